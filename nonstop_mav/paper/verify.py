"""A verifier for Problem 1 of the paper on any periodic lambda(s).

Problem 1 asks for smooth periodic q_i(s), T_i(s) with G f = w, T_i > 0 and non-stopping
carriers (dq_i/ds != 0). For lambda(s) given as a trigonometric series, each carrier's force
u_i(s) = P_i (G^+ w + N lambda(s)) is a trigonometric series too, and

    T_i = |u_i|,        |dq_i/ds| = |u_i x u_i'| / |u_i|^2.

The minima of T_i^2 and |dq_i/ds|^2 (both smooth, unlike the norms near a zero) are taken with
certified_min, so a near-stop between samples cannot hide (see its docstring for what is
guaranteed). The wrench residual is bounded analytically: G f(s) - w = (G G^+ w - w) +
G N lambda(s), so max_s |G f - w| <= |G G^+ w - w| + ||G N||_2 max_s |lambda(s)|.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics.rotations import cross
from .geometry import Grasp
from .periodic import TrigSeries, certified_min


@dataclass(frozen=True)
class Problem1Report:
    """The paper's conditions measured over the whole orbit.

    wrench_residual: max over s of |G f(s) - w| / |w|, sampled; wrench_residual_bound: an upper
    bound on it. tension_min_n and bearing_rate_min (rad per rad of phase) are the smallest
    values found; *_lower are certified lower bounds; *_carrier and *_phase_rad locate them.
    """

    wrench_residual: float
    wrench_residual_bound: float
    tension_min_n: float
    tension_min_lower_n: float
    tension_min_carrier: int
    tension_min_phase_rad: float
    bearing_rate_min: float
    bearing_rate_min_lower: float
    bearing_rate_min_carrier: int
    bearing_rate_min_phase_rad: float
    bearing_rate_max: float
    n_samples: int

    def solves(self, wrench_rtol: float = 1e-9) -> bool:
        """True when the conditions provably hold: residual bound, tension and bearing rate > 0."""
        return (
            self.wrench_residual_bound <= wrench_rtol
            and self.tension_min_lower_n > 0.0
            and self.bearing_rate_min_lower > 0.0
        )


def force_series(grasp: Grasp, w: np.ndarray, lam: TrigSeries) -> TrigSeries:
    """u(s) = G^+ w + N lambda(s) as a trigonometric series of (n, 3) forces (N, load frame)."""
    base = grasp.G_pinv @ np.asarray(w, float)
    coef = lam.coef @ grasp.N.T
    coef[0] = coef[0] + base
    return TrigSeries(coef.reshape(coef.shape[0], grasp.n, 3))


def bearing_rate(u: np.ndarray, du: np.ndarray) -> np.ndarray:
    """|dq/ds| = |u x u'| / |u|^2 for forces u and their phase derivative u' (..., 3)."""
    return np.linalg.norm(cross(u, du), axis=-1) / np.sum(u * u, axis=-1)


def verify_problem1(grasp: Grasp, w: np.ndarray, lam: TrigSeries, *, rtol: float = 1e-9) -> Problem1Report:
    """Measure Problem 1's conditions for lambda(s) over the whole orbit."""
    w = np.asarray(w, float)
    lam_max = lam.derivative_bound(0, norm_axes=(0,))
    bound = np.linalg.norm(grasp.G @ grasp.N, 2) * lam_max / max(np.linalg.norm(w), 1e-300)
    return verify_forces(grasp, w, force_series(grasp, w, lam), rtol=rtol, null_residual_bound=float(bound))


def verify_forces(grasp: Grasp, w: np.ndarray, u: TrigSeries, *, rtol: float = 1e-9, null_residual_bound: float | None = None) -> Problem1Report:
    """Problem 1's conditions for cable forces u(s) given directly as an (n, 3) series.

    The wrench residual bound then comes from the series itself: G u(s) - w is a
    trigonometric series, bounded by the sum of its coefficient norms.
    """
    w = np.asarray(w, float)

    def t2(s):
        return np.sum(u(s) ** 2, axis=-1).T  # (n, N)

    def rate2(s):
        return (bearing_rate(u(s), u(s, 1)) ** 2).T

    tmin = certified_min(t2, rtol=rtol)
    rmin = certified_min(rate2, rtol=rtol)
    i_t = int(np.argmin(tmin.value))
    i_r = int(np.argmin(rmin.value))

    s = 2 * np.pi * np.arange(rmin.n_samples) / rmin.n_samples
    f = u(s)
    wn = max(np.linalg.norm(w), 1e-300)
    resid = np.linalg.norm(grasp.wrench(f) - w, axis=-1).max() / wn
    if null_residual_bound is not None:
        bound = np.linalg.norm(grasp.G @ grasp.G_pinv @ w - w) / wn + null_residual_bound
    else:
        resid_series = TrigSeries(u.coef.reshape(u.coef.shape[0], -1) @ grasp.G.T - np.concatenate([w[None], np.zeros((u.coef.shape[0] - 1, 6))]))
        bound = float(resid_series.derivative_bound(0, norm_axes=(0,))) / wn
    rates = bearing_rate(f, u(s, 1))

    def sqrt_pos(x):
        return float(np.sqrt(max(x, 0.0)))

    return Problem1Report(
        wrench_residual=float(resid),
        wrench_residual_bound=float(bound),
        tension_min_n=sqrt_pos(tmin.value[i_t]),
        tension_min_lower_n=sqrt_pos(tmin.lower_bound.min()) if tmin.lower_bound.min() > 0 else 0.0,
        tension_min_carrier=i_t,
        tension_min_phase_rad=float(tmin.s_at[i_t]),
        bearing_rate_min=sqrt_pos(rmin.value[i_r]),
        bearing_rate_min_lower=sqrt_pos(rmin.lower_bound.min()) if rmin.lower_bound.min() > 0 else 0.0,
        bearing_rate_min_carrier=i_r,
        bearing_rate_min_phase_rad=float(rmin.s_at[i_r]),
        bearing_rate_max=float(rates.max()),
        n_samples=max(tmin.n_samples, rmin.n_samples),
    )
