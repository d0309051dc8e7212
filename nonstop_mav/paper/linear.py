"""The paper's own choices, kept as the named baseline method "paper".

- the linear solution lambda(s) = A (cos s, sin s) (paper eq. linear_solution);
- its choice of A: the lowest condition number of 1000 random k x 2 matrices with entries
  uniform in [0, 1], drawn from a seeded generator;
- its two simulation setups (section V): n = 5 with randomised attachments and n = 10 on a ring,
  with their load, cable and period figures (missions/paper-n5.yaml writes one out).

The paper works in a z-up load frame; here the load frame is FRD (z down), so the paper's
attachment height r' (0..1 m above the centre of mass) becomes b_z = -r'.
"""

from __future__ import annotations

import numpy as np

from .periodic import TrigSeries

PAPER_LOAD_MASS_KG = 0.5
PAPER_LOAD_INERTIA_KGM2 = 0.01
PAPER_RADIUS_M = 1.2
PAPER_TRIALS = 1000
PAPER_CABLE_STIFFNESS_N_PER_M = 700.0
PAPER_CABLE_DAMPING_NS_PER_M = 1.0
PAPER_REST_LENGTH_M = 0.8
PAPER_PERIOD_S = 2.0 * np.pi
"""The paper's simulation (section V) runs at t = s: one period is 2 pi seconds."""


def paper_A(k: int, rng: np.random.Generator, trials: int = PAPER_TRIALS) -> np.ndarray:
    """The paper's A (k x 2): of `trials` random matrices in [0, 1], the best conditioned."""
    cands = rng.random((trials, k, 2))
    cond = np.linalg.cond(cands)
    return cands[int(np.argmin(cond))]


def paper_orbit(k: int, rng: np.random.Generator) -> TrigSeries:
    """lambda(s) = A (cos s, sin s) with the paper's A."""
    return TrigSeries.from_linear(np.zeros(k), paper_A(k, rng))


def paper_n5_attachments(rng: np.random.Generator, n: int = 5, radius_m: float = PAPER_RADIUS_M) -> np.ndarray:
    """b_i = [Rz(2 pi i / n + 0.2 r) [1.2, 0], r'] with r in [-0.2, 0] rad, r' in [0, 1] m.

    Returned in the load FRD frame (b_z = -r', attachments above the centre of mass), (n, 3) m.
    """
    i = np.arange(n)
    r = rng.uniform(-0.2, 0.0, n)
    r_up = rng.uniform(0.0, 1.0, n)
    ang = 2.0 * np.pi * i / n + 0.2 * r
    return np.column_stack([radius_m * np.cos(ang), radius_m * np.sin(ang), -r_up])


def ring_attachments(n: int, radius_m: float = PAPER_RADIUS_M, z_m: float = 0.0) -> np.ndarray:
    """n attachments evenly on a horizontal ring (the paper's n = 10 case), (n, 3) m FRD."""
    ang = 2.0 * np.pi * np.arange(n) / n
    return np.column_stack([radius_m * np.cos(ang), radius_m * np.sin(ang), np.full(n, z_m)])
