"""How a mission is planned and flown: the design section (the method, the orbit's harmonics and
period in s, the tracking budget, with the air's share), the flight section (duration in s,
setpoint rate in Hz, connection strings, signing, failsafe, safety, dialect) and the load's route
(legs NED in m, speeds in m/s)."""

from __future__ import annotations

import dataclasses
from dataclasses import fields
from typing import Any

import numpy as np

from ..mavlink.dialects import DIALECTS
from ..physics.air import AirConfig
from .config import (METHODS, CableConfig, DesignConfig, FailsafeSpec, FlightConfig, LoadConfig, RouteConfig, RouteLeg,
                     SafetySpec, TrackingBudget, air_sigmas_mps, planning_height_m)
from .reader import _kind, _Reader, _udpout


def _parse_design(r: _Reader, d: Any) -> tuple[DesignConfig, dict[str, float]]:
    """design: {method, harmonics, time_law_harmonics, tilt_sensitivity_max_deg_per_m, period_s,
    tracking_budget}, and the budget's values the mission gives itself (the rest come from the
    air: _budget_in_air)."""
    dd = r.section(d, "design", (), ("method", "harmonics", "time_law_harmonics", "tilt_sensitivity_max_deg_per_m", "period_s",
                                     "tracking_budget"))
    if dd is None:
        return DesignConfig(), {}
    method = r.string(dd, "method", "design", default="fixed-wing")
    if method is not None and method not in METHODS:
        r.err("design.method", f"must be one of {', '.join(METHODS)}, got {method!r}")
    h = r.number(dd, "harmonics", "design", default=None, integer=True, ge=1, le=4)
    th = r.number(dd, "time_law_harmonics", "design", default=2, integer=True, ge=0, le=6)
    tilt = r.number(dd, "tilt_sensitivity_max_deg_per_m", "design", default=DesignConfig.tilt_sensitivity_max_deg_per_m, gt=0, le=1e4)
    period = None
    if "period_s" in dd:
        v = dd["period_s"]
        if method != "paper":
            r.err("design.period_s", "only for method paper (the fixed-wing designer chooses the period)")
        elif v == "airspeed":
            period = "airspeed"
        elif isinstance(v, str):
            r.err("design.period_s", f"must be a number of seconds or 'airspeed', got {_kind(v)}")
        else:
            period = r.number(dd, "period_s", "design", gt=0, le=3600)
    budget = TrackingBudget()
    budget_overrides: dict[str, float] = {}
    budget_source = "air"
    if "tracking_budget" in dd:
        budget_source = "nominal" if dd["tracking_budget"] == "nominal" else "mission"
        if dd["tracking_budget"] == "nominal":
            budget = TrackingBudget.nominal()
        elif isinstance(dd["tracking_budget"], str):
            r.err("design.tracking_budget", f"must be a mapping or 'nominal', got {_kind(dd['tracking_budget'])}")
        else:
            names = tuple(f.name for f in fields(TrackingBudget))
            bd = r.section(dd["tracking_budget"], "design.tracking_budget", (), names)
            if bd is not None:  # the values given; the rest from the air (_budget_in_air)
                vals = {f: r.number(bd, f, "design.tracking_budget", ge=0, le=100) for f in names if f in bd}
                if all(v is not None for v in vals.values()):
                    budget_overrides = {f: float(v) for f, v in vals.items()}
    return DesignConfig(method=method or "fixed-wing", harmonics=h, time_law_harmonics=th if th is not None else 2,
                        tilt_sensitivity_max_deg_per_m=float(tilt or DesignConfig.tilt_sensitivity_max_deg_per_m),
                        period_s=period, tracking_budget=budget, tracking_budget_source=budget_source), budget_overrides


def _budget_in_air(design: DesignConfig, budget_overrides: dict[str, float], air: AirConfig, wind: np.ndarray,
                   load: LoadConfig, cables: CableConfig) -> DesignConfig:
    """The design with the tracking budget of the mission's air and wind (m/s, NED), at the
    planning height of its load and cables; a nominal budget stays as it is."""
    if design.tracking_budget_source != "nominal":  # what the carriers fly in this air (TrackingBudget.of_air), with the mission's own values
        budget = TrackingBudget.of_air(*air_sigmas_mps(air, wind, planning_height_m(load, cables)))
        design = dataclasses.replace(design, tracking_budget=dataclasses.replace(budget, **budget_overrides))
    return design


def _parse_flight(r: _Reader, v: Any, n: int | None) -> FlightConfig:
    """flight: {duration_s, setpoint_rate_hz, carriers, gcs, signing, failsafe, safety, dialect};
    n: the load's attachments (None when the load section failed)."""
    fd = r.section(v, "flight", (), ("duration_s", "setpoint_rate_hz", "carriers", "gcs", "signing", "failsafe", "safety", "dialect"))
    if fd is None:
        return FlightConfig()
    dur = r.number(fd, "duration_s", "flight", default=FlightConfig.duration_s, gt=0, le=86400)
    rate = r.number(fd, "setpoint_rate_hz", "flight", default=FlightConfig.setpoint_rate_hz, gt=0, le=500)
    carriers = _parse_carriers(r, fd["carriers"], n) if "carriers" in fd else None
    # YAML reads a bare `off` (or `no`, `false`) as false: whoever writes it means off
    gcs = fd.get("gcs", FlightConfig.gcs)
    gcs = None if gcs is False or gcs == "off" else gcs
    if gcs is not None and not (isinstance(gcs, str) and gcs):
        r.err("flight.gcs", f"must be a MAVLink connection string or null, got {_kind(gcs)}")
    elif gcs is not None:
        _udpout(r, "flight.gcs", gcs)
    signing = "off" if fd.get("signing") is False else r.string(fd, "signing", "flight", default="auto")
    dialect = r.string(fd, "dialect", "flight", default="generic")
    if dialect is not None and dialect not in DIALECTS:
        r.err("flight.dialect", f"must be one of {', '.join(DIALECTS)}, got {dialect!r}")
    failsafe = _parse_failsafe(r, fd["failsafe"]) if "failsafe" in fd else FailsafeSpec()
    safety = _parse_safety(r, fd["safety"]) if "safety" in fd else SafetySpec()
    return FlightConfig(duration_s=float(dur or FlightConfig.duration_s), setpoint_rate_hz=float(rate or FlightConfig.setpoint_rate_hz),
                        carriers=carriers, gcs=gcs, signing=signing or "auto", failsafe=failsafe, safety=safety,
                        dialect=dialect if dialect in DIALECTS else "generic")


def _parse_carriers(r: _Reader, c: Any, n: int | None) -> tuple[str, ...] | None:
    """flight.carriers: one udpout connection string per attachment of the load (n of them), all different."""
    if not isinstance(c, list) or not all(isinstance(x, str) and x for x in c):
        r.err("flight.carriers", f"must be a list of MAVLink connection strings, got {_kind(c)}")
    elif n is not None and len(c) != n:
        r.err("flight.carriers", f"has {len(c)} entries but the load has {n} attachments")
    elif len(set(c)) != len(c):
        r.err("flight.carriers", "two carriers share one connection string")
    elif all(_udpout(r, f"flight.carriers[{i}]", x) for i, x in enumerate(c)):
        return tuple(c)
    return None


def _parse_failsafe(r: _Reader, v: Any) -> FailsafeSpec:
    """flight.failsafe: {takeover_s, hold_s, descent_m ("floor" or m), descent_mps}."""
    fs = r.section(v, "flight.failsafe", (), ("takeover_s", "hold_s", "descent_m", "descent_mps"))
    if fs is None:
        return FailsafeSpec()
    desc = fs.get("descent_m", "floor")
    if desc != "floor":
        desc = r.number(fs, "descent_m", "flight.failsafe", ge=0, le=1000)
    return FailsafeSpec(
        takeover_s=float(r.number(fs, "takeover_s", "flight.failsafe", default=0.25, gt=0, le=0.9) or 0.25),
        hold_s=float(r.number(fs, "hold_s", "flight.failsafe", default=60.0, ge=0, le=86400) or 0.0),
        descent_m=desc if desc is not None else 0.0,
        descent_mps=float(r.number(fs, "descent_mps", "flight.failsafe", default=0.5, gt=0, le=5) or 0.5))


def _parse_safety(r: _Reader, v: Any) -> SafetySpec:
    """flight.safety: {load_position_error_max_m, load_attitude_error_max_deg}."""
    sf = r.section(v, "flight.safety", (), ("load_position_error_max_m", "load_attitude_error_max_deg"))
    if sf is None:
        return SafetySpec()
    return SafetySpec(
        float(r.number(sf, "load_position_error_max_m", "flight.safety", default=2.0, gt=0, le=1e4) or 2.0),
        float(r.number(sf, "load_attitude_error_max_deg", "flight.safety", default=30.0, gt=0, le=180) or 30.0))


def _parse_route(r: _Reader, v: Any) -> RouteConfig | None:
    """route: {legs: [{hold_s | hold_periods}, {move_by_ned_m, speed_mps}, ...], accel_max_mps2,
    transition_periods_min}; the last leg a hold, every move a real displacement."""
    d = r.section(v, "route", ("legs",), ("accel_max_mps2", "transition_periods_min"))
    if d is None:
        return None
    acc = r.number(d, "accel_max_mps2", "route", default=RouteConfig.accel_max_mps2, gt=0, le=5)
    kmin = r.number(d, "transition_periods_min", "route", default=RouteConfig.transition_periods_min, ge=0.5, le=100)
    raw = d.get("legs")
    if not isinstance(raw, list) or not raw:
        r.err("route.legs", f"must be a non-empty list of legs, got {_kind(raw)}")
        return None
    legs = []
    for i, leg in enumerate(raw):
        path = f"route.legs[{i}]"
        if not isinstance(leg, dict):
            r.err(path, f"must be a mapping (hold_s, hold_periods, or move_by_ned_m with speed_mps), got {_kind(leg)}")
            continue
        if "move_by_ned_m" in leg:
            ld = r.section(leg, path, ("move_by_ned_m", "speed_mps"))
            by = r.vector(ld.get("move_by_ned_m"), f"{path}.move_by_ned_m")
            if by is not None and not 1.0 <= np.linalg.norm(by) <= 1e5:
                r.err(f"{path}.move_by_ned_m", f"must move the load 1 m to 100 km, got {np.linalg.norm(by):.3g} m")
                by = None
            elif by is not None and by[2] != 0.0:
                # the legs' orbits are planned and checked (altitude, ground) at the load's own height
                r.err(f"{path}.move_by_ned_m", f"a leg keeps the load's height (down must be 0, got {by[2]:g} m): "
                                               "climbing and descending legs are not planned yet")
                by = None
            sp = ld.get("speed_mps")
            if sp != "max":
                sp = r.number(ld, "speed_mps", path, gt=0, le=30)
            if by is not None and sp is not None:
                legs.append(RouteLeg("move", by_ned_m=by, speed_mps=sp if sp == "max" else float(sp)))
        else:
            ld = r.section(leg, path, (), ("hold_s", "hold_periods"))
            if ("hold_s" in ld) == ("hold_periods" in ld):
                r.err(path, "a hold needs exactly one of hold_s or hold_periods (a move: move_by_ned_m and speed_mps)")
                continue
            dur = r.number(ld, "hold_s", path, default=None, gt=0, le=86400)
            per = r.number(ld, "hold_periods", path, default=None, gt=0, le=1000)
            if dur is not None or per is not None:
                legs.append(RouteLeg("hold", duration_s=None if dur is None else float(dur), periods=None if per is None else float(per)))
    if len(legs) == len(raw) and legs[-1].kind != "hold":
        r.err(f"route.legs[{len(raw) - 1}]", "a route ends with a hold (the team keeps holding the load where it ends)")
    if r.errors or acc is None or kmin is None:
        return None
    return RouteConfig(tuple(legs), float(acc), float(kmin))
