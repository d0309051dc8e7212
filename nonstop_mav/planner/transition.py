"""A route's segments of the shared phase and the transitions between them: holds and cruises flown
as one orbit in a frame moving at a constant ground velocity (NED, m/s), transitions blending
two orbits; each segment's team kinematics over ground (NED, m, m/s, m/s^2) and the lines' pull
on the carriers (N); the certified check of a transition (check_transition).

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

from ..mission import Mission
from ..paper.geometry import Grasp
from ..physics.constants import AIR_DENSITY_SEA_LEVEL_KGPM3, GRAVITY_MPS2
from .constraints import CONSTRAINTS, UNITS, LoadModel, budgeted_channels, scales
from .kinematics import DOWN, Orbit, TeamKinematics, team_kinematics

SIGMA_PEAK_SLOPE = 35.0 / 16.0
"""max d sigma / dx of the septic smoothstep (at x = 1/2): the peak acceleration of a ramp is this
times |dv| / duration."""
NODES_PER_PERIOD = 64  # quadrature nodes over a transition, per 2 pi of phase
CHECK_PER_PERIOD = 256  # grid points of a transition's check, per 2 pi of phase
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


def smoothstep(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The septic smoothstep sigma(x) on [0, 1] and its first three derivatives: 0 to 1 with the
    first three derivatives zero at both ends, so the carriers' accelerations stay continuous."""
    x = np.clip(np.asarray(x, float), 0.0, 1.0)
    y = 1.0 - x
    s = x**4 * (35.0 - 84.0 * x + 70.0 * x**2 - 20.0 * x**3)
    return s, 140.0 * x**3 * y**3, 420.0 * x**2 * y**2 * (1.0 - 2.0 * x), 840.0 * x * y * (1.0 - 5.0 * x + 5.0 * x**2)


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
