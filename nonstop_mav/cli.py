"""The `nonstop-mav` command line.

Exit codes: 0 success (a flyable plan, a completed flight), 1 the job ran but the result is
not acceptable (plan not flyable, flight ended early), 2 bad input (one line per problem on
stderr, no traceback), 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path

from . import __version__
from .errors import InputError


def json_safe(obj):
    """Replace NaN and infinities (not valid JSON) with null, recursively."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def _out_dir(arg: str | None) -> Path | None:
    if arg is None:
        return None
    out = Path(arg)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {arg}: exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"--out {arg}: cannot create directory ({e.strerror})") from None
    return out


def cmd_plan(args: argparse.Namespace) -> int:
    from .mission import load_mission
    from .plan import format_table, make_plan, save_plan, summary
    from .plots import plot_orbit_3d, plot_profiles

    m = load_mission(args.mission)
    out = _out_dir(args.out)
    plan = make_plan(m)
    written = []
    if out is not None:
        save_plan(plan, out / "plan.json")
        plot_orbit_3d(plan.orbit, out / "orbits_3d.png", f"{m.name}: {plan.method} plan")
        plot_profiles(plan.orbit, m, out / "profiles.png", f"{m.name}: {plan.method} plan, period {plan.orbit.period_s:.1f} s")
        written = ["plan.json", "orbits_3d.png", "profiles.png"]
    if args.json:
        print(json.dumps(json_safe(summary(plan))))
    else:
        print(format_table(plan))
        if written:
            print(f"wrote {', '.join(str(out / w) for w in written)}")
    return 0 if plan.feasible else 1


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="nonstop-mav", description="Cooperative fixed-wing carriers holding a cable-suspended load still.")
    ap.add_argument("--version", action="version", version=f"nonstop-mav {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    p = sub.add_parser("plan", help="design the carrier orbits of a mission and check them")
    p.add_argument("mission", help="mission file (YAML)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.add_argument("--out", metavar="DIR", help="write plan.json and PNG plots into DIR")
    p.set_defaults(func=cmd_plan)
    return ap




def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:  # argparse already printed its one-line usage error
        return 2 if e.code not in (0, None) else 0
    if args.command is None:
        ap.print_help()
        return 2
    warnings.simplefilter("ignore")  # findings reach the user through the reports, not as warnings
    try:
        return args.func(args)
    except InputError as e:
        for line in e.lines:
            print(f"nonstop-mav: error: {line}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("nonstop-mav: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
