"""The load-and-cable physics between the carriers' hooks: a rigid load on tension-only cables.

LoadSim knows nothing of carriers: it is handed the hooks' states at the end of each step and
integrates the load over the step. Each step of length dt (the carriers' own step):
1. the carriers hold the cable force of the step's start on their hooks (zero-order hold, as
   JSBSim applies external forces) and advance dt (elsewhere: sim.fleet);
2. the load is integrated over the same dt with RK4 substeps, the hooks moving between their
   old and new states on a cubic Hermite curve (positions and velocities both match), so a
   stiff cable sees smooth end motion;
3. slack and re-tension events are counted from the tensions at the step's end.

With a line model (physics.line.LineModel) every cable is a lumped-mass chain (sim.chain): the
RK4 state carries the load and every node, the substeps resolve the chain's fastest mode as
well as the load's, the air along each cable blends from the load's air to its carrier's, and
the chains start on their steady shape (sim.chain.balanced_start). Without one, the cables are
the straight massless spring-dampers of physics.cable, exactly as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..carriers.base import CarrierState
from ..physics.cable import CableSpec, tension_n
from ..physics.line import LineModel
from ..physics.flight_air import FlightAir
from ..physics.rotations import cross, quat_to_R, skew
from ..planner.stiffness import cable_damping_matrix, cable_stiffness_terms, fastest_rate
from .cables import cable_tensions
from .chain import Chain, ChainForces, ChainKernel, balanced_start, chain_forces, fastest_chain_rate
from .kernels import CompiledLines
from .rigid import LoadParams, LoadState, load_derivative


@dataclass
class StepRecord:
    """What happened in one step (SI, NED): the load after it, and every carrier and cable.

    tension_n (n,): each cable's tension at the load end; tension_hook_n (n,): at the hook end
    (the same values for straight cables; for chains the magnitudes of the pulls on the load and
    on the carrier, whose half end segments' weight and drag they include, so a slack elastic
    still shows the few grams of cord hanging from the load); taut (n,): every segment of the
    cable taut; line_nodes_ned_m (n, S, 3): the chains' node positions (None for straight cables)."""

    time_s: float
    load: LoadState
    carriers: list[CarrierState]
    tension_n: np.ndarray
    taut: np.ndarray
    tension_hook_n: np.ndarray | None = None
    line_nodes_ned_m: np.ndarray | None = None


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


CHAIN_H_RATE = 2.2
"""RK4 step against the chains' fastest (axial) mode: inside RK4's stability region (2.8 on the
imaginary axis, 2.78 on the negative real one) with a margin, not resolving it: a line's axial
waves (hundreds of rad/s) carry nothing the load or the carriers answer to. Measured on n5 with
perfect carriers on 8-segment chains of 0.5 mm line over one period: the load's RMS errors agree with h lambda
= 1 to four digits (0.02967 m, 0.786 deg) and both ends' tensions to 1e-4 N, at 17 substeps
instead of 36 (2.7 times less CPU); a swung team's start transient grows from 1.4e-5 to 1.1e-4 N
(tests/test_lines.py)."""


def auto_substeps_lines(load: LoadParams, b_frd_m: np.ndarray, chain: Chain, state: LoadState, pv: np.ndarray,
                        air_mid: np.ndarray, dt_s: float, h_rate: float = 1.0, chain_h_rate: float = CHAIN_H_RATE) -> int:
    """Substeps per carrier step for the load on lumped-mass chains (pv (n, S + 2, 6) every point,
    air_mid the air at the segments), the most of
    - RK4 at h * lambda <= chain_h_rate for the chains' fastest mode with their ends held
      (sim.chain.fastest_chain_rate: the axial mode of one segment, about 2 sqrt(k_seg / m_node));
    - RK4 at h * lambda <= h_rate for the load's, as auto_substeps finds it, on its elastics held
      at the first nodes (each with its own stiffness EA_b / Lb and damping c_b / Lb)."""
    R = state.R_ned_from_frd
    r = np.asarray(b_frd_m, float) @ R.T
    d = pv[:, 1, :3] - pv[:, 0, :3]
    L = np.linalg.norm(d, axis=-1)
    u = d / L[:, None]
    k, c, L0 = chain.stiff_n_per_m[:, 0], chain.damp_ns_per_m[:, 0], chain.rest_m[:, 0]
    T = np.where(L > L0, k * (L - L0), 0.0)
    K = cable_stiffness_terms(u, T, L, r, k[:, None, None]).sum(axis=0)
    w = np.concatenate([u, cross(r, u)], axis=-1)
    C = np.einsum("n,ni,nj->ij", c, w, w)
    rate = fastest_rate(K, C, load.mass_kg, R @ load.inertia_frd_kgm2 @ R.T)
    return max(1, int(math.ceil(dt_s * rate / h_rate)), int(math.ceil(dt_s * fastest_chain_rate(chain, pv, air_mid) / chain_h_rate)))



class LoadSim:
    """Load + cables, stepped at dt_s with `substeps` RK4 substeps (None: auto_substeps, or
    auto_substeps_lines, at start).

    lines: every cable as a lumped-mass chain of line and elastic (None: the straight massless
    cables of `cables`, which a line model leaves unused); air_field: the flight's one air
    (physics.flight_air.FlightAir with a field): the load and every line segment's middle sample
    it where they are; without one, load_air(t): the air's velocity over ground at the load at
    time t (NED m/s; None: the steady wind_ned_mps), for the load's drag and the load end of every
    chain, whose carriers' ends see CarrierState.wind_ned_mps (None: the steady wind), the air
    between blended along the line (the independent generators' model). The airs are taken at the
    step's ends and interpolated linearly over it (a 60 Hz step resolves any turbulence a line
    notices); a segment's air at the step's end is sampled where the segment was at its start
    (it moves 0.3 m in a step, the field's shortest waves are metres).

    compiled: step the lines with sim.kernels (numba: every substep of a step in one call)
    instead of the numpy arithmetic, which stays as the reference (the two agree to round-off)."""

    def __init__(self, load: LoadParams, b_frd_m: np.ndarray, cables: CableSpec, dt_s: float,
                 wind_ned_mps=(0.0, 0.0, 0.0), substeps: int | None = None, lines: LineModel | None = None,
                 load_air: Callable[[float], np.ndarray] | None = None, compiled: bool = True,
                 air_field: FlightAir | None = None):
        self.load, self.b = load, np.asarray(b_frd_m, float)
        self.air_field = air_field if air_field is not None and air_field.one_field else None
        self._load_pos = None  # where the load samples the field (its position at the step's start)
        self._mids = None  # every segment's middle (n, S + 1, 3) at the step's start, for the field
        self.cables = cables
        self.dt_s = float(dt_s)
        self.wind = np.asarray(wind_ned_mps, float)
        self.substeps = substeps
        self.lines, self.load_air = lines, load_air
        self.chain = None
        if lines is not None:
            if lines.n != self.b.shape[0]:
                raise ValueError(f"the line model has {lines.n} cables, the load {self.b.shape[0]} attachments")
            self.chain = Chain.of(lines, load.gravity_mps2)
            self._kernel = ChainKernel(self.chain)
            self._node_shape = (lines.n, lines.segments, 6)
            self._ones_n = np.ones(lines.n)
            self._pv = np.empty((lines.n, lines.segments + 2, 6))
        self._compiled = None
        if lines is not None and compiled:
            self._compiled = CompiledLines(self._kernel, self.b)
        self.J_inv = load.inertia_inv
        # [b_i]x stacked two ways, so the cross products of the hot path are single matmuls:
        # torque_frd = sum_i b_i x g_i = B_row @ g.ravel(),  omega x b_i = -B_col @ omega.
        bx = skew(self.b)
        self._B_row = np.concatenate(list(bx), axis=1)  # (3, 3n)
        self._B_col = np.concatenate(list(bx), axis=0)  # (3n, 3)
        self._herm = None
        self._herm_array = None
        self.events = EventCounts(per_cable_slack=np.zeros(len(self.b), int))
        self._taut = None
        self.y = None
        self.time_s = 0.0

    def set_load(self, load: LoadParams) -> None:
        """A new payload from the next step on (mass, inertia, drag): cargo taken on or dropped in
        flight. The substeps chosen at start stay (a heavier load only slows the fastest mode)."""
        self.load = load
        self.J_inv = load.inertia_inv

    # --- set-up
    def hook_forces_at(self, load_state: LoadState, hook_pos_ned_m: np.ndarray, hook_vel_ned_mps: np.ndarray,
                       hook_acc_ned_mps2: np.ndarray | None = None) -> np.ndarray:
        """The cable force ON each carrier (n, 3), N, NED, with the load and hooks as given (chains:
        on the steady shape start() gives them, in the steady wind, hook_acc_ned_mps2 as there)."""
        if self.chain is not None:
            y = load_state.as_vector()
            hook_pv = np.concatenate([np.asarray(hook_pos_ned_m, float), np.asarray(hook_vel_ned_mps, float)], axis=-1)
            if self.air_field is not None:
                self._load_pos = y[0:3].copy()
                air = self._segment_air(self._chord_mids(y, hook_pv[:, :3]), self.time_s)
            else:
                air = self.chain.air_mid(self._load_wind(self.time_s), np.broadcast_to(self.wind, (self.chain.n, 3)))
            return self._balanced(y, hook_pv, air, hook_acc_ned_mps2)[0].hook_force_n
        attach, attach_v = self._attachments(load_state.as_vector())
        T, u, _ = cable_tensions(attach, attach_v, np.asarray(hook_pos_ned_m, float), np.asarray(hook_vel_ned_mps, float), self.cables)
        return -T[:, None] * u

    def start(self, load_state: LoadState, time_s: float, states: list[CarrierState],
              hook_acc_ned_mps2: np.ndarray | None = None) -> StepRecord:
        """Place the load with the carriers (already reset) at their hooks. With lines, every chain
        starts in balance on its steady shape (hook_acc_ned_mps2 (n, 3), when given, adds the
        nodes' inertia to that balance, so a swung line starts without its centripetal transient)."""
        if self.chain is not None:
            return self._start_lines(load_state, time_s, states, hook_acc_ned_mps2)
        self.y = load_state.as_vector()
        self.time_s = float(time_s)
        hooks = np.array([s.hook_pos_ned_m for s in states], float), np.array([s.hook_vel_ned_mps for s in states], float)
        if self.substeps is None:
            self.substeps = auto_substeps(self.load, self.b, self.cables, load_state, hooks[0], self.dt_s)
        attach, attach_v = self._attachments(self.y)
        T, u, taut = cable_tensions(attach, attach_v, hooks[0], hooks[1], self.cables)
        self._taut, self._u, self._hooks = taut, u, hooks
        self._last = StepRecord(self.time_s, LoadState.from_vector(self.y), states, T, taut, T)
        return self._last

    def _load_wind(self, t: float) -> np.ndarray:
        if self.air_field is not None:
            pos = self.y[0:3] if self._load_pos is None else self._load_pos
            return self.air_field.velocity_ned_mps(pos, t)[0]
        return self.wind if self.load_air is None else np.asarray(self.load_air(t), float)

    def _chord_mids(self, y, hook_p: np.ndarray) -> np.ndarray:
        """(n, S + 1, 3): the segments' middles on the straight chords from the attachments (the
        load in y) to the hooks (n, 3), spaced as the chain's unstretched arc length."""
        a = self._attachments(y)[0]
        return a[:, None, :] + self.chain.frac_mid * (hook_p - a)[:, None, :]

    def _segment_air(self, mids: np.ndarray, t: float) -> np.ndarray:
        """(n, S + 1, 3): the field's air (wind, turbulence, gust; NED m/s) at every segment's
        middle mids (n, S + 1, 3) at flight time t."""
        return self.air_field.velocity_ned_mps(mids.reshape(-1, 3), t).reshape(mids.shape)

    def _hook_winds(self, states: list[CarrierState]) -> np.ndarray:
        """(n, 3): the air each carrier sees (its wind_ned_mps, else the steady wind)."""
        return np.array([self.wind if getattr(s, "wind_ned_mps", None) is None else s.wind_ned_mps for s in states], float)

    def _balanced(self, y, hook_pv, air, hook_acc=None) -> tuple[ChainForces, np.ndarray]:
        """The chains' forces and the full (n, S + 2, 6) points with the nodes in balance."""
        pv = self._points(y, hook_pv, np.empty_like(self._pv))
        start = balanced_start(self.chain, pv[:, 0], hook_pv, air, hook_acc_ned_mps2=hook_acc)
        pv[:, 1:-1] = start.nodes_pv
        return chain_forces(self.chain, pv, air), pv

    def _start_lines(self, load_state, time_s, states, hook_acc):
        self.time_s = float(time_s)
        self._taut = None
        y_load = load_state.as_vector()
        p = np.array([s.hook_pos_ned_m for s in states], float)
        v = np.array([s.hook_vel_ned_mps for s in states], float)
        self._hooks = (p, v)
        if self.air_field is not None:
            self._load_pos = y_load[0:3].copy()
            self._mids = self._chord_mids(y_load, p)
            self._w_hook, self._w_load = None, self._load_wind(self.time_s)
            air = self._segment_air(self._mids, self.time_s)
        else:
            self._w_hook, self._w_load = self._hook_winds(states), self._load_wind(self.time_s)
            air = self.chain.air_mid(self._w_load, self._w_hook)
        self._air2 = 2.0 * air  # twice the air at every segment, as the step's start takes it
        f, pv = self._balanced(y_load, np.concatenate([p, v], axis=-1), air, hook_acc)
        self.y = np.concatenate([y_load, pv[:, 1:-1].ravel()])
        if self.substeps is None:
            self.substeps = auto_substeps_lines(self.load, self.b, self.chain, load_state, pv, air, self.dt_s)
        self._record(f, states)
        return self._last

    def _record(self, f: ChainForces, states) -> None:
        """Keep the chains' end forces and count slack events (any segment slack: the cable is)."""
        taut = f.taut.all(axis=1)
        if self._taut is not None and not np.array_equal(taut, self._taut):
            went_slack = self._taut & ~taut
            self.events.slack_events += int(went_slack.sum())
            self.events.retension_events += int((~self._taut & taut).sum())
            self.events.per_cable_slack += went_slack.astype(int)
        self._taut = taut
        self._hook_force = f.hook_force_n
        y = self.y
        nodes = y[13:].reshape(self.chain.n, self.chain.segments, 6)[..., :3].copy()
        # the end tensions are the pulls the chain applies there (its end segment's tension with
        # the half segment's weight and drag): what a load cell at the attachment or the hook reads
        T_load = np.sqrt(np.einsum("ij,ij->i", f.load_force_n, f.load_force_n))
        T_hook = np.sqrt(np.einsum("ij,ij->i", f.hook_force_n, f.hook_force_n))
        self._last = StepRecord(self.time_s, LoadState.from_vector(y), states, T_load, taut, T_hook, nodes)

    # --- physics
    def _points(self, y, hook_pv, out):
        """Every chain point (n, S + 2, 6), written into `out`: the attachments (from the load in
        y), the nodes (from y) and the hooks."""
        R = quat_to_R(y[6:10])
        n = self.b.shape[0]
        out[:, 0, :3] = y[0:3] + self.b @ R.T
        out[:, 0, 3:] = y[3:6] + (-(self._B_col @ y[10:13])).reshape(n, 3) @ R.T
        if y.shape[0] > 13:
            out[:, 1:-1] = y[13:].reshape(n, -1, 6)
        out[:, -1] = hook_pv
        return out

    def _deriv_lines(self, y, hook_pv, air2, w_load):
        """dy/dt of the load and every chain node with the hooks at hook_pv (n, 6) and twice the
        air at the segments, air2; the hot path, kept lean (views of y and of the output, no
        copies beyond the points' buffer)."""
        R = quat_to_R(y[6:10])
        pv = self._pv
        pv[:, 0, :3] = y[0:3] + self.b @ R.T
        pv[:, 0, 3:] = y[3:6] - (self._B_col @ y[10:13]).reshape(-1, 3) @ R.T
        pv[:, 1:-1] = y[13:].reshape(self._node_shape)
        pv[:, -1] = hook_pv
        F, acc, _, _, _ = self._kernel(pv, air2)
        out = np.empty_like(y)
        out[:13] = load_derivative(y, self._ones_n @ F, self._B_row @ (F @ R).ravel(), self.load, w_load, self.J_inv)
        nodes = out[13:].reshape(self._node_shape)
        nodes[..., :3] = pv[:, 1:-1, 3:]
        nodes[..., 3:] = acc
        return out

    def _attachments(self, y):
        """Attachment points and their velocities, NED (n, 3) each."""
        R = quat_to_R(y[6:10])
        n = self.b.shape[0]
        return y[0:3] + self.b @ R.T, y[3:6] - (self._B_col @ y[10:13]).reshape(n, 3) @ R.T

    def _deriv(self, y, hooks, hooks_v, wind=None):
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
        return load_derivative(y, f.sum(axis=0), torque_frd, self.load, self.wind if wind is None else wind, self.J_inv)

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
        carriers hold over the coming step (chains: the last segment's pull with the half
        segment's weight and drag at the hook)."""
        if self.chain is not None:
            return self._hook_force
        return -self._last.tension_n[:, None] * self._u

    def advance(self, new_states: list[CarrierState]) -> StepRecord:
        """Integrate the load over one dt, given every carrier's state at the step's end (the
        carriers were stepped with hook_forces())."""
        if self.chain is not None:
            return self._advance_lines(new_states)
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
        if self.load_air is not None:
            w0, w1 = self._load_wind(self.time_s), self._load_wind(self.time_s + self.dt_s)
            for k, ((ha, hva), (hm, hvm), (hb, hvb)) in enumerate(stages):
                wa, wm, wb = (w0 + ((k + x) / self.substeps) * (w1 - w0) for x in (0.0, 0.5, 1.0))
                k1 = deriv(y, ha, hva, wa)
                k2 = deriv(y + (0.5 * h) * k1, hm, hvm, wm)
                k3 = deriv(y + (0.5 * h) * k2, hm, hvm, wm)
                k4 = deriv(y + h * k3, hb, hvb, wb)
                y = y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
                y[6:10] /= np.sqrt(y[6:10] @ y[6:10])
            stages = ()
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
        self._last = StepRecord(self.time_s, LoadState(y[0:3], y[3:6], y[6:10], y[10:13]), new_states, T, taut, T)
        return self._last

    def _hook_stages(self, p0, v0, p1, v1):
        """Per substep, the hooks (n, 6) at its start, middle and end on the step's Hermite cubic."""
        def at(w):
            (a, b, c, d), (e, f, g, k) = w
            return np.concatenate([a * p0 + b * v0 + c * p1 + d * v1, e * p0 + f * v0 + g * p1 + k * v1], axis=-1)

        return [(at(wa), at(wm), at(wb)) for wa, wm, wb in self._hermite_weights()]

    def _advance_lines(self, new_states: list[CarrierState]) -> StepRecord:
        p0, v0 = self._hooks
        p1 = np.array([s.hook_pos_ned_m for s in new_states], float)
        v1 = np.array([s.hook_vel_ned_mps for s in new_states], float)
        t1 = self.time_s + self.dt_s
        if self.air_field is not None:
            wh1, wl1 = None, self._load_wind(t1)
            air1 = 2.0 * self._segment_air(self._mids, t1)
        else:
            wh1, wl1 = self._hook_winds(new_states), self._load_wind(t1)
            air1 = 2.0 * self.chain.air_mid(wl1, wh1)
        air0 = self._air2
        wl0 = self._w_load
        if self._compiled is not None:
            if self._herm_array is None:
                self._herm_array = np.array([[wp + wv for wp, wv in row] for row in self._hermite_weights()], float)
            self.y = self._compiled.advance(self.y, self._herm_array, p0, v0, p1, v1, air0, air1, wl0, wl1, self.dt_s,
                                            self.load, self.J_inv)
        else:
            self.y = self._numpy_step(p0, v0, p1, v1, air0, air1, wl0, wl1)
        self.time_s += self.dt_s
        self._hooks = (p1, v1)
        self._w_hook, self._w_load, self._air2 = wh1, wl1, air1
        pv = self._points(self.y, np.concatenate([p1, v1], axis=-1), np.empty_like(self._pv))
        if self.air_field is not None:
            self._load_pos = self.y[0:3].copy()
            self._mids = 0.5 * (pv[:, 1:, :3] + pv[:, :-1, :3])
        if self._compiled is not None:
            F, H, T, taut = self._compiled.forces(pv, air1)
            self._record(ChainForces(F, None, H, T, taut), new_states)
        else:
            F, acc, H, T, taut = self._kernel(pv, air1)
            self._record(ChainForces(F, acc, H, T[..., 0], taut[..., 0]), new_states)
        return self._last

    def _numpy_step(self, p0, v0, p1, v1, air0, air1, wl0, wl1) -> np.ndarray:
        """The load and nodes after one step, by the numpy arithmetic (the compiled path's reference)."""
        steady = np.array_equal(air0, air1) and np.array_equal(wl0, wl1)
        m = self.substeps
        h = self.dt_s / m
        y = self.y
        deriv = self._deriv_lines
        airs = (air0, air0, air0)
        winds = (wl0, wl0, wl0)
        for k, (ha, hm, hb) in enumerate(self._hook_stages(p0, v0, p1, v1)):
            if not steady:
                fr = [(k + x) / m for x in (0.0, 0.5, 1.0)]
                airs = [air0 + s * (air1 - air0) for s in fr]
                winds = [wl0 + s * (wl1 - wl0) for s in fr]
            k1 = deriv(y, ha, airs[0], winds[0])
            k2 = deriv(y + (0.5 * h) * k1, hm, airs[1], winds[1])
            k3 = deriv(y + (0.5 * h) * k2, hm, airs[1], winds[1])
            k4 = deriv(y + h * k3, hb, airs[2], winds[2])
            y = y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
            y[6:10] /= np.sqrt(y[6:10] @ y[6:10])
        return y

    @property
    def last(self) -> StepRecord:
        return self._last
