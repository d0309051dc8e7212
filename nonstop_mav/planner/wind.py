"""A wind that changes in flight: what the orbit flown tolerates, and the move to a plan for the new wind.

Tolerance. An orbit is planned for one steady wind; flown in another, its ground path and time
law stay the same and only its air-relative motion changes (airspeed, bank, thrust and braking
needs). wind_margin is the orbit's worst budgeted margin (the same channels and tracking budget
as the designer's check, on a grid of phases) with its air replaced: positive, the plan flown
still keeps every limit in that wind.

Replan. For a new wind the designer plans the hold again on the lines flown (their rest lengths
cannot change in flight), warm-started from the orbit flown, so that it stays on the same
family; the team then deforms one into the other exactly as a route's transition does
(planner/transition.py), over the shortest span of half-periods that the transition check certifies
with the air changing from the old wind to the new one as sigma does, and with that whole
schedule off by `offset_mps` either way along the change (the estimate's error, and the wind
not keeping to the schedule). The result is the route flown so far with the transition and
the new hold appended: one TargetSource, the same before the switch, bit for bit.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..mission import Mission
from .constraints import budgeted_channels, scales
from .designer import _setup
from .kinematics import Orbit
from .plan import Plan, make_plan
from .route import MAX_ROUTE_S, RoutePlan, _orbit_segment, leg_mission
from .transition import Segment, TransitionReport, _load_model, _with_nodes, check_transition

TOLERANCE_GRID = 128  # phases per period of the tolerance's grid check
SPANS_PERIODS = (0.5, 1.0, 1.5, 2.0, 3.0)  # the transitions tried, shortest first
OFFSET_MPS = 0.5  # the wind schedule's error the transition is certified against, either way


def wind_margin(orbit: Orbit, m: Mission, wind_ned_mps: np.ndarray) -> tuple[str, float]:
    """(binding constraint, worst normalised budgeted margin over the team and a period) of
    `orbit` flown in the steady wind wind_ned_mps (NED, m/s)."""
    o = dataclasses.replace(orbit, wind_ned_mps=np.asarray(wind_ned_mps, float))
    kin = o.at_phase(np.linspace(0.0, 2 * np.pi, TOLERANCE_GRID, endpoint=False))
    lm = _load_model(o, m)
    sc = scales(m.aircraft, lm)
    worst = {k: float(v.min()) / sc[k] for k, v in budgeted_channels(kin, m.aircraft, lm).items()}
    name = min(worst, key=worst.get)
    return name, worst[name]


def tolerance_mps(orbit: Orbit, m: Mission, direction_ned: np.ndarray, hi_mps: float = 10.0, tol_mps: float = 0.05) -> float:
    """How far the wind may move from the orbit's own along direction_ned (a unit vector) with the
    orbit still keeping every limit (bisection to tol_mps; 0 if the orbit breaks one already)."""
    u = np.asarray(direction_ned, float) / np.linalg.norm(direction_ned)
    w0 = np.asarray(orbit.wind_ned_mps, float)
    if wind_margin(orbit, m, w0)[1] <= 0:
        return 0.0
    lo, hi = 0.0, hi_mps
    if wind_margin(orbit, m, w0 + hi * u)[1] > 0:
        return hi
    while hi - lo > tol_mps:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if wind_margin(orbit, m, w0 + mid * u)[1] > 0 else (lo, mid)
    return lo


@dataclass(frozen=True)
class WindReplan:
    """One move to a plan for a new wind: the transition from start_s to end_s (flight time, s)
    from the orbit flown in wind_from to the new plan's in wind_to (NED, m/s), its certified check
    (report: the nominal schedule; worst_offset: the lowest normalised margin over the schedules
    off by +-OFFSET_MPS; certified False: none was, this one the best of them)."""

    start_s: float
    end_s: float
    wind_from_ned_mps: np.ndarray
    wind_to_ned_mps: np.ndarray
    span_periods: float
    plan: Plan
    report: TransitionReport
    worst_offset: float
    tried: tuple
    certified: bool = True

    def summary(self) -> dict:
        name = min(self.report.normalized, key=self.report.normalized.get)
        return {"start_s": self.start_s, "end_s": self.end_s, "wind_from_ned_mps": self.wind_from_ned_mps.tolist(),
                "wind_to_ned_mps": self.wind_to_ned_mps.tolist(), "span_periods": self.span_periods,
                "period_s": self.plan.orbit.period_s, "plan_margin": self.plan.report.worst[3],
                "transition_binding": {"constraint": name, "margin": self.report.normalized[name]},
                "transition_margin_offset_winds": self.worst_offset, "certified": self.certified,
                "spans_tried": list(self.tried)}


def as_route(plan: Plan) -> RoutePlan:
    """A hold plan as a route of its one hold (from t = 0, for ever): the form a replan extends."""
    if plan.route is not None:
        return plan.route
    o = plan.orbit
    seg = _orbit_segment("hold", o, np.zeros(3), 0.0, 0.0, o.load_pos_ned_m, MAX_ROUTE_S)
    return RoutePlan(plan.mission, (plan,), (), (seg,), (), _setup(plan.mission)[0])


def plan_for_wind(route: RoutePlan, orbit: Orbit, wind_ned_mps: np.ndarray) -> Plan:
    """The hold for wind_ned_mps on the rest lengths of `orbit` (the lines flown), searched from it."""
    m = dataclasses.replace(route.mission, wind_ned_mps=np.asarray(wind_ned_mps, float))
    return make_plan(leg_mission(m, np.zeros(3), orbit.length_m), None, orbit)


def replan(route: RoutePlan, start_s: float, wind_from_ned_mps: np.ndarray, wind_to_ned_mps: np.ndarray,
           offset_mps: float = OFFSET_MPS, uncertified_ok: bool = False) -> tuple[RoutePlan | None, WindReplan | str]:
    """The route flown so far, then from start_s a transition to the hold planned for
    wind_to_ned_mps and that hold for ever; or (None, why) when no flyable plan or no certified
    transition is found. The route must be holding at start_s. uncertified_ok: when no span is
    certified, the one with the best worst margin (the wind has already outrun the orbit flown,
    whose own limits then break at the transition's start: moving on is better than staying)."""
    seg = route.segments[int(route._which(np.array([start_s]), "t0_s")[0])]
    if seg is not route.segments[-1] or seg.kind != "hold":
        return None, f"the team is not in its last hold at t = {start_s:.1f} s"
    a = seg.a
    wa, wb = np.asarray(wind_from_ned_mps, float), np.asarray(wind_to_ned_mps, float)
    new = plan_for_wind(route, a, wb)
    if not new.feasible:
        return None, f"no flyable hold for the wind {np.round(wb, 2).tolist()} m/s on these lines ({new.report.worst[0]} {new.report.worst[3]:+.3f})"
    s0 = float(route.phase_of_time(np.array([start_s]))[0])
    x0 = seg.x0_ned_m
    zero = np.zeros(3)
    dw = wb - wa
    u = dw / np.linalg.norm(dw) if np.linalg.norm(dw) > 0 else np.array([1.0, 0.0, 0.0])
    tried = []
    idx = len(route.transitions)
    for span in SPANS_PERIODS:
        tr = _with_nodes(Segment("transition", s0, s0 + 2 * np.pi * span, start_s, start_s, x0, a, zero, new.orbit, zero,
                                 wind_a_ned_mps=wa, wind_b_ned_mps=wb))
        reps = []
        for off in (0.0, offset_mps, -offset_mps):  # the nominal schedule, then off either way, until one fails
            reps.append(check_transition(dataclasses.replace(tr, wind_a_ned_mps=wa + off * u, wind_b_ned_mps=wb + off * u),
                                         idx, route.grasp, route.mission))
            if not reps[-1].feasible:
                break
        rep, ok = reps[0], len(reps) == 3 and reps[-1].feasible
        worst = min(min(r.normalized.values()) for r in reps)
        tried.append({"span_periods": span, "certified": bool(ok), "worst": worst, "segment": tr, "report": rep})
        if ok:
            break
    else:
        if not uncertified_ok:
            return None, f"no transition of {SPANS_PERIODS[-1]:g} periods or less is certified for the wind {np.round(wb, 2).tolist()} m/s"
        best = max(tried, key=lambda x: x["worst"])
        tr, rep, span, worst = best["segment"], best["report"], best["span_periods"], best["worst"]
    certified = any(x["certified"] for x in tried)
    tried = [{k: x[k] for k in ("span_periods", "certified", "worst")} for x in tried]
    hold = _orbit_segment("hold", new.orbit, zero, tr.s1, tr.t1_s, x0, MAX_ROUTE_S)
    cut = dataclasses.replace(seg, s1=s0, t1_s=float(start_s))
    out = dataclasses.replace(route, legs=route.legs + (new,), leg_speed_mps=route.leg_speed_mps + (0.0,),
                              segments=route.segments[:-1] + (cut, tr, hold), transitions=route.transitions + (rep,))
    info = WindReplan(float(start_s), float(tr.t1_s), wa, wb, span, new, rep, worst, tuple(tried), certified)
    return out, info
