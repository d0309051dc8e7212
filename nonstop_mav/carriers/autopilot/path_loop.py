"""The carrier's path loop as a linear model: what the guidance gains were designed on, and what
the tests hold the flown aircraft to.

Per path axis (along-track, cross-track, vertical) the loop is, with e = r - x the hook's error:

    a_cmd = a_ff + kp e + kd de/dt + ki integral(e)           (position: PID, with feed-forward)
    a     = G(s) (a_cmd + D + d),  dD/dt = ka (a_cmd - a)       (acceleration: measured, integrated)
    x     = a / s^2

G(s) = exp(-delay s) / ((tau s + 1) (s^2 / wn^2 + 2 zeta s / wn + 1)) is how the airframe's
inner loops (bank, angle of attack, thrust) make the specific force the guidance asks for, per
axis, fitted to the JSBSim X8's measured response (X8_AXES). D is the acceleration loop's integrator: it drives the measured
acceleration (accelerometer, turned to NED, plus gravity) to the commanded one, so whatever
pushes the aircraft off its demand (a gust, the cable's pull, the model's error in lift, drag
or thrust) is taken out at the acceleration loop's bandwidth instead of through the position
error, as incremental (INDI) controllers do. d is that disturbance (m/s^2).

Closed loops (SI, per axis):
- tracking T(s) = x / r with the feed-forward a_ff = s^2 r: what the hook flies for a moving
  target; 1 - T is the error a target motion leaves;
- disturbance E(s) = e / d: the position error an acceleration disturbance causes (m per m/s^2);
- the open loop L(s) = C(s) Ta(s) / s^2 with Ta the closed acceleration loop, its crossover,
  phase and gain margins, and the peak sensitivity max |1 / (1 + L)|.
With G = 1 / (tau s + 1) the characteristic polynomial is
    tau s^5 + s^4 + (ka + kd) s^3 + (kp + ka kd) s^2 + (ki + ka kp) s + ka ki;
poles() finds the roots for the whole G, the delay as a first-order Pade factor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AxisModel:
    """How one path axis's acceleration follows its demand: a first-order lag tau_s (s), a
    second-order part of natural frequency wn_rps (rad/s, inf: none) and damping zeta, and a
    pure delay delay_s (s): the inner loops, the control step and the measurement's age."""

    tau_s: float
    delay_s: float
    wn_rps: float = math.inf
    zeta: float = 1.0

    def denominator(self) -> np.ndarray:
        """G's denominator without the delay, as polynomial coefficients in s."""
        d = np.array([self.tau_s, 1.0]) if self.tau_s > 0.0 else np.array([1.0])
        if math.isfinite(self.wn_rps):
            d = np.polymul(d, [1.0 / self.wn_rps**2, 2.0 * self.zeta / self.wn_rps, 1.0])
        return d


@dataclass(frozen=True)
class AxisGains:
    """One path axis's gains: kp (1/s^2), kd (1/s), ki (1/s^3) on the position error and ka
    (1/s) of the acceleration loop's integrator."""

    kp: float
    kd: float
    ki: float
    ka: float


def _G(s, m: AxisModel):
    return np.exp(-s * m.delay_s) / np.polyval(m.denominator(), s)


def accel_loop(w_rps, g: AxisGains, m: AxisModel):
    """Ta(jw): measured over commanded acceleration with the acceleration loop closed."""
    s = 1j * np.asarray(w_rps, float)
    G = _G(s, m)
    return G * (1.0 + g.ka / s) / (1.0 + G * g.ka / s)


def open_loop(w_rps, g: AxisGains, m: AxisModel):
    """L(jw) = C Ta / s^2, the position loop broken at the hook's position."""
    s = 1j * np.asarray(w_rps, float)
    return (g.kp + g.kd * s + g.ki / s) * accel_loop(w_rps, g, m) / (s * s)


def feedback_tracking(w_rps, g: AxisGains, m: AxisModel):
    """x / r of the feedback alone: a target moving in position and velocity, its acceleration
    not fed forward, C Ta / (s^2 + C Ta) (what tests/test_guidance.py flies)."""
    s = 1j * np.asarray(w_rps, float)
    C = g.kp + g.kd * s + g.ki / s
    Ta = accel_loop(w_rps, g, m)
    return C * Ta / (s * s + C * Ta)


def tracking(w_rps, g: AxisGains, m: AxisModel):
    """T(jw) = x / r with the target's acceleration fed forward (a_ff = s^2 r)."""
    s = 1j * np.asarray(w_rps, float)
    C = g.kp + g.kd * s + g.ki / s
    Ta = accel_loop(w_rps, g, m)
    return Ta * (s * s + C) / (s * s + C * Ta)


def disturbance(w_rps, g: AxisGains, m: AxisModel):
    """E(jw) = e / d: position error (m) per acceleration disturbance (m/s^2) at the airframe."""
    s = 1j * np.asarray(w_rps, float)
    G = _G(s, m)
    C = g.kp + g.kd * s + g.ki / s
    Ta = accel_loop(w_rps, g, m)
    Sa = 1.0 / (1.0 + G * g.ka / s)
    return -G * Sa / (s * s + C * Ta)


@dataclass(frozen=True)
class Margins:
    """crossover_rps: where |L| = 1 (the highest); phase_margin_deg there; gain_margin_db: the
    factor (dB) the loop gain may grow before the phase crossover above the crossover goes
    unstable; lower_gain_margin_db: how far it may fall before the one below (the integrators'
    phase); peak_sensitivity: max |1 / (1 + L)| (the disturbance amplification at worst)."""

    crossover_rps: float
    phase_margin_deg: float
    gain_margin_db: float
    lower_gain_margin_db: float
    peak_sensitivity: float


def margins(g: AxisGains, m: AxisModel, w_lo: float = 1e-3, w_hi: float = 200.0, n: int = 40000) -> Margins:
    """Stability margins of one axis (see Margins), on a log grid of frequencies (rad/s)."""
    w = np.logspace(math.log10(w_lo), math.log10(w_hi), n)
    L = open_loop(w, g, m)
    mag = np.abs(L)
    ph = np.degrees(np.unwrap(np.angle(L)))
    cross = np.where(np.diff(np.sign(mag - 1.0)) != 0)[0]
    k = cross[-1]
    wc = float(w[k])
    pm = float((ph[k] + 180.0 + 180.0) % 360.0 - 180.0)
    # phase crossovers: arg L = -180 (mod 360)
    wrapped = (ph + 180.0) % 360.0 - 180.0  # 0 where arg L = -180
    flips = np.where((np.diff(np.sign(wrapped)) != 0) & (np.abs(np.diff(wrapped)) < 180.0))[0]
    above = [j for j in flips if w[j] > wc]
    below = [j for j in flips if w[j] < wc]
    gm = float(-20.0 * np.log10(mag[above[0]])) if above else math.inf
    lgm = float(20.0 * np.log10(mag[below[-1]])) if below else math.inf
    return Margins(wc, pm, gm, lgm, float(np.max(1.0 / np.abs(1.0 + L))))


def poles(g: AxisGains, m: AxisModel) -> np.ndarray:
    """The closed loop's poles (rad/s), the delay as a first-order Pade factor (1 - sT/2)/(1 + sT/2)."""
    # open loop L = N / D with the Pade-delayed G: G = (1 - h s) / (den(s) (1 + h s)), h = delay / 2
    h = 0.5 * m.delay_s
    Gn = np.array([-h, 1.0])
    Gd = np.polymul(m.denominator(), [h, 1.0])
    # Ta = G (s + ka) / (s + G ka) = Gn (s + ka) / (s Gd + ka Gn); without the loop (ka = 0) just G
    if g.ka == 0.0:
        Ta_n, Ta_d = Gn, Gd
    else:
        Ta_n = np.polymul(Gn, [1.0, g.ka])
        Ta_d = np.polyadd(np.polymul([1.0, 0.0], Gd), g.ka * Gn)
    # C / s^2 = (kd s^2 + kp s + ki) / s^3
    Cn, Cd = np.array([g.kd, g.kp, g.ki]), np.array([1.0, 0.0, 0.0, 0.0])
    char = np.polyadd(np.polymul(Cd, Ta_d), np.polymul(Cn, Ta_n))
    return np.roots(char)


X8_AXES = (AxisModel(tau_s=0.049, delay_s=0.011), AxisModel(tau_s=0.0, delay_s=0.01, wn_rps=11.5, zeta=0.64),
           AxisModel(tau_s=0.0, delay_s=0.083))
"""The Skywalker X8's inner loops per path axis (along-track, cross-track, vertical), fitted to its
measured acceleration response with the position and acceleration loops open (JSBSim, 18 m/s,
level, 0.1-3 Hz; benchmarks/guidance_design.py measures and fits them): along-track, thrust
through the propeller, a 0.049 s lag; cross-track, bank at 8/s over the roll rate loop at 24/s,
a second-order 11.5 rad/s, damping 0.64; vertical, angle of attack at 8/s over the pitch rate
loop, flat to 3 Hz with 0.083 s of delay."""


def axis_gains(cfg) -> tuple[AxisGains, AxisGains, AxisGains]:
    """The three path axes' gains of an AutopilotConfig (kp_path, kd_path, ki_path, ka_path)."""
    return tuple(AxisGains(cfg.kp_path[i], cfg.kd_path[i], cfg.ki_path[i], cfg.ka_path[i]) for i in range(3))
