"""The `nonstop-mav` command line."""

from __future__ import annotations

import argparse
import sys

from . import __version__


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="nonstop-mav", description="Cooperative fixed-wing carriers holding a cable-suspended load still.")
    ap.add_argument("--version", action="version", version=f"nonstop-mav {__version__}")
    ap.add_subparsers(dest="command", metavar="COMMAND")
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    if args.command is None:
        ap.print_help()
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
