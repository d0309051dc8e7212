"""Static stiffness of the held load and its sensitivity to carrier errors.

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

from ..physics.cable import CableSpec, tension_n
from ..physics.air import drag_ned_n
from ..physics.constants import GRAVITY_MPS2
from ..physics.rotations import cross, rotvec_to_R, skew
from .kinematics import Orbit, TeamKinematics


def cable_stiffness_terms(d_ned: np.ndarray, tension: np.ndarray, length_m: np.ndarray, r_ned_m: np.ndarray,
                          stiffness_n_per_m: float) -> np.ndarray:
    """Each cable's share of K, (..., n, 6, 6), from the cable geometry: unit directions d_ned
    (attachment to hook, NED), tensions (N), stretched lengths (m) and attachment offsets r_ned_m
    (from the CoM, NED). K is their sum (the designer differentiates them one carrier at a time).

    With K_i = a_i I + c_i d d^T (a = T/L, c = k - a) the blocks reduce to outer products:
    [r]x^T K_i [r]x = a (|r|^2 I - r r^T) + c (d x r)(d x r)^T and -[f]x [r]x = (f . r) I - r f^T.
    """
    d, T = d_ned, tension
    a = (T / length_m)[..., None, None]
    c = stiffness_n_per_m - a
    r = np.broadcast_to(r_ned_m, d.shape)
    dxr = cross(d, r)
    eye = np.eye(3)

    def outer(x, y):
        return x[..., :, None] * y[..., None, :]

    K = np.empty(d.shape[:-1] + (6, 6))
    K[..., :3, :3] = a * eye + c * outer(d, d)
    K12 = -a * skew(r) - c * outer(d, dxr)
    K[..., :3, 3:] = K12
    K[..., 3:, :3] = np.swapaxes(K12, -1, -2)
    rr = np.sum(r * r, -1)[..., None, None]
    fr = (T * np.sum(d * r, -1))[..., None, None]
    K[..., 3:, 3:] = (a * rr + fr) * eye - a * outer(r, r) + c * outer(dxr, dxr) - T[..., None, None] * outer(r, d)
    return K


def load_stiffness_terms(kin: TeamKinematics, b_frd_m: np.ndarray, R_ned_from_frd: np.ndarray, stiffness_n_per_m: float) -> np.ndarray:
    """cable_stiffness_terms of a planned orbit's cables, (..., n, 6, 6)."""
    return cable_stiffness_terms(kin.q_frd @ R_ned_from_frd.T, kin.tension_n, kin.cable_length_m,
                                 b_frd_m @ R_ned_from_frd.T, stiffness_n_per_m)


def load_stiffness(kin: TeamKinematics, b_frd_m: np.ndarray, R_ned_from_frd: np.ndarray, stiffness_n_per_m: float) -> np.ndarray:
    """K (..., 6, 6) of the load with every hook held still (N/m, N, N m/rad blocks, NED)."""
    return load_stiffness_terms(kin, b_frd_m, R_ned_from_frd, stiffness_n_per_m).sum(-3)


def mass_scaling(mass_kg: float, inertia_ned_kgm2: np.ndarray) -> np.ndarray:
    """M^-1/2 for M = diag(m I, J): turns K into squared mode frequencies."""
    ev, V = np.linalg.eigh(inertia_ned_kgm2)
    S = np.zeros((6, 6))
    S[:3, :3] = np.eye(3) / np.sqrt(mass_kg)
    S[3:, 3:] = V @ np.diag(ev**-0.5) @ V.T
    return S


def cable_damping_matrix(d_ned: np.ndarray, r_ned_m: np.ndarray, damping_ns_per_m: float) -> np.ndarray:
    """C (6, 6): the load's damping with every hook held still, from the cables' axial damping c
    (N s/m). A load velocity (v, omega) stretches cable i at w_i . (v, omega) with
    w_i = (d_i, r_i x d_i), so C = c sum_i w_i w_i^T (N s/m, N s, N m s/rad blocks, NED)."""
    w = np.concatenate([d_ned, cross(r_ned_m, d_ned)], axis=-1)
    return damping_ns_per_m * np.einsum("ni,nj->ij", w, w)


def fastest_rate(K: np.ndarray, C: np.ndarray, mass_kg: float, inertia_ned_kgm2: np.ndarray) -> float:
    """The largest |eigenvalue| (1/s) of the linearised load, M xi'' + C xi' + K xi = 0.

    Overdamped modes matter as much as oscillating ones: a light load with wide attachments
    has a rotational damping rate c r^2 / J of hundreds per second, far above its translational
    c n / m, and an explicit integrator stepping past it goes unstable."""
    S = mass_scaling(mass_kg, inertia_ned_kgm2)
    A = np.zeros((12, 12))
    A[:6, 6:] = np.eye(6)
    A[6:, :6] = -(S @ K @ S)
    A[6:, 6:] = -(S @ C @ S)
    return float(np.abs(np.linalg.eigvals(A)).max())


def mode_frequencies_sq(K: np.ndarray, mass_kg: float, inertia_ned_kgm2: np.ndarray) -> np.ndarray:
    """Squared load mode frequencies (..., 6), rad^2/s^2, ascending (negative: unstable)."""
    S = mass_scaling(mass_kg, inertia_ned_kgm2)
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


def pose_sensitivity(orbit: Orbit, load_mass_kg: float, inertia_frd_kgm2: np.ndarray, phases: int = 64) -> Sensitivity:
    """Load shift and tilt per metre of carrier error along each cable, worst over the orbit,
    at the orbit's cable stiffness."""
    stiffness_n_per_m = orbit.cables.stiffness_n_per_m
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


def static_wrench(xi: np.ndarray, hooks_ned_m: np.ndarray, orbit: Orbit, mass_kg: float, drag_area_m2: float = 0.0) -> np.ndarray:
    """Net force (N) and torque about the CoM (N m), NED, on the load displaced by xi = (dp, dtheta)
    with the hooks still at hooks_ned_m and the orbit's cables at rest (no stretch rate), its drag
    area drag_area_m2 (m^2) in the orbit's steady wind (at the CoM, the designer's held_wrench).

    The exact nonlinear balance the linear stiffness above describes; tests compare the two.
    """
    r = orbit.b_frd_m @ (rotvec_to_R(xi[3:]) @ orbit.R_ned_from_frd).T
    dvec = hooks_ned_m - (orbit.load_pos_ned_m + xi[:3] + r)
    L = np.linalg.norm(dvec, axis=-1)
    f = (tension_n(L, np.zeros_like(L), orbit.cables) / L)[:, None] * dvec
    drag = drag_ned_n(drag_area_m2, orbit.wind_ned_mps)
    return np.concatenate([f.sum(axis=0) + mass_kg * GRAVITY_MPS2 * np.array([0.0, 0.0, 1.0]) + drag, cross(r, f).sum(axis=0)])


def quasi_static_offset(orbit: Orbit, time_s: np.ndarray, hook_pos_ned_m: np.ndarray, cables: CableSpec | None = None) -> np.ndarray:
    """The load pose deviation (T, 6: shift m, rotation rad, NED) that the static sensitivity
    predicts from each cable's length error at every time of a flight (hook_pos_ned_m (T, n, 3)).

    A cable's length error is the carrier's error along it plus the stretch the plan did not
    provide: planned length - (rest + planned T / k), with the lines `cables` (default the
    orbit's). With this, a flown load offset is explained (or not) by cable geometry alone.
    """
    c = orbit.cables if cables is None else cables
    k = c.stiffness_n_per_m
    kin = orbit.at_time(time_s)
    d = kin.q_frd @ orbit.R_ned_from_frd.T
    e_track = np.einsum("tij,tij->ti", hook_pos_ned_m - kin.pos_ned_m, d)
    e_stretch = kin.cable_length_m - (c.rest_length_m + kin.tension_n / k)
    K = load_stiffness(kin, orbit.b_frd_m, orbit.R_ned_from_frd, k)
    Je = error_wrench(kin, orbit.b_frd_m, orbit.R_ned_from_frd, k)
    return np.linalg.solve(K, np.einsum("tjn,tn->tj", Je, e_track + e_stretch)[..., None])[..., 0]
