"""A wind that changes in flight: the team moved to plans for the new wind, against flying on.

Flies missions/n10-wind.yaml (n10 holding its load while the wind rises from calm to 5 m/s over
60 s from 40 s on, then stays) in lockstep over MAVLink with JSBSim carriers, signing on, through
the same code path as `nonstop-mav fly --wind-replan`, with the wind watch on and off. The
laboratory world (--world ideal: perfect sensing, the plant's own model, straight massless
lines, no turbulence, the mission's gust kept) or the realistic one. Printed: every replan
(when it was decided, when its transition ran, the wind it planned for, the planning's wall time
against the flight time it had), and per flight the load's errors before, during and after the
rise, the estimate's error, the lowest airspeed and tension, slack events and the status.

With --load-control on both flights fly the team's load controller (which follows each new plan).

    python benchmarks/wind_replan.py [--mission n10-wind] [--world ideal|realistic] [--load-control off|on]
                                     [--out out/wind_replan]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from _args import mission_name  # noqa: E402

from nonstop_mav.flight.fly import FlyOptions, fly  # noqa: E402
from nonstop_mav.mission import load_mission  # noqa: E402
from nonstop_mav.physics.air import AirConfig, gust_velocity_ned_mps  # noqa: E402
from nonstop_mav.planner.plan import make_plan  # noqa: E402
from nonstop_mav.sim.metrics import load_errors  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def lab_mission(path: Path):
    """The mission in the laboratory world with its gust kept (`world: ideal` drops the air)."""
    real = load_mission(path)
    lab = load_mission(path, world="ideal")
    return dataclasses.replace(lab, air=AirConfig(None, real.air.gust))


def figures(log, orbit, gust) -> dict:
    pe, ae = load_errors(log, orbit.load_pos_ned_m, orbit.R_ned_from_frd)
    t = log.time_s
    out = {}
    g0, g1 = gust.start_s, gust.start_s + gust.rise_s
    for name, sel in (("before", (t > 10) & (t < g0)), ("rise", (t >= g0) & (t < g1)), ("after", t >= g1)):
        out[name] = (float(np.sqrt(np.mean(pe[sel] ** 2))), float(pe[sel].max()), float(np.sqrt(np.mean(ae[sel] ** 2))), float(ae[sel].max()))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mission", type=mission_name, default="n10-wind")
    ap.add_argument("--world", choices=("ideal", "realistic"), default="ideal")
    ap.add_argument("--load-control", choices=("off", "on"), default="off")
    ap.add_argument("--out", type=Path, default=Path("out/wind_replan"))
    args = ap.parse_args()
    path = ROOT / "missions" / f"{args.mission}.yaml"
    m = lab_mission(path) if args.world == "ideal" else load_mission(path)
    gust = m.air.gust
    if gust is None:
        sys.exit(f"{path}: the mission has no air.gust (the wind that changes)")
    plan = make_plan(m)
    print(f"{m.name} ({args.world}): planned in {plan.plan_time_s:.1f} s, period {plan.orbit.period_s:.1f} s; "
          f"the wind {np.linalg.norm(gust.velocity_ned_mps):g} m/s over {gust.rise_s:g} s from {gust.start_s:g} s")
    args.out.mkdir(parents=True, exist_ok=True)
    runs = {}
    for replan in (True, False):
        logs = []
        with tempfile.TemporaryDirectory() as d:
            s = fly(plan, FlyOptions(lockstep=True, gcs=None, out=Path(d), progress=False, free_ports=True, streamer_log=False,
                                     wind_replan=replan, products=False, on_log=logs.append, load_control=args.load_control))
        runs[replan] = (s, logs[0])
    s, log = runs[True]
    wr = s["wind_replan"]
    print("\nreplans: decided  transition       wind planned for   planning  budget  span     certified  transition margin")
    for r in wr["replans"]:
        print(f"         {r['decided_s']:6.1f}  {r['start_s']:6.1f}-{r['end_s']:6.1f}  "
              f"[{r['wind_to_ned_mps'][0]:5.2f}, {r['wind_to_ned_mps'][1]:5.2f}]     {r['planning_s']:5.2f} s  "
              f"{r['switch_s'] - r['decided_s']:5.1f} s  {r['span_periods']:4.1f} per  {str(r['certified']):9}  "
              f"{r['transition_binding']['constraint']} {r['transition_binding']['margin']:+.3f} (offset winds {r['transition_margin_offset_winds']:+.3f})")
    for r in wr["refused"]:
        took = "still planning" if r["planning_s"] is None else f"planning {r['planning_s']:.2f} s"
        print(f"  refused at {r['decided_s']:.1f} s: {r['refused']} ({took})")
    est = np.array([e[1] for e in wr["estimates"]])
    te = np.array([e[0] for e in wr["estimates"]])
    truth = np.array([gust_velocity_ned_mps(t - 2.75, gust) for t in te])  # an estimate is of the wind ~lag + window/2 before
    now = np.array([gust_velocity_ned_mps(t, gust) for t in te])
    print(f"\nwind estimate: {len(te)} estimates; off the wind {2.75:g} s before by {np.abs(est - truth)[:, :2].max():.3f} m/s at most "
          f"(RMS {np.sqrt(np.mean(np.sum((est - truth)[:, :2] ** 2, axis=1))):.3f}); off the wind at the decision by "
          f"{np.linalg.norm((est - now)[:, :2], axis=1).max():.3f} at most")
    print("\nflight        load m RMS (max) before | rise | after         load deg RMS (max) before | rise | after   airspeed min  tension    slack  status")
    for replan, (s, log) in runs.items():
        f = figures(log, plan.orbit, gust)
        pos = " | ".join(f"{f[k][0]:.3f} ({f[k][1]:.3f})" for k in ("before", "rise", "after"))
        att = " | ".join(f"{f[k][2]:.2f} ({f[k][3]:.1f})" for k in ("before", "rise", "after"))
        print(f"{'replanned' if replan else 'flown on':12}  {pos}   {att}   {s['airspeed_mps']['min']:6.2f} m/s  "
              f"{s['tension_n']['min']:.1f}-{s['tension_n']['max']:.1f} N  {s['slack_events']:4d}  {s['status']} {s['status_reasons'][:2]}")
    fig, ax = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    ax[0].plot(te, np.linalg.norm(est[:, :2], axis=1), label="estimated (wind watch)")
    tt = np.linspace(0, log.time_s[-1], 500)
    ax[0].plot(tt, [np.linalg.norm(gust_velocity_ned_mps(t, gust)) for t in tt], "k--", label="true")
    for r in wr["replans"]:
        for a in ax:
            a.axvspan(r["start_s"], r["end_s"], color="tab:green", alpha=0.15)
        ax[0].plot([r["start_s"], r["end_s"]], [np.linalg.norm(r["wind_from_ned_mps"][:2]), np.linalg.norm(r["wind_to_ned_mps"][:2])], "g-", lw=2)
    ax[0].set_ylabel("wind m/s")
    ax[0].legend()
    for replan, (s, lg) in runs.items():
        pe, _ = load_errors(lg, plan.orbit.load_pos_ned_m, plan.orbit.R_ned_from_frd)
        ax[1].plot(lg.time_s, pe, label="replanned" if replan else "flown on")
        ax[2].plot(lg.time_s, lg.airspeed_mps.min(axis=1), label="replanned" if replan else "flown on")
    ax[1].set_ylabel("load position error m")
    ax[1].legend()
    ax[2].axhline(m.aircraft.airspeed_min_mps, color="r", lw=0.8)
    ax[2].set_ylabel("lowest airspeed m/s")
    ax[2].set_xlabel("t s (green: transitions to a plan for the new wind)")
    fig.tight_layout()
    fig.savefig(args.out / "wind_replan.png", dpi=110)
    print(f"\nplot: {args.out / 'wind_replan.png'}")


if __name__ == "__main__":
    main()
