"""``python -m engine``: info, pose, validate, bench, convert, export."""

from __future__ import annotations

import argparse
import sys
import warnings

from engine.errors import EngineError


def build_parser() -> argparse.ArgumentParser:
    from engine.cli import bench, convert, export, info, pose, validate

    parser = argparse.ArgumentParser(prog="python -m engine", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for module in (info, pose, validate, bench, convert, export):
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    warnings.simplefilter("default")
    warnings.formatwarning = lambda message, category, *rest: f"warning: {message}\n"
    try:
        return int(args.run(args) or 0)
    except EngineError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
