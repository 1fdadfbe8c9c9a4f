"""The project's own sample character (``assets/``), made by :mod:`engine.authoring.sample_character`."""

from __future__ import annotations

from pathlib import Path

from engine.skinning.skinned_game_object import SkinnedGameObject

ASSETS = Path(__file__).resolve().parents[2] / "assets"
SAMPLE_CLIPS = ("idle", "walk", "run", "jab", "wave")
SAMPLE = {"obj": ASSETS / "guy.obj", "weights": ASSETS / "guy_weights.xml",
          "htr": [ASSETS / f"guy_{clip}.htr" for clip in SAMPLE_CLIPS]}


def load_sample() -> SkinnedGameObject:
    return SkinnedGameObject.load(SAMPLE["obj"], SAMPLE["weights"], SAMPLE["htr"], "guy")
