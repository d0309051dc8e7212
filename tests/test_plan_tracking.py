"""The carrier autopilot on orbits the designer planned (issue 4's designer-orbit case).

Every carrier of missions/n5.yaml in turn, alone (no load), flies its planned orbit with the
planned cable force applied at its hook: the planned tension, pulling towards its attachment
point on the held load. Setpoints at the mission's 50 Hz, autopilot at the flight rate.
Two periods each, judged over the second (the first holds the autopilot's settling). Before
the guidance's design (docs/guidance.md) the worst carrier flew 0.183 m RMS from its orbit.
"""

from pathlib import Path

import numpy as np
import pytest

from harness import fly_target

from nonstop_mav.carriers.factory import make_carriers

ROOT = Path(__file__).resolve().parents[1]


def planned_target(orbit, i):
    def target(t):
        k = orbit.at_time(np.array([t]))
        return k.pos_ned_m[0, i], k.vel_ned_mps[0, i], k.acc_ned_mps2[0, i]

    def pull(t, hook_pos):
        k = orbit.at_time(np.array([t]))
        return -k.tension_n[0, i] * (k.q_frd[0, i] @ orbit.R_ned_from_frd.T)

    return target, pull


@pytest.fixture(scope="module")
def runs(n5_ideal_plan):
    m = n5_ideal_plan.mission
    orbit = n5_ideal_plan.orbit
    out = []
    for i in range(m.n):
        car = make_carriers("jsbsim", 1, model=m.aircraft.model, origin=m.origin, wind_ned_mps=m.wind_ned_mps)[0]
        target, pull = planned_target(orbit, i)
        r = fly_target(car, target, 2 * orbit.period_s, pull, setpoint_period_s=1.0 / m.flight.setpoint_rate_hz)
        out.append(r.stats(orbit.period_s, 2 * orbit.period_s))
    return m, out


def test_every_n5_carrier_tracks_its_planned_orbit_under_the_planned_pull(runs):
    m, stats = runs
    for i, s in enumerate(stats):
        print(f"carrier {i}: RMS {s['rms_m']:.3f} m, max {s['max_m']:.3f} m, along RMS {s['along_rms_m']:.3f} m, "
              f"airspeed {s['airspeed_min_mps']:.2f}-{s['airspeed_max_mps']:.2f} m/s")
    rms = max(s["rms_m"] for s in stats)
    mx = max(s["max_m"] for s in stats)
    along = max(s["along_rms_m"] for s in stats)
    assert rms <= 0.015 and mx <= 0.03 and along <= 0.008, stats  # measured worst 0.007, 0.014 and 0.004 m
    assert min(s["airspeed_min_mps"] for s in stats) >= m.aircraft.airspeed_min_mps  # the plan's floor, 14 m/s
