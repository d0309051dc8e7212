"""How fast the JSBSim carriers run: simulated seconds per wall-clock second at 120 Hz.

Measured in one process, one after the other:
  bare      the skywalker_x8 FDM alone (fdm.run() in a loop), the reference every ratio is
            given against (a small aircraft steps about 800x real time on this machine);
  boundary  the same plus reading the full SI state through the boundary each step;
  1 carrier a JSBSimCarrier with its autopilot, a setpoint every step (the worst case);
  N carriers N of them stepped together, round robin (the load simulation's pattern).
Each ratio is also given relative to bare.

    python benchmarks/carrier_speed.py [--seconds 60] [--carriers 10]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from nonstop_mav.carriers.base import Setpoint
from nonstop_mav.carriers.jsbsim_aircraft import JSBSimAircraft
from nonstop_mav.carriers.jsbsim_carrier import DEFAULT_ORIGIN, JSBSimCarrier


def circle(phase: float, radius_m=60.0, speed_mps=16.0, alt_m=100.0):
    w = speed_mps / radius_m

    def target(t):
        c, s = math.cos(w * t + phase), math.sin(w * t + phase)
        return (np.array([radius_m * c, radius_m * s, -alt_m]), np.array([-speed_mps * s, speed_mps * c, 0.0]),
                np.array([-speed_mps * w * c, -speed_mps * w * s, 0.0]))
    return target


def one_aircraft(seconds: float, with_read: bool) -> float:
    """The bare FDM (fdm.run()) or the boundary's step + SI read, in near-level flight."""
    ac = JSBSimAircraft("skywalker_x8", DEFAULT_ORIGIN)
    ac.set_controls(0.0, -0.05, 0.0, 0.6)
    ac.set_state((0.0, 0.0, -100.0), (16.0, 0.0, 0.0), (0.0, 0.06, 0.0), (0.0, 0.0, 0.0))
    ac.spin_up()
    n = int(seconds / ac.dt_s)
    run = ac.fdm.run
    t0 = time.perf_counter()
    if with_read:
        for _ in range(n):
            ac.step()
            ac.read()
    else:
        for _ in range(n):
            run()
    return n * ac.dt_s / (time.perf_counter() - t0)


def carriers(count: int, seconds: float, control_hz: float = 120.0) -> float:
    """count carriers stepped together; control_hz 60 is the flights' rate (JSBSim stays at 120 Hz)."""
    cars, targets = [], []
    for i in range(count):
        tgt = circle(2.0 * math.pi * i / count)
        car = JSBSimCarrier(dt_s=1.0 / control_hz, fdm_steps=int(round(120.0 / control_hz)))
        car.reset(*tgt(0.0), np.zeros(3), 0.0)
        cars.append(car)
        targets.append(tgt)
    n = int(seconds / cars[0].dt_s)
    pull = np.array([0.0, 0.0, 3.0])
    t0 = time.perf_counter()
    for _ in range(n):
        for car, tgt in zip(cars, targets):
            t = car.state.time_s
            car.set_setpoint(Setpoint(t, *tgt(t)))
            car.step(pull)
    wall = time.perf_counter() - t0
    worst = max(np.linalg.norm(c.state.hook_pos_ned_m - tg(c.state.time_s)[0]) for c, tg in zip(cars, targets))
    assert worst < 1.0, worst  # they really flew their targets
    return n * cars[0].dt_s / wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per case")
    ap.add_argument("--carriers", type=int, default=10)
    args = ap.parse_args()
    JSBSimCarrier()  # build (and cache) the airframe model outside the timings
    r_bare = one_aircraft(args.seconds, with_read=False)
    rows = [("bare JSBSim skywalker_x8", r_bare), ("boundary: step + SI read", one_aircraft(args.seconds, with_read=True)),
            ("1 carrier with autopilot", carriers(1, args.seconds)),
            (f"{args.carriers} carriers with autopilots", carriers(args.carriers, args.seconds / 4)),
            ("1 carrier, autopilot at 60 Hz", carriers(1, args.seconds, 60.0)),
            (f"{args.carriers} carriers, autopilots at 60 Hz", carriers(args.carriers, args.seconds / 4, 60.0))]
    print(f"simulated seconds per wall second, JSBSim at 120 Hz ({args.seconds:g} s simulated per case; "
          f"autopilot at 120 Hz unless stated: `fly` runs it at 60 Hz)")
    for name, r in rows:
        print(f"  {name:32s} {r:8.1f}x real time   {r / r_bare:6.3f} of bare")


if __name__ == "__main__":
    main()
