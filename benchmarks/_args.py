"""Argument types the benchmark scripts share: a bad name or number is argparse's one line and
exit 2, not a traceback."""

from __future__ import annotations

import argparse
from pathlib import Path

MISSIONS = Path(__file__).resolve().parents[1] / "missions"


def mission_name(v: str) -> str:
    """A mission of missions/ by its name (n5, n10, ...)."""
    if not (MISSIONS / f"{v}.yaml").is_file():
        names = sorted(p.stem for p in MISSIONS.glob("*.yaml"))
        raise argparse.ArgumentTypeError(f"no mission {v!r} in missions/ ({', '.join(names)})")
    return v


def positive(v: str) -> float:
    """A finite number above zero."""
    try:
        x = float(v)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {v!r}") from None
    if not (x > 0.0 and x < float("inf")):
        raise argparse.ArgumentTypeError(f"must be above zero, got {v}")
    return x
