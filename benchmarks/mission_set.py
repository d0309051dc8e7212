"""Is "flyable" true in flight? Plans every mission of missions/set/ and the shipped n5 and n10;
flies each flyable one for 5 periods in lockstep (JSBSim X8 carriers over MAVLink, signing on,
the default world) and prints, per mission: the plan's verdict, its worst margins inside the
tracking budget, and the flight's verdict against the plan's promise (slack, tension, airspeed,
bank, the load within what the budget allows). Refused missions print their reason and advice.
Then plan time and lockstep speed against the team size (ratios to n = 5, in this one run).

    python benchmarks/mission_set.py [MISSION.yaml ...] [--periods 5]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fly_speed import timed_flight  # noqa: E402

from nonstop_mav.flight.fly import FlyOptions, fly
from nonstop_mav.mission import load_mission
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.planner.report import summary

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("missions", nargs="*")
    ap.add_argument("--periods", type=float, default=5.0)
    a = ap.parse_args()
    paths = [Path(p) for p in a.missions] or [ROOT / "missions" / "n5.yaml", ROOT / "missions" / "n10.yaml",
                                              *sorted((ROOT / "missions" / "set").glob("*.yaml"), key=lambda p: (len(p.stem), p.stem))]
    scale = []
    largest = None
    with tempfile.TemporaryDirectory() as tmp:
        for path in paths:
            m = load_mission(path)
            plan = make_plan(m)
            sm = summary(plan)
            ib = sm["inside_budget"]
            b = sm["binding"]
            head = (f"{m.name:18s} n={m.n:2d} k={m.cables.stiffness_n_per_m:g} N/m: plan {plan.plan_time_s:5.1f} s, "
                    f"{'FLYABLE' if plan.feasible else 'REFUSED'}; worst margin {b['constraint']} {b['margin']:.3g} {b['unit']}; "
                    f"inside the budget tension {ib['tension_n']['min']:.2f}-{ib['tension_n']['max']:.2f} N, "
                    f"load up to {ib['load_shift_m_max']:.2f} m / {ib['load_tilt_deg_max']:.1f} deg")
            print(head, flush=True)
            if not plan.feasible:
                for v in sm["violations"][:3]:
                    print(f"    {v}")
                for v in sm["advice"]:
                    print(f"    advice: {v['note']}")
                continue
            dur = a.periods * plan.orbit.period_s
            w0 = time.perf_counter()
            s = fly(plan, FlyOptions(duration_s=dur, lockstep=True, gcs=None, out=Path(tmp) / m.name, progress=False),
                    log=lambda x: None)
            wall = time.perf_counter() - w0
            pc = s["plan_check"]
            f, tr = pc["flown"], pc["tracking"]
            print(f"    flown {dur:.0f} s ({s['real_time_factor']:.2f}x real time): {s['status']}, promise "
                  f"{'kept' if pc['kept'] else 'BROKEN'}; slack {s['slack_events']}, tension {f['tension_n']['min']:.2f}-"
                  f"{f['tension_n']['max']:.2f} N, airspeed {f['airspeed_mps']['min']:.1f}-{f['airspeed_mps']['max']:.1f} m/s, "
                  f"bank {f['bank_deg_max']:.1f} deg, load {f['load_shift_m_max']:.3f} m / {f['load_tilt_deg_max']:.2f} deg; "
                  f"tracking along {tr['along_cable_m']:.3f} m, across {tr['across_cable_m']:.3f} m, airspeed "
                  f"{tr['airspeed_mps']:.2f} m/s, bank +{tr['bank_deg']:.1f} deg", flush=True)
            for x in pc["broken"]:
                print(f"    broken: {x}")
            if s["status_reasons"]:
                print(f"    reasons: {'; '.join(s['status_reasons'])}")
            scale.append((m.n, m.name, plan.plan_time_s, s["real_time_factor"], wall))
            if largest is None or m.n > largest.orbit.n:
                largest = plan
        if largest is not None:
            # Where the per-carrier cost goes in the largest team: 20 s with timers on each part.
            s, acc = timed_flight(largest, 20.0, Path(tmp) / "timed")
            steps = s["sim_time_s"] * 60.0 * largest.orbit.n  # carrier-steps at 60 Hz control
            wall = s["wall_time_s"]
            print(f"\nwhere the time goes at n = {largest.orbit.n} ({largest.mission.name}, 20 s, instrumented):")
            for k, v in list(acc.items()) + [("the rest (loop, logging, waits)", wall - sum(acc.values()))]:
                print(f"  {k:34s} {1e6 * v / steps:7.1f} us per carrier-step  {100 * v / wall:5.1f} %")
    base = next((x for x in scale if x[0] == 5), scale[0] if scale else None)
    if base:
        print("\nscale (ratios to the n = 5 flight of this run):")
        for n, name, tp, rtf, _ in sorted(scale):
            print(f"  n={n:2d} {name:18s} plan {tp:6.1f} s ({tp / base[2]:5.2f}x), lockstep {rtf:6.2f}x real time "
                  f"({base[3] / rtf:5.2f}x slower; carrier-steps per second {n * rtf / (base[0] * base[3]):.2f}x)")
    sys.exit(0)


if __name__ == "__main__":
    main()
