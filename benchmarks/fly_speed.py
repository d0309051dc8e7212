"""How fast `nonstop-mav fly --lockstep` runs, and what bounds it, measured in one run.

Prints, for missions/n5.yaml and missions/n10.yaml: the lockstep real-time factor (simulated
seconds per wall second) over several repetitions (median and best: this machine's speed
varies from run to run), the ratio of that to bare JSBSim stepping measured here in the same
run, and where the time of one step goes (carriers' autopilots, JSBSim, the load integrator,
the MAVLink bridges, the rest). Then a wall-clock flight at real time: the setpoint rate and
the phase skew between carriers, measured at the carriers.

    python benchmarks/fly_speed.py [--repeats 3] [--seconds 40]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from nonstop_mav.carriers.autopilot.fixed_wing import FixedWingAutopilot
from nonstop_mav.carriers.jsbsim_aircraft import JSBSimAircraft
from nonstop_mav.flight.fly import FlyOptions, fly
from nonstop_mav.mavlink.bridge import VehicleBridge
from nonstop_mav.mission import load_mission
from nonstop_mav.physics.geodesy import GeodeticOrigin
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.sim.load import LoadSim

ROOT = Path(__file__).resolve().parents[1]


def bare_jsbsim_rtf(seconds: float = 20.0) -> float:
    """Real-time factor of one bare JSBSim X8 stepped at 120 Hz (no autopilot)."""
    ac = JSBSimAircraft("skywalker_x8", GeodeticOrigin(47.3977, 8.5456, 488.0), None, 1.0 / 120.0)
    ac.set_state((0.0, 0.0, -100.0), (18.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    ac.set_controls(0.0, 0.0, 0.0, 0.67)
    n = int(seconds * 120)
    t0 = time.perf_counter()
    for _ in range(n):
        ac.step()
    return seconds / (time.perf_counter() - t0)


def timed_flight(plan, seconds: float, out: Path):
    """One lockstep flight with timers around the parts of a step."""
    acc: dict[str, float] = {}
    originals = []

    def wrap(cls, name, key):
        f = getattr(cls, name)
        originals.append((cls, name, f))

        def g(*a, **k):
            t = time.perf_counter()
            try:
                return f(*a, **k)
            finally:
                acc[key] = acc.get(key, 0.0) + time.perf_counter() - t
        setattr(cls, name, g)

    wrap(FixedWingAutopilot, "update", "autopilots")
    wrap(JSBSimAircraft, "step", "JSBSim")
    wrap(LoadSim, "advance", "load integrator")
    wrap(VehicleBridge, "poll", "MAVLink bridges")
    wrap(VehicleBridge, "publish", "MAVLink bridges")
    wrap(VehicleBridge, "apply_due", "MAVLink bridges")
    try:
        s = fly(plan, FlyOptions(duration_s=seconds, lockstep=True, gcs=None, out=out, progress=False), log=lambda x: None)
    finally:
        for cls, name, f in originals:
            setattr(cls, name, f)
    return s, acc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=40.0)
    args = ap.parse_args()
    bare = bare_jsbsim_rtf()
    print(f"bare JSBSim X8 at 120 Hz: {bare:.0f}x real time")
    with tempfile.TemporaryDirectory() as tmp:
        for name, target in (("n5", 10.0), ("n10", 5.0)):
            plan = make_plan(load_mission(ROOT / "missions" / f"{name}.yaml"))
            rtfs = []
            for k in range(args.repeats):
                s = fly(plan, FlyOptions(duration_s=args.seconds, lockstep=True, gcs=None, out=Path(tmp) / name, progress=False),
                        log=lambda x: None)
                assert s["status"] == "ok", s["status"]
                rtfs.append(s["real_time_factor"])
            med = statistics.median(rtfs)
            print(f"\n{name}: lockstep {med:.1f}x real time (median of {args.repeats}; best {max(rtfs):.1f}, worst {min(rtfs):.1f}; "
                  f"target {target:g}x) = {med / bare:.4f} of bare JSBSim, {med * plan.orbit.n / bare:.3f} per carrier")
            s, acc = timed_flight(plan, args.seconds, Path(tmp) / f"{name}-timed")
            wall = s["wall_time_s"]
            steps = s["sim_time_s"] * 60.0
            autopilot = acc.get("autopilots", 0.0)
            parts = {"carriers' autopilots": autopilot, "JSBSim": acc.get("JSBSim", 0.0),
                     "load integrator": acc.get("load integrator", 0.0), "MAVLink bridges": acc.get("MAVLink bridges", 0.0)}
            # advance_load is outside the carriers; the carriers' other glue is in "the rest".
            rest = wall - sum(parts.values())
            print(f"  where a step goes ({steps / wall:.0f} steps/s at 60 Hz control, the instrumented run is slower):")
            for k, v in list(parts.items()) + [("the rest (carrier glue, loop, logging, waits)", rest)]:
                print(f"    {k:48s} {1e6 * v / steps:7.1f} us  {100 * v / wall:5.1f} %")
        plan = make_plan(load_mission(ROOT / "missions" / "n5.yaml"))
        s = fly(plan, FlyOptions(duration_s=20.0, speedup=1.0, gcs=None, out=Path(tmp) / "wall", progress=False), log=lambda x: None)
        r = s["setpoint_rate_hz"]
        print(f"\nn5 at real time, 20 s: setpoint rate measured at the carriers {r['min']:.2f} to {r['max']:.2f} Hz "
              f"(requested {r['requested']:g}); phase skew between carriers max {s['phase_skew_ms']['max']:.2f} ms, "
              f"99th percentile {s['phase_skew_ms']['p99']:.2f} ms; longest gap between setpoint stamps "
              f"{max(s['setpoint_gap_ms_max'])} ms; real-time factor {s['real_time_factor']:.3f}")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
