"""The demo's scenes, as data (engine/gameplay/scene_file.py reads them)."""

from pathlib import Path

SAMPLE_SCENE = Path(__file__).with_name("sample.toml")
