"""The load as a 6-DoF rigid body: state, parameters and the equations of motion.

Attitude is a unit quaternion (w, x, y, z) taking load FRD vectors to NED, so there is no
Euler-angle singularity; Euler angles appear only in reports.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics.constants import AIR_DENSITY_SEA_LEVEL_KGPM3, GRAVITY_MPS2
from ..physics.rotations import quat_to_R


@dataclass(frozen=True)
class LoadParams:
    """mass_kg; inertia_frd_kgm2 (3x3 about the CoM, body frame); drag_area_m2 = C_D A (0: no drag)."""

    mass_kg: float
    inertia_frd_kgm2: np.ndarray
    drag_area_m2: float = 0.0
    gravity_mps2: float = GRAVITY_MPS2

    @property
    def inertia_inv(self) -> np.ndarray:
        return np.linalg.inv(self.inertia_frd_kgm2)

    @staticmethod
    def of(load_config) -> "LoadParams":
        """The parameters of a mission's load (mission.LoadConfig)."""
        return LoadParams(load_config.mass_kg, load_config.inertia_kgm2, load_config.drag_area_m2)


@dataclass(frozen=True)
class LoadState:
    """pos_ned_m, vel_ned_mps (CoM); quat_wxyz (FRD -> NED); omega_frd_rps (body rates)."""

    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    quat_wxyz: np.ndarray
    omega_frd_rps: np.ndarray

    def as_vector(self) -> np.ndarray:
        return np.concatenate([self.pos_ned_m, self.vel_ned_mps, self.quat_wxyz, self.omega_frd_rps])

    @staticmethod
    def from_vector(y: np.ndarray) -> "LoadState":
        return LoadState(y[0:3].copy(), y[3:6].copy(), y[6:10].copy(), y[10:13].copy())

    @property
    def R_ned_from_frd(self) -> np.ndarray:
        return quat_to_R(self.quat_wxyz)


def load_derivative(y: np.ndarray, force_ned_n: np.ndarray, torque_frd_nm: np.ndarray, p: LoadParams,
                    wind_ned_mps: np.ndarray, J_inv: np.ndarray) -> np.ndarray:
    """dy/dt of the 13-vector (pos, vel, quat, omega) under an external force (NED, at the CoM,
    gravity and drag excluded) and torque (body frame); gravity and drag are added here."""
    out = np.empty(13)
    out[0:3] = y[3:6]
    acc = force_ned_n / p.mass_kg
    acc[2] += p.gravity_mps2
    if p.drag_area_m2 > 0.0:
        va = y[3:6] - wind_ned_mps
        acc -= 0.5 * AIR_DENSITY_SEA_LEVEL_KGPM3 * p.drag_area_m2 * np.sqrt(va @ va) * va / p.mass_kg
    out[3:6] = acc
    w, x, yy, z = y[6:10]
    ox, oy, oz = y[10:13]
    out[6] = 0.5 * (-x * ox - yy * oy - z * oz)
    out[7] = 0.5 * (w * ox + yy * oz - z * oy)
    out[8] = 0.5 * (w * oy + z * ox - x * oz)
    out[9] = 0.5 * (w * oz + x * oy - yy * ox)
    Jw = p.inertia_frd_kgm2 @ y[10:13]
    gyro = np.array([oy * Jw[2] - oz * Jw[1], oz * Jw[0] - ox * Jw[2], ox * Jw[1] - oy * Jw[0]])  # omega x J omega
    out[10:13] = J_inv @ (torque_frd_nm - gyro)
    return out
