"""The carrier guidance as designed (docs/guidance.md): the path loop's linear model and its margins,
and one JSBSim X8's measured closed-loop response against that model.

The model (carriers/autopilot/path_loop.py) takes the X8's inner loops from their open-loop
acceleration response (X8_AXES, fitted by benchmarks/guidance_design.py); the closed-loop flights
here are another experiment, so their agreement with the model checks the design, not the fit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nonstop_mav.carriers.autopilot.fixed_wing import LEGACY_GUIDANCE, AutopilotConfig
from nonstop_mav.carriers.autopilot.path_loop import (
    X8_AXES, AxisGains, axis_gains, disturbance, feedback_tracking, margins, poles,
)
from nonstop_mav.carriers.base import Setpoint
from nonstop_mav.carriers.jsbsim_carrier import JSBSimCarrier

AXES = ("along", "cross", "vertical")
ORBIT_HARMONIC_RPS = 0.29  # n5's first orbit harmonic (2 pi / 21.5 s)


def test_the_designed_loop_keeps_its_margins_and_sits_above_the_orbit_harmonics():
    gains = axis_gains(AutopilotConfig())
    legacy = axis_gains(AutopilotConfig(**LEGACY_GUIDANCE))
    # crossovers (rad/s) as docs/guidance.md gives them: 2.83, 2.45, 2.95
    for name, g, m, wc in zip(AXES, gains, X8_AXES, (2.83, 2.45, 2.95)):
        mg = margins(g, m)
        assert mg.crossover_rps == pytest.approx(wc, rel=0.03), name
        assert mg.phase_margin_deg > 60.0, name  # 68, 68, 69 deg
        assert mg.peak_sensitivity < 1.7, name  # 1.17, 1.59, 1.35
        assert poles(g, m).real.max() < -0.1, name  # the slowest, the position integrator's: -0.114 to -0.119 rad/s
        # an acceleration disturbance at the orbit's harmonic: 0.045 to 0.073 m per m/s^2, 38 to 62
        # times less than the legacy loop's 2.78
        e, e_old = abs(disturbance(ORBIT_HARMONIC_RPS, g, m)), abs(disturbance(ORBIT_HARMONIC_RPS, legacy[0], m))
        assert e < 0.08 and e_old / e > 30.0, name
    # the legacy loop on the same airframe: its crossover an octave lower
    assert margins(legacy[1], X8_AXES[1]).crossover_rps < 1.5


def fly_offset(axis: int, w_rps: float, amp_m: float = 0.5, cycles: int = 4, speed_mps: float = 18.0):
    """One X8 on a straight level line at speed_mps, its target offset sinusoidally along one path
    axis (position and velocity; its acceleration left out, so only the feedback answers):
    (gain, phase rad) of the hook's offset against the target's at w_rps."""
    e = np.eye(3)[axis]

    def target(t):
        return (np.array([speed_mps * t, 0.0, -100.0]) + amp_m * math.sin(w_rps * t) * e,
                np.array([speed_mps, 0.0, 0.0]) + amp_m * w_rps * math.cos(w_rps * t) * e, np.zeros(3))

    car = JSBSimCarrier()
    car.reset(np.array([0.0, 0.0, -100.0]), np.array([speed_mps, 0.0, 0.0]), np.zeros(3), np.zeros(3), 0.0)
    settle = 5.0
    n = int(round((cycles * 2 * math.pi / w_rps + settle) / car.dt_s))
    ts, ys = np.empty(n), np.empty(n)
    for k in range(n):
        t = car.state.time_s
        car.set_setpoint(Setpoint(t, *target(t)))
        st = car.step(np.zeros(3))
        ts[k], ys[k] = st.time_s, (st.hook_pos_ned_m - np.array([speed_mps * st.time_s, 0.0, -100.0])) @ e
    sel = ts > settle
    M = np.c_[np.sin(w_rps * ts[sel]), np.cos(w_rps * ts[sel]), np.ones(sel.sum()), ts[sel]]
    a, b, _, _ = np.linalg.lstsq(M, ys[sel], rcond=None)[0]
    return math.hypot(a, b) / amp_m, math.atan2(b, a)


@pytest.mark.parametrize("axis", [0, 1, 2], ids=AXES)
@pytest.mark.parametrize("w_rps", [0.6, 1.5])
def test_one_carrier_flies_the_designed_closed_loop(axis, w_rps):
    """At 0.6 and 1.5 rad/s, each axis's closed loop as the model has it. Measured: gain within
    0.013 and phase within 0.4 deg of the model (the feedback's own peak, 1.14-1.20, included)."""
    g: AxisGains = axis_gains(AutopilotConfig())[axis]
    model = complex(feedback_tracking(w_rps, g, X8_AXES[axis]))
    gain, phase = fly_offset(axis, w_rps)
    assert gain == pytest.approx(abs(model), abs=0.03)
    assert math.degrees(phase) == pytest.approx(math.degrees(np.angle(model)), abs=1.5)
