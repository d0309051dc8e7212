"""The load loop's linear model and its margins: is the closed loop stable, and by how much.

control.load learns a table of hook moves along the cables per phase of the orbit, in its
first H harmonics. Its coordinates here: for every carrier i, the coefficients
c_i = (a_0, a_1, b_1, ..., a_H, b_H) of z_i(s) = a_0 + sum_k a_k cos(k s) + b_k sin(k s), metres.
Over one period the table changes by Delta = -A(xi) (A: the controller itself, fed the pose
errors xi it would measure; linear), and xi = d + P c (d: the orbit's own error, P: how the load
answers the moves). So period after period

    c <- M c - A d,     M = I - A P,

and the learning converges if and only if the spectral radius rho(M) < 1; rho is also how much
of the learnable error is left after each period. P is either measured (flights with a fixed
table, benchmarks/load_loop_stability.py) or modelled:

    carriers   y = G c: each carrier's move along its cable per commanded move, per harmonic
               (complex, measured; G = I with no lag is a perfect tracker);
    load       xi(s) = H(s, k W) y_k(s) at harmonic k (W = 2 pi / P), frozen-phase:
               H = (K(s) + j k W C(s) - (k W)^2 M)^-1 E(s), the plan's stiffness K, the cables'
               damping C, the load's mass M and the wrench per metre along each cable E
               (planner.stiffness). H -> X = K^-1 E, the controller's own quasi-static model,
               as k W -> 0.

Margins: how far the learning gain can grow (gain_margin) and how much more delay the carriers
can add (delay_margin_s) before rho reaches 1.
"""

from __future__ import annotations

import copy
from typing import Callable

import numpy as np

from ..paper.periodic import TWO_PI
from ..physics.rotations import rotvec_to_R
from ..planner.kinematics import Orbit
from ..planner.stiffness import cable_damping_matrix, error_wrench, load_stiffness
from .load import LoadController

Response = Callable[[np.ndarray], np.ndarray]
"""c (n (2H + 1),) -> the load's pose error (T, 6) it causes at the controller's measurement
times over one period (shift m, rotation vector rad, NED), against the flight without moves."""


def harmonic_basis(ctl: LoadController) -> np.ndarray:
    """(bins, 2H + 1): column j of the basis at the table's bin phases (1, cos s, sin s, ...)."""
    s = TWO_PI * np.arange(ctl.cfg.bins) / ctl.cfg.bins
    cols = [np.ones_like(s)]
    for k in range(1, ctl.cfg.harmonics + 1):
        cols += [np.cos(k * s), np.sin(k * s)]
    return np.stack(cols, axis=1)


def table_of(ctl: LoadController, c: np.ndarray) -> np.ndarray:
    """The table (bins, n) of coefficients c (n (2H + 1),), carrier after carrier."""
    return harmonic_basis(ctl) @ np.asarray(c, float).reshape(ctl.orbit.n, -1).T


def coefficients_of(ctl: LoadController, table: np.ndarray) -> np.ndarray:
    """The coefficients (n (2H + 1),) of a table in the span of the basis (least squares)."""
    coef, *_ = np.linalg.lstsq(harmonic_basis(ctl), table, rcond=None)
    return coef.T.ravel()


def measurement_times(ctl: LoadController, rate_hz: float, t0_s: float) -> np.ndarray:
    """One period of measurement times from t0_s at rate_hz (s)."""
    return t0_s + np.arange(int(round(ctl.orbit.period_s * rate_hz))) / rate_hz


class _MemoTimeLaw:
    """A time law that remembers s(t) per single time: the learning map replays one period of
    the same measurement times once per coefficient, and s(t) (Newton's method, twice per
    measurement) was most of its cost. The same numbers, computed once (each call gets a copy);
    everything else is the law's own."""

    def __init__(self, law):
        self._law, self._memo = law, {}

    def phase_of_time(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, float)
        if t.shape != (1,):
            return self._law.phase_of_time(t)
        key = t.tobytes()
        s = self._memo.get(key)
        if s is None:
            s = self._memo[key] = self._law.phase_of_time(t)
        return s.copy()

    def __getattr__(self, name: str):
        return getattr(self._law, name)


class _MemoOrbit:
    """The orbit, its time law remembering s(t) (_MemoTimeLaw); everything else the orbit's own."""

    def __init__(self, orbit: Orbit):
        self._orbit, self.time_law = orbit, _MemoTimeLaw(orbit.time_law)

    def __getattr__(self, name: str):
        return getattr(self._orbit, name)


def learning_step(ctl: LoadController, times_s: np.ndarray, xi: np.ndarray, _orbit=None) -> np.ndarray:
    """A(xi): the coefficient change the controller makes over one period of measurements of
    pose errors xi (T, 6) at times_s, starting from an empty table (the change does not depend
    on the table it starts from). _orbit: the controller's orbit as the copy should see it
    (learning_map's memo of s(t); the orbit is never changed by the controller)."""
    c = copy.deepcopy(ctl) if _orbit is None else copy.deepcopy(ctl, {id(ctl.orbit): _orbit})
    c.z_rep[:] = 0.0
    c._last_meas_t = float(times_s[0] - (times_s[1] - times_s[0]))
    o = c.orbit
    R0 = o.R_ned_from_frd
    for t, x in zip(times_s, xi):
        c.observe(float(t), o.load_pos_ned_m + x[:3], rotvec_to_R(x[3:]) @ R0)
    return coefficients_of(c, c.z_rep)


def learning_map(ctl: LoadController, response: Response, times_s: np.ndarray) -> np.ndarray:
    """M = I - A P (m, m), column by column from the response to unit coefficients.
    A is linear in xi, so one pass per coefficient gives A P exactly."""
    m = ctl.orbit.n * (2 * ctl.cfg.harmonics + 1)
    eps = 1e-3  # m: the columns from millimetre moves, well inside the range the controller learns from
    memo = _MemoOrbit(ctl.orbit)
    AP = np.stack([-learning_step(ctl, times_s, response(eps * e), memo) / eps for e in np.eye(m)], axis=1)
    return np.eye(m) - AP


def learnable(M: np.ndarray, tol: float = 1e-3) -> tuple[np.ndarray, int]:
    """(M on the moves the load answers, how many it does not): an orthonormal basis U of the
    range of A P (singular values above tol times the largest), and U^T M U. range(A P) is
    invariant under M and the learnable error lives there; the rest are neutral: moves the load
    does not see (n10's null space, n - 6 per phase), which the learning neither makes nor undoes."""
    AP = np.eye(len(M)) - M
    U, sv, _ = np.linalg.svd(AP)
    r = int(np.sum(sv > tol * sv[0]))
    U = U[:, :r]
    return U.T @ M @ U, len(M) - r


def spectral_radius(M: np.ndarray) -> float:
    """rho of the learning map on what the load answers (learnable): the share of the learnable
    error left after each period."""
    Mr, _ = learnable(M)
    return float(np.abs(np.linalg.eigvals(Mr)).max())


def gain_margin(M: np.ndarray) -> float:
    """The factor on the learning gain at which rho(I - g (I - M)) reaches 1 (inf if never, up
    to 100): with M = I - A P, scaling the gain scales A P."""
    Mr, _ = learnable(M)
    AP = np.eye(len(Mr)) - Mr

    def rho(g):
        return float(np.abs(np.linalg.eigvals(np.eye(len(Mr)) - g * AP)).max())

    if rho(1.0) >= 1.0:
        return float("nan")
    lo, hi = 1.0, 2.0
    while rho(hi) < 1.0:
        lo, hi = hi, 2.0 * hi
        if hi > 100.0:
            return float("inf")
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rho(mid) < 1.0 else (lo, mid)
    return lo


# -- the model


def load_response_matrices(orbit: Orbit, mass_kg: float, inertia_frd_kgm2: np.ndarray, phases: np.ndarray,
                           harmonics: int) -> np.ndarray:
    """H (K + 1, S, 6, n) complex: the load's pose per metre along each cable at harmonic
    k = 0..K of the orbit, frozen at phases s (S,). Row k = 0 is the quasi-static X = K^-1 E."""
    kin = orbit.at_phase(phases)
    R = orbit.R_ned_from_frd
    k_n_per_m = orbit.cables.stiffness_n_per_m
    K = load_stiffness(kin, orbit.b_frd_m, R, k_n_per_m)  # (S, 6, 6)
    E = error_wrench(kin, orbit.b_frd_m, R, k_n_per_m)  # (S, 6, n)
    d = kin.q_frd @ R.T
    r = orbit.b_frd_m @ R.T
    C = np.stack([cable_damping_matrix(d[j], r, orbit.cables.damping_ns_per_m) for j in range(len(phases))])
    Mm = np.zeros((6, 6))
    Mm[:3, :3] = mass_kg * np.eye(3)
    Mm[3:, 3:] = R @ inertia_frd_kgm2 @ R.T
    W = TWO_PI / orbit.period_s
    return np.stack([np.linalg.solve(K + 1j * k * W * C - (k * W) ** 2 * Mm, E.astype(complex)) for k in range(harmonics + 1)])


def model_response(ctl: LoadController, mass_kg: float, inertia_frd_kgm2: np.ndarray, times_s: np.ndarray,
                   carrier_gain: np.ndarray | None = None, extra_delay_s: float = 0.0,
                   quasi_static: bool = False) -> Response:
    """The modelled P: carrier_gain (K + 1, n, n) complex, row k each carrier's move along its
    cable per commanded move of every carrier at harmonic k (None: perfect tracking, the
    identity), times exp(-j k W extra_delay_s); the load frozen-phase dynamic (quasi_static:
    the controller's X at every harmonic)."""
    o = ctl.orbit
    H = ctl.cfg.harmonics
    n = o.n
    s = o.time_law.phase_of_time(times_s) % TWO_PI
    Hs = load_response_matrices(o, mass_kg, inertia_frd_kgm2, s, H)
    if quasi_static:
        Hs = np.broadcast_to(Hs[0], Hs.shape)
    G = np.broadcast_to(np.eye(n, dtype=complex), (H + 1, n, n)) if carrier_gain is None else np.asarray(carrier_gain, complex)
    W = TWO_PI / o.period_s
    delay = np.exp(-1j * np.arange(H + 1) * W * extra_delay_s)

    def response(c: np.ndarray) -> np.ndarray:
        cc = np.asarray(c, float).reshape(n, 2 * H + 1)
        xi = np.zeros((len(times_s), 6))
        for k in range(H + 1):
            amp = cc[:, 0].astype(complex) if k == 0 else cc[:, 2 * k - 1] - 1j * cc[:, 2 * k]  # a cos + b sin = Re[(a - jb) e^{jks}]
            y = delay[k] * (G[k] @ amp)  # (n,) complex, each carrier's move
            xi += np.real(np.einsum("tin,n->ti", Hs[k], y) * np.exp(1j * k * s)[:, None])
        return xi

    return response


def delay_margin_s(ctl: LoadController, mass_kg: float, inertia_frd_kgm2: np.ndarray, times_s: np.ndarray,
                   carrier_gain: np.ndarray | None = None, quasi_static: bool = False, tol_s: float = 0.05) -> tuple[float, float]:
    """(later, earlier): how much more delay, and how much less, the carriers' response can
    have before the modelled rho reaches 1 (s; up to half a period)."""
    def rho(tau):
        r = model_response(ctl, mass_kg, inertia_frd_kgm2, times_s, carrier_gain, tau, quasi_static)
        return spectral_radius(learning_map(ctl, r, times_s))

    out = []
    for sign in (1.0, -1.0):
        lo, hi = 0.0, 0.5 * ctl.orbit.period_s
        if rho(sign * hi) < 1.0:
            out.append(hi)
            continue
        while hi - lo > tol_s:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if rho(sign * mid) < 1.0 else (lo, mid)
        out.append(lo)
    return out[0], out[1]
