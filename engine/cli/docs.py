"""``python -m engine docs --out DIR``: the API reference as HTML pages, one per package, from the docstrings.

Built with pdoc: it reads the docstrings and each package's ``__all__`` (the public API, listed in one place per
package) with no configuration, renders reStructuredText, and writes plain static HTML (``DIR/index.html``
and a page per module); Sphinx autodoc would need a conf.py and a theme for the same pages.
"""

from __future__ import annotations

import warnings
from pathlib import Path

PACKAGES = ("engine", "engine.animation", "engine.skinning", "engine.scene", "engine.gameplay", "engine.formats",
            "engine.maths", "engine.convert", "engine.rendering", "engine.course", "engine.editing", "engine.app",
            "engine.errors")


def add_parser(sub) -> None:
    p = sub.add_parser("docs", help="build the API reference pages (HTML) from the docstrings")
    p.add_argument("--out", type=Path, required=True, help="the folder to write (index.html, a page per package)")
    p.set_defaults(run=run)


def build(out: Path) -> list[str]:
    """Write the pages into ``out``; returns the warnings pdoc gave (none is expected)."""
    try:
        import pdoc
        import pdoc.render
    except ImportError:
        from engine.errors import EngineError
        raise EngineError("the API pages are built with pdoc: pip install 'skinning-engine[docs]'") from None
    import pyglet
    pyglet.options["headless"] = True  # the rendering modules load GL when imported; no window is opened
    pdoc.render.configure(docformat="restructuredtext", footer_text="skinning-engine", show_source=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pdoc.pdoc(*PACKAGES, output_directory=out)
    return [str(w.message) for w in caught]


def run(args) -> int:
    said = build(args.out)
    for line in said:
        print(f"warning: {line}")
    pages = sorted(args.out.rglob("*.html"))
    print(f"wrote {args.out / 'index.html'} ({len(pages)} pages)")
    return 1 if said else 0
