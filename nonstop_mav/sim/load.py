"""The load-and-cable physics between the carriers' hooks: a rigid load on tension-only cables.

LoadSim knows nothing of carriers: it is handed the hooks' states at the end of each step and
integrates the load over the step. Each step of length dt (the carriers' own step):
1. the carriers hold the cable force of the step's start on their hooks (zero-order hold, as
   JSBSim applies external forces) and advance dt (elsewhere: sim.fleet);
2. the load is integrated over the same dt with RK4 substeps, the hooks moving between their
   old and new states on a cubic Hermite curve (positions and velocities both match), so a
   stiff cable sees smooth end motion;
3. slack and re-tension events are counted from the tensions at the step's end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..carriers.base import CarrierState
from ..physics.cable import CableSpec, tension_n
from ..physics.rotations import quat_to_R, skew
from ..planner.stiffness import cable_damping_matrix, cable_stiffness_terms, fastest_rate
from .cables import cable_tensions
from .rigid import LoadParams, LoadState, load_derivative


@dataclass
class StepRecord:
    """What happened in one step (SI, NED): the load after it, and every carrier and cable."""

    time_s: float
    load: LoadState
    carriers: list[CarrierState]
    tension_n: np.ndarray
    taut: np.ndarray


@dataclass
class EventCounts:
    slack_events: int = 0
    retension_events: int = 0
    per_cable_slack: np.ndarray = field(default_factory=lambda: np.zeros(0, int))


def auto_substeps(load: LoadParams, b_frd_m: np.ndarray, cables: CableSpec, state: LoadState,
                  hook_pos_ned_m: np.ndarray, dt_s: float, h_rate: float = 1.0) -> int:
    """Load substeps per carrier step so that RK4 sees h * lambda_max <= h_rate, lambda_max the
    fastest eigenvalue of the linearised load (stiffness and damping, hooks held where they are).
    RK4 is stable to h |lambda| of about 2.8 on the real and imaginary axes; 1.0 keeps it accurate."""
    R = state.R_ned_from_frd
    r = b_frd_m @ R.T
    d = hook_pos_ned_m - (state.pos_ned_m + r)
    L = np.linalg.norm(d, axis=-1)
    u = d / L[:, None]
    T = tension_n(L, np.zeros_like(L), cables)
    K = cable_stiffness_terms(u, T, L, r, cables.stiffness_n_per_m).sum(axis=0)
    C = cable_damping_matrix(u, r, cables.damping_ns_per_m)
    rate = fastest_rate(K, C, load.mass_kg, R @ load.inertia_frd_kgm2 @ R.T)
    return max(1, int(math.ceil(dt_s * rate / h_rate)))


class LoadSim:
    """Load + cables, stepped at dt_s with `substeps` RK4 substeps (None: auto_substeps at start)."""

    def __init__(self, load: LoadParams, b_frd_m: np.ndarray, cables: CableSpec, dt_s: float,
                 wind_ned_mps=(0.0, 0.0, 0.0), substeps: int | None = None):
        self.load, self.b = load, np.asarray(b_frd_m, float)
        self.cables = cables
        self.dt_s = float(dt_s)
        self.wind = np.asarray(wind_ned_mps, float)
        self.substeps = substeps
        self.J_inv = load.inertia_inv
        # [b_i]x stacked two ways, so the cross products of the hot path are single matmuls:
        # torque_frd = sum_i b_i x g_i = B_row @ g.ravel(),  omega x b_i = -B_col @ omega.
        bx = skew(self.b)
        self._B_row = np.concatenate(list(bx), axis=1)  # (3, 3n)
        self._B_col = np.concatenate(list(bx), axis=0)  # (3n, 3)
        self._herm = None
        self.events = EventCounts(per_cable_slack=np.zeros(len(self.b), int))
        self.y = None
        self.time_s = 0.0

    # --- set-up
    def hook_forces_at(self, load_state: LoadState, hook_pos_ned_m: np.ndarray, hook_vel_ned_mps: np.ndarray) -> np.ndarray:
        """The cable force ON each carrier (n, 3), N, NED, with the load and hooks as given."""
        attach, attach_v = self._attachments(load_state.as_vector())
        T, u, _ = cable_tensions(attach, attach_v, np.asarray(hook_pos_ned_m, float), np.asarray(hook_vel_ned_mps, float), self.cables)
        return -T[:, None] * u

    def start(self, load_state: LoadState, time_s: float, states: list[CarrierState]) -> StepRecord:
        """Place the load with the carriers (already reset) at their hooks."""
        self.y = load_state.as_vector()
        self.time_s = float(time_s)
        hooks = np.array([s.hook_pos_ned_m for s in states], float), np.array([s.hook_vel_ned_mps for s in states], float)
        if self.substeps is None:
            self.substeps = auto_substeps(self.load, self.b, self.cables, load_state, hooks[0], self.dt_s)
        attach, attach_v = self._attachments(self.y)
        T, u, taut = cable_tensions(attach, attach_v, hooks[0], hooks[1], self.cables)
        self._taut, self._u, self._hooks = taut, u, hooks
        self._last = StepRecord(self.time_s, LoadState.from_vector(self.y), states, T, taut)
        return self._last

    # --- physics
    def _attachments(self, y):
        """Attachment points and their velocities, NED (n, 3) each."""
        R = quat_to_R(y[6:10])
        n = self.b.shape[0]
        return y[0:3] + self.b @ R.T, y[3:6] - (self._B_col @ y[10:13]).reshape(n, 3) @ R.T

    def _deriv(self, y, hooks, hooks_v):
        """dy/dt of the load with the hooks at (hooks, hooks_v); the hot path, kept lean."""
        R = quat_to_R(y[6:10])
        n = self.b.shape[0]
        rb = self.b @ R.T  # attachment offsets, NED
        wxb = (-(self._B_col @ y[10:13])).reshape(n, 3) @ R.T  # R (omega x b_i)
        d = hooks - (y[0:3] + rb)
        L = np.sqrt(np.einsum("ij,ij->i", d, d))
        u = d / L[:, None]
        Ldot = np.einsum("ij,ij->i", u, hooks_v - (y[3:6] + wxb))
        f = tension_n(L, Ldot, self.cables)[:, None] * u
        torque_frd = self._B_row @ (f @ R).ravel()  # sum_i b_i x (R^T f_i)
        return load_derivative(y, f.sum(axis=0), torque_frd, self.load, self.wind, self.J_inv)

    def _hermite_weights(self):
        """Hermite weights at the substep times used by RK4 (fixed dt and substeps)."""
        if self._herm is None:
            h = self.dt_s / self.substeps
            dt = self.dt_s
            self._herm = []
            for k in range(self.substeps):
                row = []
                for tau in (k * h, k * h + 0.5 * h, (k + 1) * h):
                    s_ = tau / dt
                    wp = (2 * s_**3 - 3 * s_**2 + 1, (s_**3 - 2 * s_**2 + s_) * dt, -2 * s_**3 + 3 * s_**2, (s_**3 - s_**2) * dt)
                    wv = ((6 * s_**2 - 6 * s_) / dt, 3 * s_**2 - 4 * s_ + 1, (-6 * s_**2 + 6 * s_) / dt, 3 * s_**2 - 2 * s_)
                    row.append((wp, wv))
                self._herm.append(row)
        return self._herm

    def hook_forces(self) -> np.ndarray:
        """The cable force ON each carrier at the step's start (n, 3), N, NED: what the
        carriers hold over the coming step."""
        return -self._last.tension_n[:, None] * self._u

    def advance(self, new_states: list[CarrierState]) -> StepRecord:
        """Integrate the load over one dt, given every carrier's state at the step's end (the
        carriers were stepped with hook_forces())."""
        p0, v0 = self._hooks
        p1 = np.array([s.hook_pos_ned_m for s in new_states])
        v1 = np.array([s.hook_vel_ned_mps for s in new_states])
        h = self.dt_s / self.substeps
        y = self.y
        if self.substeps == 1:
            # Hermite at the ends is the data itself; only the midpoint needs the cubic.
            stages = [((p0, v0), (0.5 * (p0 + p1) + (0.125 * h) * (v0 - v1), (1.5 / h) * (p1 - p0) - 0.25 * (v0 + v1)), (p1, v1))]
        else:
            def at(w):
                (a, b, c, d), (e, f, g, k) = w
                return a * p0 + b * v0 + c * p1 + d * v1, e * p0 + f * v0 + g * p1 + k * v1

            stages = [(at(wa), at(wm), at(wb)) for wa, wm, wb in self._hermite_weights()]
        deriv = self._deriv
        for (ha, hva), (hm, hvm), (hb, hvb) in stages:
            k1 = deriv(y, ha, hva)
            k2 = deriv(y + (0.5 * h) * k1, hm, hvm)
            k3 = deriv(y + (0.5 * h) * k2, hm, hvm)
            k4 = deriv(y + h * k3, hb, hvb)
            y = y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
            y[6:10] /= np.sqrt(y[6:10] @ y[6:10])
        self.y = y
        self.time_s += self.dt_s
        self._hooks = (p1, v1)
        attach, attach_v = self._attachments(y)
        T, u, taut = cable_tensions(attach, attach_v, p1, v1, self.cables)
        if not np.array_equal(taut, self._taut):
            went_slack = self._taut & ~taut
            self.events.slack_events += int(went_slack.sum())
            self.events.retension_events += int((~self._taut & taut).sum())
            self.events.per_cable_slack += went_slack.astype(int)
            self._taut = taut
        self._u = u
        self._last = StepRecord(self.time_s, LoadState(y[0:3], y[3:6], y[6:10], y[10:13]), new_states, T, taut)
        return self._last

    @property
    def last(self) -> StepRecord:
        return self._last
