"""The carrier guidance's design figures (docs/guidance.md), measured on one JSBSim X8.

1. The inner loops: the position and acceleration loops opened (their gains zero, the target's
   bank-rate feed-forward off), a sinusoidal acceleration demand along one path axis on a
   straight level line at 18 m/s; the achieved acceleration's gain and phase at 0.1-3 Hz, and
   the lag, second-order and delay model fitted to them (path_loop.X8_AXES).
2. The designed loop on that model: crossover, phase and gain margins, peak sensitivity, the
   slowest pole, and the position error per m/s^2 of acceleration disturbance at n5's orbit
   harmonics (0.29, 0.58 rad/s) and its slowest load mode (about 1.1 rad/s), beside the legacy
   loop's (the guidance before: LEGACY_GUIDANCE).
3. The closed loop flown: the target offset in position and velocity at 0.6 and 1.5 rad/s, the
   hook's answer against the model's (what tests/test_guidance.py asserts).

    python benchmarks/guidance_design.py
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from nonstop_mav.carriers.autopilot import path_loop as pl  # noqa: E402
from nonstop_mav.carriers.autopilot.fixed_wing import LEGACY_GUIDANCE, AutopilotConfig  # noqa: E402
from nonstop_mav.carriers.base import Setpoint  # noqa: E402
from nonstop_mav.carriers.jsbsim_carrier import JSBSimCarrier  # noqa: E402
from test_guidance import fly_offset  # noqa: E402

AXES = ("along", "cross", "vertical")
SPEED_MPS = 18.0
FREQS_HZ = (0.1, 0.2, 0.4, 0.7, 1.0, 1.5, 2.0, 3.0)


def open_loop_response(axis: int, f_hz: float, amp_mps2: float = 1.0, cycles: int = 6) -> complex:
    """The achieved acceleration over the demanded one at f_hz along one path axis, the
    position and acceleration loops open."""
    w = 2 * math.pi * f_hz
    e = np.eye(3)[axis]
    open_cfg = {"kp_path": (0.0,) * 3, "kd_path": (0.0,) * 3, "ki_path": (0.0,) * 3, "ka_path": (0.0,) * 3, "rate_ff_tau_s": 1e9}

    def target(t):
        return np.array([SPEED_MPS * t, 0.0, -100.0]), np.array([SPEED_MPS, 0.0, 0.0]), amp_mps2 * math.sin(w * t) * e

    car = JSBSimCarrier(autopilot=open_cfg)
    car.reset(np.array([0.0, 0.0, -100.0]), np.array([SPEED_MPS, 0.0, 0.0]), np.zeros(3), np.zeros(3), 0.0)
    n = int(round((cycles / f_hz + 2.0) / car.dt_s))
    ts, vs = np.empty(n), np.empty((n, 3))
    for k in range(n):
        t = car.state.time_s
        car.set_setpoint(Setpoint(t, *target(t)))
        st = car.step(np.zeros(3))
        ts[k], vs[k] = st.time_s, st.vel_ned_mps
    acc = np.gradient(vs, ts, axis=0) @ e
    sel = ts > 2.0
    M = np.c_[np.sin(w * ts[sel]), np.cos(w * ts[sel]), np.ones(sel.sum())]
    a, b, _ = np.linalg.lstsq(M, acc[sel], rcond=None)[0]
    return complex(a, b) / amp_mps2  # a sin + b cos = Im[(a + j b) e^{j w t}]


def fit(f_hz: np.ndarray, H: np.ndarray, second_order: bool) -> tuple[pl.AxisModel, float]:
    s = 2j * math.pi * f_hz
    if second_order:
        def model(p):
            return pl.AxisModel(0.0, p[2], p[0], p[1])
        x0, lo, hi = [10.0, 0.6, 0.02], [1.0, 0.05, 0.0], [80.0, 3.0, 0.3]
    else:
        def model(p):
            return pl.AxisModel(p[0], p[1])
        x0, lo, hi = [0.1, 0.02], [0.0, 0.0], [1.0, 0.3]

    def res(p):
        m = model(p)
        d = np.exp(-s * m.delay_s) / np.polyval(m.denominator(), s) - H
        return np.r_[d.real, d.imag]

    r = least_squares(res, x0, bounds=(lo, hi))
    return model(r.x), float(np.sqrt(np.mean(r.fun ** 2)))


def main() -> None:
    print("1. inner loops, position and acceleration loops open (gain, phase deg):")
    f = np.array(FREQS_HZ)
    for i, name in enumerate(AXES):
        H = np.array([open_loop_response(i, x) for x in f])
        print(f"  {name:8s} " + "  ".join(f"{x:.1f} Hz {abs(h):.2f}/{math.degrees(np.angle(h)):+.0f}" for x, h in zip(f, H)))
        for second in (False, True):
            m, r = fit(f, H, second)
            print(f"    fit {'second order' if second else 'lag + delay '}: {m} (residual {r:.3f})")
        print(f"    X8_AXES[{i}]: {pl.X8_AXES[i]}")
    print("2. the designed loop on X8_AXES (legacy beside it)")
    for label, cfg in (("designed", AutopilotConfig()), ("legacy", AutopilotConfig(**LEGACY_GUIDANCE))):
        for i, (g, m) in enumerate(zip(pl.axis_gains(cfg), pl.X8_AXES)):
            mg = pl.margins(g, m)
            e = np.abs(pl.disturbance(np.array([0.29, 0.58, 1.1]), g, m))
            print(f"  {label:8s} {AXES[i]:8s} kp {g.kp:g} kd {g.kd:g} ki {g.ki:g} ka {g.ka:g}: crossover {mg.crossover_rps:.2f} rad/s, "
                  f"phase margin {mg.phase_margin_deg:.0f} deg, gain margin {mg.gain_margin_db:.0f} dB, peak |S| "
                  f"{mg.peak_sensitivity:.2f}, slowest pole {pl.poles(g, m).real.max():.3f} rad/s; "
                  f"|e/d| at 0.29, 0.58, 1.1 rad/s: {', '.join(f'{x:.3f}' for x in e)} m per m/s^2")
    print("3. the closed loop flown (target offset in position and velocity, no acceleration fed forward):")
    for i, g in enumerate(pl.axis_gains(AutopilotConfig())):
        for w in (0.6, 1.5):
            model = complex(pl.feedback_tracking(w, g, pl.X8_AXES[i]))
            gain, phase = fly_offset(i, w)
            print(f"  {AXES[i]:8s} {w:.1f} rad/s: flown {gain:.3f} / {math.degrees(phase):+.1f} deg, model {abs(model):.3f} / "
                  f"{math.degrees(np.angle(model)):+.1f} deg")


if __name__ == "__main__":
    main()
