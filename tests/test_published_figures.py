"""The published figures and their commands: every table docs/performance.md quotes names the command before it, and
that command, run small, still prints the table's header as quoted (so a quoted table is what the command prints,
not a table it printed once). The README's figures name their command too."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from tests.conftest import ROOT

PAGE = ROOT / "docs" / "performance.md"
COMMAND = re.compile(r"python -m (?:engine|game|pytest|tests\.\w+)[^`\n]*")


def output_blocks(text: str) -> list[tuple[str, list[str]]]:
    """Each indented block that is a command's output (a table or a JSON line), with the page's text before it since
    the block before (where its command is named)."""
    out, before, block = [], [], []
    for line in [*text.splitlines(), "end"]:
        if line.startswith("    ") or (block and not line.strip()):
            block.append(line[4:])
            continue
        if block:
            lines = [b for b in block if b.strip()]
            commands = [b for b in lines if b.startswith("python -m")]
            rest = [b for b in lines if not b.startswith("python -m")]
            if rest:
                out.append(("\n".join(before + commands), rest))
                before = []
            else:
                before += commands
            block = []
        before.append(line)
    return out


def headers(lines: list[str]) -> list[str]:
    """A table's header lines: those just above a rule of dashes."""
    return [" ".join(lines[i - 1].split()) for i, line in enumerate(lines) if i and set(line.strip()) == {"-"}]


def test_every_table_and_json_on_the_performance_page_names_its_command():
    blocks = output_blocks(PAGE.read_text())
    assert len(blocks) >= 10
    for before, lines in blocks:
        named = COMMAND.findall(before)
        assert named, f"no command named before the quoted output starting {lines[0][:70]!r}"
        assert headers(lines) or lines[0].startswith("{") or ":" in lines[0], lines[0]  # a table, a JSON or a titled list


def test_every_paragraph_of_the_readme_with_a_measured_figure_names_its_command():
    figure = re.compile(r"\d[\d,.]*\s?(?:ms|µs|fps|NPCs|s|seconds|cm|%|×|x raylib)(?![\w-])|\de-\d")
    text = (ROOT / "README.md").read_text()
    for paragraph in re.split(r"\n\s*\n", text):
        if figure.search(paragraph) and not paragraph.lstrip().startswith(("    ", "|")):
            assert COMMAND.search(paragraph), f"a figure with no command beside it: {paragraph[:160]!r}"


SMALL = {  # the page's command (its first words) -> the same command, small
    "python -m engine bench --peer raylib": ["bench", "--peer", "raylib", "{glb}", "--clip", "1", "--frames", "20"],
    "python -m engine bench --crowd ": ["bench", "--crowd", "3", "--frames", "5"],
    "python -m engine bench --scaling": ["bench", "--scaling", "--scaling-vertices", "500", "--scaling-joints", "20",
                                         "--frames", "3"],
    "python -m engine bench --only skinning": ["bench", "--only", "skinning", "--sizes", "500", "--repeat", "2"],
    "python -m engine bench --only morphs": ["bench", "--only", "morphs", "--morph-counts", "10", "--repeat", "5"],
    "python -m engine bench --only physics": ["bench", "--only", "physics"],
    "python -m engine bench --only render": ["bench", "--only", "render", "--repeat", "2"],
}
# --crowd-max, --scene-max and first-run take minutes even small: their own tests (test_crowd, test_bench_instruments)
# run them and check what they print


@pytest.mark.slow
@pytest.mark.render
def test_each_quoted_table_is_what_its_command_prints_now(tmp_path):
    glb = tmp_path / "guy.glb"
    assert subprocess.run([sys.executable, "-m", "engine", "export", "sample", "--gltf", str(glb)], cwd=ROOT,
                          capture_output=True).returncode == 0
    printed: dict[str, str] = {}
    checked = 0
    for before, lines in output_blocks(PAGE.read_text()):
        command = COMMAND.findall(before)[-1]
        small = next((args for start, args in SMALL.items() if command.startswith(start)), None)
        if small is None or not headers(lines):
            continue
        key = " ".join(small)
        if key not in printed:
            run = subprocess.run([sys.executable, "-m", "engine", *[a.format(glb=glb) for a in small]], cwd=ROOT,
                                 capture_output=True, text=True, timeout=900)
            assert run.returncode == 0, (key, run.stderr[-2000:])
            printed[key] = "\n".join(" ".join(line.split()) for line in run.stdout.splitlines())
        for header in headers(lines):
            assert header in printed[key], f"{command}: the page quotes {header!r}, the command prints otherwise"
            checked += 1
    assert checked >= 8 and len(printed) == len(SMALL)
