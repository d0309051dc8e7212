"""The one simulation loop: a rigid load on cables, carriers behind the Carrier interface.

Each step of length dt (the carriers' own step):
1. every carrier gets the cable force of the step's start on its hook (zero-order hold, as
   JSBSim applies external forces) and advances dt;
2. the load is integrated over the same dt with RK4 substeps, the hooks moving between their
   old and new states on a cubic Hermite curve (positions and velocities both match), so a
   stiff cable sees smooth end motion;
3. slack and re-tension events are counted from the tensions at the step's end.

The load and cable code never knows which kind of carrier it pulls on.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..carriers.base import Carrier, CarrierState, Setpoint
from .cables import Cables, cable_tensions
from .rigid import LoadParams, LoadState, load_derivative, quat_to_R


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


class Simulation:
    """Load + cables + carriers, stepped at the carriers' dt with `substeps` RK4 load substeps."""

    def __init__(self, load: LoadParams, b_frd_m: np.ndarray, cables: Cables, carriers: list[Carrier] | None,
                 wind_ned_mps=(0.0, 0.0, 0.0), substeps: int = 4, dt_s: float | None = None):
        """carriers None: they are stepped elsewhere (start(reset=...), advance_load); dt_s then
        gives the step."""
        dts = {c.dt_s for c in carriers} if carriers else {dt_s}
        if len(dts) != 1 or None in dts:
            raise ValueError(f"all carriers must share one step, got {sorted(dts, key=str)}")
        self.dt_s = dts.pop()
        self.load, self.b = load, np.asarray(b_frd_m, float)
        self.cables, self.carriers = cables, carriers
        self.wind = np.asarray(wind_ned_mps, float)
        self.substeps = int(substeps)
        self.J_inv = load.inertia_inv
        # [b_i]x stacked two ways, so the cross products of the hot path are single matmuls:
        # torque_frd = sum_i b_i x g_i = B_row @ g.ravel(),  omega x b_i = -B_col @ omega.
        bx = np.array([[[0.0, -bz, by], [bz, 0.0, -bx_], [-by, bx_, 0.0]] for bx_, by, bz in self.b])
        self._B_row = np.concatenate(list(bx), axis=1)  # (3, 3n)
        self._B_col = np.concatenate(list(bx), axis=0)  # (3n, 3)
        self._herm = None
        self.events = EventCounts(per_cable_slack=np.zeros(len(self.b), int))
        self.y = None
        self.time_s = 0.0

    # --- set-up
    def start(self, load_state: LoadState, time_s: float, carrier_pos, carrier_vel, carrier_acc, reset=None) -> StepRecord:
        """Place the load and reset every carrier to its given hook state; the carriers start
        already flying against the cable force this geometry produces. reset(forces) -> states
        replaces the carriers' own reset when they live elsewhere."""
        self.y = load_state.as_vector()
        self.time_s = float(time_s)
        attach, attach_v = self._attachments(self.y)
        T, u, taut = cable_tensions(attach, attach_v, np.asarray(carrier_pos, float), np.asarray(carrier_vel, float), self.cables)
        f = T[:, None] * u
        if reset is not None:
            states = reset(-f)
        else:
            states = [c.reset(carrier_pos[i], carrier_vel[i], carrier_acc[i], -f[i], time_s) for i, c in enumerate(self.carriers)]
        self._taut = taut
        self._u = u
        self._hooks = (np.array([s.hook_pos_ned_m for s in states], float), np.array([s.hook_vel_ned_mps for s in states], float))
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
        c = self.cables
        T = np.maximum(c.stiffness_n_per_m * (L - c.rest_length_m) + c.damping_ns_per_m * Ldot, 0.0)
        T[L <= c.rest_length_m] = 0.0  # slack: no force, whatever the damper says
        f = T[:, None] * u
        torque_frd = self._B_row @ (f @ R).ravel()  # sum_i b_i x (R^T f_i)
        return load_derivative(y, f.sum(axis=0), torque_frd, self.load, self.wind, self.J_inv)

    def _hermite_weights(self):
        """Hermite weights at the substep times used by RK4 (fixed dt and substeps)."""
        if self._herm is None:
            h = self.dt_s / self.substeps
            taus = [(k * h, k * h + 0.5 * h, (k + 1) * h) for k in range(self.substeps)]
            self._herm = []
            for trip in taus:
                row = []
                for tau in trip:
                    s_ = tau / self.dt_s
                    dt = self.dt_s
                    wp = (2 * s_**3 - 3 * s_**2 + 1, (s_**3 - 2 * s_**2 + s_) * dt, -2 * s_**3 + 3 * s_**2, (s_**3 - s_**2) * dt)
                    wv = ((6 * s_**2 - 6 * s_) / dt, 3 * s_**2 - 4 * s_ + 1, (-6 * s_**2 + 6 * s_) / dt, 3 * s_**2 - 2 * s_)
                    row.append((wp, wv))
                self._herm.append(row)
        return self._herm

    def step(self, setpoints: list[Setpoint | None] | None = None) -> StepRecord:
        """Advance one dt. setpoints (one per carrier, None = nothing new) are handed over first."""
        if setpoints is not None:
            for c, sp in zip(self.carriers, setpoints):
                c.set_setpoint(sp)
        f = self.hook_forces()
        return self.advance_load([c.step(f[i]) for i, c in enumerate(self.carriers)])

    def hook_forces(self) -> np.ndarray:
        """The cable force ON each carrier at the step's start (n, 3), N, NED: what the
        carriers hold over the coming step."""
        return -self._last.tension_n[:, None] * self._u

    def advance_load(self, new_states: list[CarrierState]) -> StepRecord:
        """Integrate the load over one dt, given every carrier's state at the step's end (the
        carriers were stepped, here or elsewhere, with hook_forces())."""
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
