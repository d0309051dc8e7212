"""What a tracking-error budget does to a plan: worst-case tension, load tilt and shift.

A carrier flies near, not on, its planned hook position: its tracking error, which the
mission bounds by a budget (design.tracking_budget: along_cable_m along its cable, across_cable_m
across it). With the load in static balance (stiffness.py), a hook displaced by u_j (NED, m)
changes cable j's force on the load by C_j u_j, with the cable's 3x3 stiffness
C_j = k d d^T + (T/L)(I - d d^T) (axial and geometric), so the load moves by

    xi = K^-1 sum_j B_j u_j,       B_j = [C_j; [r_j]x C_j]   (6 x 3)

and cable i's tension changes by dT_i = k d_i . (u_i - dp - dtheta x r_i) = k d_i . u_i - k g_i . xi,
g_i = [d_i; r_i x d_i]. Over every set of hook errors inside the budget (all carriers at once,
worst signs) each effect is at most sum_j (e_along |A_j d_j| + e_across ||A_j P_j||), A_j its
derivative by u_j and P_j the projection across cable j: bounds, reached only if every carrier
errs its worst way at the same instant. A tension is one cable's business (its own carrier's
error dominates), so its limit must hold for the bound; the load's pose sums every carrier's
part, and carriers whose errors are independent add as a root sum of squares, which is what
the plan holds against the load's envelope (the bound is reported beside it and the flight is
checked against it).

The load's stability with the tensions lowered by their worst change (the geometric stiffness
T/L is what holds a load with fewer than six cables) is the robust stability.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics.rotations import cross, skew
from .kinematics import TeamKinematics
from .stiffness import cable_stiffness_terms


@dataclass(frozen=True)
class BudgetResponse:
    """Worst-case effect of hook errors up to the budget, per sampled phase.

    tension_change_n (..., n): the largest change of each cable's tension (N, either sign);
    tilt_deg (...,), shift_m (...,): the largest load rotation (deg) and displacement (m);
    tension_low_n (..., n): tensions lowered by their worst change (floored at 0), for the
    robust stability; tilt_rss_deg, shift_rss_m: the load's rotation and displacement for
    carriers erring independently (root sum of the carriers' worst parts).
    """

    tension_change_n: np.ndarray
    tilt_deg: np.ndarray
    shift_m: np.ndarray
    tension_low_n: np.ndarray
    tilt_rss_deg: np.ndarray
    shift_rss_m: np.ndarray


def hook_sensitivity(d_ned: np.ndarray, tension_n: np.ndarray, length_m: np.ndarray, r_ned_m: np.ndarray,
                     stiffness_n_per_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(dxi/du (..., 6, n, 3): load shift (m) and rotation (rad) per metre of hook j's
    displacement (NED); dT/du (..., n, n, 3): cable i's tension (N) per metre of hook j's
    displacement). Inputs as stiffness.cable_stiffness_terms."""
    k = stiffness_n_per_m
    d = d_ned
    r = np.broadcast_to(r_ned_m, d.shape)
    K = cable_stiffness_terms(d, tension_n, length_m, r, k).sum(-3)  # (..., 6, 6)
    a = (tension_n / length_m)[..., None, None]
    dd = d[..., :, None] * d[..., None, :]
    C = a * np.eye(3) + (k - a) * dd  # (..., n, 3, 3)
    B = np.concatenate([C, skew(r) @ C], axis=-2)  # (..., n, 6, 3)
    n = d.shape[-2]
    Bm = np.moveaxis(B, -3, -2).reshape(B.shape[:-3] + (6, 3 * n))  # columns: hook j, axis c
    X = np.linalg.solve(K, Bm).reshape(B.shape[:-3] + (6, n, 3))
    g = np.concatenate([d, cross(r, d)], axis=-1)  # (..., n, 6)
    dT = -k * np.einsum("...ik,...kjc->...ijc", g, X)
    idx = np.arange(n)
    dT[..., idx, idx, :] += k * d
    return X, dT


def budget_response(kin: TeamKinematics, b_frd_m: np.ndarray, R_ned_from_frd: np.ndarray, stiffness_n_per_m: float,
                    along_m: float, across_m: float) -> BudgetResponse:
    """BudgetResponse of a planned orbit's samples for hook errors of up to along_m along each
    cable and across_m across it (m)."""
    d = kin.q_frd @ R_ned_from_frd.T
    r = b_frd_m @ R_ned_from_frd.T
    X, dT = hook_sensitivity(d, kin.tension_n, kin.cable_length_m, r, stiffness_n_per_m)
    # An orthonormal pair across each cable: e1 = d x (the axis least along d), e2 = d x e1.
    axis = np.eye(3)[np.argmin(np.abs(d), axis=-1)]
    e1 = cross(d, axis)
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    e2 = cross(d, e1)

    def across_norm(A1, A2):
        """Spectral norm of [A1 A2] (..., 3, 2) from the 2x2 Gram matrix, in closed form."""
        g11, g22, g12 = np.sum(A1 * A1, -1), np.sum(A2 * A2, -1), np.sum(A1 * A2, -1)
        tr, det = g11 + g22, g11 * g22 - g12**2
        return np.sqrt(np.maximum(0.5 * (tr + np.sqrt(np.maximum(tr**2 - 4 * det, 0.0))), 0.0))

    def worst(A):
        """|sum_j A_j u_j| over the budget, A (..., 3, n, 3) (output, hook j, input): the bound
        (every carrier its worst way at once) and the root sum of squares of the carriers' parts
        (the size of the sum when the carriers' errors are independent of each other)."""
        Aj = np.moveaxis(A, -2, -3)  # (..., n, 3, 3)
        a = np.linalg.norm(np.einsum("...jmc,...jc->...jm", Aj, d), axis=-1)
        c = across_norm(np.einsum("...jmc,...jc->...jm", Aj, e1), np.einsum("...jmc,...jc->...jm", Aj, e2))
        part = along_m * a + across_m * c
        return part.sum(-1), np.sqrt((part**2).sum(-1))

    # Tension: one row (m = 1) per cable i.
    dT_d = np.einsum("...ijc,...jc->...ij", dT, d)
    dT_c = np.hypot(np.einsum("...ijc,...jc->...ij", dT, e1), np.einsum("...ijc,...jc->...ij", dT, e2))
    dT_worst = (along_m * np.abs(dT_d) + across_m * dT_c).sum(-1)
    tilt, tilt_rss = worst(X[..., 3:, :, :])
    shift, shift_rss = worst(X[..., :3, :, :])
    return BudgetResponse(dT_worst, np.degrees(tilt), shift, np.maximum(kin.tension_n - dT_worst, 0.0),
                          np.degrees(tilt_rss), shift_rss)
