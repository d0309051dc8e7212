"""A flight's outcome: where the load was meant to be (load_reference: the held pose or the
route's goal, lowered with the team's safe action; NED, m), the status and its reasons
(classify), a route's figures segment by segment (route_figures) and the `fly --json` summary.

The summary's status says what happened to the load:
- ok: every limit held, no slack, no failsafe used;
- degraded: the load held, but something did not (the reasons are listed); a limit the plan
  itself breaks (the paper's missions) was the planner's to report and is not counted again;
- lost: the load left its safety envelope (flight.safety) at some moment of the flight.
Load errors are measured from where the load is meant to be: the held pose, lowered with the
formation once the team's safe action has begun (load_reference).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..carriers.companion import FailsafeConfig, descent_m
from ..mission import Mission
from ..planner.air_response import MARGIN, predict
from ..planner.plan import Plan
from ..sim.log import FlightLog
from ..sim.metrics import flight_metrics, load_errors
from .promise import plan_check


def load_reference(plan: Plan, flog: FlightLog, failsafe: FailsafeConfig, host_stats: list[dict], srep: dict):
    """Where the load is meant to be at each logged step (steps, 3), and when the team's safe
    action began: the held position, lowered by the mean of the carriers' descents (each from
    its companion's DESCEND, else from the streamer's switch to the safe action). (None, None)
    when no carrier began one."""
    t0s = []
    for h in host_stats:
        comp = h["companion"]
        t0 = next((t for t, mo in comp["events"] if mo == "DESCEND"), None) if comp else None
        t0s.append(t0 if t0 is not None else srep.get("safe_action_s"))
    goal = None if plan.route is None else plan.load_goal_ned_m(flog.time_s)  # a route's goal moves
    if all(t is None or t >= flog.time_s[-1] for t in t0s):
        return goal, None
    d = sum(descent_m(flog.time_s, t0, failsafe.descent_m, failsafe.descent_mps)[0] for t0 in t0s if t0 is not None) / len(t0s)
    ref = plan.load_goal_ned_m(flog.time_s)
    ref[:, 2] += d
    return ref, min(t for t in t0s if t is not None)


def classify(plan: Plan, flog: FlightLog, met: dict, host_stats: list[dict], watch_events: list[dict],
             srep: dict, load_ref_ned_m=None, check: dict | None = None) -> tuple[str, list[str]]:
    """ok, degraded or lost, with the reasons (see the module docstring)."""
    m = plan.mission
    safe = m.flight.safety
    ref = plan.orbit.load_pos_ned_m if load_ref_ned_m is None else load_ref_ned_m
    pe, ae = load_errors(flog, ref, plan.orbit.R_ned_from_frd)
    out = (pe > safe.load_position_error_max_m) | (ae > safe.load_attitude_error_max_deg)
    unflyable = []
    if not plan.feasible:
        # flown anyway: said whatever the flight did; for the fixed-wing method it also makes an
        # otherwise clean flight degraded (the paper's method is judged against the limits its plan keeps)
        name, carrier, margin, _, _ = plan.report.worst
        why = f"{name} on carrier {carrier}: margin {margin:+.3g}" if not plan.report.feasible else "its route"
        unflyable.append(f"flown from a plan that is not flyable ({why})")
    if np.any(out):
        # when, and the whole flight's worst: a flight's figures leave its first period out, its envelope does not
        t_out = float(flog.time_s[np.argmax(out)])
        when = " (in the first period, which the flight's figures leave out)" if t_out < plan.targets.period_s else ""
        return "lost", [f"the load left its safety envelope at t = {t_out:.1f} s{when}: {pe.max():.2f} m and {ae.max():.1f} deg "
                        f"at worst (flight.safety: {safe.load_position_error_max_m:g} m, {safe.load_attitude_error_max_deg:g} deg)"] + unflyable
    reasons = []
    ac = m.aircraft
    ex = plan.report.extremes
    if m.design.method == "fixed-wing" and not plan.feasible:
        reasons += unflyable
    elif plan.feasible and not plan.holds_in_air:
        a = plan.air
        reasons.append(f"flown from a plan NOT FLYABLE IN THIS AIR (predicted {a.attitude_max_deg:.1f} deg, "
                       f"{a.position_max_m:.2f} m at worst: less than {MARGIN:g}x inside flight.safety)")
    if met["slack_events"] > 0:
        reasons.append(f"{met['slack_events']} slack events")
    if plan.feasible and check is not None:
        # A flyable plan promised its limits inside the tracking budget: every broken one is named.
        reasons += [f"the plan's promise broken: {x}" for x in check["broken"]]
    else:
        # A limit the plan itself breaks (the paper's missions crawl at under 1 m/s) was reported
        # by the planner; the flight is judged against the limits its plan keeps.
        if flog.tension_n.max() > ac.tension_max_n and ex["tension_max_n"].max() <= ac.tension_max_n:
            reasons.append(f"tension {flog.tension_n.max():.1f} N above the {ac.tension_max_n:g} N limit")
        if flog.airspeed_mps.min() < ac.airspeed_min_mps and ex["airspeed_min_mps"].min() >= ac.airspeed_min_mps:
            reasons.append(f"airspeed {flog.airspeed_mps.min():.1f} m/s below the {ac.airspeed_min_mps:g} m/s floor")
    modes = {mo for row in flog.modes for mo in row}
    if any(mo == "LOITER" or mo.endswith(".LOITER") for mo in modes):
        reasons.append("a carrier's autopilot fell back to loitering")
    if modes & {"HOLD", "DESCEND", "LOW"}:
        reasons.append("the failsafe flew: " + ", ".join(sorted(modes & {"HOLD", "DESCEND", "LOW"})))
    if srep.get("link_losses"):
        reasons.append(f"{len(srep['link_losses'])} link losses")
    if watch_events:
        reasons.append("; ".join(e["event"] for e in watch_events))
    died = any(e["event"] == "streamer died" for e in watch_events)
    if srep.get("status") not in ("ok", None) and not died:  # a dead streamer reports nothing
        reasons.append(f"streamer: {srep['status']}")
    return ("degraded" if reasons else "ok"), reasons


def route_figures(plan: Plan, flog: FlightLog, ref: np.ndarray) -> dict:
    """A route's flight, segment by segment: the load's errors from its moving goal (RMS and
    largest), and where the flight ended against where the route ends."""
    pe, ae = load_errors(flog, ref, plan.orbit.R_ned_from_frd)
    rows = []
    t_end = float(flog.time_s[-1])
    last = len(plan.route.segments) - 1
    for k, sg in enumerate(plan.route.segments):
        # the last hold goes on for as long as the flight does; a segment the flight cut ends with it
        sel = (flog.time_s >= sg.t0_s) & ((flog.time_s < sg.t1_s) | (k == last))
        if not sel.any():
            continue
        end = t_end if (k == last or t_end < sg.t1_s) else sg.t1_s
        rows.append({"kind": sg.kind, "start_s": sg.t0_s, "end_s": end, "planned_end_s": sg.t1_s,
                     "load_position_error_m": {"rms": float(np.sqrt(np.mean(pe[sel] ** 2))), "max": float(pe[sel].max())},
                     "load_attitude_error_deg": {"rms": float(np.sqrt(np.mean(ae[sel] ** 2))), "max": float(ae[sel].max())}})
    end = plan.route.segments[-1].x0_ned_m
    return {"planned_duration_s": plan.route.duration_s, "flown_to_s": float(flog.time_s[-1]),
            "load_end_ned_m": flog.load_pos_ned_m[-1].tolist(), "route_end_ned_m": end.tolist(),
            "carried_m": float(np.linalg.norm(flog.load_pos_ned_m[-1] - plan.orbit.load_pos_ned_m)),
            "route_length_m": float(np.linalg.norm(end - plan.orbit.load_pos_ned_m)), "segments": rows}


def _world_flown(m: Mission, orbit) -> dict:
    """Which world the flight flew: its name and what of the realistic world was in it."""
    t = m.air.turbulence
    return {"name": m.world, "sensors": None if m.sensors is None else ("rtk" if m.sensors.gnss.horizontal_sigma_m < 0.1 else "gnss"),
            "load_cell": m.sensors is not None and m.sensors.load_cell is not None, "model_error": m.model_error is not None,
            "turbulence": None if t is None or t.model == "none" else (
                f"{t.model} {t.severity}" if t.wind_at_20ft_mps is None else f"{t.model}, wind at 20 ft {t.wind_at_20ft_mps:.2f} m/s"), "gust": m.air.gust is not None,
            "lines": orbit.line is not None}


def _summary(status, plan, flog, host_stats, srep, watch_events, wall_total, rate, opts, out, key_source, failsafe,
             ref, t_safe) -> dict:
    """The `fly --json` object; ref, t_safe: load_reference's (where the load is meant to be)."""
    orbit = plan.targets
    met = flight_metrics(flog, orbit, load_ref_ned_m=ref)
    whole = flight_metrics(flog, orbit, skip_s=0.0, load_ref_ned_m=ref)
    check = plan_check(plan, flog, t_safe if t_safe is not None else np.inf, ref)
    if not plan.feasible:  # a plan that is not flyable promised nothing: its figures, no verdict
        check = {**check, "kept": None, "broken": []}
    w = opts.world  # the air flown: a campaign run's own turbulence and wind
    air_prediction = predict(w.mission(plan.mission), plan.orbit, wind_ned_mps=w.wind_ned_mps)
    verdict, reasons = classify(plan, flog, met, host_stats, watch_events, srep, ref, check)
    safe_action = None
    if t_safe is not None:
        pe, ae = load_errors(flog, ref, orbit.R_ned_from_frd)
        during = flog.time_s >= t_safe
        safe_action = {"start_s": t_safe, "depth_m": failsafe.descent_m, "rate_mps": failsafe.descent_mps,
                       "lowered_m": float(ref[-1, 2] - orbit.load_pos_ned_m[2]),
                       "load_position_error_m_max": float(pe[during].max()), "load_attitude_error_deg_max": float(ae[during].max())}
    if status is None:
        status = verdict
    else:
        reasons = [status] + reasons
        if verdict == "lost":
            status = "lost"
    rates = [(h["applied"] - 1) / (h["last_s"] - h["first_s"]) for h in host_stats
             if h["first_s"] is not None and h["last_s"] is not None and h["last_s"] > h["first_s"]]
    # Phase skew: for each setpoint instant every carrier received, the spread of its arrival.
    arrivals = [h["arrival_wall_s"] for h in host_stats]
    common = set.intersection(*(set(a) for a in arrivals)) if arrivals else set()
    spreads = np.array([max(a[k] for a in arrivals) - min(a[k] for a in arrivals) for k in sorted(common)])
    # The longest a carrier flew on one setpoint (its stamps' spacing): past SETPOINT_STALE_S its
    # autopilot would have stopped extrapolating it.
    gaps_ms = [int(np.diff(sorted(a)).max()) if len(a) > 1 else None for a in arrivals]
    refused: dict[str, int] = {}
    params_set: dict[str, int] = {}  # what the vehicles' controller retuned (a PX4 team's phase hold sets its trim)
    for h in host_stats:
        for k, v in h["refused"].items():
            refused[k] = refused.get(k, 0) + v
        for k, v in h["parameters_set"].items():
            params_set[k] = params_set.get(k, 0) + v
    return {
        "status": status,
        "status_reasons": reasons,
        "mission": plan.mission.name,
        "carriers": orbit.n,
        "carrier_model": opts.carriers,
        "clock": "lockstep" if opts.lockstep else f"wall x{opts.speedup:g}",
        "signing": key_source,
        "world": {k: v for k, v in dataclasses.asdict(opts.world).items() if v is not None},  # where the truth differed from the plan
        "simulated_world": _world_flown(opts.world.mission(plan.mission), orbit),
        # the streamer's load controller: measurements it used, largest move, events (None: off)
        "load_control": srep.get("load_control"),
        "sim_time_s": met["sim_time_s"],
        "wall_time_s": wall_total,
        "real_time_factor": met["sim_time_s"] / max(wall_total, 1e-9),
        # the figures below are from this time on: the first period, or the whole flight if it is shorter
        "figures_from_s": met["figures_from_s"],
        "load_position_error_m": met["load_position_error_m"],
        "load_attitude_error_deg": met["load_attitude_error_deg"],
        "whole_flight": {"load_position_error_m": whole["load_position_error_m"], "load_attitude_error_deg": whole["load_attitude_error_deg"]},
        "carrier_tracking_error_m": met["carrier_tracking_error_m"],
        "airspeed_mps": met["airspeed_mps"],
        "bank_deg_max": met["bank_deg_max"],
        "tension_n": met["tension_n"],
        "slack_events": met["slack_events"],
        "setpoints_received": [h["received"] for h in host_stats],
        "setpoint_rate_hz": {"requested": rate, "min": float(min(rates)) if rates else 0.0, "max": float(max(rates)) if rates else 0.0},
        "setpoint_gap_ms_max": gaps_ms,
        "phase_skew_ms": {"max": float(spreads.max() * 1000) if spreads.size else None,
                          "p99": float(np.percentile(spreads, 99) * 1000) if spreads.size else None},
        "link_losses": srep.get("link_losses", []),
        "streamer": {"status": srep.get("status"), "events": watch_events, "refused": srep.get("refused", {}),
                     "safe_action_s": srep.get("safe_action_s"), "messages_received": srep.get("messages_received"),
                     "cpu_s": srep.get("cpu_s")},
        "refused": refused,
        "parameters_set": params_set,
        "plan_check": check,
        # the load's errors the plan predicted in the mission's air (planner.air_response) beside the flown ones
        "air": {"predicted": air_prediction.as_dict(),
                "flown": {"attitude_rms_deg": met["load_attitude_error_deg"]["rms"], "attitude_max_deg": met["load_attitude_error_deg"]["max"],
                          "position_rms_m": met["load_position_error_m"]["rms"], "position_max_m": met["load_position_error_m"]["max"]}},
        "route": None if plan.route is None else route_figures(plan, flog, ref),
        "failsafe": {"takeover_s": failsafe.takeover_s, "hold_s": failsafe.hold_s, "descent_m": failsafe.descent_m,
                     "safe_action": safe_action,
                     "events": [[h["sysid"], e] for h in host_stats if h["companion"] for e in h["companion"]["events"]],
                     "link_setpoints_ignored": sum(h["companion"]["link_setpoints_ignored"] for h in host_stats if h["companion"])},
        "dropped_by_impairment": sum(h["dropped_by_impairment"] for h in host_stats),
        "final_modes": [h["mode"] for h in host_stats],  # the autopilots' (HEARTBEAT), what a ground station shows
        "final_companion_modes": [h["companion"]["mode"] if h["companion"] else None for h in host_stats],
        "malformed_packets": sum(h["malformed"] for h in host_stats),
        "files": {k: str(out / f) for k, f in (("plan", "plan.json"), ("tlog", "flight.tlog"), ("csv", "flight.csv"), ("plot", "flight.png"))
                  if opts.products or k in ("plan", "tlog")},
    }
