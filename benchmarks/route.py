"""Carrying the load: the route missions flown end to end, at 3 m/s and at the fastest the plan allows.

Plans missions/n5-route.yaml and missions/n10-route.yaml (hold two periods, carry the load
500 m, hold two periods) with the carrying speed as written (3 m/s) and with speed "max" (the
continuation and bisection of planner.route.max_speed), and flies each in lockstep over MAVLink
with JSBSim carriers, signing on, through the same code path as `nonstop-mav fly`, in the
laboratory world and the realistic one (`--worlds`), with the team's load controller off and on
(`--load-control`; on: the load's GNSS/INS over its own link, the loop on the route's phase). Columns:

    plan s        planning time (hold, carrying orbits, transitions and their checks)
    speed         the carrying speed (m/s over ground)
    trans margin  the transitions' smallest certified normalised margin (planned)
    load m, deg   the load's error from its moving goal, RMS after the first period (max)
    cruise m, deg the same over the cruise alone
    airspeed min  the lowest airspeed any carrier flew (stall 9.3 m/s; planned floor 14)
    slack         slack events; status: the flight's (lost: where the load left its envelope)

Plots go to --out (default out/route): each flight's load error over time, and for the first
flight the route in 3-D with the load's flown path and the margins along it.

    python benchmarks/route.py [--missions n5-route n10-route] [--worlds ideal realistic] [--speeds 3 max]
                               [--load-control off on]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402
from _args import mission_name  # noqa: E402

from nonstop_mav.flight.fly import FlyOptions, fly  # noqa: E402
from nonstop_mav.mission import parse_mission  # noqa: E402
from nonstop_mav.planner.route import route_margins  # noqa: E402
from nonstop_mav.planner.route_planning import plan_mission  # noqa: E402
from nonstop_mav.plots import plot_route_3d, plot_route_margins  # noqa: E402
from nonstop_mav.sim.metrics import load_errors  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def speed_arg(v: str):
    if v == "max":
        return v
    try:
        x = float(v)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a speed is a number of m/s or 'max', got {v!r}") from None
    if not 0 < x <= 30:
        raise argparse.ArgumentTypeError(f"a speed must be in (0, 30] m/s, got {v}")
    return x


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", nargs="*", type=mission_name, default=["n5-route", "n10-route"])
    ap.add_argument("--worlds", nargs="*", choices=("ideal", "realistic"), default=["ideal", "realistic"])
    ap.add_argument("--speeds", nargs="*", type=speed_arg, default=[3.0, "max"])
    ap.add_argument("--load-control", nargs="*", choices=("off", "on"), default=["off", "on"])
    ap.add_argument("--out", type=Path, default=Path("out") / "route")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    print(f"{'mission':10} {'world':9} {'loop':4} | {'plan s':>6} {'speed':>5} {'trans margin':>12} | {'load m':>6} {'(max)':>6} {'deg':>5} {'(max)':>6} | "
          f"{'cruise m':>8} {'deg':>5} | {'airspeed min':>12} {'slack':>5} | status", flush=True)
    curves = []
    with tempfile.TemporaryDirectory() as tmp:
        for world in a.worlds:
            for name in a.missions:
                for speed in a.speeds:
                    src = yaml.safe_load((ROOT / "missions" / f"{name}.yaml").read_text())
                    src["world"] = world
                    for leg in src["route"]["legs"]:
                        if "move_by_ned_m" in leg:
                            leg["speed_mps"] = speed
                    m = parse_mission(src)
                    t0 = time.perf_counter()
                    plan = plan_mission(m)
                    plan_s = time.perf_counter() - t0
                    r = plan.route
                    margin = min(min(tr.normalized.values()) for tr in r.transitions)
                    if not plan.feasible:
                        print(f"{name:10} {world:9} | {plan_s:6.0f} {r.leg_speed_mps[0]:5.2f} {margin:12.3f} | refused: "
                              f"{'; '.join(r.violations()[:2])}", flush=True)
                        continue
                    for loop in a.load_control:
                        curves += fly_one(plan, name, world, loop, plan_s, margin, Path(tmp) / f"{world}-{name}-{speed}-{loop}",
                                          a.out, first=not curves)
    if curves:
        fig, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
        for label, t, pe, ae in curves:
            axes[0].plot(t, pe, lw=0.8, label=label)
            axes[1].plot(t, ae, lw=0.8)
        axes[0].set_ylabel("load from its goal [m]")
        axes[1].set_ylabel("load attitude error [deg]")
        axes[1].set_xlabel("time [s]")
        axes[0].legend(fontsize=7)
        fig.suptitle("routes flown over MAVLink (JSBSim carriers, lockstep)")
        fig.tight_layout()
        fig.savefig(a.out / "route_flights.png", dpi=110)
        print(f"plots: {a.out}/route_flights.png, route_3d.png, route_margins.png")
    sys.exit(0)


def fly_one(plan, name: str, world: str, loop: str, plan_s: float, margin: float, out: Path, plots: Path, first: bool) -> list:
    """One route flight, its table row printed; its curve (and the first flight's route plots)."""
    r = plan.route
    logs = []
    w0 = time.perf_counter()
    s = fly(plan, FlyOptions(lockstep=True, gcs=None, out=out, progress=False, load_control=loop,
                             free_ports=True, products=False, streamer_log=False, on_log=logs.append), log=lambda x: None)
    wall = time.perf_counter() - w0
    log = logs[0]
    cr = next(row for row in s["route"]["segments"] if row["kind"] == "cruise")
    p, q = s["load_position_error_m"], s["load_attitude_error_deg"]
    print(f"{name:10} {world:9} {loop:4} | {plan_s:6.0f} {r.leg_speed_mps[0]:5.2f} {margin:12.3f} | {p['rms']:6.3f} {p['max']:6.3f} "
          f"{q['rms']:5.2f} {q['max']:6.1f} | {cr['load_position_error_m']['rms']:8.3f} {cr['load_attitude_error_deg']['rms']:5.2f} | "
          f"{s['airspeed_mps']['min']:12.2f} {s['slack_events']:5d} | {s['status']} ({wall:.0f} s wall, "
          f"carried {s['route']['carried_m']:.1f} m)", flush=True)
    if s["status_reasons"]:
        print(f"{'':23}{'; '.join(s['status_reasons'])[:300]}", flush=True)
    goal = plan.load_goal_ned_m(log.time_s)
    pe, ae = load_errors(log, goal, plan.orbit.R_ned_from_frd)
    if first:
        t = np.arange(0.0, r.duration_s, 0.5)
        plot_route_3d(r, plots / "route_3d.png", f"{name}, {world} world: the route and the load flown", log)
        plot_route_margins(r, route_margins(r, t), t, plots / "route_margins.png",
                           f"{name}: margins along the route (planned, inside the tracking budget)")
    return [(f"{name} {world} {r.leg_speed_mps[0]:.2f} m/s, loop {loop}", log.time_s, pe, ae)]


if __name__ == "__main__":
    main()
