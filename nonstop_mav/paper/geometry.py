"""The paper's geometry of admissible cable forces (sections II-III of
van Goor, Gabellieri and Franchi, "The Geometry of Coordinated Trajectories for Non-stop Flying
Carriers Holding a Cable-Suspended Load"; docs/design.md summarises what this project takes from it).

A rigid load hangs from n cables attached at b_i (load body frame, FRD, metres). The stacked
cable forces on the load f = (f_1 .. f_n) (newtons, load frame) exert the wrench G f, with

    G = [ I3     ...  I3     ]
        [ [b_1]x ...  [b_n]x ]          (6 x 3n)

All force sets that exert a wrench w are f = G^+ w + N lambda with N an orthonormal basis of
null(G) (k = 3n - 6 columns) and lambda in R^k. The admissible manifold keeps every f_i != 0;
then T_i = |f_i|, q_i = f_i / T_i (unit vector from attachment point towards carrier i) and

    Dq_i(lambda) = (I - q_i q_i^T) P_i N / T_i        (3 x k)

Everything here is a pure function of its arguments; arrays broadcast over leading axes of lambda
so that a whole orbit (many phases) is evaluated in one call.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..physics.constants import GRAVITY_MPS2
from ..physics.rotations import skew

_RANK_RTOL = 1e-9


class GeometryError(ValueError):
    """The attachment geometry cannot hold the load (raised with the reason in the message)."""


class Lemma1Warning(UserWarning):
    """Some P_i N loses rank: the paper's Lemma 1 condition is broken for these attachments."""


def grasp_matrix(b_frd_m: np.ndarray) -> np.ndarray:
    """The grasp matrix G (6 x 3n) for attachment points b_frd_m (n x 3, metres)."""
    b = np.asarray(b_frd_m, dtype=float)
    n = b.shape[0]
    G = np.zeros((6, 3 * n))
    for i in range(n):
        G[:3, 3 * i : 3 * i + 3] = np.eye(3)
        G[3:, 3 * i : 3 * i + 3] = skew(b[i])
    return G


def selector(i: int, n: int) -> np.ndarray:
    """P_i (3 x 3n): picks carrier i's force f_i out of the stacked f."""
    P = np.zeros((3, 3 * n))
    P[:, 3 * i : 3 * i + 3] = np.eye(3)
    return P


def canonical_null_basis(G: np.ndarray, k: int) -> np.ndarray:
    """An orthonormal basis (3n x k) of null(G), fixed by G alone.

    The null space of G is k-fold degenerate, so an SVD may return any rotation of a basis
    depending on the LAPACK build. Column-pivoted QR of the orthogonal projector I - G^+ G is
    a fixed algorithm on a well-defined matrix, and each column's sign is fixed so that its
    largest entry is positive: the same attachments give the same N, and the paper's random
    A (defined relative to N) means the same orbit.
    """
    n3 = G.shape[1]
    proj = np.eye(n3) - np.linalg.pinv(G) @ G
    Q, _, _ = scipy.linalg.qr(proj, pivoting=True)
    N = Q[:, :k]
    signs = np.sign(N[np.argmax(np.abs(N), axis=0), np.arange(k)])
    return N * signs


@dataclass(frozen=True, eq=False)
class Grasp:
    """Attachment geometry and the matrices of the admissible-force parametrisation.

    b_frd_m: (n, 3) attachment points in the load FRD frame, metres.
    G: (6, 3n) grasp matrix; G_pinv: (3n, 6) its pseudoinverse; N: (3n, k) orthonormal
    null-space basis with G N = 0, N^T N = I, k = 3n - 6.
    findings: the Lemma 1 findings (empty when every P_i N has rank 3).
    """

    b_frd_m: np.ndarray
    G: np.ndarray
    G_pinv: np.ndarray
    N: np.ndarray
    findings: tuple[str, ...]

    @property
    def n(self) -> int:
        return self.b_frd_m.shape[0]

    @property
    def k(self) -> int:
        return self.N.shape[1]

    def selector(self, i: int) -> np.ndarray:
        """P_i (3 x 3n)."""
        return selector(i, self.n)

    def PN(self) -> np.ndarray:
        """The blocks P_i N stacked: (n, 3, k)."""
        return self.N.reshape(self.n, 3, self.k)

    def forces(self, w: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """Cable forces on the load, (..., n, 3) newtons in the load frame, for lambda (..., k)."""
        f = self.G_pinv @ np.asarray(w, float) + np.asarray(lam, float) @ self.N.T
        return f.reshape(*f.shape[:-1], self.n, 3)

    def wrench(self, f: np.ndarray) -> np.ndarray:
        """Wrench G f (..., 6) of forces f (..., n, 3)."""
        return f.reshape(*f.shape[:-2], 3 * self.n) @ self.G.T

    def tensions(self, w: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """T_i = |P_i f| (..., n), newtons."""
        return np.linalg.norm(self.forces(w, lam), axis=-1)

    def directions(self, w: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """q_i = P_i f / T_i (..., n, 3): unit vectors from attachment point to carrier."""
        f = self.forces(w, lam)
        return f / np.linalg.norm(f, axis=-1, keepdims=True)

    def bearing_jacobian(self, w: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """Dq_i(lambda) = (I - q_i q_i^T) P_i N / T_i, shape (..., n, 3, k) (1/N)."""
        f = self.forces(w, lam)
        T = np.linalg.norm(f, axis=-1)
        q = f / T[..., None]
        proj = np.eye(3) - q[..., :, None] * q[..., None, :]
        return proj @ self.PN() / T[..., None, None]

    def is_admissible(self, w: np.ndarray, lam: np.ndarray, tension_min_n: float = 0.0) -> np.ndarray:
        """Membership in the admissible manifold: every T_i > tension_min_n (bool, shape (...))."""
        return np.all(self.tensions(w, lam) > tension_min_n, axis=-1)


def lemma1_findings(b_frd_m: np.ndarray, N: np.ndarray) -> list[str]:
    """Carriers whose block P_i N has rank < 3, each with the reason.

    Lemma 1: for n >= 4, if every n - 1 attachment points are non-collinear then every P_i N has
    full rank, so carrier i can start moving in any direction while the others compensate.
    The rank is what matters, so it is measured directly; the message names the cause.
    """
    b = np.asarray(b_frd_m, float)
    n = b.shape[0]
    scale = max(1.0, float(np.max(np.abs(b))))
    out = []
    for i in range(n):
        sv = np.linalg.svd(N[3 * i : 3 * i + 3, :], compute_uv=False)
        rank = int(np.sum(sv > _RANK_RTOL * scale * max(sv[0], 1.0)))
        if rank < 3:
            if n == 3:
                why = "n = 3: the other two attachments always lie on one line (Lemma 1 needs n >= 4)"
            else:
                why = f"the other {n - 1} attachments are collinear"
            out.append(f"carrier {i}: P_{i} N has rank {rank} < 3 ({why}); its force can only move in a plane")
    return out


def make_grasp(b_frd_m: np.ndarray, *, warn: bool = True) -> Grasp:
    """Validate attachment points and build the admissible-force parametrisation.

    Raises GeometryError for n < 3, non-finite points and a rank-deficient G (some wrench
    cannot be produced, e.g. all attachments on one line). Lemma 1 violations are not fatal:
    they are stored in Grasp.findings and, with warn=True, issued as a Lemma1Warning.
    """
    b = np.asarray(b_frd_m, dtype=float)
    if b.ndim != 2 or b.shape[1] != 3:
        raise GeometryError(f"attachment points must be an n x 3 array, got shape {b.shape}")
    n = b.shape[0]
    if n < 3:
        raise GeometryError(f"at least 3 attachment points are needed to hold a rigid load still, got {n}")
    if not np.all(np.isfinite(b)):
        raise GeometryError("attachment points contain NaN or infinity")
    G = grasp_matrix(b)
    sv = np.linalg.svd(G, compute_uv=False)
    rank = int(np.sum(sv > _RANK_RTOL * sv[0]))
    if rank < 6:
        spread = b - b.mean(axis=0)
        if np.linalg.matrix_rank(spread, tol=_RANK_RTOL * max(1.0, np.abs(b).max())) <= 1:
            why = "all attachment points lie on one line, so no torque about that line can be produced"
        else:
            why = "the wrench cannot be produced by these attachments"
        raise GeometryError(f"grasp matrix G has rank {rank} < 6: {why}")
    k = 3 * n - 6
    N = canonical_null_basis(G, k)
    findings = tuple(lemma1_findings(b, N))
    if warn:
        for msg in findings:
            warnings.warn(msg, Lemma1Warning, stacklevel=2)
    return Grasp(b_frd_m=b, G=G, G_pinv=np.linalg.pinv(G), N=N, findings=findings)


def gravity_wrench(mass_kg: float, R_ned_from_frd: np.ndarray | None = None, g_mps2: float = GRAVITY_MPS2) -> np.ndarray:
    """The wrench w (6,) the cables must exert, in the load frame, to cancel gravity.

    Gravity acts at the centre of mass (the load frame origin), so the torque part is zero and
    the force part is -m g R^T e_down: for a level load (R = I) w = (0, 0, -m g, 0, 0, 0).
    """
    R = np.eye(3) if R_ned_from_frd is None else np.asarray(R_ned_from_frd, float)
    down_frd = R.T @ np.array([0.0, 0.0, 1.0])
    return np.concatenate([-mass_kg * g_mps2 * down_frd, np.zeros(3)])
