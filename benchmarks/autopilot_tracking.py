"""Tracking figures of the JSBSim carrier's autopilot (no load attached), as the issue asks them.

Cases (each started in the target's planned state; one lap to converge unless stated):
  circle           60 m radius at 16 m/s, 5 laps measured; also started 28 m off, flying away
  crosswind        the same circle in a steady 5 m/s crosswind
  inclined+pull    inclined ellipse, 15 to 20.5 m/s, +-8 deg climb, 6 N pulling down and inwards
  wrong model      inclined+pull with the controller's airframe model deliberately off
  energy-adverse   the ellipse flown fastest at the top: it asks for more braking than drag and
                   a windmilling propeller give, the error a thrust-infeasible plan costs
For each: 3-D RMS and max of the hook's distance from the time-parametrised target, split into
along-track, cross-track and vertical parts, and the airspeed range.

    python benchmarks/autopilot_tracking.py [--laps 5]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # the test harness (tests/harness.py) flies the targets

from harness import circle, fly_target, inclined_orbit, perturbed_airframe, pull_towards  # noqa: E402

from nonstop_mav.carriers.jsbsim_carrier import JSBSimCarrier  # noqa: E402
from nonstop_mav.mission import load_mission  # noqa: E402
from nonstop_mav.planner.plan import make_plan  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--laps", type=int, default=5, help="laps measured after the first")
    args = ap.parse_args()
    n = args.laps
    circ, Tc = circle()
    orb, To = inclined_orbit()
    adverse, Ta = inclined_orbit(speed_swing_mps=-2.6)
    pull = pull_towards((0.0, 0.0, -60.0), 6.0)
    cases = []

    def run(name, car, target, T, force=None, start=None):
        t0 = time.perf_counter()
        if start is not None:
            car.reset(*start, np.zeros(3), 0.0)
        r = fly_target(car, target, (n + 1) * T, force, reset=start is None)
        cases.append((name, r.stats(T, (n + 1) * T), (n + 1) * T / (time.perf_counter() - t0)))

    run("circle 60 m / 16 m/s", JSBSimCarrier(), circ, Tc)
    run("circle, started 28 m off", JSBSimCarrier(), circ, Tc,
        start=(np.array([40.0, -20.0, -95.0]), np.array([18.0, 0.0, 0.0]), np.zeros(3)))
    run("circle, 5 m/s crosswind", JSBSimCarrier(wind_ned_mps=(0.0, 5.0, 0.0)), circ, Tc)
    run("inclined ellipse + 6 N pull", JSBSimCarrier(), orb, To, pull)
    car = JSBSimCarrier()
    car.airframe = perturbed_airframe(car.airframe)
    run("  same, wrong airframe model", car, orb, To, pull)
    run("energy-adverse ellipse + pull", JSBSimCarrier(), adverse, Ta, pull)
    # The designer's own orbits: every carrier of missions/n5.yaml alone, with the planned
    # cable force at its hook, at the flight's control rate (autopilot 60 Hz, JSBSim 120 Hz)
    # and at 120 Hz, setpoints at 50 Hz.
    m = load_mission(ROOT / "missions" / "n5.yaml")
    orbit = make_plan(m).orbit
    for dt, k in ((1 / 60, 2), (1 / 120, 1)):
        for i in range(m.n):
            def target(t, i=i):
                kin = orbit.at_time(np.array([t]))
                return kin.pos_ned_m[0, i], kin.vel_ned_mps[0, i], kin.acc_ned_mps2[0, i]

            def planned_pull(t, p, i=i):
                kin = orbit.at_time(np.array([t]))
                return -kin.tension_n[0, i] * (kin.q_frd[0, i] @ orbit.R_ned_from_frd.T)

            car = JSBSimCarrier(m.aircraft.model, m.origin, dt_s=dt, fdm_steps=k)
            t0 = time.perf_counter()
            r = fly_target(car, target, (n + 1) * orbit.period_s, planned_pull, setpoint_period_s=1 / m.flight.setpoint_rate_hz)
            cases.append((f"n5 carrier {i}, planned pull, {1 / dt:.0f} Hz", r.stats(orbit.period_s, (n + 1) * orbit.period_s),
                          (n + 1) * orbit.period_s / (time.perf_counter() - t0)))

    print(f"hook tracking error over laps 2..{n + 1} (m); airspeed (m/s); x real time of the run")
    print(f"{'case':32s} {'RMS':>6s} {'max':>6s} | {'along':>6s} {'max':>6s} | {'cross':>6s} {'max':>6s} | "
          f"{'vert':>6s} {'max':>6s} | {'Va min':>6s} {'Va max':>6s} | {'speed':>6s}")
    for name, s, speed in cases:
        print(f"{name:32s} {s['rms_m']:6.3f} {s['max_m']:6.3f} | {s['along_rms_m']:6.3f} {s['along_max_m']:6.3f} | "
              f"{s['cross_rms_m']:6.3f} {s['cross_max_m']:6.3f} | {s['vertical_rms_m']:6.3f} {s['vertical_max_m']:6.3f} | "
              f"{s['airspeed_min_mps']:6.2f} {s['airspeed_max_mps']:6.2f} | {speed:5.0f}x")


if __name__ == "__main__":
    main()
