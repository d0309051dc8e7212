"""Periodic functions of the orbit phase s in [0, 2 pi): trigonometric series and certified minima.

Every orbit quantity in nonstop-mav (cable force, carrier position, airspeed, bank, separation)
is a smooth 2 pi-periodic function of the shared phase s. Two tools live here:

- TrigSeries, a finite Fourier series with exact derivatives and exact derivative bounds;
- certified_min, the minimum of any smooth periodic function over the whole circle with a lower
  bound that covers what happens between samples (a near-stop between two samples is caught).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True, eq=False)
class TrigSeries:
    """x(s) = c_0 + sum_{h=1..H} (a_h cos(h s) + b_h sin(h s)).

    coef has shape (1 + 2H, *shape): rows c_0, a_1, b_1, a_2, b_2, ... Each row is an array of
    the value's shape (a k-vector for lambda(s), an (n, 3) block for the cable forces).
    """

    coef: np.ndarray

    @property
    def harmonics(self) -> int:
        return (self.coef.shape[0] - 1) // 2

    @property
    def shape(self) -> tuple[int, ...]:
        return self.coef.shape[1:]

    def __call__(self, s: np.ndarray, deriv: int = 0) -> np.ndarray:
        """The deriv-th derivative d^m x/ds^m at phases s: shape (*s.shape, *self.shape)."""
        s = np.asarray(s, dtype=float)
        H = self.harmonics
        out = np.zeros(s.shape + self.shape)
        if deriv == 0:
            out = out + self.coef[0]
        if H == 0:
            return out
        h = np.arange(1, H + 1)
        hs = s[..., None] * h  # (..., H)
        # d^m/ds^m cos(hs) = h^m cos(hs + m pi/2), likewise for sin.
        shift = deriv * np.pi / 2.0
        cos_t = h**deriv * np.cos(hs + shift)
        sin_t = h**deriv * np.sin(hs + shift)
        a = self.coef[1::2].reshape(H, -1)
        b = self.coef[2::2].reshape(H, -1)
        flat = cos_t @ a + sin_t @ b
        return out + flat.reshape(s.shape + self.shape)

    def derivative_bound(self, deriv: int, norm_axes: tuple[int, ...] = ()) -> np.ndarray:
        """An upper bound on |d^m x/ds^m| over all s.

        Each entry is bounded on its own, or, with norm_axes, the Euclidean norm over those
        value axes (e.g. axis 1 for the 3 components of (n, 3) forces). Per harmonic
        |a cos + b sin| <= sqrt(|a|^2 + |b|^2) (Cauchy-Schwarz): exact for one harmonic, never
        an underestimate.
        """
        ax = tuple(1 + a for a in norm_axes)
        a, b = self.coef[1::2], self.coef[2::2]
        per_h = np.sqrt(np.sum(a**2 + b**2, axis=ax))  # (H, *rest)
        h = np.arange(1, self.harmonics + 1, dtype=float).reshape((-1,) + (1,) * (per_h.ndim - 1))
        total = np.sum(h**deriv * per_h, axis=0)
        if deriv == 0:
            total = total + np.sqrt(np.sum(self.coef[0] ** 2, axis=tuple(norm_axes)))
        return total

    def map(self, fn) -> "TrigSeries":
        """Apply a linear map to every coefficient row (e.g. lambda -> P_i N lambda)."""
        return TrigSeries(np.stack([fn(c) for c in self.coef]))

    @staticmethod
    def from_linear(offset: np.ndarray, A: np.ndarray) -> "TrigSeries":
        """offset + A (cos s, sin s) with A of shape (*shape, 2): the paper's linear family."""
        A = np.asarray(A, float)
        return TrigSeries(np.stack([np.asarray(offset, float), A[..., 0], A[..., 1]]))


@dataclass(frozen=True)
class PeriodicMin:
    """Minimum of periodic channels over the whole circle.

    value: the smallest value found (per channel); lower_bound: a value the true minimum
    cannot be below (see certified_min); s_at: the phase of value (rad); n_samples: the
    uniform sample count that resolved the functions.
    """

    value: np.ndarray
    lower_bound: np.ndarray
    s_at: np.ndarray
    n_samples: int


def _interp_eval(cn: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The trigonometric interpolant with half-spectrum cn (K,) evaluated at phases x."""
    k = np.arange(cn.shape[0])
    w = np.where(k == 0, 1.0, 2.0)
    return np.real(np.exp(1j * np.outer(x, k)) @ (w * cn))


def certified_min(
    fn,
    *,
    n0: int = 128,
    rtol: float = 1e-9,
    n_max: int = 1 << 15,
    refine: int = 8,
    gap_rtol: float = 1e-3,
    max_rounds: int = 30,
) -> PeriodicMin:
    """The minimum over s in [0, 2 pi) of each channel of a smooth periodic fn, with a bound.

    fn(s) maps phases (N,) to values (C, N) (or (N,) for one channel).

    Method: sample uniformly at N points, doubling N until the Fourier spectrum is resolved
    (the coefficients in the top quarter of the band sum to at most rtol of the signal's
    scale). The trigonometric interpolant p of the samples has the exact curvature bound
    |p''| <= L2 = sum_k k^2 |c_k|, so on a grid of spacing h

        min p >= min(grid values) - L2 h^2 / 8.

    p is evaluated on a grid `refine` times finer, then only the intervals that could still
    hold the minimum are bisected (exact evaluation of p) until the gap between the value found
    and the bound is within gap_rtol of the value, or max_rounds is reached.

    The gap to the true function is |fn - p| <= 2 * (spectral tail), estimated by the top
    quarter band and subtracted from the bound. What is guaranteed: for a trigonometric
    polynomial of degree < N/4 (cable forces, the paper's linear orbits) lower_bound is
    rigorous up to rounding; for any other smooth fn it is rigorous up to the unresolved tail,
    which the doubling drives below rtol of the scale. A near-stop narrower than the sample
    spacing is either resolved or lowers the bound; it cannot pass unseen.
    """
    N = n0
    while True:
        s = TWO_PI * np.arange(N) / N
        g = np.atleast_2d(np.asarray(fn(s), dtype=float))
        c = np.fft.rfft(g, axis=-1) / N
        amp = 2.0 * np.abs(c)
        amp[:, 0] *= 0.5
        scale = np.maximum(np.max(np.abs(g), axis=-1), 1e-300)
        tail = np.sum(amp[:, N // 4 + 1 :], axis=-1)
        if np.all(tail <= rtol * scale) or N >= n_max:
            break
        N *= 2
    # The interpolant p on the fine grid: zero-pad the half-spectrum. The Nyquist bin of the
    # coarse grid becomes an ordinary bin (it appears at +k and -k), so it is halved.
    cn = c.copy()
    if N % 2 == 0:
        cn[:, -1] *= 0.5
    k = np.arange(cn.shape[1])
    curv = np.sum(k**2 * 2.0 * np.abs(cn), axis=-1)  # L2 per channel

    C = g.shape[0]
    value = np.empty(C)
    lower = np.empty(C)
    s_at = np.empty(C)
    for ch in range(C):
        # Fine grid by zero-padded FFT (cheap), made finer until few intervals remain
        # candidates; those few are then bisected with exact evaluations of p.
        M = refine * N
        while True:
            v = np.fft.irfft(cn[ch] * M, n=M)
            h = TWO_PI / M
            left = np.minimum(v, np.roll(v, -1))  # interval [x_j, x_j + h]
            best_j = int(np.argmin(v))
            best = float(v[best_j])
            cand = left - curv[ch] * h * h / 8.0 < best
            if np.count_nonzero(cand) <= 64 or M >= (1 << 21):
                break
            M *= 4
        # Intervals [xa, xa + h] with end values va, vb.
        xa = h * np.arange(M)
        va, vb = v, np.roll(v, -1)
        best_x = float(xa[best_j])
        for _ in range(max_rounds):
            slack = curv[ch] * h * h / 8.0
            low = np.minimum(va, vb) - slack
            if best - low.min() <= gap_rtol * abs(best):
                break
            cand = low < best
            xa, va, vb = xa[cand], va[cand], vb[cand]
            xm = xa + 0.5 * h
            vm = _interp_eval(cn[ch], xm)
            j = int(np.argmin(vm))
            if vm[j] < best:
                best, best_x = float(vm[j]), float(xm[j] % TWO_PI)
            xa = np.concatenate([xa, xm])
            va, vb = np.concatenate([va, vm]), np.concatenate([vm, vb])
            h *= 0.5
        slack = curv[ch] * h * h / 8.0
        lower[ch] = min(best, float(np.minimum(va, vb).min()) - slack) - 2.0 * tail[ch]
        value[ch] = best
        s_at[ch] = best_x
    return PeriodicMin(value=value, lower_bound=lower, s_at=s_at, n_samples=N)
