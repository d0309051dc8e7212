"""Planning a mission's route: the hold's plan, then one carrying plan per move leg on the hold's
rest lengths, each found by continuation from the hold in steps of ground speed (m/s); a leg of
speed "max" flies the fastest speed whose carrying orbit is flyable, below what its length
leaves for the ramps, then the fastest whose two ramps the transition check certifies. The legs
are joined by route.build_route; plan_mission is any mission's plan, with its route or without.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import InputError
from ..mission import Mission, RouteLeg
from .kinematics import Orbit
from .plan import Plan, make_plan
from .route import MAX_ROUTE_S, RoutePlan, build_route, leg_mission, leg_velocity
from .transition import SIGMA_PEAK_SLOPE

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
