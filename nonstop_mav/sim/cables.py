"""Tension-only spring-damper cables between the load's attachment points and carrier hooks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Cables:
    """rest_length_m (n,), stiffness_n_per_m, damping_ns_per_m (massless cables)."""

    rest_length_m: np.ndarray
    stiffness_n_per_m: float
    damping_ns_per_m: float


def cable_tensions(attach_ned_m: np.ndarray, attach_vel_ned_mps: np.ndarray, hook_ned_m: np.ndarray,
                   hook_vel_ned_mps: np.ndarray, c: Cables) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(tension_n (n,), unit direction attachment -> hook (n, 3), taut (n,) bool).

    T = k (L - L0) + c dL/dt while stretched (L > L0), clipped at zero: a cable never pushes,
    not even when it shortens fast; slack (L <= L0) carries nothing.
    """
    d = hook_ned_m - attach_ned_m
    L = np.linalg.norm(d, axis=-1)
    u = d / np.maximum(L, 1e-12)[..., None]
    Ldot = np.sum(u * (hook_vel_ned_mps - attach_vel_ned_mps), axis=-1)
    taut = L > c.rest_length_m
    T = np.where(taut, np.maximum(c.stiffness_n_per_m * (L - c.rest_length_m) + c.damping_ns_per_m * Ldot, 0.0), 0.0)
    return T, u, taut
