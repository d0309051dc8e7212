"""Static stiffness of the held load and its sensitivity to carrier errors (DESIGN.md section 3).

With the carriers' tow hooks held where the plan puts them, the load sits in the balance of
its spring-damper cables and gravity. For a small load displacement xi = (dp, dtheta) (m and
rad, NED; dtheta a rotation vector) the restoring wrench is -K xi with

    K = [ sum K_i                -sum K_i [r_i]x                          ]
        [ sum [r_i]x K_i          sum ([r_i]x^T K_i [r_i]x - [f_i]x [r_i]x) ]

    K_i = k d_i d_i^T + (T_i / L_i) (I - d_i d_i^T)        (axial + geometric stiffness)

where r_i = R b_i, d_i the unit cable direction, T_i, L_i tension and stretched length and f_i
the cable force on the load. The load is statically stable only if K is positive definite:
with fewer than six cables one mode (a mechanism) stretches no cable, and only gravity and
cable geometry decide its sign. The mode frequencies are the eigenvalues of M^-1/2 K M^-1/2
(M = diag(m I, J)), squared rad/s.

A carrier off its planned point ALONG its cable by e pulls with k e more; the load answers with
xi = K^-1 k [d_i; r_i x d_i] e: metres of shift and degrees of tilt per metre of carrier error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .frames import cross
from .geometry import GRAVITY_MPS2
from .kinematics import Orbit, TeamKinematics


def _skew(v: np.ndarray) -> np.ndarray:
    """[v]x for v (..., 3) -> (..., 3, 3)."""
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2)


def load_stiffness_terms(kin: TeamKinematics, b_frd_m: np.ndarray, R_ned_from_frd: np.ndarray, stiffness_n_per_m: float) -> np.ndarray:
    """Each cable's share of K, (..., n, 6, 6): K is their sum (the designer differentiates
    them one carrier at a time).

    With K_i = a_i I + c_i d d^T (a = T/L, c = k - a) the blocks reduce to outer products:
    [r]x^T K_i [r]x = a (|r|^2 I - r r^T) + c (d x r)(d x r)^T and -[f]x [r]x = (f . r) I - r f^T.
    """
    d = kin.q_frd @ R_ned_from_frd.T  # unit cable directions, NED (..., n, 3)
    T = kin.tension_n
    a = (T / kin.cable_length_m)[..., None, None]
    c = stiffness_n_per_m - a
    r = np.broadcast_to(b_frd_m @ R_ned_from_frd.T, d.shape)
    dxr = cross(d, r)
    eye = np.eye(3)

    def outer(x, y):
        return x[..., :, None] * y[..., None, :]

    K = np.empty(d.shape[:-1] + (6, 6))
    K[..., :3, :3] = a * eye + c * outer(d, d)
    K12 = -a * _skew(r) - c * outer(d, dxr)
    K[..., :3, 3:] = K12
    K[..., 3:, :3] = np.swapaxes(K12, -1, -2)
    rr = np.sum(r * r, -1)[..., None, None]
    fr = (T * np.sum(d * r, -1))[..., None, None]
    K[..., 3:, 3:] = (a * rr + fr) * eye - a * outer(r, r) + c * outer(dxr, dxr) - T[..., None, None] * outer(r, d)
    return K


def load_stiffness(kin: TeamKinematics, b_frd_m: np.ndarray, R_ned_from_frd: np.ndarray, stiffness_n_per_m: float) -> np.ndarray:
    """K (..., 6, 6) of the load with every hook held still (N/m, N, N m/rad blocks, NED)."""
    return load_stiffness_terms(kin, b_frd_m, R_ned_from_frd, stiffness_n_per_m).sum(-3)


def _mass_scaling(mass_kg: float, inertia_ned_kgm2: np.ndarray) -> np.ndarray:
    """M^-1/2 for M = diag(m I, J): turns K into squared mode frequencies."""
    ev, V = np.linalg.eigh(inertia_ned_kgm2)
    S = np.zeros((6, 6))
    S[:3, :3] = np.eye(3) / np.sqrt(mass_kg)
    S[3:, 3:] = V @ np.diag(ev**-0.5) @ V.T
    return S


def mode_frequencies_sq(K: np.ndarray, mass_kg: float, inertia_ned_kgm2: np.ndarray) -> np.ndarray:
    """Squared load mode frequencies (..., 6), rad^2/s^2, ascending (negative: unstable)."""
    S = _mass_scaling(mass_kg, inertia_ned_kgm2)
    A = S @ K @ S
    return np.linalg.eigvalsh(0.5 * (A + np.swapaxes(A, -1, -2)))


def error_wrench(kin: TeamKinematics, b_frd_m: np.ndarray, R_ned_from_frd: np.ndarray, stiffness_n_per_m: float) -> np.ndarray:
    """dW/de (..., 6, n): the wrench on the load per metre of carrier error along each cable."""
    d = kin.q_frd @ R_ned_from_frd.T
    r = np.broadcast_to(b_frd_m @ R_ned_from_frd.T, d.shape)
    return np.swapaxes(stiffness_n_per_m * np.concatenate([d, cross(r, d)], axis=-1), -1, -2)


def tilt_sensitivity_deg_per_m(K: np.ndarray, kin: TeamKinematics, b_frd_m: np.ndarray, R_ned_from_frd: np.ndarray, stiffness_n_per_m: float) -> np.ndarray:
    """Load tilt (deg) per metre of each carrier's error along its cable, (..., n)."""
    X = np.linalg.solve(K, error_wrench(kin, b_frd_m, R_ned_from_frd, stiffness_n_per_m))
    return np.degrees(np.linalg.norm(X[..., 3:, :], axis=-2))


@dataclass(frozen=True)
class Sensitivity:
    """Worst over the orbit, per carrier: tilt_deg_per_m (n,), shift_m_per_m (n,).

    mode_freq_min_rad_s: the slowest load mode with the hooks held (NaN if unstable);
    stable: K positive definite at every sampled phase.
    """

    tilt_deg_per_m: np.ndarray
    shift_m_per_m: np.ndarray
    stiffness_n_per_m: float
    mode_freq_sq_min: float
    stable: bool

    @property
    def tilt_max(self) -> float:
        return float(self.tilt_deg_per_m.max())

    @property
    def shift_max(self) -> float:
        return float(self.shift_m_per_m.max())


def pose_sensitivity(orbit: Orbit, load_mass_kg: float, inertia_frd_kgm2: np.ndarray, stiffness_n_per_m: float, phases: int = 64) -> Sensitivity:
    """Load shift and tilt per metre of carrier error along each cable, worst over the orbit."""
    s = np.linspace(0.0, 2 * np.pi, phases, endpoint=False)
    kin = orbit.at_phase(s)
    R = orbit.R_ned_from_frd
    K = load_stiffness(kin, orbit.b_frd_m, R, stiffness_n_per_m)
    J_ned = R @ inertia_frd_kgm2 @ R.T
    w2 = mode_frequencies_sq(K, load_mass_kg, J_ned)
    Je = error_wrench(kin, orbit.b_frd_m, R, stiffness_n_per_m)
    stable = bool(np.all(w2[:, 0] > 0))
    if not stable:
        inf = np.full(orbit.n, np.inf)
        return Sensitivity(inf, inf, stiffness_n_per_m, float(w2[:, 0].min()), False)
    X = np.linalg.solve(K, Je)  # (S, 6, n)
    shift = np.linalg.norm(X[:, :3, :], axis=1).max(axis=0)
    tilt = np.degrees(np.linalg.norm(X[:, 3:, :], axis=1)).max(axis=0)
    return Sensitivity(tilt, shift, stiffness_n_per_m, float(w2[:, 0].min()), True)


def static_wrench(xi: np.ndarray, hooks_ned_m: np.ndarray, orbit: Orbit, rest_m: np.ndarray, k_n_per_m: float, mass_kg: float) -> np.ndarray:
    """Net force (N) and torque about the CoM (N m), NED, on the load displaced by xi = (dp, dtheta).

    The exact nonlinear balance the linear stiffness above describes; tests compare the two.
    """
    th = np.linalg.norm(xi[3:])
    Rd = np.eye(3)
    if th > 0:
        kx = _skew(xi[3:] / th)
        Rd = np.eye(3) + np.sin(th) * kx + (1 - np.cos(th)) * kx @ kx
    r = orbit.b_frd_m @ (Rd @ orbit.R_ned_from_frd).T
    dvec = hooks_ned_m - (orbit.load_pos_ned_m + xi[:3] + r)
    L = np.linalg.norm(dvec, axis=-1)
    T = k_n_per_m * np.maximum(L - rest_m, 0.0)
    f = (T / L)[:, None] * dvec
    return np.concatenate([f.sum(axis=0) + mass_kg * GRAVITY_MPS2 * np.array([0.0, 0.0, 1.0]), cross(r, f).sum(axis=0)])
