"""Routes: the load held, carried along straight legs and held again, by one team flying on.

Transport. A load carried at a constant ground velocity v is, for the team, a load held still in
a frame that moves with it: its cables must cancel gravity and the drag of the air it moves
through, and every carrier's air-relative motion is its orbit in that frame against the wind
w - v. So a carrying leg is planned by the same designer as a hold (leg_mission: the mission
with the wind w - v and the hold's rest lengths, which the lines keep all flight), and flown as
that orbit plus the frame's motion.

Transitions. Between two legs the team deforms one solution into the other over a span of the
shared phase s (never a jump: every carrier keeps its phase). With sigma(s) a C3 smoothstep
from 0 to 1 over [s0, s1], the cable forces are

    u(s) = G^+ w(s) + N N^T [(1 - sigma) u_A(s) + sigma u_B(s)],

the particular solution of the load's wrench w(s) (gravity, drag, and m times the frame's
acceleration while the load speeds up or slows down) plus the blended null-space part of the two
periodic solutions. G u = w at every phase by construction: this is the paper's path through
the admissible set, made explicit (both ends are admissible points, the affine set is convex
in its null-space coordinate for a fixed wrench, and the wrench moves continuously). The time law
blends likewise (dt/ds = (1 - sigma) tau_A + sigma tau_B > 0), as do the lines' shapes, and the
load's ground velocity is v_A + sigma (v_B - v_A). What blending cannot promise is the carriers'
limits in between: those are checked over the whole transition (check_transition), on a dense
grid with the same margins, tracking budget and bounds as a periodic orbit's grid check.

Time and load position over a transition are integrals of the blended time law; they are taken
with Gauss-Legendre quadrature between stored nodes (exact to round-off for these smooth
integrands), so the same mission gives the same route bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..mission import Mission, RouteLeg
from ..paper.geometry import Grasp
from ..physics.constants import AIR_DENSITY_SEA_LEVEL_KGPM3, GRAVITY_MPS2
from .constraints import CONSTRAINTS, UNITS, LoadModel, budgeted_channels, scales
from .designer import _setup
from .kinematics import DOWN, Orbit, TeamKinematics, team_kinematics
from .plan import Plan, make_plan

SIGMA_PEAK_SLOPE = 35.0 / 16.0
"""max d sigma / dx of the septic smoothstep (at x = 1/2): the peak acceleration of a ramp is this
times |dv| / duration."""
NODES_PER_PERIOD = 64  # quadrature nodes over a transition, per 2 pi of phase
MAX_ROUTE_S = 86400.0  # a flight's longest (fly --duration, flight.duration_s)
CHECK_PER_PERIOD = 256  # grid points of a transition's check, per 2 pi of phase
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


def smoothstep(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The septic smoothstep sigma(x) on [0, 1] and its first three derivatives: 0 to 1 with the
    first three derivatives zero at both ends, so the carriers' accelerations stay continuous."""
    x = np.clip(np.asarray(x, float), 0.0, 1.0)
    y = 1.0 - x
    s = x**4 * (35.0 - 84.0 * x + 70.0 * x**2 - 20.0 * x**3)
    return s, 140.0 * x**3 * y**3, 420.0 * x**2 * y**2 * (1.0 - 2.0 * x), 840.0 * x * y * (1.0 - 5.0 * x + 5.0 * x**2)


def leg_mission(m: Mission, load_vel_ned_mps: np.ndarray, rest_length_m: np.ndarray | None) -> Mission:
    """The mission the designer plans a leg with: the load still in the frame moving at
    load_vel_ned_mps, so the air blows at the wind less that velocity; rest_length_m: the lines
    the route flies (None: the mission's own length choice)."""
    cables = m.cables if rest_length_m is None else dataclasses.replace(m.cables, length_m=np.array(rest_length_m, float), length_range_m=None)
    return dataclasses.replace(m, wind_ned_mps=np.asarray(m.wind_ned_mps, float) - np.asarray(load_vel_ned_mps, float), cables=cables)


@dataclass(frozen=True, eq=False)
class Segment:
    """A span [s0, s1] of the shared (unwrapped) phase, from time t0_s, the load at x0_ned_m.

    kind "hold" or "cruise": orbit a flown in the frame moving at v_a over ground (a planned in
    that frame: its wind is the mission's less v_a); "transition": from a (at v_a) to b (at
    v_b). nodes: the transition's quadrature table (phase, time, load position). wind_a_ned_mps,
    wind_b_ned_mps: a transition's air when the wind changes over it (the team moving to a plan
    for a new wind), blended from a to b as sigma; None: the mission's wind throughout."""

    kind: str
    s0: float
    s1: float
    t0_s: float
    t1_s: float
    x0_ned_m: np.ndarray
    a: Orbit
    v_a: np.ndarray
    b: Orbit | None = None
    v_b: np.ndarray | None = None
    nodes_s: np.ndarray | None = None
    nodes_t_s: np.ndarray | None = None
    nodes_x_ned_m: np.ndarray | None = None
    wind_a_ned_mps: np.ndarray | None = None
    wind_b_ned_mps: np.ndarray | None = None


class _Blend:
    """The transition's blended quantities at phases s (...,): sigma and its derivatives, the time
    law tau and its derivatives, the load's ground velocity."""

    def __init__(self, seg: Segment, s: np.ndarray):
        span = seg.s1 - seg.s0
        x = (np.asarray(s, float) - seg.s0) / span
        sg, s1, s2, s3 = smoothstep(x)
        self.sigma, self.d1, self.d2, self.d3 = sg, s1 / span, s2 / span**2, s3 / span**3
        ta, tb = seg.a.time_law.tau, seg.b.time_law.tau
        a0, a1, a2 = (ta(s, k) for k in range(3))
        b0, b1, b2 = (tb(s, k) for k in range(3))
        self.tau = a0 + sg * (b0 - a0)
        self.tau1 = a1 + sg * (b1 - a1) + self.d1 * (b0 - a0)
        self.tau2 = a2 + sg * (b2 - a2) + 2.0 * self.d1 * (b1 - a1) + self.d2 * (b0 - a0)
        dv = seg.v_b - seg.v_a
        self.dv = dv
        self.v = seg.v_a + self.sigma[..., None] * dv


def _integrals(seg: Segment, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(integral of tau, integral of tau v_load) over [lo, hi] (arrays), Gauss-Legendre."""
    half = 0.5 * (hi - lo)
    pts = (lo + half)[..., None] + half[..., None] * _GL_X
    b = _Blend(seg, pts)
    dt = np.sum(b.tau * _GL_W, axis=-1) * half
    dx = np.sum((b.tau[..., None] * b.v) * _GL_W[:, None], axis=-2) * half[..., None]
    return dt, dx


def _with_nodes(seg: Segment) -> Segment:
    """The transition with its quadrature table and end time."""
    k = max(2, int(math.ceil((seg.s1 - seg.s0) / (2 * np.pi) * NODES_PER_PERIOD)))
    s = np.linspace(seg.s0, seg.s1, k + 1)
    dt, dx = _integrals(seg, s[:-1], s[1:])
    t = seg.t0_s + np.concatenate([[0.0], np.cumsum(dt)])
    x = seg.x0_ned_m + np.concatenate([np.zeros((1, 3)), np.cumsum(dx, axis=0)])
    return dataclasses.replace(seg, nodes_s=s, nodes_t_s=t, nodes_x_ned_m=x, t1_s=float(t[-1]))


def _transition_time_pos(seg: Segment, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    k = np.clip(np.searchsorted(seg.nodes_s, s, side="right") - 1, 0, len(seg.nodes_s) - 2)
    dt, dx = _integrals(seg, seg.nodes_s[k], s)
    return seg.nodes_t_s[k] + dt, seg.nodes_x_ned_m[k] + dx


def _orbit_time(seg: Segment, s: np.ndarray) -> np.ndarray:
    tl = seg.a.time_law
    return seg.t0_s + tl.time_of_phase(s) - tl.time_of_phase(np.array(seg.s0))


def _shifted(kin: TeamKinematics, dpos: np.ndarray, vel: np.ndarray) -> TeamKinematics:
    return dataclasses.replace(kin, pos_ned_m=kin.pos_ned_m + dpos[..., None, :], vel_ned_mps=kin.vel_ned_mps + vel[..., None, :])


def segment_kinematics(seg: Segment, s: np.ndarray, grasp: Grasp, m: Mission
                       ) -> tuple[TeamKinematics, np.ndarray, np.ndarray, np.ndarray]:
    """(team kinematics over ground, load position (..., 3), load velocity (..., 3), the lines'
    planned pull on the carriers (..., n, 3)) at phases s inside the segment."""
    s = np.asarray(s, float)
    if seg.kind != "transition":
        t = _orbit_time(seg, s)
        x = seg.x0_ned_m + (t - seg.t0_s)[..., None] * seg.v_a
        kin = seg.a.at_phase(s)  # in the moving frame: its air is the orbit's own wind
        v = np.broadcast_to(seg.v_a, x.shape)
        return _shifted(kin, x - seg.a.load_pos_ned_m, v), x, v, seg.a.pull_at_phase(s)
    a, b = seg.a, seg.b
    bl = _Blend(seg, s)
    _, x = _transition_time_pos(seg, s)
    rate = 1.0 / bl.tau
    rate_s = -bl.tau1 / bl.tau**2
    rate_ss = -bl.tau2 / bl.tau**2 + 2.0 * bl.tau1**2 / bl.tau**3
    dv = bl.dv
    acc = (bl.d1 * rate)[..., None] * dv
    acc_s = (bl.d2 * rate + bl.d1 * rate_s)[..., None] * dv
    acc_ss = (bl.d3 * rate + 2.0 * bl.d2 * rate_s + bl.d1 * rate_ss)[..., None] * dv
    # The cables' pull on the load (NED): m a - m g - drag, the drag c |u| u of the air u = -va
    # the load meets (va: the load's velocity through the air), as held_wrench has it
    if seg.wind_a_ned_mps is None:
        wind = np.broadcast_to(np.asarray(m.wind_ned_mps, float), bl.v.shape)
    else:
        wind = seg.wind_a_ned_mps + bl.sigma[..., None] * (seg.wind_b_ned_mps - seg.wind_a_ned_mps)
    c = 0.5 * AIR_DENSITY_SEA_LEVEL_KGPM3 * m.load.drag_area_m2
    va = bl.v - wind
    dva = dv if seg.wind_a_ned_mps is None else dv - (seg.wind_b_ned_mps - seg.wind_a_ned_mps)
    va1 = bl.d1[..., None] * dva
    va2 = bl.d2[..., None] * dva
    sp = np.sqrt(np.sum(va * va, axis=-1, keepdims=True))
    if c > 0.0:
        safe = np.maximum(sp, 1e-9)
        dot1 = np.sum(va * va1, axis=-1, keepdims=True)
        drag = c * sp * va
        drag1 = c * (sp * va1 + dot1 / safe * va)
        drag2 = c * (sp * va2 + 2.0 * dot1 / safe * va1
                     + ((np.sum(va1 * va1, -1, keepdims=True) + np.sum(va * va2, -1, keepdims=True)) / safe - dot1**2 / safe**3) * va)
    else:
        drag = drag1 = drag2 = np.zeros_like(va)
    mass = m.load.mass_kg
    R = a.R_ned_from_frd
    # drag, drag1, drag2 above are of va; the air's drag on the load is their negative (c|x|x is odd)
    f0 = mass * acc - mass * GRAVITY_MPS2 * DOWN + drag
    f1 = mass * acc_s + drag1
    f2 = mass * acc_ss + drag2
    n = a.n
    zeros = np.zeros(f0.shape)

    def particular(f):  # G^+ of the wrench [R^T f, 0] (load frame), as (..., n, 3)
        w6 = np.concatenate([f @ R, zeros], axis=-1)
        return (w6 @ grasp.G_pinv.T).reshape(f.shape[:-1] + (n, 3))

    P = grasp.N @ grasp.N.T

    def null(u):
        return (u.reshape(u.shape[:-2] + (3 * n,)) @ P).reshape(u.shape)

    sg = bl.sigma[..., None, None]
    d1, d2 = bl.d1[..., None, None], bl.d2[..., None, None]
    ua, ub = [a.force(s, k) for k in range(3)], [b.force(s, k) for k in range(3)]
    blend0 = ua[0] + sg * (ub[0] - ua[0])
    blend1 = ua[1] + sg * (ub[1] - ua[1]) + d1 * (ub[0] - ua[0])
    blend2 = ua[2] + sg * (ub[2] - ua[2]) + 2.0 * d1 * (ub[1] - ua[1]) + d2 * (ub[0] - ua[0])
    u = particular(f0) + null(blend0)
    du = particular(f1) + null(blend1)
    ddu = particular(f2) + null(blend2)
    offset = hook = None
    pull = -(u @ R.T)
    if a.line is not None and b.line is not None:
        oa, ob = [a.line.offset(s, k) for k in range(3)], [b.line.offset(s, k) for k in range(3)]
        offset = (oa[0] + sg * (ob[0] - oa[0]),
                  oa[1] + sg * (ob[1] - oa[1]) + d1 * (ob[0] - oa[0]),
                  oa[2] + sg * (ob[2] - oa[2]) + 2.0 * d1 * (ob[1] - oa[1]) + d2 * (ob[0] - oa[0]))
        # the line pulls its carrier back along the load end's force, plus its own weight and drag:
        # that extra is blended, the load end's force is u's
        extra_a = a.line.hook_force(s) + a.force(s) @ R.T
        extra_b = b.line.hook_force(s) + b.force(s) @ R.T
        hook = pull = -(u @ R.T) + extra_a + sg * (extra_b - extra_a)
    kin = team_kinematics(u, du, ddu, a.b_frd_m, a.length_m, a.stretch_stiffness_n_per_m, rate, rate_s,
                          x[..., None, :], R, wind[..., None, :], a.carrier_mass_kg, offset, hook,
                          load_vel_ned_mps=bl.v[..., None, :], load_acc_ned_mps2=acc[..., None, :])
    return kin, x, bl.v, pull


@dataclass(frozen=True)
class TransitionReport:
    """The certified check of one transition over its whole span.

    margin / lower_bound: name -> worst physical margin over carriers and phases, and the bound
    the grid cannot miss below (positive: the limit holds throughout); at_s: where, from the
    route's start; normalized: margin over the constraint's scale (constraints.scales);
    duration_s, distance_m: the transition's own; accel_max_mps2: the load's
    largest acceleration over ground."""

    index: int
    margin: dict
    lower_bound: dict
    normalized: dict
    at_s: dict
    duration_s: float
    distance_m: float
    accel_max_mps2: float
    span_periods: float

    @property
    def feasible(self) -> bool:
        return all(v > 0 for v in self.lower_bound.values())

    def violations(self) -> list[str]:
        out = []
        for k in CONSTRAINTS:
            if self.lower_bound[k] > 0:
                continue
            if self.margin[k] <= 0:
                out.append(f"transition {self.index}: {k} violated by {-self.margin[k]:.3g} {UNITS[k]} at t = {self.at_s[k]:.1f} s")
            else:  # the grid's own minimum is positive, but too close to the limit to be sure between points
                out.append(f"transition {self.index}: {k} within {self.margin[k]:.3g} {UNITS[k]} of its limit at t = {self.at_s[k]:.1f} s, "
                           f"too close to certify between the check's points (bound {self.lower_bound[k]:.3g})")
        return out


def _load_model(orbit: Orbit, m: Mission) -> LoadModel:
    return LoadModel.of(orbit, m.load, m.design.tilt_sensitivity_max_deg_per_m, m.design.tracking_budget, m.flight.safety)


def route_margins(route: "RoutePlan", t_s: np.ndarray) -> dict[str, np.ndarray]:
    """Each constraint's worst normalised margin over the team at times t_s (name -> (T,)),
    inside the tracking budget: the route's margins over time (plots)."""
    m = route.mission
    lm = _load_model(route.hold, m)
    chans = budgeted_channels(route.at_time(np.asarray(t_s, float)), m.aircraft, lm)
    sc = scales(m.aircraft, lm)
    return {k: v.min(axis=-1) / sc[k] for k, v in chans.items()}


def check_transition(seg: Segment, index: int, grasp: Grasp, m: Mission) -> TransitionReport:
    """Every margin of the mission over the whole transition, inside the tracking budget: on a
    grid of CHECK_PER_PERIOD points per period of phase, each margin's bound is its grid minimum
    less half its largest step between neighbours (the first-order rise between two points)."""
    span = seg.s1 - seg.s0
    k = max(16, int(math.ceil(span / (2 * np.pi) * CHECK_PER_PERIOD)))
    s = np.linspace(seg.s0, seg.s1, k + 1)
    kin, x, v, _ = segment_kinematics(seg, s, grasp, m)
    lm = _load_model(seg.a, m)
    chans = budgeted_channels(kin, m.aircraft, lm)
    t, _ = _transition_time_pos(seg, s)
    margin, lower, at = {}, {}, {}
    for name in CONSTRAINTS:
        g = chans[name]
        worst = g.min(axis=-1)
        j = int(np.argmin(worst))
        step = 0.5 * float(np.abs(np.diff(g, axis=0)).max())
        margin[name], lower[name], at[name] = float(worst[j]), float(worst[j]) - step, float(t[j])
    acc = np.linalg.norm(np.diff(v, axis=0), axis=-1) / np.diff(t)
    sc = scales(m.aircraft, lm)
    return TransitionReport(index, margin, lower, {k: margin[k] / sc[k] for k in margin}, at, seg.t1_s - seg.t0_s, float(np.linalg.norm(x[-1] - x[0])),
                            float(acc.max()), span / (2 * np.pi))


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


CONTINUATION_STEP_MPS = 1.0
"""A carrying leg's orbit is found by continuation from the hold: planned at speeds this far
apart, each search starting from the last orbit (designer.warm_start), so that it stays on the
hold's family and the transition between them deforms one solution a little instead of
crossing between families (whose blend can stop a carrier)."""


def _leg_plan(m: Mission, leg: RouteLeg, speed: float, lengths: np.ndarray, warm: Orbit, progress=None) -> Plan:
    """The carrying orbit at `speed` along the leg, searched from `warm`, with its progress line."""
    p = make_plan(leg_mission(m, leg_velocity(leg, speed), lengths), None, warm)
    if progress is not None:
        progress(f"route: carrying at {speed:.2f} m/s {'flyable' if p.feasible else 'refused'} (worst margin {p.report.worst[3]:+.3f})")
    return p


def _cruise_plan(m: Mission, i: int, leg: RouteLeg, speed: float, lengths: np.ndarray, warm: Orbit, progress=None) -> Plan:
    """The carrying orbit at `speed` along leg i, by continuation from the orbit `warm` (the
    hold's, at speed 0); InputError at the first speed on the way that no orbit flies (the ones
    beyond it would start from a refused orbit: far off, and slow to plan)."""
    steps = max(1, int(math.ceil(speed / CONTINUATION_STEP_MPS - 1e-9)))
    p = None
    for j in range(1, steps + 1):
        v = speed if j == steps else speed * j / steps
        p = _leg_plan(m, leg, v, lengths, warm, progress)
        warm = p.orbit
        if not p.feasible and j < steps:
            raise InputError(f"route.legs[{i}].speed_mps: {speed:g} m/s is beyond this team: no carrying orbit flies from "
                             f"{v:.2f} m/s on ({p.report.violations()[0] if p.report.violations() else p.report.worst[0]}); "
                             "speed_mps: max finds the fastest")
    return p


def max_speed(m: Mission, leg: RouteLeg, lengths: np.ndarray, warm: Orbit, hi_mps: float, progress=None,
              tol_mps: float = 0.1) -> tuple[float, Plan | None]:
    """The highest ground speed along the leg whose carrying orbit is flyable: by continuation
    from the hold's orbit `warm` in CONTINUATION_STEP_MPS steps up to hi_mps until one is
    refused, then by bisection between the last flyable speed and it (each search starting from
    the last flyable orbit) to tol_mps. (speed, its plan or None)."""
    lo, best = 0.0, None
    hi = None
    v = min(CONTINUATION_STEP_MPS, hi_mps)
    while v <= hi_mps + 1e-9:
        p = _leg_plan(m, leg, v, lengths, warm if best is None else best.orbit, progress)
        if not p.feasible:
            hi = v
            break
        lo, best = v, p
        v = hi_mps if lo < hi_mps - tol_mps and lo + CONTINUATION_STEP_MPS > hi_mps else v + CONTINUATION_STEP_MPS
    if hi is None:
        return lo, best

    def trial(v, b):
        p = _leg_plan(m, leg, v, lengths, warm if b is None else b.orbit, progress)
        return p, p.feasible

    return _bisect(lo, hi, best, trial, tol_mps)


def _bisect(lo: float, hi: float, best, trial, tol_mps: float):
    """The highest speed between lo (which passes, with `best`) and hi (which does not), to
    tol_mps: trial(speed, best) -> (what that speed gives, whether it passes). (speed, its best)."""
    while hi - lo > tol_mps:
        mid = 0.5 * (lo + hi)
        got, passed = trial(mid, best)
        if passed:
            lo, best = mid, got
        else:
            hi = mid
    return lo, best


def _certified_max_speed(m: Mission, r: RoutePlan, row: dict, progress=None, tol_mps: float = 0.1) -> RoutePlan:
    """The route with max leg row["leg"] at the fastest speed whose carrying orbit is flyable and
    whose two ramps the transition check certifies: down from the orbit's own fastest in
    CONTINUATION_STEP_MPS steps to the first certified speed, then by bisection to tol_mps (each
    orbit searched from the last one). row is updated; the route as it was when no speed down to
    the first step passes (refused, with its violations)."""
    k = sum(1 for leg in m.route.legs[:row["leg"]] if leg.kind == "move")  # the leg's index among the moves

    def ok(route: RoutePlan) -> bool:
        return route.legs[k + 1].feasible and route.transitions[2 * k].feasible and route.transitions[2 * k + 1].feasible

    if ok(r):
        return r
    leg = m.route.legs[row["leg"]]
    lengths = r.hold.length_m

    def at(speed: float, warm: Orbit) -> RoutePlan:
        p = _leg_plan(m, leg, speed, lengths, warm, progress)
        legs, speeds = list(r.legs), list(r.leg_speed_mps)
        legs[k + 1], speeds[k] = p, speed
        route = build_route(m, legs, speeds)
        if progress is not None:
            progress(f"route: its ramps at {speed:.2f} m/s {'certified' if ok(route) else 'refused'}")
        return route

    hi, top = row["speed_mps"], r.legs[k + 1].orbit
    lo, best = None, None
    v = hi - CONTINUATION_STEP_MPS
    warm = top
    while v >= CONTINUATION_STEP_MPS - 1e-9:
        route = at(v, warm)
        warm = route.legs[k + 1].orbit
        if ok(route):
            lo, best = v, route
            break
        hi, v = v, v - CONTINUATION_STEP_MPS
    if best is None:
        return r

    def trial(v, b):
        route = at(v, b.legs[k + 1].orbit)
        return route, ok(route)

    lo, best = _bisect(lo, hi, best, trial, tol_mps)
    row.update(speed_mps=lo, limited_by="the transitions' limits")
    return best


def plan_mission(m: Mission, progress=None) -> Plan:
    """The mission's plan: its hold's (make_plan), with the route (Plan.route) when it has one."""
    if m.route is None:
        return make_plan(m, progress)
    r = plan_route(m, progress)
    return dataclasses.replace(r.legs[0], route=r)


def ramp_limited_speed_mps(m: Mission, distance_m: float, period_s: float) -> float:
    """The fastest a leg of distance_m can be flown at all with its two ramps (each at least
    transition_periods_min periods of about period_s and no harder than accel_max_mps2, covering
    about half its duration at the leg's speed): the largest v with
    v max(K P, SIGMA_PEAK_SLOPE v / a) <= distance_m."""
    rc = m.route
    kp = rc.transition_periods_min * period_s
    v_time = distance_m / kp  # the ramps' fewest periods bind
    if SIGMA_PEAK_SLOPE * v_time / rc.accel_max_mps2 <= kp:
        return v_time
    return math.sqrt(rc.accel_max_mps2 * distance_m / SIGMA_PEAK_SLOPE)  # the acceleration limit binds


def plan_route(m: Mission, progress=None) -> RoutePlan:
    """Plan every leg of m.route (the hold, then one carrying plan per move speed, all on the
    hold's rest lengths) and join them. A move leg's speed "max" is the fastest flyable speed
    along it (max_speed), below what its length allows for the ramps (ramp_limited_speed_mps,
    less 5 %: the ramps also cruise a little, at phases the estimate does not know)."""
    hold = make_plan(m, progress)
    lengths = hold.orbit.length_m
    legs, speeds, made = [hold], [], {}
    max_legs = []
    for i, leg in enumerate(m.route.legs):
        if leg.kind != "move":
            continue
        if leg.speed_mps == "max":
            fit = 0.95 * ramp_limited_speed_mps(m, float(np.linalg.norm(leg.by_ned_m)), hold.orbit.period_s)
            hi = min(m.aircraft.airspeed_max_mps, fit)
            speed, p = max_speed(m, leg, lengths, hold.orbit, hi, progress)
            if p is None:
                raise InputError(f"route.legs[{i}]: no carrying speed up to {hi:.2f} m/s is flyable along the leg")
            max_legs.append({"leg": i, "speed_mps": speed, "limited_by": "the leg's length for its ramps" if speed >= hi - 0.1 else "the plan's limits",
                             "ramp_limit_mps": fit})
        else:
            speed = float(leg.speed_mps)
            p = made.get(tuple(leg_velocity(leg, speed))) or _cruise_plan(m, i, leg, speed, lengths, hold.orbit, progress)
        made[tuple(leg_velocity(leg, speed))] = p
        legs.append(p)
        speeds.append(speed)
    r = build_route(m, legs, speeds)
    for row in max_legs:  # a flyable carrying orbit whose ramps the check refuses: slower, until they pass
        r = _certified_max_speed(m, r, row, progress)
    if r.duration_s > MAX_ROUTE_S:
        raise InputError(f"route: the legs take {r.duration_s:.0f} s, beyond the {MAX_ROUTE_S:g} s a flight may last (a faster speed_mps?)")
    return dataclasses.replace(r, max_speeds=tuple(max_legs))
