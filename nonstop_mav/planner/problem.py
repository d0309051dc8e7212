"""The fixed-wing design problem: margins of candidate orbits and their exact-structure Jacobian.

A candidate is x = [lambda coefficients / W (1 + 2H rows of k), cable lengths / 100 m (when
the mission gives a range), tau_0 (s/rad), time-law harmonics relative to tau_0 (2M)]. It is
judged at S sample phases by the same margin functions check_orbit uses (planner.constraints), each
normalised by its scale. The optimiser sees one Kreisselmeier-Steinhauser smooth minimum per
channel over the samples.

Why the Jacobian is structured: a plain forward difference costs dim + 1 evaluations (about 90
for n = 10). But every carrier's own margins depend only on its own cable force coefficients
and length, separation depends on two carriers' positions, and the load's stiffness is a sum of
per-cable terms. So perturbing one force coefficient of every carrier at once gives every
carrier's derivative in one evaluation: 3 (1 + 2H) + 1 evaluations cover all carriers, the
pair and load channels follow by the chain rule, and only the 1 + 2M time-law parameters need
full evaluations. tests/test_design.py checks it against plain differences.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..mission import Mission
from ..paper.geometry import Grasp
from ..paper.periodic import TWO_PI, TrigSeries
from ..physics.constants import GRAVITY_MPS2
from .constraints import CARRIER_CONSTRAINTS, STABILITY_FACTOR, carrier_margins, scales
from .kinematics import TimeLaw, pairwise_distance, team_kinematics
from .stiffness import error_wrench, load_stiffness_terms, mass_scaling

KS_RHO = 200.0
"""Sharpness of the smooth minimum: it lies below the sampled minimum by at most log(S) / rho."""


def ks_min(g: np.ndarray, rho: float, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Kreisselmeier-Steinhauser smooth minimum along an axis and its weights (d KS / d g)."""
    gmin = g.min(axis=axis, keepdims=True)
    e = np.exp(-rho * (g - gmin))
    tot = e.sum(axis=axis, keepdims=True)
    return np.squeeze(gmin, axis) - np.log(np.squeeze(tot, axis)) / rho, e / tot


def compress(g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """g -> -log(1 - g) below zero (C1 at 0, margins >= 0 unchanged) and its derivative.

    An unstable load mode can be a thousand times its scale and would swamp the search.
    """
    neg = g < 0
    gm = np.where(neg, g, 0.0)
    return np.where(neg, -np.log1p(-gm), g), np.where(neg, 1.0 / (1.0 - gm), 1.0)


@dataclass
class _Local:
    """Per-carrier quantities at the samples, batch-first: (B, S, n, ...)."""

    margins: np.ndarray  # (B, S, n, L) normalised carrier margins
    pos: np.ndarray  # (B, S, n, 3)
    speed: np.ndarray  # (B, S, n) airspeed
    K_terms: np.ndarray  # (B, S, n, 6, 6)
    J_err: np.ndarray  # (B, S, n, 6) wrench per metre of error along the cable


class DesignProblem:
    """Margins of candidate orbits at S sample phases, for batches of parameter vectors."""

    def __init__(self, m: Mission, grasp: Grasp, w: np.ndarray, H: int, M: int, S: int):
        self.m, self.grasp, self.w, self.H, self.M = m, grasp, w, H, M
        self.n, self.k = grasp.n, grasp.k
        self.W = m.load.mass_kg * GRAVITY_MPS2 / self.n  # force scale per carrier (N)
        self.s = np.linspace(0.0, TWO_PI, S, endpoint=False)
        h = np.arange(1, H + 1)
        hs = np.outer(self.s, h)
        self.basis = []  # rows c0, a1, b1, ... -> value and two phase derivatives at the samples
        for d in range(3):
            Bm = np.zeros((S, 1 + 2 * H))
            if d == 0:
                Bm[:, 0] = 1.0
            Bm[:, 1::2] = h**d * np.cos(hs + d * np.pi / 2)
            Bm[:, 2::2] = h**d * np.sin(hs + d * np.pi / 2)
            self.basis.append(Bm)
        mm = np.arange(1, M + 1)
        ms = np.outer(self.s, mm)
        self.tau_basis = [np.concatenate([np.cos(ms), np.sin(ms)], axis=1),
                          np.concatenate([-mm * np.sin(ms), mm * np.cos(ms)], axis=1)]
        self.u0 = (grasp.G_pinv @ w).reshape(self.n, 3)
        self.free_lengths = m.cables.length_m is None
        self.n_lam = (1 + 2 * H) * self.k
        self.n_len = self.n if self.free_lengths else 0
        self.dim = self.n_lam + self.n_len + 1 + 2 * M
        self.ratio_max: float | None = None
        # Lines with weight and drag (planner.lines), frozen from the last shaped orbit at the
        # samples: the hooks' offsets from the straight line and their two phase derivatives, and
        # the line's own weight and drag on each carrier ((S, n, 3) each, NED). None: straight lines.
        self.line_correction: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self.trust: tuple[np.ndarray, float] | None = None  # bounds() within a box, see designer
        R = m.load.R_ned_from_frd
        self.R = R
        self.Sm = mass_scaling(m.load.mass_kg, R @ m.load.inertia_kgm2 @ R.T)
        self.tilt_max = m.design.tilt_sensitivity_max_deg_per_m
        self.sc = scales(m.aircraft)
        _, self.pi, self.pj = pairwise_distance(np.zeros((self.n, 3)))

    # -- parameters
    def pack(self, lam_coef: np.ndarray, lengths: np.ndarray, tau0: float, tau_h: np.ndarray) -> np.ndarray:
        parts = [lam_coef.ravel() / self.W]
        if self.free_lengths:
            parts.append(lengths / 100.0)
        parts += [np.array([tau0]), tau_h]
        return np.concatenate(parts)

    def unpack(self, x: np.ndarray):
        x = np.atleast_2d(x)
        B = x.shape[0]
        lam = x[:, : self.n_lam].reshape(B, 1 + 2 * self.H, self.k) * self.W
        o = self.n_lam
        if self.free_lengths:
            lengths = x[:, o : o + self.n] * 100.0
            o += self.n
        else:
            lengths = np.broadcast_to(self.m.cables.length_m, (B, self.n))
        return lam, lengths, x[:, o], x[:, o + 1 :]

    def bounds(self) -> list[tuple[float | None, float | None]]:
        b: list[tuple[float | None, float | None]] = [(None, None)] * self.n_lam
        if self.free_lengths:
            lo, hi = self.m.cables.length_range_m
            b += [(lo / 100.0, hi / 100.0)] * self.n
        b += [(0.2, 50.0)]
        b += [(-0.2, 0.2)] * (2 * self.M)
        if self.trust is not None:  # a box about a centre, in the normalised parameters
            centre, radius = self.trust
            b = [(max(c - radius * max(1.0, abs(c)), -np.inf if lo is None else lo),
                  min(c + radius * max(1.0, abs(c)), np.inf if hi is None else hi)) for c, (lo, hi) in zip(centre, b)]
        return b

    def time_law(self, tau0: float, tau_h: np.ndarray) -> TimeLaw:
        coef = np.zeros(1 + 2 * self.M)
        coef[0] = tau0
        coef[1::2] = tau0 * tau_h[: self.M]
        coef[2::2] = tau0 * tau_h[self.M :]
        return TimeLaw(TrigSeries(coef))

    def forces(self, lam: np.ndarray) -> np.ndarray:
        """Cable force coefficients F (B, 1 + 2H, n, 3) of lambda coefficients (B, 1 + 2H, k)."""
        F = (lam @ self.grasp.N.T).reshape(lam.shape[0], 1 + 2 * self.H, self.n, 3)
        F[:, 0] += self.u0
        return F

    # -- evaluation
    def _local(self, F: np.ndarray, lengths: np.ndarray, tau0: np.ndarray, tau_h: np.ndarray) -> _Local:
        m = self.m
        u = np.einsum("sr,brnc->bsnc", self.basis[0], F)
        du = np.einsum("sr,brnc->bsnc", self.basis[1], F)
        ddu = np.einsum("sr,brnc->bsnc", self.basis[2], F)
        rel = 1.0 + tau_h @ self.tau_basis[0].T  # (B, S)
        tau = tau0[:, None] * rel
        dtau = tau0[:, None] * (tau_h @ self.tau_basis[1].T)
        # Keep cables off zero tension inside the search (q is undefined there).
        u = np.where(np.linalg.norm(u, axis=-1, keepdims=True) < 1e-6, u + 1e-6, u)
        offset = hook_force = None
        if self.line_correction is not None:
            *offset, line_force = self.line_correction
            hook_force = line_force - u @ self.R.T  # a carrier's own: the structure below holds
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            kin = team_kinematics(u, du, ddu, self.grasp.b_frd_m, lengths[:, None, :], m.cables.stiffness_n_per_m,
                                  1.0 / tau, -dtau / tau**2, m.load.position_ned_m, self.R, m.wind_ned_mps,
                                  m.aircraft.mass_kg, offset, hook_force)
            cm = carrier_margins(kin, m.aircraft, both_ends=False)
            cols = []
            for name in CARRIER_CONSTRAINTS:
                v = cm[name] / self.sc[name]
                cols += [v[..., : self.n], v[..., self.n :]] if v.shape[-1] == 2 * self.n else [v]
            K_terms = load_stiffness_terms(kin, self.grasp.b_frd_m, self.R, m.cables.stiffness_n_per_m)
            J_err = np.swapaxes(error_wrench(kin, self.grasp.b_frd_m, self.R, m.cables.stiffness_n_per_m), -1, -2)
        return _Local(np.stack(cols, axis=-1), kin.pos_ned_m, kin.airspeed_mps, K_terms, J_err)

    def _global(self, L: _Local, tau0: np.ndarray, tau_h: np.ndarray):
        """Raw normalised channels (B, S, C) and what their derivatives need."""
        B, S = L.pos.shape[:2]
        diff = L.pos[:, :, self.pi] - L.pos[:, :, self.pj]
        d = np.linalg.norm(diff, axis=-1)
        sep = (d - self.m.aircraft.separation_min_m) / self.sc["separation"]
        K = L.K_terms.sum(axis=2)
        A = self.Sm @ K @ self.Sm
        w2, V = np.linalg.eigh(0.5 * (A + np.swapaxes(A, -1, -2)))
        lim = (STABILITY_FACTOR / tau0) ** 2  # (B,)
        stab = (w2[..., 0] - lim[:, None]) / lim[:, None]
        X = np.linalg.solve(K, np.swapaxes(L.J_err, -1, -2))  # (B, S, 6, n)
        rot = np.linalg.norm(X[..., 3:, :], axis=-2)  # rad per m, (B, S, n)
        tilt = (self.tilt_max - np.degrees(rot)) / self.tilt_max
        rel = 1.0 + tau_h @ self.tau_basis[0].T
        g = np.concatenate([L.margins.reshape(B, S, -1), sep, stab[..., None], tilt, ((rel - 0.25) / 0.75)[..., None]], axis=-1)
        aux = {"diff": diff, "d": d, "K": K, "vmin": V[..., :, 0], "lim": lim, "X": X, "rot": rot}
        return np.nan_to_num(g, nan=-1e3, posinf=1e3, neginf=-1e3), aux

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(compressed normalised margins (B, S, C), airspeeds (B, S, n))."""
        lam, lengths, tau0, tau_h = self.unpack(x)
        L = self._local(self.forces(lam), lengths, tau0, tau_h)
        g, _ = self._global(L, tau0, tau_h)
        return compress(g)[0], np.nan_to_num(L.speed, nan=1.0)

    def channels(self, x: np.ndarray) -> np.ndarray:
        return self.evaluate(x)[0]

    def worst(self, x: np.ndarray) -> np.ndarray:
        """The worst normalised margin over every channel and sample, (B,)."""
        return self.channels(x).min(axis=(1, 2))

    def _ratio(self, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Speed-spread channel (B,) and its derivative wrt each airspeed (B, S*n)."""
        logV = np.log(np.maximum(speed, 1e-3)).reshape(speed.shape[0], -1)
        lo, w_lo = ks_min(logV, KS_RHO, axis=1)
        hi_neg, w_hi = ks_min(-logV, KS_RHO, axis=1)
        lim = math.log(self.ratio_max)
        spread = -hi_neg - lo
        dspread_dlogV = w_hi - w_lo
        return (lim - spread) / lim, -dspread_dlogV / lim / np.maximum(speed, 1e-3).reshape(speed.shape[0], -1)

    def aggregated(self, x: np.ndarray) -> np.ndarray:
        """Each channel's smooth minimum over the samples, (B, C) (+1 speed-ratio channel)."""
        g, V = self.evaluate(x)
        out = ks_min(g, KS_RHO, axis=1)[0]
        if self.ratio_max is not None:
            out = np.concatenate([out, self._ratio(V)[0][:, None]], axis=1)
        return out

    def aggregated_and_jacobian(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """aggregated(x) for one x, and its Jacobian (C, dim) with the structure above."""
        x = np.asarray(x, float)
        lam, lengths, tau0, tau_h = self.unpack(x)
        F = self.forces(lam)
        n, R1 = self.n, 1 + 2 * self.H
        # Slots: every force coefficient (row r, axis c) of every carrier at once, then lengths.
        slots = [(r, c) for r in range(R1) for c in range(3)]
        hF = 1e-6 * self.W
        Fb = np.repeat(F, 1 + len(slots) + int(self.free_lengths), axis=0)
        Lb = np.repeat(np.asarray(lengths, float), Fb.shape[0], axis=0)
        for j, (r, c) in enumerate(slots):
            Fb[1 + j, r, :, c] += hF
        hL = 1e-6 * 100.0
        if self.free_lengths:
            Lb[-1] += hL
        t0b = np.repeat(tau0, Fb.shape[0])
        thb = np.repeat(tau_h, Fb.shape[0], axis=0)
        Lc = self._local(Fb, Lb, t0b, thb)
        L0 = _Local(Lc.margins[:1], Lc.pos[:1], Lc.speed[:1], Lc.K_terms[:1], Lc.J_err[:1])
        g_raw, aux = self._global(L0, tau0, tau_h)
        g, dcomp = compress(g_raw)
        g, dcomp = g[0], dcomp[0]  # (S, C)
        steps = np.array([hF] * len(slots) + ([hL] if self.free_lengths else []))

        def dslot(a):  # (P, S, n, ...): carrier i's own quantity differentiated wrt its slot p
            return (a[1:] - a[:1]) / steps.reshape((-1,) + (1,) * (a.ndim - 1))

        dM = dslot(Lc.margins)  # (P, S, n, Lm)
        dpos = dslot(Lc.pos)  # (P, S, n, 3)
        dK = dslot(Lc.K_terms)  # (P, S, n, 6, 6)
        dJ = dslot(Lc.J_err)  # (P, S, n, 6)
        dV = dslot(Lc.speed)  # (P, S, n)
        P, S = dM.shape[0], dM.shape[1]
        Lm = dM.shape[-1]
        # dg[p, s, channel, i]: derivative of each raw channel wrt slot p of carrier i.
        npairs = len(self.pi)
        C = g.shape[1]
        dg = np.zeros((P, S, C, n))
        idx = np.arange(n)
        # carrier-local margins: channel (i, l) at column i * Lm + l
        for l in range(Lm):
            dg[:, :, idx * Lm + l, idx] = dM[:, :, :, l]
        o = n * Lm
        e = aux["diff"][0] / aux["d"][0][..., None]  # (S, P, 3)
        sc_sep = self.sc["separation"]
        dg[:, :, o + np.arange(npairs), self.pi] = np.einsum("spk,qspk->qsp", e, dpos[:, :, self.pi]) / sc_sep
        dg[:, :, o + np.arange(npairs), self.pj] = -np.einsum("spk,qspk->qsp", e, dpos[:, :, self.pj]) / sc_sep
        o += npairs
        v = aux["vmin"][0]  # (S, 6)
        Sv = v @ self.Sm.T  # Sm is symmetric
        dg[:, :, o, :] = np.einsum("sa,qsiab,sb->qsi", Sv, dK, Sv) / aux["lim"][0]
        o += 1
        K0, X0, rot0 = aux["K"][0], aux["X"][0], aux["rot"][0]  # (S,6,6), (S,6,n), (S,n)
        # dX = K^-1 (dJ e_i^T - dK_i X) for a change of carrier i's slot.
        rhs = -np.einsum("qsiab,sbc->qsiac", dK, X0)  # (P, S, i, 6, n)
        rhs[:, :, idx, :, idx] += np.moveaxis(dJ, 2, 0)  # column i gains dJ_i
        dX = np.einsum("sab,qsibc->qsiac", np.linalg.inv(K0), rhs)
        drot = np.einsum("sac,qsiac->qsic", X0[:, 3:, :], dX[:, :, :, 3:, :]) / np.maximum(rot0, 1e-12)[None, :, None, :]
        dg[:, :, o + np.arange(n), :] = np.moveaxis(-np.degrees(drot) / self.tilt_max, 2, 3)
        # (the time-law positivity channel does not depend on carrier slots)
        dg *= dcomp[None, :, :, None]
        dg = np.nan_to_num(dg)

        agg, wts = ks_min(g[None], KS_RHO, axis=1)
        agg, wts = agg[0], wts[0]  # (C,), (S, C)
        dagg = np.einsum("sc,qsci->cqi", wts, dg)  # (C, P, n)
        # Chain slots to x: force slot (r, c) of carrier i -> lambda row r via N; lengths direct.
        Nb = self.grasp.N.reshape(n, 3, self.k)
        J = np.zeros((C, self.dim))
        for j, (r, c) in enumerate(slots):
            J[:, r * self.k : (r + 1) * self.k] += dagg[:, j, :] @ Nb[:, c, :] * self.W
        if self.free_lengths:
            J[:, self.n_lam : self.n_lam + n] = dagg[:, -1, :] * 100.0
        rows = [agg]
        if self.ratio_max is not None:
            ratio, dratio_dV = self._ratio(Lc.speed[:1])
            dV_x = np.zeros(self.dim)
            # d ratio / d slot of carrier i = sum_s dratio/dV[s, i] dV[p, s, i]
            dRi = np.einsum("si,qsi->qi", dratio_dV[0].reshape(S, n), dV)
            for j, (r, c) in enumerate(slots):
                dV_x[r * self.k : (r + 1) * self.k] += dRi[j] @ Nb[:, c, :] * self.W
            if self.free_lengths:
                dV_x[self.n_lam : self.n_lam + n] = dRi[-1] * 100.0
            rows.append(ratio)
            J = np.vstack([J, dV_x[None]])
        val = np.concatenate(rows)
        # Time-law parameters change every carrier's rate: plain forward differences.
        o = self.n_lam + self.n_len
        ht = 1e-6
        Xt = np.repeat(x[None], self.dim - o, axis=0)
        Xt[np.arange(self.dim - o), o + np.arange(self.dim - o)] += ht
        J[:, o:] = ((self.aggregated(Xt) - val[None]) / ht).T
        return val, J
