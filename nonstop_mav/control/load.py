"""Closed-loop load holding: the team corrects its planned hooks from the load's measured pose.

The plan's own geometry says how the load answers a carrier that flies off its point along its
cable: xi = X(s) e, with X = K^-1 dW/de (planner.stiffness; 6 x n, metres and radians of load
pose per metre along each cable, NED) at the orbit's phase s. The controller turns that around:
from the measured pose error xi it moves each hook along its cable by

    z(t) = z_R(s(t)) + z_D(t)      z_R per phase, learnt (the orbit's own error, steady offsets
                                   in its mean), z_D = -d X^+(s) xi' (optional damping, off by default)

X^+ the weighted least-squares inverse (a rotation weighed by the load's radius against a
shift). A plain integrator of constant moves does not belong here: the cable directions turn
with the orbit, so a constant move's mean effect is not what X^+ at each phase inverts (it
made n5's 5.0 deg RMS 6.5 deg); the table, phase by phase, is the consistent form. What does not
repeat is left to the carriers' own guidance (docs/guidance.md): docs/air.md shows why feedback
through the lines cannot do much with it (the load's fast modes, the measurement's latency).

The repetitive table z_R(s) is the integral of the error seen at that phase, one period after
the next (the error of a periodic orbit repeats), smoothed to its first few harmonics
(the filter that keeps it stable where the quasi-static X stops describing the load: near the
load's own modes), and applied `lag_s` early (what the carriers and the load take to answer).
Each hook's move is held inside the plan's tracking budget along the cable (what the
constraints were certified with), so the corrected setpoints stay inside every margin.

Without load measurements for `stale_s` the corrections fade to zero over `fade_s` (the plan
flown open loop), without a jump, and come back when the measurements do. While the load is
further off its pose than the linear model describes (learn_within_deg, learn_within_m: a gust's
excursion), the table is held: learning from it wound the table to its limits and turned a
recoverable 40 deg excursion into a lost load (n5, light turbulence, seed 1). control.stability
gives the loop's linear model and margins.

On a route (a RoutePlan) the same loop runs on the route's shared phase: the geometry (X^+, the
cables' directions, the tension windows) is the route's at each phase, the held pose is the
load's moving goal, and a measurement teaches the table its share of the phase it covered. The
table carries over from leg to leg (one phase, one table): what a new orbit's carriers miss
differs, and the loop learns it again at its own rate over the transition and the cruise.

A new goal pose (set_goal: a shift and a tilt of the held load) is reached by feedforward, ramped
smoothly over ramp_s: the shift by translating every hook with it (exact: the same cables, the
same forces, in uniform air), the tilt by the moves X^+ gives for it (inside the same limit); the
loop then measures the pose against the ramped goal and learns what the feedforward missed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..paper.periodic import TWO_PI
from ..physics.rotations import R_to_rotvec
from ..planner.kinematics import Orbit
from ..planner.route import RoutePlan
from ..planner.stiffness import error_wrench, load_stiffness


ROUTE_LEARNING_GAIN = 0.8
"""The learning gain a route is flown with: every leg's orbit leaves its own error, which the loop
learns again over the transition and cruise, so it learns faster there than on a hold (0.5). n5-route
in the laboratory: 2.19 deg RMS at 0.5, 1.81 at 0.8; the hold's loop keeps converging to a gain
2.62 times its 0.5 (measured, control.stability), so 0.8 leaves a margin of 1.64."""


@dataclass(frozen=True)
class LoadControlConfig:
    """Gains and limits. damping_s: d, metres of move per m/s of the load's velocity (0: off;
    0.1 s changed n5 in the light breeze from 2.96 to 3.11 deg RMS, 4 seeds: docs/air.md);
    learning_gain: the share of a period's error the repetitive table takes back per period;
    harmonics: of the repetitive table; lag_s: how far ahead the table is applied; bins: phase
    bins of the table; rotation_weight_m_per_rad: how much a radian of tilt counts against a
    metre of shift; limit_m: the largest move along a cable (None: the plan's tracking budget);
    stale_s, fade_s: measurements older than stale_s fade the corrections out over fade_s;
    learn_within_deg, learn_within_m: the table learns only from measurements within this
    attitude and position error (beyond them the load is outside what the plan's linear model
    describes, a gust's excursion that would wind the table up: it is held as it is)."""

    damping_s: float = 0.0
    learning_gain: float = 0.5
    harmonics: int = 2
    lag_s: float = 0.5
    bins: int = 64
    rotation_weight_m_per_rad: float = 1.0
    limit_m: float | None = None
    stale_s: float = 2.0  # above the streamer's lead (0.5 s), the latency and a few lost outputs
    fade_s: float = 5.0
    learn_within_deg: float = 20.0
    learn_within_m: float = 1.0

    def __post_init__(self):
        ok = (all(np.isfinite(v) and v >= 0.0 for v in (self.damping_s, self.lag_s, self.stale_s, self.learn_within_deg,
                                                          self.learn_within_m, self.rotation_weight_m_per_rad))
              and 0.0 < self.learning_gain < 2.0 and self.fade_s > 0.0 and self.harmonics >= 0
              and self.bins >= 2 * self.harmonics + 2 and (self.limit_m is None or self.limit_m > 0.0))
        if not ok:
            raise ValueError(f"LoadControlConfig: gains and times finite and not negative, 0 < learning_gain < 2 "
                             f"(the loop diverges at 2 on its own model), fade_s > 0, bins > 2 harmonics + 1, limit_m > 0: {self}")


class LoadController:
    """The team's load controller for one orbit or a route: observe(t, pos, R) with each load
    measurement, correction(t) -> every hook's move (n, 3) NED m; targets(t) is the plan's with
    the moves added (a TargetSource)."""

    def __init__(self, orbit: Orbit | RoutePlan, cfg: LoadControlConfig = LoadControlConfig(), limit_m: float | None = None,
                 phases: int = 256, tension_range_n: tuple[float, float] | None = None):
        """orbit: the held orbit, or the route flown; limit_m: the largest move along a cable (m;
        cfg.limit_m first); tension_range_n: the carriers' (min, max) hook tension (N), checked
        against each move at its phase: a move along the cable changes the tension by the line's
        stiffness times it. phases: the geometry's grid per period."""
        self.route = orbit if isinstance(orbit, RoutePlan) else None
        self.orbit = orbit.hold if self.route is not None else orbit  # the route's first hold: lines, attachments, attitude
        self.cfg = cfg
        self.limit_m = cfg.limit_m if cfg.limit_m is not None else limit_m
        self._tension_range = tension_range_n
        self._phases = phases
        self.tension_clipped = 0  # moves the tension window cut short
        if self.route is None:  # one period's geometry, once
            self._inv, self._dir, self._lo, self._hi = self._geometry_at(self.orbit.at_phase(TWO_PI * np.arange(phases) / phases))
        else:  # the route's, grid point by grid point of its unwrapped phase as the flight reaches them
            self._route_geometry: dict[int, tuple[np.ndarray, ...]] = {}
        n = self.orbit.n
        self.z_rep = np.zeros((cfg.bins, n))
        self._rate: np.ndarray | None = None  # the newest measurement's pose rate (6, NED: m/s, rad/s), for the damping
        self._last_meas_t: float | None = None
        self._last_meas_s: float | None = None  # its phase (an orbit's wrapped, a route's unwrapped)
        self.events: list[tuple[float, str]] = []
        self._fading = False
        self.measurements = 0
        self.move_max_m = 0.0
        self._paused = False
        self.refused = 0  # measurements refused (not finite)
        self.paused_s = 0.0  # time the learning was held (the load too far off its pose), s
        self._goal: tuple[float, float, np.ndarray, np.ndarray] | None = None  # t0 s, ramp s, shift m, rotvec rad

    def follow(self, route: RoutePlan) -> None:
        """Fly on with a new route (the wind watch's replan: the route flown so far, the same
        plan bit for bit until its transition, which starts after every setpoint already sent).
        The table is kept, the geometry from now on the route's."""
        self.route = route
        self._route_geometry = {}
        if self._last_meas_t is not None:  # the last measurement's phase on the route's unwrapped phase
            self._last_meas_s = float(route.phase_of_time(np.array([self._last_meas_t]))[0])
        self.events.append((float(route.segments[-2].t0_s) if len(route.segments) > 1 else 0.0,
                            "a new plan flown from here: the loop follows its geometry"))

    # -- the goal pose
    def set_goal(self, time_s: float, shift_ned_m=(0.0, 0.0, 0.0), rotvec_ned_rad=(0.0, 0.0, 0.0), ramp_s: float = 10.0) -> None:
        """Hold the load shifted by shift_ned_m (m) and turned by rotvec_ned_rad (rad, NED) from
        the plan's pose, reached over ramp_s from time_s along a smooth (cosine) ramp.
        ValueError for a goal that is not finite or a ramp that is not positive."""
        if not (np.all(np.isfinite(shift_ned_m)) and np.all(np.isfinite(rotvec_ned_rad)) and np.isfinite(time_s)
                and np.isfinite(ramp_s) and ramp_s > 0.0):
            raise ValueError(f"set_goal: a finite goal and a positive ramp, got shift {shift_ned_m}, tilt {rotvec_ned_rad}, "
                             f"time {time_s}, ramp {ramp_s}")
        self._goal = (float(time_s), max(float(ramp_s), 1e-9), np.asarray(shift_ned_m, float), np.asarray(rotvec_ned_rad, float))
        self.events.append((float(time_s), f"new goal: shift {np.round(self._goal[2], 3).tolist()} m, "
                                           f"tilt {np.degrees(np.linalg.norm(self._goal[3])):.1f} deg over {ramp_s:g} s"))

    def _ramp(self, t_s: np.ndarray) -> np.ndarray:
        """How far along its ramp the goal is at t_s (0..1), (T,)."""
        if self._goal is None:
            return np.zeros(len(t_s))
        x = np.clip((t_s - self._goal[0]) / self._goal[1], 0.0, 1.0)
        return 0.5 * (1.0 - np.cos(np.pi * x))

    def goal_pose(self, time_s: float) -> np.ndarray:
        """The goal's offset from the plan's pose at time_s: (shift m, rotation vector rad), NED."""
        if self._goal is None:
            return np.zeros(6)
        return float(self._ramp(np.array([time_s]))[0]) * np.concatenate([self._goal[2], self._goal[3]])

    # -- geometry at a phase
    def _geometry_at(self, kin) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(X^+ (S, n, 6), cable directions (S, n, 3) NED attachment to hook, each move's window
        lo, hi (S, n) m) of the team kinematics at S phases."""
        o = self.orbit
        k = o.cables.stiffness_n_per_m
        K = load_stiffness(kin, o.b_frd_m, o.R_ned_from_frd, k)
        X = np.linalg.solve(K, error_wrench(kin, o.b_frd_m, o.R_ned_from_frd, k))  # (S, 6, n)
        W = np.diag([1.0, 1.0, 1.0] + [self.cfg.rotation_weight_m_per_rad] * 3)
        inv = np.linalg.pinv(W @ X) @ W  # (S, n, 6): e = inv xi, least squares
        dirs = kin.q_frd @ o.R_ned_from_frd.T  # (S, n, 3): unit cable directions, attachment to hook
        lim = np.inf if self.limit_m is None else self.limit_m
        shape = kin.hook_tension_n.shape
        lo, hi = np.full(shape, -lim), np.full(shape, lim)
        if self._tension_range is not None:
            T = kin.hook_tension_n
            lo = np.maximum(lo, (self._tension_range[0] - T) / k)
            hi = np.minimum(hi, (self._tension_range[1] - T) / k)
        return inv, dirs, lo, hi

    def _index(self, s: np.ndarray) -> np.ndarray:
        return np.round(np.asarray(s) / TWO_PI * self._phases).astype(int) % self._phases

    def _geometry(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(X^+, directions, lo, hi) at phases s (T,) (an orbit's wrapped or a route's unwrapped),
        each at its nearest grid point."""
        if self.route is None:
            i = self._index(s)
            return self._inv[i], self._dir[i], self._lo[i], self._hi[i]
        keys = np.round(np.asarray(s, float) / TWO_PI * self._phases).astype(int)
        new = sorted(set(keys.tolist()) - self._route_geometry.keys())
        if new:
            if len(self._route_geometry) > 4 * self._phases:  # the flight has moved on: keep the cache small
                self._route_geometry.clear()
                new = sorted(set(keys.tolist()))
            kin = self.route.at_phase(np.array(new, float) * TWO_PI / self._phases)
            parts = self._geometry_at(kin)
            for r, key in enumerate(new):
                self._route_geometry[key] = tuple(p[r] for p in parts)
        rows = [self._route_geometry[key] for key in keys.tolist()]
        return tuple(np.stack([r[c] for r in rows]) for c in range(4))

    def _phase(self, t_s: np.ndarray) -> np.ndarray:
        """The phase at times t_s: an orbit's in [0, 2 pi), a route's unwrapped."""
        t_s = np.asarray(t_s, float)
        if self.route is not None:
            return self.route.phase_of_time(t_s)
        return self.orbit.time_law.phase_of_time(t_s) % TWO_PI

    def pose_error(self, pos_ned_m: np.ndarray, R_ned_from_frd: np.ndarray, time_s: float | None = None,
                   phase: np.ndarray | None = None) -> np.ndarray:
        """xi = (shift m, rotation vector rad), NED, of a measured pose from the held one (on a
        route: from the load's goal at time_s, whose route phase the caller may already have)."""
        o = self.orbit
        if self.route is None:
            held = o.load_pos_ned_m
        else:
            held = self.route.at_route_phase(self._phase(np.array([float(time_s)])) if phase is None else phase)[1][0]
        return np.concatenate([np.asarray(pos_ned_m, float) - held, R_to_rotvec(np.asarray(R_ned_from_frd) @ o.R_ned_from_frd.T)])

    def observe(self, time_s: float, pos_ned_m: np.ndarray, R_ned_from_frd: np.ndarray,
                vel_ned_mps: np.ndarray | None = None, omega_ned_rps: np.ndarray | None = None) -> None:
        """One load measurement, valid at time_s (s, the flight's clock); with the load's velocity
        and angular rate (NED) the damping term acts on them."""
        cfg = self.cfg
        parts = [np.asarray(time_s, float), np.asarray(pos_ned_m, float), np.asarray(R_ned_from_frd, float)]
        parts += [np.asarray(v, float) for v in (vel_ned_mps, omega_ned_rps) if v is not None]
        if not all(np.all(np.isfinite(p)) for p in parts):  # one bad reading must not poison the table
            self.refused += 1
            if self.refused == 1:
                self.events.append((float(time_s) if np.isfinite(time_s) else float("nan"), "a load measurement that is not finite: refused"))
            return
        s = self._phase(np.array([time_s]))
        xi = self.pose_error(pos_ned_m, R_ned_from_frd, time_s, s) - self.goal_pose(time_s)
        gap = 0.0 if self._last_meas_t is None else max(time_s - self._last_meas_t, 0.0)
        dt = min(gap, cfg.stale_s)
        if self._fading:
            if time_s > self.events[-1][0]:
                self.events.append((time_s, "load measurements back: closing the loop again"))
            else:  # a move asked for ahead of time saw the gap before this measurement filled it
                self.events.pop()
            self._fading = False
        last_s = self._last_meas_s
        self._last_meas_t, self._last_meas_s = time_s, float(s[0])
        self.measurements += 1
        inv = self._geometry(s)[0][0]
        e = inv @ xi  # (n,) the along-cable errors that explain xi
        if cfg.damping_s > 0.0 and vel_ned_mps is not None and omega_ned_rps is not None:
            self._rate = np.concatenate([np.asarray(vel_ned_mps, float) - self._goal_velocity(time_s), omega_ned_rps])
        # the repetitive table: at the phase whose move this error answers, the share of the
        # error a period's worth of samples takes back, smoothed to its first harmonics
        P = self.orbit.period_s
        s_cause = float(self._phase(np.array([time_s - cfg.lag_s]))[0]) % TWO_PI
        b = int(s_cause / TWO_PI * cfg.bins) % cfg.bins
        if self.route is None:
            share = dt * cfg.bins / P  # of a bin, the time this measurement stands for
        else:  # a route's period changes from leg to leg: the phase it covered (the gap clipped as dt)
            ds = 0.0 if last_s is None else float(s[0]) - last_s
            share = ds * (dt / gap if gap > 0.0 else 0.0) * cfg.bins / TWO_PI
        if np.degrees(np.linalg.norm(xi[3:])) > cfg.learn_within_deg or np.linalg.norm(xi[:3]) > cfg.learn_within_m:
            if not self._paused:
                self._paused = True
                self.events.append((time_s, f"the load {np.degrees(np.linalg.norm(xi[3:])):.0f} deg, {np.linalg.norm(xi[:3]):.2f} m "
                                            "off its pose: learning held"))
            self.paused_s += dt
            return
        if self._paused:
            self._paused = False
            self.events.append((time_s, "the load back near its pose: learning again"))
        self.z_rep[b] -= cfg.learning_gain * share * e
        spec = np.fft.rfft(self.z_rep, axis=0)
        spec[cfg.harmonics + 1:] = 0.0
        self.z_rep = np.fft.irfft(spec, n=cfg.bins, axis=0)

    def _goal_velocity(self, time_s: float) -> np.ndarray:
        """The goal's velocity (NED m/s) at time_s: what the load should move at (a route's held
        pose moves with its legs; a ramped goal shift with its ramp)."""
        if self.route is None:
            return np.zeros(3)
        h = 0.05
        a, b = (self.route.at_route_phase(self._phase(np.array([t])))[1][0] for t in (time_s - h, time_s + h))
        return (b - a) / (2 * h)

    def _damping(self, s: np.ndarray) -> np.ndarray:
        """The damping's moves along the cables (T, n) at phases s: -d X^+(s) xi' of the newest
        measured rate (zero without one)."""
        if self._rate is None:
            return np.zeros((len(s), self.orbit.n))
        return -self.cfg.damping_s * np.einsum("tnk,k->tn", self._geometry(s)[0], self._rate)

    def _clip(self, z: np.ndarray, s: np.ndarray, tally: int) -> np.ndarray:
        """Each move inside its window at its phase: the limit, and the tension range if given;
        the first `tally` rows are counted (the setpoints' own times, not a rate's side samples)."""
        _, _, lo, hi = self._geometry(s)
        lim = np.inf if self.limit_m is None else self.limit_m
        zt, lt, ht = z[:tally], lo[:tally], hi[:tally]
        self.tension_clipped += int(np.sum((zt > ht) & (ht < lim)) + np.sum((zt < lt) & (lt > -lim)))
        z = np.clip(z, lo, hi)
        if tally:
            self.move_max_m = max(self.move_max_m, float(np.abs(z[:tally]).max()))
        return z

    def _fade(self, time_s: float) -> float:
        """1 while measurements are fresh, falling linearly to 0 over fade_s once they are stale."""
        if self._last_meas_t is None:
            return 0.0
        late = time_s - self._last_meas_t - self.cfg.stale_s
        if late <= 0.0:
            return 1.0
        if not self._fading:
            self._fading = True
            self.events.append((self._last_meas_t + self.cfg.stale_s, "no load measurements: fading back to the open-loop plan"))
        return max(0.0, 1.0 - late / self.cfg.fade_s)

    def move_along_m(self, t_s: np.ndarray, s: np.ndarray | None = None, tally: int | None = None) -> np.ndarray:
        """Each hook's move along its cable at times t_s (T, n), m, the limit held (s: their
        phases, if the caller has them; tally: how many leading times count in the summary,
        default all)."""
        t_s = np.atleast_1d(np.asarray(t_s, float))
        if s is None:
            s = self._phase(t_s)
        # the table is periodic and smooth: interpolate it linearly between bins
        x = s / TWO_PI * self.cfg.bins
        i0 = np.floor(x).astype(int) % self.cfg.bins
        f = (x - np.floor(x))[:, None]
        rep = (1 - f) * self.z_rep[i0] + f * self.z_rep[(i0 + 1) % self.cfg.bins]
        fade = np.array([self._fade(float(t)) for t in t_s])[:, None]
        z = fade * (rep + self._damping(s))
        if self._goal is not None:  # the tilt's feedforward: what X^+ moves for it
            z = z + self._ramp(t_s)[:, None] * (self._geometry(s)[0][..., 3:] @ self._goal[3])
        return self._clip(z, s, len(t_s) if tally is None else tally)

    def summary(self) -> dict:
        """What the controller did: measurements taken, the largest move along a cable (m), its
        limit (m), how long its learning was held (s) and its events (time s, what)."""
        return {"measurements": self.measurements, "move_max_m": self.move_max_m, "limit_m": self.limit_m,
                "learning_held_s": self.paused_s, "tension_clipped": self.tension_clipped, "refused": self.refused,
                "events": [{"time_s": t, "event": e} for t, e in self.events]}

    def correction(self, t_s: np.ndarray, tally: int | None = None) -> np.ndarray:
        """Every hook's move (T, n, 3), NED m: along its cable, and the goal's shift."""
        t_s = np.atleast_1d(np.asarray(t_s, float))
        s = self._phase(t_s)
        c = self.move_along_m(t_s, s, tally)[..., None] * self._geometry(s)[1]
        if self._goal is not None:  # the shift's feedforward: every hook translated with it
            c = c + self._ramp(t_s)[:, None, None] * self._goal[2]
        return c

    def move_and_rate(self, t_s: np.ndarray, h_s: float = 0.05) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every hook's move (T, n, 3), NED m, its rate (m/s) and its acceleration (m/s^2), central
        differences over 2 h_s, in one evaluation: what a setpoint adds to the plan's position,
        velocity and acceleration (the moves' acceleration fed forward like the orbit's)."""
        t_s = np.atleast_1d(np.asarray(t_s, float))
        T = len(t_s)
        c = self.correction(np.concatenate([t_s, t_s - h_s, t_s + h_s]), tally=T)
        mid, lo, hi = c[:T], c[T:2 * T], c[2 * T:]
        return mid, (hi - lo) / (2 * h_s), (hi - 2.0 * mid + lo) / (h_s * h_s)

    def targets(self, t_s: np.ndarray):
        """The plan's hook targets with the moves: (pos, vel, acc), each (T, n, 3), the moves'
        rate and acceleration added (a TargetSource)."""
        pos, vel, acc = (self.orbit if self.route is None else self.route).targets(t_s)
        d, rate, dd = self.move_and_rate(t_s)
        return pos + d, vel + rate, acc + dd
