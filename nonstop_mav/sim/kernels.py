"""The load-and-lines step compiled (numba): every RK4 substep of one carrier step in one call.

The same arithmetic as the numpy hot path of sim.load.LoadSim (ChainKernel for the chains,
rigid.load_derivative for the load), written as loops over cables and segments so that one call
does what costs the numpy path about sixty array operations per RK4 stage: a 5-carrier team on
8-segment lines takes 16 substeps (64 stages) per 1/60 s step. The numpy path stays as the
reference (LoadSim(compiled=False)); tests hold the two within round-off of each other.

State layout (as LoadSim's y): [0:13] the load (pos_ned_m, vel_ned_mps, quat_wxyz, omega_frd_rps),
then the nodes (n cables, S nodes, 6: pos_ned_m, vel_ned_mps) raveled.

Compiled when a LoadSim with lines is built (CompiledLines warms up) and cached on disk (numba's
cache, beside this file), so the compilation, a few seconds, is paid once per install and later
processes load it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..physics.constants import AIR_DENSITY_SEA_LEVEL_KGPM3


def _jit(f):
    """numba's njit with its on-disk cache; where no cache can be written (a read-only install
    without a writable home or NUMBA_CACHE_DIR) numba refuses a cached function, and each
    process compiles its own instead."""
    try:
        return njit(cache=True)(f)
    except RuntimeError:
        return njit(f)


@_jit
def _quat_R(y, R):
    w, x, yy, z = y[6], y[7], y[8], y[9]
    R[0, 0] = 1 - 2 * (yy * yy + z * z)
    R[0, 1] = 2 * (x * yy - w * z)
    R[0, 2] = 2 * (x * z + w * yy)
    R[1, 0] = 2 * (x * yy + w * z)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (yy * z - w * x)
    R[2, 0] = 2 * (x * z - w * yy)
    R[2, 1] = 2 * (yy * z + w * x)
    R[2, 2] = 1 - 2 * (x * x + yy * yy)


@_jit
def chain_forces(pv, air2, rest, stiff, stiff_rest, damp, qn8, qt8, inv_m, weight, attach_weight, hook_weight,
                 load_f, acc, hook_f, tension, taut):
    """ChainKernel's arithmetic per segment: pv (n, S + 2, 6) the points, air2 (n, S + 1, 3) twice
    the air at each segment's middle. Writes load_f (n, 3), acc (n, S, 3), hook_f (n, 3),
    tension (n, S + 1) and taut (n, S + 1)."""
    n, P = pv.shape[0], pv.shape[1]
    S = P - 2
    d = np.empty(3)
    dv = np.empty(3)
    w2 = np.empty(3)
    up = np.empty(3)
    down_prev = np.empty(3)
    for i in range(n):
        for j in range(S + 1):
            g00 = 0.0
            g01 = 0.0
            g02 = 0.0
            g22 = 0.0
            for k in range(3):
                d[k] = pv[i, j + 1, k] - pv[i, j, k]
                dv[k] = pv[i, j + 1, 3 + k] - pv[i, j, 3 + k]
                w2[k] = pv[i, j + 1, 3 + k] + pv[i, j, 3 + k] - air2[i, j, k]
                g00 += d[k] * d[k]
                g01 += d[k] * dv[k]
                g02 += d[k] * w2[k]
                g22 += w2[k] * w2[k]
            l = math.sqrt(max(g00, 1e-24))
            inv_l = 1.0 / l
            is_taut = l > rest[i, j]
            T = 0.0
            if is_taut:
                T = max(stiff[i, j] * l - stiff_rest[i, j] + damp[i, j] * (g01 * inv_l), 0.0)
            wt2 = g02 * inv_l
            gn = qn8[i, j] * math.sqrt(max(g22 - wt2 * wt2, 0.0))
            t_l = T * inv_l
            a = (gn - qt8[i, j] * abs(wt2)) * wt2 + t_l
            b = gn * l
            for k in range(3):
                up[k] = a * d[k] - b * w2[k]
            tension[i, j] = T
            taut[i, j] = is_taut
            if j == 0:
                for k in range(3):
                    load_f[i, k] = up[k] + attach_weight[i, k]
            else:
                for k in range(3):
                    acc[i, j - 1, k] = (up[k] - down_prev[k] + weight[i, j - 1, k]) * inv_m[i, j - 1]
            for k in range(3):
                down_prev[k] = 2.0 * t_l * d[k] - up[k]
        for k in range(3):
            hook_f[i, k] = hook_weight[i, k] - down_prev[k]


@_jit
def _deriv(y, hook, air2, wl, b, mass, inertia, J_inv, drag_area, gravity, rest, stiff, stiff_rest, damp, qn8, qt8,
           inv_m, weight, attach_weight, hook_weight, pv, R, load_f, acc, hook_f, tension, taut, out):
    """dy/dt of the load and every node (LoadSim._deriv_lines), into out."""
    n, S = pv.shape[0], pv.shape[1] - 2
    _quat_R(y, R)
    ox, oy, oz = y[10], y[11], y[12]
    for i in range(n):
        bx, by, bz = b[i, 0], b[i, 1], b[i, 2]
        cx, cy, cz = oy * bz - oz * by, oz * bx - ox * bz, ox * by - oy * bx  # omega x b_i (FRD)
        for k in range(3):
            pv[i, 0, k] = y[k] + R[k, 0] * bx + R[k, 1] * by + R[k, 2] * bz
            pv[i, 0, 3 + k] = y[3 + k] + R[k, 0] * cx + R[k, 1] * cy + R[k, 2] * cz
        base = 13 + i * S * 6
        for j in range(S):
            for k in range(6):
                pv[i, j + 1, k] = y[base + j * 6 + k]
        for k in range(6):
            pv[i, S + 1, k] = hook[i, k]
    chain_forces(pv, air2, rest, stiff, stiff_rest, damp, qn8, qt8, inv_m, weight, attach_weight, hook_weight,
                 load_f, acc, hook_f, tension, taut)
    # the load: force (NED) and torque (FRD: sum b_i x R^T F_i)
    fx = fy = fz = 0.0
    tx = ty = tz = 0.0
    for i in range(n):
        Fx, Fy, Fz = load_f[i, 0], load_f[i, 1], load_f[i, 2]
        fx += Fx
        fy += Fy
        fz += Fz
        gx = R[0, 0] * Fx + R[1, 0] * Fy + R[2, 0] * Fz
        gy = R[0, 1] * Fx + R[1, 1] * Fy + R[2, 1] * Fz
        gz = R[0, 2] * Fx + R[1, 2] * Fy + R[2, 2] * Fz
        bx, by, bz = b[i, 0], b[i, 1], b[i, 2]
        tx += by * gz - bz * gy
        ty += bz * gx - bx * gz
        tz += bx * gy - by * gx
    out[0], out[1], out[2] = y[3], y[4], y[5]
    ax, ay, az = fx / mass, fy / mass, fz / mass + gravity
    if drag_area > 0.0:
        vx, vy, vz = y[3] - wl[0], y[4] - wl[1], y[5] - wl[2]
        q = 0.5 * AIR_DENSITY_SEA_LEVEL_KGPM3 * drag_area * math.sqrt(vx * vx + vy * vy + vz * vz) / mass
        ax -= q * vx
        ay -= q * vy
        az -= q * vz
    out[3], out[4], out[5] = ax, ay, az
    w, x, yy, z = y[6], y[7], y[8], y[9]
    out[6] = 0.5 * (-x * ox - yy * oy - z * oz)
    out[7] = 0.5 * (w * ox + yy * oz - z * oy)
    out[8] = 0.5 * (w * oy + z * ox - x * oz)
    out[9] = 0.5 * (w * oz + x * oy - yy * ox)
    jx = inertia[0, 0] * ox + inertia[0, 1] * oy + inertia[0, 2] * oz
    jy = inertia[1, 0] * ox + inertia[1, 1] * oy + inertia[1, 2] * oz
    jz = inertia[2, 0] * ox + inertia[2, 1] * oy + inertia[2, 2] * oz
    mx = tx - (oy * jz - oz * jy)
    my = ty - (oz * jx - ox * jz)
    mz = tz - (ox * jy - oy * jx)
    for k in range(3):
        out[10 + k] = J_inv[k, 0] * mx + J_inv[k, 1] * my + J_inv[k, 2] * mz
    for i in range(n):
        base = 13 + i * S * 6
        for j in range(S):
            for k in range(3):
                out[base + j * 6 + k] = pv[i, j + 1, 3 + k]
                out[base + j * 6 + 3 + k] = acc[i, j, k]


@_jit
def advance_lines(y, herm, p0, v0, p1, v1, air0_2, air1_2, wl0, wl1, dt, b, mass, inertia, J_inv, drag_area, gravity,
                  rest, stiff, stiff_rest, damp, qn8, qt8, inv_m, weight, attach_weight, hook_weight):
    """The load and nodes y after one step dt of len(herm) RK4 substeps (LoadSim._advance_lines):
    the hooks on the step's cubic Hermite from (p0, v0) to (p1, v1) (each (n, 3)), herm (m, 3, 8)
    the Hermite weights (position a b c d, velocity e f g k) at every substep's start, middle and
    end; twice the air at the segments and the load's air linear in time from (air0_2, wl0) to
    (air1_2, wl1). Returns a new array."""
    n, S = rest.shape[0], rest.shape[1] - 1
    m = herm.shape[0]
    if m == 0:  # no substeps: the warm-up's call
        return y.copy()
    h = dt / m
    N = y.shape[0]
    pv = np.empty((n, S + 2, 6))
    R = np.empty((3, 3))
    load_f = np.empty((n, 3))
    acc = np.empty((n, S, 3))
    hook_f = np.empty((n, 3))
    tension = np.empty((n, S + 1))
    taut = np.empty((n, S + 1), dtype=np.bool_)
    hooks = np.empty((3, n, 6))
    airs = np.empty((3, n, S + 1, 3))
    winds = np.empty((3, 3))
    k1, k2, k3, k4 = np.empty(N), np.empty(N), np.empty(N), np.empty(N)
    tmp = np.empty(N)
    y = y.copy()
    for s in range(m):
        for st in range(3):
            wp = herm[s, st]
            for i in range(n):
                for k in range(3):
                    hooks[st, i, k] = wp[0] * p0[i, k] + wp[1] * v0[i, k] + wp[2] * p1[i, k] + wp[3] * v1[i, k]
                    hooks[st, i, 3 + k] = wp[4] * p0[i, k] + wp[5] * v0[i, k] + wp[6] * p1[i, k] + wp[7] * v1[i, k]
            fr = (s + 0.5 * st) / m
            for k in range(3):
                winds[st, k] = wl0[k] + fr * (wl1[k] - wl0[k])
            for i in range(n):
                for j in range(S + 1):
                    for k in range(3):
                        airs[st, i, j, k] = air0_2[i, j, k] + fr * (air1_2[i, j, k] - air0_2[i, j, k])
        _deriv(y, hooks[0], airs[0], winds[0], b, mass, inertia, J_inv, drag_area, gravity, rest, stiff, stiff_rest, damp,
               qn8, qt8, inv_m, weight, attach_weight, hook_weight, pv, R, load_f, acc, hook_f, tension, taut, k1)
        for q in range(N):
            tmp[q] = y[q] + 0.5 * h * k1[q]
        _deriv(tmp, hooks[1], airs[1], winds[1], b, mass, inertia, J_inv, drag_area, gravity, rest, stiff, stiff_rest, damp,
               qn8, qt8, inv_m, weight, attach_weight, hook_weight, pv, R, load_f, acc, hook_f, tension, taut, k2)
        for q in range(N):
            tmp[q] = y[q] + 0.5 * h * k2[q]
        _deriv(tmp, hooks[1], airs[1], winds[1], b, mass, inertia, J_inv, drag_area, gravity, rest, stiff, stiff_rest, damp,
               qn8, qt8, inv_m, weight, attach_weight, hook_weight, pv, R, load_f, acc, hook_f, tension, taut, k3)
        for q in range(N):
            tmp[q] = y[q] + h * k3[q]
        _deriv(tmp, hooks[2], airs[2], winds[2], b, mass, inertia, J_inv, drag_area, gravity, rest, stiff, stiff_rest, damp,
               qn8, qt8, inv_m, weight, attach_weight, hook_weight, pv, R, load_f, acc, hook_f, tension, taut, k4)
        for q in range(N):
            y[q] = y[q] + (h / 6.0) * (k1[q] + 2.0 * (k2[q] + k3[q]) + k4[q])
        qn = math.sqrt(y[6] * y[6] + y[7] * y[7] + y[8] * y[8] + y[9] * y[9])
        for k in range(6, 10):
            y[k] /= qn
    return y


class CompiledLines:
    """The chains' constants laid out for the compiled functions (contiguous, one float per
    segment or node), from a sim.chain.ChainKernel; the load's are passed per call (set_load may
    change them)."""

    def __init__(self, kernel, b_frd_m: np.ndarray):
        def flat(a):
            return np.ascontiguousarray(a[..., 0], dtype=float)

        self.b = np.ascontiguousarray(b_frd_m, dtype=float)
        self.chain_consts = (flat(kernel.rest), flat(kernel.stiff), flat(kernel.stiff_rest), flat(kernel.damp),
                             flat(kernel.qn8), flat(kernel.qt8), flat(kernel.inv_m), np.ascontiguousarray(kernel.weight, dtype=float),
                             np.ascontiguousarray(kernel.attach_weight, dtype=float),
                             np.ascontiguousarray(kernel.hook_weight, dtype=float))
        self.n, self.S = self.chain_consts[0].shape[0], self.chain_consts[0].shape[1] - 1
        self._warm_up()

    def _warm_up(self) -> None:
        """Compile (or load from the cache) both functions now, for the array types every later
        call passes: a first compilation takes seconds, which a flight must not spend mid-air
        (its carriers would fall silent to their controller)."""
        n, S = self.n, self.S
        pv = np.zeros((n, S + 2, 6))
        pv[:, :, 2] = np.arange(S + 2)  # one metre per segment: no zero length to divide by
        air2 = np.zeros((n, S + 1, 3))
        self.forces(pv, air2)
        hooks = np.zeros((n, 3))
        advance_lines(np.r_[np.zeros(6), 1.0, np.zeros(6 + 6 * n * S)], np.zeros((0, 3, 8)), hooks, hooks, hooks, hooks,
                      air2, air2, np.zeros(3), np.zeros(3), 0.01, self.b, 1.0, np.eye(3), np.eye(3), 0.0, 9.8, *self.chain_consts)

    def advance(self, y, herm, p0, v0, p1, v1, air0_2, air1_2, wl0, wl1, dt_s, load, J_inv) -> np.ndarray:
        """advance_lines with these chains and the load's parameters (rigid.LoadParams)."""
        c = np.ascontiguousarray  # a non-contiguous view would make numba compile another version
        return advance_lines(c(y, float), c(herm, float), c(p0, float), c(v0, float), c(p1, float), c(v1, float), c(air0_2, float),
                             c(air1_2, float), c(wl0, float), c(wl1, float), float(dt_s), self.b, float(load.mass_kg),
                             c(load.inertia_frd_kgm2, float), c(J_inv, float), float(load.drag_area_m2), float(load.gravity_mps2),
                             *self.chain_consts)

    def forces(self, pv, air2):
        """(load force (n, 3), hook force (n, 3), tensions (n, S + 1), taut (n, S + 1)) of the
        points pv (n, S + 2, 6) with twice the air air2 (n, S + 1, 3)."""
        n, S = self.n, self.S
        F, H, T, taut = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, S + 1)), np.empty((n, S + 1), dtype=bool)
        chain_forces(np.ascontiguousarray(pv, float), np.ascontiguousarray(air2, float), *self.chain_consts,
                     F, np.empty((n, S, 3)), H, T, taut)
        return F, H, T, taut
