"""The plan file (JSON): a plan written out, and read back exactly.

The file embeds the mission as parsed from YAML (so a plan is self-contained and re-validated
on load) and the orbit's coefficients. Python writes floats with repr, which round-trips
exactly, so `fly` and the streamer fly bit for bit the orbit the designer made. The cable
stiffness and damping are the embedded mission's (one place for them).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..files import atomic_writer
from ..mission import METHODS, Mission, parse_mission, planning_source
from ..paper.periodic import TrigSeries, certified_min
from .designer import make_orbit
from .kinematics import TimeLaw
from .plan import Plan, checked_plan
from .report import summary
from .route import build_route, leg_mission, leg_velocity

PLAN_FORMAT = "nonstop-mav-plan"
PLAN_VERSION = 2
FORCE_MAX_N = 1e6  # no cable force of a plan comes near: beyond it the file is corrupt


def plan_to_dict(plan: Plan) -> dict:
    """The plan file's content, with the summary for people who read the file.

    The cable stiffness and damping are the embedded mission's; the orbit section holds what the
    designer chose (the lengths it planned with and whether the hooks include the stretch).
    """
    out = {
        "format": PLAN_FORMAT,
        "version": PLAN_VERSION,
        "method": plan.method,
        "mission": plan.mission.source,
        "orbit": _orbit_dict(plan.orbit),
    }
    if plan.route is not None:
        # each carrying leg's orbit, planned in its moving frame (route.leg_mission), with its speed
        out["route"] = {"speed_mps": list(plan.route.leg_speed_mps), "orbits": [_orbit_dict(p.orbit) for p in plan.route.legs[1:]],
                        "max_speeds": list(plan.route.max_speeds)}  # how each speed "max" was found, for the summary
    # how the designer got there, for the summary of a plan read back (its rounds with the lines in the loop)
    out["design"] = {"line_rounds": list((plan.info or {}).get("line_rounds", []))}
    # the summary without the design's wall time: the same mission gives the same file, byte for byte
    out["summary"] = {k: v for k, v in summary(plan).items() if k != "plan_time_s"}
    return out


def _orbit_dict(o) -> dict:
    orbit = {
        "force_coef_n": o.force.coef.tolist(),
        "length_m": o.length_m.tolist(),
        "stretch_planned": o.stretch_planned,
        "time_law_coef_s_per_rad": o.time_law.tau.coef.tolist(),
    }
    if o.line is not None:
        # the lines' shape the designer solved (seconds of line solves): loading takes it and
        # checks it with one solve, which must give its residual again
        orbit["line_offset_coef_m"] = o.line.offset.coef.tolist()
        orbit["line_residual_m"] = o.line.residual_m
    return orbit


def same_orbits(a: Plan, b: Plan) -> bool:
    """Whether two plans fly the same orbits (the hold's and every carrying leg's), as their
    files would write them."""
    def orbits(p: Plan) -> list[dict]:
        return [_orbit_dict(o) for o in [p.orbit] + ([q.orbit for q in p.route.legs[1:]] if p.route is not None else [])]
    return orbits(a) == orbits(b)


def save_plan(plan: Plan, path: str | Path) -> None:
    """Write the plan file (temp file + rename: never half a file)."""
    with atomic_writer(path) as f:
        json.dump(plan_to_dict(plan), f, indent=1)
        f.write("\n")


def plan_for(path: str | Path, m: Mission, mission_name: str) -> Plan:
    """The plan file at `path` read back for mission m (`--plan`), with m's own flight section;
    InputError when it was made for another mission, or for this one in another world (whose
    lines it shapes otherwise). mission_name: how the user named the mission, for the message."""
    plan = load_plan(path)
    made, here = planning_source(plan.mission.source), planning_source(m.source)
    if made != here:
        if {**made, "world": here["world"]} == here:
            raise InputError(f"--plan {path}: the plan was made in the {made['world']} world, this flight is in the "
                             f"{here['world']} world; fly it with --world {made['world']}, or plan it there "
                             f"(nonstop-mav plan {mission_name} --world {here['world']} --out DIR)")
        raise InputError(f"--plan {path}: the plan was made for mission {plan.mission.name!r} "
                         f"({'another version of it' if plan.mission.name == m.name else 'another mission'}), not {mission_name}; "
                         f"plan this one (nonstop-mav plan {mission_name} --out DIR)")
    return dataclasses.replace(plan, mission=m)


def load_plan(path: str | Path) -> Plan:
    """Read a plan file back exactly; raises InputError with one line per problem."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: no such plan file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read ({e})") from None
    except json.JSONDecodeError as e:
        raise InputError(f"{path}: not a plan file (invalid JSON at line {e.lineno}: {e.msg})") from None
    if not isinstance(data, dict) or data.get("format") != PLAN_FORMAT:
        raise InputError(f"{path}: not a nonstop-mav plan file (format must be {PLAN_FORMAT!r})")
    if data.get("version") != PLAN_VERSION:
        raise InputError(f"{path}: plan version {data.get('version')!r} is not supported (expected {PLAN_VERSION})")
    try:
        m = parse_mission(data["mission"])
    except InputError as e:
        raise InputError([f"{path}: embedded mission: {line}" for line in e.lines]) from None
    except KeyError:
        raise InputError(f"{path}: plan has no mission") from None
    try:
        method = str(data["method"])
    except KeyError:
        raise InputError(f"{path}: plan has no method") from None
    if method not in METHODS:
        raise InputError(f"{path}: method must be one of {', '.join(METHODS)}, got {method!r}")
    design = data.get("design", {})  # older files have none
    rounds = design.get("line_rounds", []) if isinstance(design, dict) else None
    if not (isinstance(rounds, list) and all(isinstance(r, dict) for r in rounds)):
        raise InputError(f"{path}: design.line_rounds must be a list of the designer's rounds")
    plan = _read_plan(path, m, data.get("orbit"), "orbit", method, {"line_rounds": rounds})
    if m.route is None:
        if "route" in data:
            raise InputError(f"{path}: the plan has a route section but its mission has no route")
        return plan
    rd = data.get("route")
    if not isinstance(rd, dict):
        raise InputError(f"{path}: the mission has a route but the plan has no route section")
    speeds, orbits = rd.get("speed_mps"), rd.get("orbits")
    if not isinstance(speeds, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in speeds):
        raise InputError(f"{path}: route.speed_mps must be a list of numbers (m/s)")
    if not isinstance(orbits, list):
        raise InputError(f"{path}: route.orbits must be a list of orbit sections")
    speeds = [float(v) for v in speeds]
    moves = [leg for leg in m.route.legs if leg.kind == "move"]
    if len(speeds) != len(moves) or len(orbits) != len(moves):
        raise InputError(f"{path}: route has {len(speeds)} speeds and {len(orbits)} orbits for {len(moves)} carrying legs")
    legs = [plan]
    for j, (leg, v, od) in enumerate(zip(moves, speeds, orbits)):
        if not (math.isfinite(v) and 0 < v <= 30) or (leg.speed_mps != "max" and v != leg.speed_mps):
            raise InputError(f"{path}: route.speed_mps[{j}] is {v!r}, the mission's leg says {leg.speed_mps!r}")
        lm = leg_mission(m, leg_velocity(leg, v), plan.orbit.length_m)
        legs.append(_read_plan(path, lm, od, f"route.orbits[{j}]", method, None))
    try:
        r = build_route(m, legs, speeds)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError, ZeroDivisionError) as e:
        raise InputError(f"{path}: the route cannot be checked ({type(e).__name__}: {e})") from None
    found = rd.get("max_speeds", [])
    ok = isinstance(found, list) and all(
        isinstance(x, dict) and isinstance(x.get("leg"), int) and isinstance(x.get("limited_by"), str)
        and all(isinstance(x.get(k), (int, float)) and math.isfinite(x[k]) for k in ("speed_mps", "ramp_limit_mps")) for x in found)
    if not ok:
        raise InputError(f"{path}: route.max_speeds is malformed")
    return dataclasses.replace(plan, route=dataclasses.replace(r, max_speeds=tuple(found)))


def _read_plan(path: Path, m, od, where: str, method: str, info: dict | None) -> Plan:
    """One orbit section read back and checked as a plan of mission m (info: the designer's, as
    the file keeps it)."""
    try:
        coef = np.array(od["force_coef_n"], dtype=float)
        lengths = np.array(od["length_m"], dtype=float)
        tau = np.array(od["time_law_coef_s_per_rad"], dtype=float)
        stretch = od["stretch_planned"]
    except (KeyError, TypeError, ValueError) as e:
        raise InputError(f"{path}: {where} section is malformed ({type(e).__name__}: {e})") from None
    n = m.n
    if coef.ndim != 3 or coef.shape[1:] != (n, 3) or coef.shape[0] % 2 != 1 or not np.all(np.isfinite(coef)):
        raise InputError(f"{path}: {where}.force_coef_n must be finite with shape (1 + 2H, {n}, 3), got {coef.shape}")
    if np.abs(coef).max() > FORCE_MAX_N:
        raise InputError(f"{path}: {where}.force_coef_n holds forces beyond {FORCE_MAX_N:g} N")
    if lengths.shape != (n,) or not np.all(np.isfinite(lengths)) or not np.all((lengths > 0) & (lengths <= 1e4)):
        raise InputError(f"{path}: {where}.length_m must be {n} lengths in (0, 10 km]")
    if tau.ndim != 1 or tau.shape[0] % 2 != 1 or not np.all(np.isfinite(tau)) or tau[0] <= 0:
        raise InputError(f"{path}: {where}.time_law_coef_s_per_rad is malformed")
    if certified_min(lambda s_: TrigSeries(tau)(s_)).lower_bound[0] <= 0:
        raise InputError(f"{path}: {where}.time_law_coef_s_per_rad: dt/ds must stay > 0 over the whole orbit (time would run backwards)")
    if not isinstance(stretch, bool):
        raise InputError(f"{path}: {where}.stretch_planned must be true or false")
    offsets = None
    if "line_offset_coef_m" in od:
        try:
            offsets = np.array(od["line_offset_coef_m"], dtype=float)
            stored_residual = float(od["line_residual_m"])
        except (KeyError, TypeError, ValueError) as e:
            raise InputError(f"{path}: {where}.line_offset_coef_m / line_residual_m are malformed ({type(e).__name__}: {e})") from None
        if offsets.ndim != 3 or offsets.shape[1:] != (n, 3) or offsets.shape[0] % 2 != 1:
            raise InputError(f"{path}: {where}.line_offset_coef_m must have shape (1 + 2H, {n}, 3), got {offsets.shape}")
        if not np.all(np.isfinite(offsets)) or np.abs(offsets).max(initial=0.0) > 1e4:
            raise InputError(f"{path}: {where}.line_offset_coef_m must be finite offsets under 10 km")
    orbit = make_orbit(m, TrigSeries(coef), lengths, TimeLaw(TrigSeries(tau)), stretch_planned=stretch, line_offset_coef=offsets)
    if offsets is not None:
        if orbit.line is None:
            raise InputError(f"{path}: {where}.line_offset_coef_m is given but the embedded mission has straight massless lines")
        # the same coefficients on the same lines give the residual the designer found, to the last
        # digits; anything else is a plan whose lines or offsets were changed after it was made
        if not abs(orbit.line.residual_m - stored_residual) <= 1e-9 + 1e-6 * abs(stored_residual):
            raise InputError(f"{path}: {where}.line_offset_coef_m does not fit the embedded mission's lines (residual "
                             f"{orbit.line.residual_m:.3g} m, the plan says {stored_residual:.3g} m)")
    try:
        return checked_plan(m, method, orbit, plan_time_s=None, info=info)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError, ZeroDivisionError) as e:
        raise InputError(f"{path}: the orbit cannot be checked ({type(e).__name__}: {e})") from None
