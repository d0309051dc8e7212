"""The cable law: a tension-only spring-damper line, and the stretched length it implies.

A cable of unstretched (rest) length L0, axial stiffness k and damping c carries

    T = max(0, k (L - L0) + c dL/dt)   while L > L0,        T = 0 while slack (L <= L0),

so it never pushes, not even when it shortens fast. The planner uses the same law backwards:
a cable that carries T is L0 + T / k long. Both directions live here so that the simulator, the
planner and the checks cannot disagree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CableSpec:
    """The physical lines: rest_length_m (n,) unstretched, stiffness_n_per_m (axial, N per m of
    stretch), damping_ns_per_m (N per m/s of stretch rate). Massless and drag-free."""

    rest_length_m: np.ndarray
    stiffness_n_per_m: float
    damping_ns_per_m: float


def tension_n(length_m: np.ndarray, length_rate_mps: np.ndarray, spec: CableSpec) -> np.ndarray:
    """Tension (N) of cables at lengths length_m stretching at length_rate_mps (the law above)."""
    stretch = length_m - spec.rest_length_m
    T = np.maximum(spec.stiffness_n_per_m * stretch + spec.damping_ns_per_m * length_rate_mps, 0.0)
    return np.where(stretch > 0.0, T, 0.0)


def stretched_length_m(tension: np.ndarray, rest_length_m: np.ndarray, stiffness_n_per_m: float) -> np.ndarray:
    """Length (m) of a cable at rest carrying `tension` (N): L0 + T / k."""
    return rest_length_m + tension / stiffness_n_per_m
