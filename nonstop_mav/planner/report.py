"""What people read of a plan: the summary (`plan --json`) and the table `nonstop-mav plan` prints."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..physics.constants import GRAVITY_MPS2
from .advice import Advice
from .air_response import MARGIN as AIR_MARGIN
from .constraints import CONSTRAINTS, UNITS
from .plan import Plan


def summary(plan: Plan, searched: Advice | None = None) -> dict:
    """The plan as one JSON-ready dict (the `plan --json` output). advice: for a refused plan,
    the search's suggestions (`searched`, from advice.search_advice: `plan --advise`) and the
    qualitative hints, each {field, from, to, relative_change, flyable_margin, note} (a hint
    has only its note)."""
    r, ex = plan.report, plan.report.extremes
    vmin, vmax = float(ex["airspeed_min_mps"].min()), float(ex["airspeed_max_mps"].max())
    name, carrier, margin, norm, phase = r.worst
    carriers = []
    for i in range(plan.orbit.n):
        carriers.append({
            "carrier": i,
            "airspeed_mps": {"min": float(ex["airspeed_min_mps"][i]), "max": float(ex["airspeed_max_mps"][i])},
            "bank_deg_max": float(ex["bank_max_deg"][i]),
            "flight_path_angle_deg_max": float(ex["flight_path_angle_max_deg"][i]),
            "tension_n": {"min": float(ex["tension_min_n"][i]), "max": float(ex["tension_max_n"][i])},
            "hook_tension_n": {"min": float(ex["hook_tension_min_n"][i]), "max": float(ex["hook_tension_max_n"][i])},
            "cable_length_m": {"rest": float(plan.orbit.cables.rest_length_m[i]), "min": float(ex["cable_length_min_m"][i]), "max": float(ex["cable_length_max_m"][i])},
            "closest_neighbour": {"carrier": r.neighbour[i][0], "distance_m": r.neighbour[i][1]},
            "margins": {c: float(r.margin[c][i]) for c in CONSTRAINTS},
            "tilt_deg_per_m": float(plan.sensitivity.tilt_deg_per_m[i]),
            "shift_m_per_m": float(plan.sensitivity.shift_m_per_m[i]),
        })
    w2 = float(np.min(ex["load_mode_freq_sq_min"]))
    return {
        "feasible": bool(plan.feasible),
        "mission": plan.mission.name,
        "method": plan.method,
        "n": plan.orbit.n,
        "period_s": plan.orbit.period_s,
        "speed_ratio": vmax / vmin,
        "airspeed_mps": {"min": vmin, "max": vmax},
        "bank_deg_max": float(ex["bank_max_deg"].max()),
        "flight_path_angle_deg_max": float(ex["flight_path_angle_max_deg"].max()),
        "thrust_accel_mps2": {"min": float(ex["thrust_accel_min_mps2"].min()), "max": float(ex["thrust_accel_max_mps2"].max())},
        "tension_n": {"min": float(ex["tension_min_n"].min()), "max": float(ex["tension_max_n"].max())},
        "hook_tension_n": {"min": float(ex["hook_tension_min_n"].min()), "max": float(ex["hook_tension_max_n"].max())},
        "lines": _lines(plan),
        "separation_m_min": float(min(d for _, d in r.neighbour)),
        "altitude_agl_m_min": float(ex["altitude_agl_min_m"].min()),
        "wrench_residual": plan.problem1.wrench_residual,
        "wrench_residual_bound": plan.problem1.wrench_residual_bound,
        "bearing_rate_min": plan.problem1.bearing_rate_min,
        "load_mode_freq_hz_min": float(np.sqrt(w2) / (2 * np.pi)) if w2 > 0 else None,
        "sensitivity": {
            "tilt_deg_per_m": plan.sensitivity.tilt_max,
            "shift_m_per_m": plan.sensitivity.shift_max,
            "stiffness_n_per_m": plan.sensitivity.stiffness_n_per_m,
        },
        "tracking_budget": dataclasses.asdict(plan.mission.design.tracking_budget),
        "tracking_budget_source": plan.mission.design.tracking_budget_source,
        "air": {**plan.air.as_dict(), "needs_margin": AIR_MARGIN},
        "holds_in_air": bool(plan.holds_in_air),
        "inside_budget": {
            "tension_n": {"min": float(ex["budget_tension_min_n"].min()), "max": float(ex["budget_tension_max_n"].max())},
            "tension_change_n_max": float(ex["budget_tension_change_max_n"].max()),
            "load_tilt_deg_max": float(ex["budget_load_tilt_deg"][0]),
            "load_shift_m_max": float(ex["budget_load_shift_m"][0]),
            "load_tilt_deg_independent": float(ex["budget_load_tilt_rss_deg"][0]),
            "load_shift_m_independent": float(ex["budget_load_shift_rss_m"][0]),
        },
        "binding": {"constraint": name, "carrier": carrier, "margin": margin, "unit": UNITS[name], "normalized": norm,
                    "phase_deg": float(np.degrees(phase))},
        "violations": r.violations() + ([] if plan.route is None else plan.route.violations()),
        "route": None if plan.route is None else plan.route.summary(),
        "advice": ([] if searched is None or plan.feasible else searched.as_dicts()) + [
            {"field": None, "from": None, "to": None, "relative_change": None, "flyable_margin": None, "note": a} for a in advice(plan)],
        **({} if searched is None or plan.feasible else {"advice_search": {"plans": searched.plans, "time_s": searched.time_s}}),
        "plan_time_s": plan.plan_time_s,
        "carriers": carriers,
    }


def _lines(plan: Plan) -> dict | None:
    """The physical lines of the plan (None: straight and massless) and what they cost."""
    ln, ex = plan.orbit.line, plan.report.extremes
    if ln is None:
        return None
    lm = ln.lines
    return {"line": dataclasses.asdict(lm.line), "elastic": dataclasses.asdict(lm.elastic),
            "elastic_length_m": [float(x) for x in lm.elastic_length_m], "density_kgpm3": lm.density_kgpm3,
            "extra_thrust_n": {"mean": float(ex["line_extra_thrust_mean_n"].mean()), "max": float(ex["line_extra_thrust_max_n"].max())},
            "hook_offset_m_max": float(ex["line_hook_offset_max_m"].max()), "shape_residual_m": ln.residual_m,
            # searches after the straight-line one, with the lines' effect in the margins (designer)
            "design_rounds": len((plan.info or {}).get("line_rounds", []))}


def format_table(plan: Plan, searched: Advice | None = None) -> str:
    """The readable report `nonstop-mav plan` prints (searched: the advice search's result, see summary)."""
    sm = summary(plan, searched)
    lines = [f"mission {sm['mission']}: method {sm['method']}, {sm['n']} carriers, period {sm['period_s']:.2f} s, "
             + ("read from its plan file" if sm["plan_time_s"] is None else f"planned in {sm['plan_time_s']:.2f} s")]
    hdr = f"{'carrier':>7} {'airspeed [m/s]':>15} {'bank':>6} {'fpa':>5} {'tension [N]':>12} {'cable [m]':>10} {'closest':>14} {'tilt':>8}"
    lines += [hdr, f"{'':>7} {'min - max':>15} {'[deg]':>6} {'[deg]':>5} {'min - max':>12} {'rest':>10} {'(carrier: m)':>14} {'[deg/m]':>8}"]
    for c in sm["carriers"]:
        nb = c["closest_neighbour"]
        lines.append(
            f"{c['carrier']:>7} {c['airspeed_mps']['min']:7.2f} - {c['airspeed_mps']['max']:5.2f} {c['bank_deg_max']:6.1f} "
            f"{c['flight_path_angle_deg_max']:5.1f} {c['tension_n']['min']:5.2f} - {c['tension_n']['max']:5.2f} "
            f"{c['cable_length_m']['rest']:10.1f} {nb['carrier']:>6}: {nb['distance_m']:6.1f} {c['tilt_deg_per_m']:8.1f}")
    b = sm["binding"]
    tb, ib = sm["tracking_budget"], sm["inside_budget"]
    f_hz = sm["load_mode_freq_hz_min"]
    lines += [
        f"speed ratio {sm['speed_ratio']:.3f}; wrench residual {sm['wrench_residual']:.1e}; bearing rate min {sm['bearing_rate_min']:.4f}; "
        f"slowest load mode {'unstable' if f_hz is None else f'{f_hz:.2f} Hz'}",
        f"sensitivity at k = {sm['sensitivity']['stiffness_n_per_m']:g} N/m: load tilt {sm['sensitivity']['tilt_deg_per_m']:.1f} deg "
        f"and shift {sm['sensitivity']['shift_m_per_m']:.2f} m per metre of carrier error along a cable",
        f"tracking budget{' (the air' + chr(39) + 's)' if sm['tracking_budget_source'] == 'air' else ''} {tb['along_cable_m']:g} m along / "
        f"{tb['across_cable_m']:g} m across each cable, {tb['airspeed_mps']:g} m/s, {tb['bank_deg']:g} deg"
        + (f", gusts of {tb['gust_mps']:g} m/s inside the stall margin" if tb.get("gust_mps") else "")
        + (f", vertical gusts of {tb['updraft_mps']:g} m/s inside thrust and braking" if tb.get("updraft_mps") else "")
        + f": tension {ib['tension_n']['min']:.2f} to {ib['tension_n']['max']:.2f} N "
        f"(changes up to {ib['tension_change_n_max']:.2f} N); load {ib['load_tilt_deg_independent']:.1f} deg and "
        f"{ib['load_shift_m_independent']:.2f} m for independent carrier errors, at most {ib['load_tilt_deg_max']:.1f} deg and "
        f"{ib['load_shift_m_max']:.2f} m",
        *([] if sm["lines"] is None else [
            f"lines: {1000 * sm['lines']['line']['diameter_m']:g} mm line with a {min(sm['lines']['elastic_length_m']):.2f}-"
            f"{max(sm['lines']['elastic_length_m']):.2f} m elastic at the load; under weight and drag the hooks sit up to "
            f"{sm['lines']['hook_offset_m_max']:.1f} m off the straight line, pulling {sm['hook_tension_n']['min']:.2f} to "
            f"{sm['hook_tension_n']['max']:.2f} N; the drag costs {sm['lines']['extra_thrust_n']['mean']:.2f} N of thrust on "
            f"average (at most {sm['lines']['extra_thrust_n']['max']:.2f} N); the shape is consistent with the hooks' motion to "
            f"{sm['lines']['shape_residual_m']:.2f} m"
            + ("" if not sm["lines"]["design_rounds"] else
               f"; designed with the lines in the loop ({sm['lines']['design_rounds']} round{'s' if sm['lines']['design_rounds'] > 1 else ''} "
               "after the straight-line search)")
            + ("" if sm["lines"]["shape_residual_m"] <= tb["along_cable_m"] else
               f" -- WARNING: more than the tracking budget's {tb['along_cable_m']:g} m along the cable, the carriers "
               f"will fly off the plan by about that much")]),
        f"binding constraint: {b['constraint']} on carrier {b['carrier']}, margin {b['margin']:.3g} {b['unit']} "
        f"({100 * b['normalized']:.1f} % of its limit) at phase {b['phase_deg']:.0f} deg",
    ]
    a = sm["air"]
    lines.append(f"in the mission's air (sigma_u {a['sigma_u_mps']:.2f} m/s at the team's height): the load predicted to "
                 f"{a['attitude_rms_deg']:.2f} deg and {a['position_rms_m']:.3f} m RMS, {a['attitude_max_deg']:.1f} deg and "
                 f"{a['position_max_m']:.2f} m at worst ({100 * a['air_share']:.0f} % of it the air's), "
                 f"{a['margin']:.1f}x inside flight.safety (needs {AIR_MARGIN:g}x)")
    if sm["route"] is not None:
        lines += _route_lines(sm["route"])
    if sm["feasible"] and not sm["holds_in_air"]:
        lines.append("NOT FLYABLE IN THIS AIR: every margin holds, but the load is predicted outside flight.safety's "
                     f"half (attitude {a['attitude_max_deg']:.1f} deg, position {a['position_max_m']:.2f} m at worst)")
        lines += [f"  advice: {x}" for x in air_advice(plan)]
    elif sm["feasible"]:
        lines.append("FLYABLE: every margin is positive over the whole orbit" + ("" if sm["route"] is None else
                     ", every carrying leg's orbit and every transition"))
    else:
        lines.append("NOT FLYABLE:")
        lines += [f"  {v}" for v in sm["violations"]] or ["  the paper's conditions fail (see wrench residual, bearing rate)"]
        lines += [f"  advice: {a}" for a in ([] if searched is None else searched.lines())]
        lines += [f"  advice: {a['note']}" for a in sm["advice"] if a["field"] is None]
        if searched is None:
            lines.append("  (`nonstop-mav plan --advise` searches for the nearest change that makes it flyable: some tens of plans)")
    return "\n".join(lines)


def _route_lines(rs: dict) -> list[str]:
    """The route's part of the table: one line per segment with its binding margin."""
    out = [f"route: {rs['duration_s']:.1f} s to the last hold, load acceleration at most {rs['accel_max_mps2']:g} m/s^2"]
    out += [f"  leg {x['leg']}: speed max is {x['speed_mps']:.2f} m/s, limited by {x['limited_by']} (the ramps allow "
            f"{x['ramp_limit_mps']:.2f} m/s)" for x in rs.get("max_speeds", [])]
    for sg in rs["segments"]:
        head = f"  {sg['start_s']:7.1f} - {sg['end_s']:7.1f} s  {sg['kind']:<10}"
        if sg["kind"] == "hold":
            out.append(f"{head} at {', '.join(f'{x:.1f}' for x in sg['from_ned_m'])} m NED")
        elif sg["kind"] == "cruise":
            b = sg["binding"]
            out.append(f"{head} {sg['speed_mps']:.2f} m/s over ground, airspeed {sg['airspeed_mps']['min']:.2f} - "
                       f"{sg['airspeed_mps']['max']:.2f} m/s, period {sg['period_s']:.2f} s, binding {b['constraint']} "
                       f"(carrier {b['carrier']}, {b['margin']:.3g} {UNITS[b['constraint']]}){'' if sg['feasible'] else ' -- REFUSED'}")
        else:
            b = sg["binding"]
            out.append(f"{head} over {sg['span_periods']:.2f} periods and {sg['distance_m']:.1f} m, load acceleration "
                       f"{sg['load_accel_max_mps2']:.3f} m/s^2, binding {b['constraint']} {b['margin']:.3g} {UNITS[b['constraint']]} "
                       f"at {b['at_s']:.1f} s{'' if sg['feasible'] else ' -- VIOLATED'}")
    return out


def air_advice(plan: Plan) -> list[str]:
    """What would hold the load in the mission's air, for a plan predicted outside the envelope."""
    a = plan.air
    out = []
    if a.air_share > 0.5:
        out.append("the air's gusts on the lines move the load: shorter lines (the drag at the load grows with the length), "
                   "more carriers on a wider ring (n10 holds its load three times as still as n5 in the same air), "
                   "or another day: the turbulence grows with the mean wind (MIL-F-8785C)")
    else:
        out.append("the carriers' own errors move the load: a geometry less sensitive to them (plan's tilt per metre)")
    return out


def line_weight_n(plan: Plan) -> np.ndarray | None:
    """Each physical line's own weight (n,), elastic included, N; None for straight massless lines."""
    ln = plan.orbit.line
    if ln is None:
        return None
    lm = ln.lines
    le = np.broadcast_to(np.asarray(lm.elastic_length_m, float), np.shape(lm.rest_length_m))
    return GRAVITY_MPS2 * (lm.line.mass_kg_per_m * (np.asarray(lm.rest_length_m) - le) + lm.elastic.mass_kg_per_m * le)


LINE_HEAVY_SHARE = 0.25
"""A line heavier than this share of its carrier's part of the load's weight is what the
advice names first: a lighter load would not help a carrier that mostly tows its line."""


def advice(plan: Plan) -> list[str]:
    """What would make a refused plan fly, one line per kind of violation (empty if flyable)."""
    if plan.feasible:
        return []
    r, m = plan.report, plan.mission
    ex, k, b = r.extremes, plan.orbit.cables.stiffness_n_per_m, m.design.tracking_budget
    weight = line_weight_n(plan)
    share = m.load.mass_kg * GRAVITY_MPS2 / m.n
    heavy = weight is not None and float(weight.max()) > LINE_HEAVY_SHARE * share
    lighter = (f"a lighter or thinner line (each weighs up to {float(weight.max()):.1f} N against the load's "
               f"{share:.1f} N per carrier, and its drag costs up to {float(ex['line_extra_thrust_max_n'].max()):.2f} N "
               "of thrust)") if heavy else "a lighter load"
    out = []
    bad = {name for name in r.lower_bound if np.any(r.lower_bound[name] <= 0)}
    if bad & {"tension_min", "tension_max"}:
        # The budget's tension change scales with the line stiffness: the stiffness at which the
        # planned range plus twice the change fits the limits.
        dT = float(ex["budget_tension_change_max_n"].max())
        room = m.aircraft.tension_max_n - m.aircraft.tension_min_n - float(ex["tension_max_n"].max() - ex["tension_min_n"].min())
        if room > 0 and dT > 0 and room / (2 * dT) < 1.0:
            out.append(f"carrier errors of {b.along_cable_m:g} m along a {k:g} N/m line move its tension by up to {dT:.2f} N: "
                       f"an in-line elastic element of at most {k * room / (2 * dT):.3g} N/m would leave room for it")
        elif room > 0:
            out.append(f"the planned tensions themselves ({float(ex['tension_min_n'].min()):.2f} to {float(ex['tension_max_n'].max()):.2f} N) "
                       f"come within the budget's {dT:.2f} N of the limits: {lighter}, more carriers, or a wider tension range")
        else:
            out.append(f"the planned tensions alone span {float(ex['tension_max_n'].max() - ex['tension_min_n'].min()):.2f} N of the "
                       f"{m.aircraft.tension_max_n - m.aircraft.tension_min_n:.2f} N range: {lighter}, more carriers, or a wider tension range")
    if bad & {"load_tilt", "load_shift", "load_tilt_sensitivity", "load_stability"}:
        out.append("the load answers carrier errors too strongly: softer lines, a wider attachment ring or longer lines "
                   "(load tilt up to {:.1f} deg, shift up to {:.2f} m inside the budget)".format(
                       float(ex["budget_load_tilt_deg"][0]), float(ex["budget_load_shift_m"][0])))
    if bad & {"airspeed_min", "airspeed_max", "bank", "excess_thrust", "braking", "flight_path_angle"}:
        out.append("the orbits ask more of the aircraft than its limits less the budget: "
                   + (f"{lighter}, or more carriers" if heavy else "longer lines (a wider, slower orbit), a lighter load or more carriers"))
    if bad & {"separation", "altitude"}:
        out.append("the carriers come too close to each other or the ground: longer lines or fewer carriers")
    return out
