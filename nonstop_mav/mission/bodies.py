"""The mission's physical sections: the load (mass, inertia about its CoM in its FRD frame, NED
position, attitude, attachments), its cables (rest lengths or a range, stiffness, the line and
its elastic) and the carriers' aircraft (the operating limits, the propulsion's along-track
limits by airspeed), each checked against the others where they meet."""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Any

import numpy as np

from ..carriers.models import AircraftModelError, available_models, model_figures, search_path
from ..mavlink.conventions import LOAD_SYSID
from ..paper.geometry import GeometryError, Lemma1Warning, make_grasp
from ..physics.line import elastic_length_m
from .config import (DEFAULT_ELASTIC, DEFAULT_LINE, MAX_TEAM, REST_LENGTHS, STALL_MARGIN, AircraftConfig, AirspeedLimit,
                     CableConfig, LoadConfig, default_drag_area_m2)
from .reader import _kind, _number_or_numeric_string, _parse_dataclass, _Reader

def _parse_load(r: _Reader, d: Any) -> LoadConfig | None:
    n_err = len(r.errors)
    d = r.section(d, "load", ("mass_kg", "inertia_kgm2", "position_ned_m", "attitude_rpy_deg", "attachments_frd_m"), ("drag_area_m2",))
    if d is None:
        return None
    mass = r.number(d, "mass_kg", "load", ge=1e-3, le=1e3)
    drag = r.number(d, "drag_area_m2", "load", default=None, ge=0, le=2)  # 2 m^2: a parachute, not a payload
    if drag is None and mass is not None and "drag_area_m2" not in d:
        drag = default_drag_area_m2(float(mass))
    J = None
    if "inertia_kgm2" in d:
        v = d["inertia_kgm2"]
        if isinstance(v, list) and len(v) == 3 and all(isinstance(x, list) for x in v):
            rows = [r.vector(x, f"load.inertia_kgm2[{i}]") for i, x in enumerate(v)]
            if all(x is not None for x in rows):
                J = np.array(rows)
        else:
            diag = r.vector(v, "load.inertia_kgm2")
            if diag is not None:
                J = np.diag(diag)
        if J is not None:
            if not np.allclose(J, J.T, rtol=1e-9, atol=1e-12):
                r.err("load.inertia_kgm2", "must be symmetric")
                J = None
            elif np.linalg.eigvalsh(J).min() <= 0:
                r.err("load.inertia_kgm2", "must be positive definite (all principal moments > 0)")
                J = None
            else:
                ev = np.linalg.eigvalsh(J)
                if ev[0] + ev[1] < ev[2] * (1 - 1e-9):
                    r.err("load.inertia_kgm2", "violates the triangle inequality of principal moments: no rigid body has it")
                    J = None
    pos = r.vector(d["position_ned_m"], "load.position_ned_m") if "position_ned_m" in d else None
    if pos is not None and pos[2] >= 0:
        r.err("load.position_ned_m", f"the load must be held above the ground (NED z < 0), got z = {pos[2]:g}")
    elif pos is not None and (pos[2] < -1e4 or np.hypot(pos[0], pos[1]) > 1e5):
        r.err("load.position_ned_m", f"must lie within 100 km of the origin and 10 km above it, got {pos.tolist()}")
    att = r.vector(d["attitude_rpy_deg"], "load.attitude_rpy_deg") if "attitude_rpy_deg" in d else None
    if att is not None and (abs(att[0]) >= 90 or abs(att[1]) >= 90):
        r.err("load.attitude_rpy_deg", "roll and pitch must be within (-90, 90) degrees")
        att = None
    b = None
    if "attachments_frd_m" in d:
        v = d["attachments_frd_m"]
        if not isinstance(v, list):
            r.err("load.attachments_frd_m", f"must be a list of [x, y, z] rows, got {_kind(v)}")
        else:
            rows = [r.vector(x, f"load.attachments_frd_m[{i}]") for i, x in enumerate(v)]
            if all(x is not None for x in rows):
                if len(rows) < 3:
                    r.err("load.attachments_frd_m", f"at least 3 attachments are needed to hold a rigid load still, got {len(rows)}")
                elif len(rows) > MAX_TEAM:
                    r.err("load.attachments_frd_m", f"at most {MAX_TEAM} carriers: MAVLink system ids 1 to {MAX_TEAM} are the "
                                                    f"carriers', {LOAD_SYSID} the load's; got {len(rows)}")
                else:
                    b = np.array(rows)
                    try:
                        with warnings.catch_warnings():
                            warnings.simplefilter("ignore", Lemma1Warning)
                            make_grasp(b)
                    except GeometryError as e:
                        r.err("load.attachments_frd_m", str(e))
                        b = None
    if len(r.errors) > n_err or any(v is None for v in (mass, J, pos, att, b)):
        return None
    return LoadConfig(mass_kg=float(mass), inertia_kgm2=J, position_ned_m=pos, attitude_rpy_deg=att,
                      attachments_frd_m=b, drag_area_m2=float(drag))


def _parse_cables(r: _Reader, d: Any, n: int | None) -> CableConfig | None:
    n_err = len(r.errors)
    d = r.section(d, "cables", ("length_m", "stiffness_n_per_m", "damping_ns_per_m"), ("rest_length", "line", "elastic"))
    if d is None:
        return None
    k = r.number(d, "stiffness_n_per_m", "cables", ge=1e-3, le=1e8)
    c = r.number(d, "damping_ns_per_m", "cables", ge=0, le=1e6)
    rest = r.string(d, "rest_length", "cables", default="given")
    if rest is not None and rest not in REST_LENGTHS:
        r.err("cables.rest_length", f"must be one of {', '.join(REST_LENGTHS)}, got {rest!r}")
    length, rng = None, None
    if "length_m" in d:
        v = d["length_m"]
        if isinstance(v, dict):
            sub = r.section(v, "cables.length_m", ("min", "max"))
            if sub is not None:
                lo = r.number(sub, "min", "cables.length_m", gt=0, le=1e4)
                hi = r.number(sub, "max", "cables.length_m", gt=0, le=1e4)
                if lo is not None and hi is not None:
                    if lo > hi:
                        r.err("cables.length_m", f"min ({lo:g}) must not exceed max ({hi:g})")
                    else:
                        rng = (float(lo), float(hi))
        elif isinstance(v, list):
            arr = r.vector(v, "cables.length_m", size=None)
            if arr is not None:
                if n is not None and len(arr) != n:
                    r.err("cables.length_m", f"has {len(arr)} lengths but the load has {n} attachments")
                elif np.any(arr <= 0):
                    r.err("cables.length_m", "every length must be > 0")
                else:
                    length = arr
        else:
            x = r.number(d, "length_m", "cables", gt=0, le=1e4)
            if x is not None and n is not None:
                length = np.full(n, float(x))
    line = d.get("line", {})
    line = None if line in ("none", None) else _parse_dataclass(r, line, "cables.line", DEFAULT_LINE)
    if line is not None and line.mass_kg_per_m <= 0:
        r.err("cables.line.mass_kg_per_m", "must be > 0: a line with weight and drag has mass (`line: none` for a massless one)")
    elastic = d.get("elastic", {})
    elastic = None if elastic in ("none", None) else _parse_dataclass(r, elastic, "cables.elastic", DEFAULT_ELASTIC)
    if line is None and elastic is not None and "elastic" in d:
        r.err("cables.elastic", "an elastic without a line is not modelled: give a line, or `elastic: none` with `line: none`")
    if line is not None and elastic is None and d.get("elastic", {}) in ("none", None):
        r.err("cables.elastic", "a line needs its in-line elastic (the simulator and the plan take the line's "
                                "compliance as the elastic's, cut to give stiffness_n_per_m); say `line: none` for a massless line")
    if len(r.errors) > n_err or k is None or c is None or (length is None and rng is None):
        return None
    return CableConfig(length_m=length, length_range_m=rng, stiffness_n_per_m=float(k), damping_ns_per_m=float(c), rest_length=rest,
                       line=line, elastic=elastic)


def _cables_as_flown(r: _Reader, cables: CableConfig | None, ideal: bool, method: str) -> CableConfig | None:
    """The cables as the mission's world flies them (straight and massless in the ideal world),
    their elastic cut to the stiffness (checked against the lines), pretensioned for method
    paper only."""
    if cables is not None and ideal:
        cables = dataclasses.replace(cables, line=None, elastic=None)
    if cables is not None and cables.line is not None and cables.elastic is not None:
        lengths = cables.length_m if cables.length_m is not None else np.array(cables.length_range_m)
        try:
            elastic_length_m(cables.stiffness_n_per_m, lengths, cables.line, cables.elastic)
        except ValueError as e:
            r.err("cables.stiffness_n_per_m", str(e))
    if cables is not None and cables.rest_length == "pretensioned" and method != "paper":
        r.err("cables.rest_length", "pretensioned is only for method paper: a fixed-wing plan already places each hook "
                                    "so that its line carries the planned tension")
    return cables


def _parse_aircraft(r: _Reader, d: Any) -> AircraftConfig | None:
    req = ("model", "airspeed_min_mps", "airspeed_max_mps", "bank_max_deg", "flight_path_angle_max_deg",
           "tension_max_n", "separation_min_m", "altitude_min_agl_m")
    n_err = len(r.errors)
    d = r.section(d, "aircraft", req, ("tension_min_n", "mass_kg", "excess_thrust_max_mps2", "braking_max_mps2", "propulsion_reserve"))
    if d is None:
        return None
    model = r.string(d, "model", "aircraft")
    if model is not None and model not in available_models():
        have = ", ".join(available_models()) or "none"
        r.err("aircraft.model", f"no aircraft model {model!r} on the aircraft search path (available: {have}; "
                                f"searched {', '.join(str(p) for p in search_path())})")
        model = None
    vmin = r.number(d, "airspeed_min_mps", "aircraft", gt=0, le=100)
    vmax = r.number(d, "airspeed_max_mps", "aircraft", gt=0, le=150)
    if vmin is not None and vmax is not None and vmin >= vmax:
        r.err("aircraft.airspeed_min_mps", f"must be below airspeed_max_mps ({vmin:g} >= {vmax:g})")
    bank = r.number(d, "bank_max_deg", "aircraft", gt=0, lt=80)
    fpa = r.number(d, "flight_path_angle_max_deg", "aircraft", gt=0, lt=45)
    tmax = r.number(d, "tension_max_n", "aircraft", gt=0, le=1e5)
    tmin = r.number(d, "tension_min_n", "aircraft", default=None, ge=0)
    if tmin is not None and tmax is not None and tmin >= tmax:
        r.err("aircraft.tension_min_n", f"must be below tension_max_n ({tmin:g} >= {tmax:g})")
    sep = r.number(d, "separation_min_m", "aircraft", gt=0, le=1e4)
    alt = r.number(d, "altitude_min_agl_m", "aircraft", ge=0, le=1e4)
    mass = r.number(d, "mass_kg", "aircraft", default=None, ge=1e-2, le=1e4)
    figures = None
    if model is not None and len(r.errors) == n_err:
        try:
            figures = model_figures(model)
        except AircraftModelError as e:
            r.err("aircraft.model", f"cannot read the model's figures: {e}")
    if mass is None and figures is not None:
        mass = figures.mass_kg
    if figures is not None and vmin is not None and vmin <= figures.stall_speed_mps:
        r.err("aircraft.airspeed_min_mps", f"must be above the model's stall speed, {figures.stall_speed_mps:g} m/s (figures.yaml), got {vmin:g}")
    if figures is not None and vmax is not None and vmax > figures.max_level_speed_mps:
        r.err("aircraft.airspeed_max_mps", f"must not exceed the model's top level speed, {figures.max_level_speed_mps:g} m/s (figures.yaml), got {vmax:g}")
    reserve = r.number(d, "propulsion_reserve", "aircraft", default=AircraftConfig.propulsion_reserve, ge=0, lt=1)
    keep = 1.0 - (reserve if reserve is not None else 0.0)
    thrust, thrust_full = _airspeed_limit(r, d, "excess_thrust_max_mps2", figures, "excess_thrust_by_airspeed_mps2", keep)
    brake, brake_full = _airspeed_limit(r, d, "braking_max_mps2", figures, "braking_by_airspeed_mps2", keep)
    if len(r.errors) > n_err:
        return None
    return AircraftConfig(model=model, airspeed_min_mps=float(vmin), airspeed_max_mps=float(vmax), bank_max_deg=float(bank),
                          flight_path_angle_max_deg=float(fpa), tension_max_n=float(tmax), separation_min_m=float(sep),
                          altitude_min_agl_m=float(alt), tension_min_n=float(0.1 * tmax if tmin is None else tmin),
                          mass_kg=float(mass), excess_thrust_max_mps2=thrust, braking_max_mps2=brake,
                          propulsion_reserve=float(reserve), excess_thrust_full_mps2=thrust_full, braking_full_mps2=brake_full,
                          stall_floor_mps=STALL_MARGIN * figures.stall_speed_mps if figures is not None else 0.0)


def _airspeed_limit(r: _Reader, d: dict, key: str, figures, figure: str,
                    keep: float) -> tuple[AirspeedLimit | None, AirspeedLimit | None]:
    """(the limit, the model's whole figure): a number (flat) or a mapping {airspeed_mps: value},
    with no whole figure (the mission's limit is its own), or, when absent, the model's figure
    times `keep` (1 - the propulsion reserve) beside the figure itself (what a vertical gust draws
    on: TrackingBudget.updraft_mps)."""
    p = f"aircraft.{key}"
    if key not in d:
        pairs = getattr(figures, figure, ()) if figures is not None else ()
        if figures is not None and not pairs:
            r.err(p, f"missing, and the aircraft model states no {figure} in its figures.yaml")
        if not pairs:
            return None, None
        v = tuple(a for a, _ in pairs)
        return AirspeedLimit(v, tuple(keep * x for _, x in pairs)), AirspeedLimit(v, tuple(x for _, x in pairs))
    return _given_limit(r, d, key, p), None


def _given_limit(r: _Reader, d: dict, key: str, p: str) -> AirspeedLimit | None:
    """The mission's own limit at aircraft.<key> (p): a number (flat) or a mapping {airspeed_mps: value}."""
    v = d[key]
    if isinstance(v, dict):
        pairs = []
        for a, x in v.items():
            speed = _number_or_numeric_string(a)  # JSON (a plan file) turns numeric keys into strings
            if speed is None or isinstance(x, bool) or not isinstance(x, (int, float)):
                r.err(p, f"must map airspeeds (m/s) to limits (m/s^2), e.g. {{14: 4.8, 25: 0.9}}; got {a!r}: {_kind(x)}")
                return None
            pairs.append((speed, float(x)))
        pairs.sort()
        if not pairs or any(not (math.isfinite(a) and math.isfinite(x)) or a <= 0 or x <= 0 for a, x in pairs):
            r.err(p, "every airspeed and every limit must be finite and > 0")
            return None
        if any(b - a < 0.1 for (a, _), (b, _) in zip(pairs, pairs[1:])):
            r.err(p, "airspeeds must be at least 0.1 m/s apart")
            return None
        return AirspeedLimit(tuple(a for a, _ in pairs), tuple(x for _, x in pairs))
    x = r.number(d, key, "aircraft", gt=0)
    return None if x is None else AirspeedLimit((1.0,), (float(x),))
