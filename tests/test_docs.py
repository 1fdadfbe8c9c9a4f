"""The README and docs/ as a newcomer reads them: short, free of the project's history, and every command in
them accepted by the command it names; the scene file in the README plays as written."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from tests.conftest import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
ISSUE_NUMBER = re.compile(r"(?<!\]\] )(?<![\w/&])#\d+\b")  # "[[character]] #1" is how a scene error names a table
OPTION = re.compile(r"(?<![\w-])--[a-z][\w-]*")


def code_lines(text: str) -> list[str]:
    """Lines of the page's code: indented blocks and fenced blocks, a continued command joined to its first line."""
    out, fenced = [], False
    for line in text.splitlines():
        if line.startswith("```"):
            fenced = not fenced
            continue
        if fenced or line.startswith("    "):
            stripped = line.strip()
            if out and stripped.startswith(("[--", "--", "(--")) and out[-1].startswith("python -m "):
                out[-1] += " " + stripped
            else:
                out.append(stripped)
    return out


def commands() -> list[tuple[str, str]]:
    """Every ``python -m engine …`` and ``python -m game …`` of the pages: in code blocks, and in inline code."""
    found = []
    for page in PAGES:
        text = page.read_text()
        inline = [span for span in re.findall(r"`(python -m [^`]+)`", text.replace("\n", " "))]
        for line in code_lines(text) + inline:
            line = re.sub(r"\s{2,}#.*$|\s{3,}\S.*$", "", line) if not line.startswith("python -m game edit") else line
            if re.match(r"python -m (engine [a-z]|game( |$))", line):
                found.append((page.name, line))
    return found


def parser_for(line: str):
    words = line.split()
    if words[2] == "engine":
        from engine.cli import build_parser
        top = build_parser()
        sub = next(a for a in top._actions if a.__class__.__name__ == "_SubParsersAction")
        return sub.choices[words[3]]
    from game.options import parser
    kind = words[3] if len(words) > 3 else ""
    return parser(viewer=kind == "view", editor=kind == "edit")


def test_the_readme_is_at_most_200_lines_and_links_every_docs_page():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    for page in PAGES[1:]:
        assert f"(docs/{page.name})" in text, page.name


LOCAL_LINK = re.compile(r"\]\((?!https?://|#|mailto:)([^)\s]+)\)")


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_every_picture_and_page_a_page_links_is_there(page):
    """Links and pictures are read from where the page is (a docs page's ``../assets``), as GitHub shows them."""
    missing = [target for target in LOCAL_LINK.findall(page.read_text())
               if not (page.parent / target.split("#")[0]).exists()]
    assert not missing, missing


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_no_page_names_an_issue_or_the_projects_history(page):
    text = page.read_text()
    assert not ISSUE_NUMBER.findall(text), ISSUE_NUMBER.findall(text)
    for phrase in ("this round", "the last stop", "last stop's", "skinning-engine[docs]", "asked ("):
        assert phrase not in text, phrase


def test_the_pages_hold_the_commands_they_should():
    found = commands()
    assert len(found) > 30
    assert {line.split()[3] for _, line in found if line.split()[2] == "engine"} >= {
        "info", "validate", "pose", "convert", "export", "bench", "retarget", "handout", "grade", "docs"}


@pytest.mark.parametrize("page, line", commands())
def test_every_command_in_the_docs_is_accepted_by_the_command_it_names(page, line):
    accepted = set(parser_for(line)._option_string_actions)
    unknown = [option for option in OPTION.findall(line) if option not in accepted]
    assert not unknown, f"{page}: {line}: {unknown} not options of this command"


def test_the_readmes_scene_file_plays_as_written(tmp_path):
    from engine.gameplay.scene_file import read_scene
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", text, re.S)
    assert blocks
    for k, block in enumerate(blocks):
        scene = tmp_path / f"scene_{k}.toml"
        scene.write_text(block)
        read_scene(scene)
        run = subprocess.run([sys.executable, "-m", "game", "--scene", str(scene), "--headless", "--size", "64x48",
                              "--frames", "20", "--input", "hold W 0.3"], capture_output=True, text=True, cwd=ROOT,
                             timeout=300)
        assert run.returncode == 0, run.stderr
