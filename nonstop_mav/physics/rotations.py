"""Rotations, one definition each: skew matrices, cross products, 3-2-1 Euler angles, unit
quaternions, rotation vectors and the angle between two attitudes.

Conventions: R_ned_from_frd takes body FRD vectors to local NED; Euler angles are aerospace
3-2-1 (yaw, then pitch, then roll), radians; quaternions are (w, x, y, z) with w >= 0.
euler_to_R_rows and R_to_euler work on plain floats (nested tuples in, or any R indexable as
R[i][j]) because the carriers' autopilots call them at the control rate, where a numpy call
costs more than the arithmetic.
"""

from __future__ import annotations

import math

import numpy as np


def skew(v: np.ndarray) -> np.ndarray:
    """[v]x, with [v]x u = v x u, for v (..., 3): shape (..., 3, 3)."""
    v = np.asarray(v, float)
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b along the last axis, broadcasting; several times faster than np.cross on the
    small arrays of the simulation's inner loop."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def euler_to_R_rows(roll_rad: float, pitch_rad: float, yaw_rad: float) -> tuple:
    """Rows of R_ned_from_frd for 3-2-1 Euler angles, as nested tuples of floats."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


def euler_to_R(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """R_ned_from_frd (3, 3) for 3-2-1 Euler angles."""
    return np.array(euler_to_R_rows(roll_rad, pitch_rad, yaw_rad))


def R_to_euler(R) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in rad of R_ned_from_frd (3-2-1); R indexable as R[i][j]."""
    pitch = math.asin(min(1.0, max(-1.0, -float(R[2][0]))))
    roll = math.atan2(float(R[2][1]), float(R[2][2]))
    yaw = math.atan2(float(R[1][0]), float(R[0][0]))
    return roll, pitch, yaw


def quat_to_R(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def R_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method)."""
    tr = np.trace(R)
    k = int(np.argmax([tr, R[0, 0], R[1, 1], R[2, 2]]))
    if k == 0:
        w = 0.5 * np.sqrt(1 + tr)
        q = np.array([w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w)])
    else:
        i, j, m = (k - 1), k % 3, (k + 1) % 3
        v = np.zeros(3)
        v[i] = 0.5 * np.sqrt(1 + R[i, i] - R[j, j] - R[m, m])
        w = (R[m, j] - R[j, m]) / (4 * v[i])
        v[j] = (R[j, i] + R[i, j]) / (4 * v[i])
        v[m] = (R[m, i] + R[i, m]) / (4 * v[i])
        q = np.concatenate([[w], v])
    q = q / np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def rotvec_to_R(rotvec: np.ndarray) -> np.ndarray:
    """The rotation by |rotvec| radians about rotvec's direction (Rodrigues' formula)."""
    th = float(np.linalg.norm(rotvec))
    if th == 0.0:
        return np.eye(3)
    kx = skew(np.asarray(rotvec, float) / th)
    return np.eye(3) + math.sin(th) * kx + (1.0 - math.cos(th)) * kx @ kx


def R_to_rotvec(R: np.ndarray) -> np.ndarray:
    """The rotation vector (rad) of rotation matrix R, the inverse of rotvec_to_R for angles
    below pi (from the skew part; near pi the axis from the symmetric part)."""
    R = np.asarray(R, float)
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    s = float(np.linalg.norm(w))
    th = math.atan2(s, float(c))
    if s < 1e-12:
        if c > 0:
            return w  # the identity (to first order)
        # a half turn: the axis is the column of R + I with the largest norm
        B = R + np.eye(3)
        a = B[:, int(np.argmax(np.linalg.norm(B, axis=0)))]
        return math.pi * a / np.linalg.norm(a)
    return th * w / s


def rotation_angle_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """The angle (deg) of the rotation taking attitude R_b to R_a (0 when equal)."""
    c = (np.trace(R_a.T @ R_b) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
