"""The API reference: the pages build with pdoc with no warnings, and every public name has a docstring."""

from __future__ import annotations

import importlib

import pytest

from engine.cli import main
from engine.cli.docs import PACKAGES


def test_the_api_pages_build_with_no_warnings(tmp_path, capsys):
    assert main(["docs", "--out", str(tmp_path / "api")]) == 0
    out = capsys.readouterr().out
    assert "warning" not in out and (tmp_path / "api" / "index.html").exists()
    for package in PACKAGES:
        page = tmp_path / "api" / (package.replace(".", "/") + ".html")
        assert page.exists() or (tmp_path / "api" / package.replace(".", "/") / "index.html").exists(), package


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_has_a_docstring(package):
    import pdoc.doc
    import pyglet
    pyglet.options["headless"] = True
    module = pdoc.doc.Module(importlib.import_module(package))
    assert module.docstring.strip(), package
    undocumented = [m.name for m in module.members.values() if not m.docstring.strip()]
    assert undocumented == [], f"{package}: {undocumented}"
