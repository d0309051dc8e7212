"""The cables between the load's attachment points and the carriers' hooks, as the simulator
sees them: straight lines under the tension-only spring-damper law of physics.cable."""

from __future__ import annotations

import numpy as np

from ..physics.cable import CableSpec, tension_n


def cable_tensions(attach_ned_m: np.ndarray, attach_vel_ned_mps: np.ndarray, hook_ned_m: np.ndarray,
                   hook_vel_ned_mps: np.ndarray, spec: CableSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(tension_n (n,), unit direction attachment -> hook (n, 3), taut (n,) bool), NED."""
    d = hook_ned_m - attach_ned_m
    L = np.sqrt(np.einsum("...j,...j->...", d, d))
    u = d / np.maximum(L, 1e-12)[..., None]
    Ldot = np.einsum("...j,...j->...", u, hook_vel_ned_mps - attach_vel_ned_mps)
    return tension_n(L, Ldot, spec), u, L > spec.rest_length_m
