"""A mission file read into a Mission: load_mission and parse_mission, which reads the
sections one by one (each section's own function, in bodies, world and operation) and then
raises one InputError listing every problem; in_world (the mission in another world) and
planning_source (what of a mission's YAML a plan depends on)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..carriers.sensing import LoadSensorConfig
from ..errors import InputError
from ..files import parse_yaml, read_text
from ..physics.geodesy import GeodeticOrigin
from .bodies import _cables_as_flown, _parse_aircraft, _parse_cables, _parse_load
from .config import WORLDS, DesignConfig, FlightConfig, Mission
from .operation import _budget_in_air, _parse_design, _parse_flight, _parse_route
from .reader import _kind, _Reader
from .world import _parse_wind, _parse_world


def planning_source(source: dict) -> dict:
    """What a plan depends on in a mission's YAML: everything but how it is flown (the flight
    section, the load's sensing and its control), as it reads back from JSON (a plan file keeps
    it that way: mapping keys become strings)."""
    d = {k: v for k, v in json.loads(json.dumps(source, sort_keys=True)).items()
         if k not in ("flight", "load_sensors", "load_control")}
    d.setdefault("world", "realistic")  # a mission without the key is in the default world
    return d


def load_mission(path: str | Path, world: str | None = None) -> Mission:
    """Read and validate a mission file; raises InputError listing every problem. world: fly it
    in that world instead of its own (`--world`; the ideal world does not check the lines)."""
    path = Path(path)
    text = read_text(path, "mission file")
    data = parse_yaml(text, path)
    if world is not None and isinstance(data, dict):
        data = _with_world(data, world)
    return parse_mission(data)


def _with_world(data: dict, world: str) -> dict:
    """A mission's YAML flown in `world` (`--world`)."""
    if world not in WORLDS:
        raise InputError(f"--world: must be one of {', '.join(WORLDS)}, got {world!r}")
    return {**data, "world": world}


def parse_mission(data: Any) -> Mission:
    """Validate a mission already parsed from YAML (a dict) into a Mission."""
    r = _Reader()
    if not isinstance(data, dict):
        raise InputError(f"the mission must be a mapping of keys (name, seed, origin, load, ...), got {_kind(data)}")
    top = r.section(data, "", ("name", "seed", "origin", "load", "cables", "aircraft"),
                    ("wind", "design", "flight", "world", "sensors", "model_error", "air", "load_sensors", "load_control", "route"))
    name = _parse_name(r, top)
    seed = r.number(top, "seed", "", integer=True, ge=0)
    origin = _parse_origin(r, top["origin"]) if "origin" in top else None
    load = _parse_load(r, top.get("load")) if "load" in top else None
    n = load.n if load is not None else None
    cables = _parse_cables(r, top.get("cables"), n) if "cables" in top else None
    aircraft = _parse_aircraft(r, top.get("aircraft")) if "aircraft" in top else None
    wind = _parse_wind(r, top["wind"]) if "wind" in top else np.zeros(3)
    design, budget_overrides = _parse_design(r, top["design"]) if "design" in top else (DesignConfig(), {})
    flight = _parse_flight(r, top["flight"], n) if "flight" in top else FlightConfig()
    world, sensors, model_error, air, load_sensors = _parse_world(r, top)
    load_control = _parse_load_control(r, top.get("load_control", "off"))
    cables = _cables_as_flown(r, cables, world == "ideal", design.method)
    route = _parse_route(r, top["route"]) if "route" in top else None
    if r.errors:
        raise InputError(r.errors)
    design = _budget_in_air(design, budget_overrides, air, wind, load, cables)
    return Mission(name=name, seed=int(seed), origin=origin, load=load, cables=cables, aircraft=aircraft,
                   wind_ned_mps=wind, design=design, flight=flight, source=data, world=world, sensors=sensors,
                   model_error=model_error, air=air, load_sensors=load_sensors or LoadSensorConfig(), load_control=load_control,
                   route=route)


def _parse_name(r: _Reader, top: dict) -> str | None:
    """name: a plain name (it names the output folder)."""
    name = r.string(top, "name", "")
    if name is not None and (name in (".", "..") or any(c in name for c in "/\\\0") or len(name) > 100):
        r.err("name", f"must be a plain name (it names the output folder): no path separators or NUL, at most 100 characters, got {name!r}")
    return name


def _parse_origin(r: _Reader, v: Any) -> GeodeticOrigin | None:
    """origin: {lat_deg, lon_deg, alt_m}, the local NED frame's origin (WGS-84 deg, m above MSL)."""
    o = r.section(v, "origin", ("lat_deg", "lon_deg", "alt_m"))
    if o is None:
        return None
    lat = r.number(o, "lat_deg", "origin", ge=-90, le=90)
    lon = r.number(o, "lon_deg", "origin", ge=-180, le=180)
    alt = r.number(o, "alt_m", "origin", ge=-500, le=9000)
    if None not in (lat, lon, alt):
        return GeodeticOrigin(float(lat), float(lon), float(alt))
    return None


def _parse_load_control(r: _Reader, lc: Any) -> bool:
    """load_control: on or off (the team correcting its orbits from the load's measured pose)."""
    if not (isinstance(lc, bool) or (isinstance(lc, str) and lc in ("on", "off"))):  # YAML 1.1 reads a bare on / off as true / false
        r.err("load_control", f"must be on or off, got {lc!r}")
    return lc in ("on", True)


def in_world(m: Mission, world: str | None) -> Mission:
    """The mission in `world` (`--world`: "realistic" or "ideal"; None: the mission's own). The
    ideal world is the same mission with perfect sensing, the plant's own model, no turbulence
    or gusts and straight massless lines; a plan made in it says so (its embedded mission does)."""
    if world is None or world == m.world:
        return m
    return parse_mission(_with_world(m.source, world))
