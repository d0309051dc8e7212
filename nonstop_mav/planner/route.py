"""Routes: the load held, carried along straight legs and held again, by one team flying on.

Transport. A load carried at a constant ground velocity v is, for the team, a load held still in
a frame that moves with it: its cables must cancel gravity and the drag of the air it moves
through, and every carrier's air-relative motion is its orbit in that frame against the wind
w - v. So a carrying leg is planned by the same designer as a hold (leg_mission: the mission
with the wind w - v and the hold's rest lengths, which the lines keep all flight), and flown as
that orbit plus the frame's motion.

A route is its legs' plans joined into segments (build_route, RoutePlan); the segments and the
check of each transition are planner/transition.py's, the legs' plans at their speeds
planner/route_planning.py's.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..mission import Mission, RouteLeg
from ..paper.geometry import Grasp
from .constraints import CONSTRAINTS, budgeted_channels, scales
from .designer import _setup
from .kinematics import Orbit, TeamKinematics
from .plan import Plan
from .transition import (SIGMA_PEAK_SLOPE, Segment, TransitionReport, _Blend, _load_model, _transition_time_pos, _with_nodes,
                         check_transition, segment_kinematics)

MAX_ROUTE_S = 86400.0  # a flight's longest (fly --duration, flight.duration_s)


def leg_mission(m: Mission, load_vel_ned_mps: np.ndarray, rest_length_m: np.ndarray | None) -> Mission:
    """The mission the designer plans a leg with: the load still in the frame moving at
    load_vel_ned_mps, so the air blows at the wind less that velocity; rest_length_m: the lines
    the route flies (None: the mission's own length choice)."""
    cables = m.cables if rest_length_m is None else dataclasses.replace(m.cables, length_m=np.array(rest_length_m, float), length_range_m=None)
    return dataclasses.replace(m, wind_ned_mps=np.asarray(m.wind_ned_mps, float) - np.asarray(load_vel_ned_mps, float), cables=cables)


def route_margins(route: "RoutePlan", t_s: np.ndarray) -> dict[str, np.ndarray]:
    """Each constraint's worst normalised margin over the team at times t_s (name -> (T,)),
    inside the tracking budget: the route's margins over time (plots)."""
    m = route.mission
    lm = _load_model(route.hold, m)
    chans = budgeted_channels(route.at_time(np.asarray(t_s, float)), m.aircraft, lm)
    sc = scales(m.aircraft, lm)
    return {k: v.min(axis=-1) / sc[k] for k, v in chans.items()}


@dataclass(frozen=True, eq=False)
class RoutePlan:
    """A mission's route: the plans of its legs (legs[0] the hold), the segments of phase the
    team flies them in, each transition's check. A TargetSource (targets(t)) for streamer and
    simulator; load_goal_ned_m(t) is where the load should be. After the last segment's start the
    final hold goes on for ever."""

    mission: Mission
    legs: tuple[Plan, ...]
    leg_speed_mps: tuple[float, ...]
    segments: tuple[Segment, ...]
    transitions: tuple[TransitionReport, ...]
    grasp: Grasp
    max_speeds: tuple = ()  # for legs of speed "max": {leg, speed_mps, limited_by, ramp_limit_mps}

    # Flown like an orbit: what the simulator, metrics and plots read of one is the hold's (the
    # lines, attachments, attitude, start; the period the judging windows are measured in).
    @property
    def hold(self) -> Orbit:
        return self.legs[0].orbit

    @property
    def n(self) -> int:
        return self.hold.n

    @property
    def period_s(self) -> float:
        return self.hold.period_s

    @property
    def R_ned_from_frd(self) -> np.ndarray:
        return self.hold.R_ned_from_frd

    @property
    def load_pos_ned_m(self) -> np.ndarray:
        """Where the route starts."""
        return self.hold.load_pos_ned_m

    @property
    def b_frd_m(self) -> np.ndarray:
        return self.hold.b_frd_m

    @property
    def cables(self):
        return self.hold.cables

    @property
    def line(self):
        return self.hold.line

    @property
    def wind_ned_mps(self) -> np.ndarray:
        return self.hold.wind_ned_mps

    @property
    def duration_s(self) -> float:
        """When the last hold begins plus its own planned length (the route's planned end)."""
        return float(self.segments[-1].t1_s)

    @property
    def feasible(self) -> bool:
        return all(p.feasible for p in self.legs) and all(r.feasible for r in self.transitions)

    def _which(self, values: np.ndarray, key: str) -> np.ndarray:
        starts = np.array([getattr(sg, key) for sg in self.segments])
        return np.clip(np.searchsorted(starts, values, side="right") - 1, 0, len(self.segments) - 1)

    def phase_of_time(self, t_s: np.ndarray) -> np.ndarray:
        t = np.asarray(t_s, float)
        out = np.empty(t.shape)
        idx = self._which(t, "t0_s")
        for i in np.unique(idx):
            sg, sel = self.segments[i], idx == i
            tt = t[sel]
            if sg.kind != "transition":
                tl = sg.a.time_law
                out[sel] = tl.phase_of_time(tt - sg.t0_s + tl.time_of_phase(np.array(sg.s0)))
                continue
            s = np.interp(tt, sg.nodes_t_s, sg.nodes_s)
            for _ in range(30):
                tc, _ = _transition_time_pos(sg, s)
                step = (tc - tt) / _Blend(sg, s).tau
                s = np.clip(s - step, sg.s0, sg.s1)
                if np.all(np.abs(step) < 1e-13):
                    break
            out[sel] = s
        return out

    def at_route_phase(self, s: np.ndarray) -> tuple[TeamKinematics, np.ndarray, np.ndarray, np.ndarray]:
        """(kinematics over ground, load position, load velocity, the lines' pull on the
        carriers) at unwrapped phases s (T,)."""
        s = np.asarray(s, float)
        idx = self._which(s, "s0")
        parts = {}
        for i in np.unique(idx):
            sel = np.nonzero(idx == i)[0]
            parts[i] = (sel, segment_kinematics(self.segments[i], s[sel], self.grasp, self.mission))
        fields_ = [f.name for f in dataclasses.fields(TeamKinematics)]
        first = next(iter(parts.values()))[1][0]
        out = {f: np.empty(s.shape + getattr(first, f).shape[1:]) for f in fields_}
        x, v, pull = np.empty(s.shape + (3,)), np.empty(s.shape + (3,)), np.empty(s.shape + (self.n, 3))
        for sel, (kin, xx, vv, pp) in parts.values():
            for f in fields_:
                out[f][sel] = getattr(kin, f)
            x[sel], v[sel], pull[sel] = xx, vv, pp
        return TeamKinematics(**out), x, v, pull

    def at_phase(self, s: np.ndarray) -> TeamKinematics:
        return self.at_route_phase(s)[0]

    def at_time(self, t_s: np.ndarray) -> TeamKinematics:
        return self.at_phase(self.phase_of_time(t_s))

    def pull_ned_n(self, t_s: float) -> np.ndarray:
        """The lines' planned pull on every carrier at time t_s, (n, 3) NED, N (PlannedPull)."""
        return self.at_route_phase(self.phase_of_time(np.array([float(t_s)])))[3][0]

    def targets(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Hook targets over ground at times t_s (T,): (pos_ned_m, vel_ned_mps, acc_ned_mps2), (T, n, 3)."""
        k = self.at_time(np.asarray(t_s, float))
        return k.pos_ned_m, k.vel_ned_mps, k.acc_ned_mps2

    def violations(self) -> list[str]:
        """One line per limit a leg's orbit or a transition breaks."""
        out = []
        for j, p in enumerate(self.legs[1:], start=1):
            out += [f"carrying leg {j} ({self.leg_speed_mps[j - 1]:.2f} m/s): {v}" for v in p.report.violations()]
        for r in self.transitions:
            out += r.violations()
        return out

    def summary(self) -> dict:
        """The route as JSON-ready figures: each segment of the flight and its binding margin."""
        segs, tr = [], iter(self.transitions)
        speeds = iter(self.leg_speed_mps)
        plans = iter(self.legs[1:])
        for sg in self.segments:
            row = {"kind": sg.kind, "start_s": sg.t0_s, "end_s": sg.t1_s, "from_ned_m": sg.x0_ned_m.tolist(),
                   "load_velocity_ned_mps": (sg.v_a if sg.kind != "transition" else sg.v_b).tolist()}
            if sg.kind == "transition":
                r = next(tr)
                name = min(CONSTRAINTS, key=lambda k: r.normalized[k])
                row.update(feasible=r.feasible, span_periods=r.span_periods, distance_m=r.distance_m,
                           load_accel_max_mps2=r.accel_max_mps2, margins=r.margin, lower_bounds=r.lower_bound,
                           binding={"constraint": name, "margin": r.margin[name], "at_s": r.at_s[name]})
            elif sg.kind == "cruise":
                p = next(plans)
                row.update(speed_mps=next(speeds), feasible=bool(p.feasible), period_s=p.orbit.period_s,
                           airspeed_mps={"min": float(p.report.extremes["airspeed_min_mps"].min()),
                                         "max": float(p.report.extremes["airspeed_max_mps"].max())},
                           binding={"constraint": p.report.worst[0], "carrier": p.report.worst[1], "margin": p.report.worst[2]})
            segs.append(row)
        return {"feasible": bool(self.feasible), "duration_s": self.duration_s, "accel_max_mps2": self.mission.route.accel_max_mps2,
                "max_speeds": list(self.max_speeds), "segments": segs, "violations": self.violations()}

    def load_goal_ned_m(self, t_s: np.ndarray) -> np.ndarray:
        """Where the load should be at times t_s (T, 3), NED m."""
        return self.at_route_phase(self.phase_of_time(t_s))[1]


def leg_velocity(leg: RouteLeg, speed_mps: float) -> np.ndarray:
    """A move leg's load velocity over ground at speed_mps (NED, m/s): one expression for the
    planner and the plan file, so a plan read back is the plan made, bit for bit."""
    d = np.asarray(leg.by_ned_m, float)
    return speed_mps * d / np.linalg.norm(d)


EXTEND_STEP_PERIODS = 0.5
EXTEND_MAX_PERIODS = 4.0
"""A transition the check refuses at its shortest span is tried longer, half a period at a time up
to this many periods more: its margins depend on the phases it starts and ends at (n5's first
ramp measured 0.020 of braking at 3.25 periods, 0.104 at 4), not only on how fast it blends."""


def _transition(a: Orbit, va, b: Orbit, vb, s0: float, t0: float, x0: np.ndarray, m: Mission, extra_periods: float = 0.0) -> Segment:
    """The transition from (a, va) to (b, vb) from phase s0: as short as the route's acceleration
    limit and minimum number of periods allow, plus extra_periods."""
    rc = m.route
    grid = np.linspace(0.0, 2 * np.pi, 256, endpoint=False)
    rate_max = float(max((1.0 / a.time_law.tau(grid)).max(), (1.0 / b.time_law.tau(grid)).max()))
    dv = float(np.linalg.norm(np.asarray(vb) - np.asarray(va)))
    span = max(2 * np.pi * rc.transition_periods_min, SIGMA_PEAK_SLOPE * dv * rate_max / rc.accel_max_mps2) + 2 * np.pi * extra_periods
    seg = Segment("transition", s0, s0 + span, t0, t0, np.asarray(x0, float), a, np.asarray(va, float), b, np.asarray(vb, float))
    return _with_nodes(seg)


def _extensions() -> np.ndarray:
    return np.arange(0.0, EXTEND_MAX_PERIODS + 1e-9, EXTEND_STEP_PERIODS)


def _first_certified(tries):
    """tries: (parts, TransitionReport) for ever longer spans. The first certified; if none is,
    the shortest (refused with its violations)."""
    first = None
    for parts, rep in tries:
        first = first or (parts, rep)
        if rep.feasible:
            return parts, rep
    return first


def _orbit_segment(kind: str, orbit: Orbit, v, s0: float, t0: float, x0, duration_s: float) -> Segment:
    tl = orbit.time_law
    t_rel0 = float(tl.time_of_phase(np.array(s0)))
    s1 = float(tl.phase_of_time(np.array(t_rel0 + duration_s)))
    return Segment(kind, s0, s1, t0, t0 + duration_s, np.asarray(x0, float), orbit, np.asarray(v, float))


def build_route(m: Mission, legs: list[Plan], speeds: list[float]) -> RoutePlan:
    """The route of mission m from its legs' plans (legs[0] the hold, then one per move leg in
    route order, planned in its frame) and each move leg's speed (m/s)."""
    grasp, _ = _setup(m)
    hold = legs[0].orbit
    plans = iter(legs[1:])
    segs: list[Segment] = []
    reports: list[TransitionReport] = []
    s, t, x = 0.0, 0.0, np.asarray(m.load.position_ned_m, float)
    zero = np.zeros(3)
    moves = iter(speeds)
    for i, leg in enumerate(m.route.legs):
        if leg.kind == "hold":
            dur = leg.duration_s if leg.duration_s is not None else leg.periods * hold.period_s
            seg = _orbit_segment("hold", hold, zero, s, t, x, dur)
            segs.append(seg)
            s, t = seg.s1, seg.t1_s
            continue
        speed = next(moves)
        v = leg_velocity(leg, speed)
        cruise = next(plans).orbit
        goal = x + np.asarray(leg.by_ned_m, float)
        d_total = float(np.linalg.norm(leg.by_ned_m))
        j = len(reports)
        d_down_min = float(np.linalg.norm(_transition(cruise, v, hold, zero, 0.0, 0.0, zero, m).nodes_x_ned_m[-1]))

        def ups():  # the ramp up, ever longer while it leaves room for the ramp down
            for extra in _extensions():
                up = _transition(hold, zero, cruise, v, s, t, x, m, extra)
                if extra > 0 and float(np.linalg.norm(up.nodes_x_ned_m[-1] - x)) + d_down_min > d_total:
                    return
                yield up, check_transition(up, j, grasp, m)

        up, rep = _first_certified(ups())
        reports.append(rep)
        d_up = float(np.linalg.norm(up.nodes_x_ned_m[-1] - x))

        def downs():  # the ramp down likewise, each span with its own cruise
            for extra in _extensions():
                try:
                    cr, down = _cruise_and_down(m, i, cruise, v, hold, up, goal, d_total, d_up, extra)
                except InputError:
                    if extra == 0:
                        raise
                    return  # longer ramps no longer fit the leg
                yield (cr, down), check_transition(down, j + 1, grasp, m)

        (cr, down), rep = _first_certified(downs())
        reports.append(rep)
        segs += [up, cr, down]
        s, t, x = down.s1, down.t1_s, down.nodes_x_ned_m[-1]  # within 1e-9 m of the goal
    return RoutePlan(m, tuple(legs), tuple(speeds), tuple(segs), tuple(reports), grasp)


def _cruise_and_down(m: Mission, i: int, cruise: Orbit, v: np.ndarray, hold: Orbit, up: Segment, goal: np.ndarray,
                     d_total: float, d_up: float, extra: float) -> tuple[Segment, Segment]:
    """Leg i's cruise and its ramp down (extra periods longer than the shortest), the cruise as long
    as brings the load to `goal` when the ramp down ends."""
    zero = np.zeros(3)
    speed = float(np.linalg.norm(v))
    d_down = float(np.linalg.norm(_transition(cruise, v, hold, zero, 0.0, 0.0, zero, m, extra).nodes_x_ned_m[-1]))  # first from phase 0
    for _ in range(30):  # the ramp down's distance depends a little on the phase it starts at
        rest = d_total - d_up - d_down
        if rest < 0:
            raise InputError(f"route.legs[{i}]: {d_total:g} m is too short to speed up to {speed:.2f} m/s and stop again "
                             f"(the ramps alone cover {d_total - rest:.0f} m at accel_max_mps2 {m.route.accel_max_mps2:g})")
        cr = _orbit_segment("cruise", cruise, v, up.s1, up.t1_s, up.nodes_x_ned_m[-1], rest / speed)
        down = _transition(cruise, v, hold, zero, cr.s1, cr.t1_s, cr.x0_ned_m + v * (cr.t1_s - cr.t0_s), m, extra)
        if float(np.linalg.norm(down.nodes_x_ned_m[-1] - goal)) < 1e-9:
            break
        d_down = float(np.linalg.norm(down.nodes_x_ned_m[-1] - down.x0_ned_m))
    return cr, down
