"""The flight against its plan's promise.

A flyable plan promises that, with every carrier inside the mission's tracking budget, the
cable tensions stay within the aircraft's tension limits, every airspeed against the mean wind
within the band and every airspeed flown, gusts and all, above the autopilot's stall margin,
every bank within its limit and the load within the tilt and shift the budget can cause (the
bounds of planner/robust.py). plan_check measures each of those in the flight (after the first period,
before any safe action), and the carriers' tracking against the budget, so that a broken promise
says which part broke: the carriers (outside the budget) or the plan (a limit broken with the
carriers inside it).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..planner.plan import Plan
from ..sim.log import FlightLog
from ..sim.metrics import load_errors, tracking_figures, window


def plan_check(plan: Plan, log: FlightLog, t_to_s: float = np.inf, load_ref_ned_m=None) -> dict:
    """{"kept": bool, "broken": [lines], "tracking": measured budget figures, "budget": the
    mission's, "flown"/"promised": the figures compared}; judged over [one period, t_to_s), the
    load against load_ref_ned_m (steps, 3) where given (a route's goal), else its held pose."""
    m, o = plan.mission, plan.targets
    ac, ex = m.aircraft, plan.report.extremes
    budget = dataclasses.asdict(m.design.tracking_budget)
    sel = window(log, o.period_s, t_to_s)
    track = tracking_figures(log, o, o.period_s, t_to_s, m.wind_ned_mps)
    pe, ae = load_errors(log, o.load_pos_ned_m if load_ref_ned_m is None else load_ref_ned_m, o.R_ned_from_frd)
    v_mean = np.linalg.norm(log.hook_vel_ned_mps[sel] - np.asarray(m.wind_ned_mps, float), axis=-1)
    flown = {"tension_n": {"min": float(log.tension_n[sel].min()), "max": float(log.tension_n[sel].max())},
             "airspeed_mps": {"min": float(v_mean.min()), "max": float(v_mean.max())},
             "airspeed_flown_min_mps": float(log.airspeed_mps[sel].min()),
             "bank_deg_max": float(np.degrees(np.abs(log.roll_rad[sel])).max()),
             "load_tilt_deg_max": float(ae[sel].max()), "load_shift_m_max": float(pe[sel].max())}
    promised = {"tension_n": {"min": ac.tension_min_n, "max": ac.tension_max_n},
                "airspeed_mps": {"min": ac.airspeed_min_mps, "max": ac.airspeed_max_mps},
                "airspeed_flown_min_mps": ac.stall_floor_mps,
                "bank_deg_max": ac.bank_max_deg,
                "load_tilt_deg_max": float(ex["budget_load_tilt_deg"][0]), "load_shift_m_max": float(ex["budget_load_shift_m"][0])}
    broken = []
    f, p = flown, promised
    if f["tension_n"]["max"] > p["tension_n"]["max"]:
        broken.append(f"tension {f['tension_n']['max']:.2f} N above the {p['tension_n']['max']:g} N limit")
    if f["tension_n"]["min"] < p["tension_n"]["min"]:
        broken.append(f"tension {f['tension_n']['min']:.2f} N below the {p['tension_n']['min']:g} N floor")
    if f["airspeed_mps"]["min"] < p["airspeed_mps"]["min"] or f["airspeed_mps"]["max"] > p["airspeed_mps"]["max"]:
        broken.append(f"airspeed against the mean wind {f['airspeed_mps']['min']:.1f} to {f['airspeed_mps']['max']:.1f} m/s outside the "
                      f"{p['airspeed_mps']['min']:g} to {p['airspeed_mps']['max']:g} m/s band")
    if f["airspeed_flown_min_mps"] < p["airspeed_flown_min_mps"]:
        broken.append(f"a gust took the airspeed to {f['airspeed_flown_min_mps']:.1f} m/s, below the stall margin "
                      f"{p['airspeed_flown_min_mps']:.1f} m/s")
    if f["bank_deg_max"] > p["bank_deg_max"]:
        broken.append(f"bank {f['bank_deg_max']:.1f} deg beyond the {p['bank_deg_max']:g} deg limit")
    if f["load_tilt_deg_max"] > p["load_tilt_deg_max"] or f["load_shift_m_max"] > p["load_shift_m_max"]:
        broken.append(f"load {f['load_shift_m_max']:.3f} m / {f['load_tilt_deg_max']:.2f} deg beyond the "
                      f"{p['load_shift_m_max']:.3f} m / {p['load_tilt_deg_max']:.2f} deg the budget allows")
    outside = [f"{k} {track[k]:.3g} > {v:g}" for k, v in budget.items() if k in track and track[k] > v]
    if broken and outside:
        broken.append("the carriers flew outside the tracking budget: " + ", ".join(outside))
    return {"kept": not broken, "broken": broken, "carriers_inside_budget": not outside, "tracking": track,
            "budget": budget, "flown": flown, "promised": promised}
