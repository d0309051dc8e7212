"""The world a mission is flown in: which world (WORLDS), the steady wind (NED, m/s), the
carriers' sensors, the autopilot's model error, the air's turbulence and gusts and the load's own
sensing. The ideal world checks the realistic world's blocks all the same, then sets them aside."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import numpy as np

from ..carriers.model_error import ModelErrorConfig
from ..carriers.sensing import LoadSensorConfig, SensorConfig
from ..physics.air import AirConfig, GustConfig
from .config import DEFAULT_TURBULENCE, SENSOR_PRESETS, WORLDS
from .reader import _kind, _parse_dataclass, _Reader


def _parse_world(r: _Reader, top: dict) -> tuple[str | None, SensorConfig | None, ModelErrorConfig | None, AirConfig,
                                                LoadSensorConfig]:
    """world, sensors, model_error, air, load_sensors: the simulated world and its blocks (world
    None when it is not one of WORLDS)."""
    world = r.string(top, "world", "", default="realistic")
    if world is not None and world not in WORLDS:
        r.err("world", f"must be one of {', '.join(WORLDS)}, got {world!r}")
        world = None
    ideal = world == "ideal"
    sensors = _parse_sensors(r, top.get("sensors", "rtk"))
    me = top.get("model_error", {})
    model_error = None if me in ("none", None) else _parse_dataclass(r, me, "model_error", ModelErrorConfig())
    air = _parse_air(r, top.get("air", {}))
    load_sensors = _parse_dataclass(r, top.get("load_sensors", {}), "load_sensors", LoadSensorConfig())
    if ideal:  # the laboratory world: the realistic world's blocks checked all the same, then set aside
        sensors, model_error, air, load_sensors = None, None, AirConfig(None, None), LoadSensorConfig.perfect()
    return world, sensors, model_error, air, load_sensors


def _parse_wind(r: _Reader, d: Any) -> np.ndarray:
    """wind: {ned_mps}: the steady wind (NED, m/s), at most 20 m/s (a mission without it: still air)."""
    wind = np.zeros(3)
    wd = r.section(d, "wind", ("ned_mps",))
    if wd is not None and "ned_mps" in wd:
        v = r.vector(wd["ned_mps"], "wind.ned_mps")
        if v is not None:
            if np.linalg.norm(v) > 20.0:
                r.err("wind.ned_mps", f"a {np.linalg.norm(v):.1f} m/s wind is beyond any small fixed-wing carrier (limit 20 m/s)")
            wind = v
    return wind


def _parse_sensors(r: _Reader, v: Any) -> SensorConfig | None:
    """sensors: a preset name (rtk, gnss, ideal) or a mapping of overrides on a preset
    (`preset: gnss` picks which, rtk by default)."""
    if v == "ideal":
        return None
    if isinstance(v, str):
        if v not in SENSOR_PRESETS:
            r.err("sensors", f"must be one of {', '.join([*SENSOR_PRESETS, 'ideal'])} or a mapping, got {v!r}")
            return None
        return SENSOR_PRESETS[v]()
    if not isinstance(v, dict):
        r.err("sensors", f"must be a preset name or a mapping, got {_kind(v)}")
        return None
    preset = v.get("preset", "rtk")
    if not isinstance(preset, str) or preset not in SENSOR_PRESETS:
        r.err("sensors.preset", f"must be one of {', '.join(SENSOR_PRESETS)} (for perfect sensing: `sensors: ideal`), got {_kind(preset)}")
        return None
    return _parse_dataclass(r, {k: x for k, x in v.items() if k != "preset"}, "sensors", SENSOR_PRESETS[preset]())


def _parse_air(r: _Reader, v: Any) -> AirConfig:
    """air: {turbulence: mapping | none, gust: mapping | none}; turbulence defaults to
    DEFAULT_TURBULENCE (the intensity of the mission's mean wind), no gust."""
    if v in ("none", None):
        return AirConfig(None, None)
    d = r.section(v, "air", (), ("turbulence", "gust"))
    if d is None:
        return AirConfig(DEFAULT_TURBULENCE, None)
    turb = d.get("turbulence", {})
    if isinstance(turb, dict) and turb.get("severity", "wind") != "wind" and turb.get("wind_at_20ft_mps") is not None:
        r.err("air.turbulence", f"names its intensity twice: severity {turb['severity']!r} and wind_at_20ft_mps "
                                f"{turb['wind_at_20ft_mps']!r} (give one)")
        turb = {k: v for k, v in turb.items() if k != "wind_at_20ft_mps"}
    turb = None if turb in ("none", None) else _parse_dataclass(r, turb, "air.turbulence", DEFAULT_TURBULENCE)
    gust = d.get("gust")
    if gust in ("none", None):
        return AirConfig(turb, None)
    names = tuple(f.name for f in fields(GustConfig))
    g = r.section(gust, "air.gust", names)
    if g is None or any(k not in g for k in names):
        return AirConfig(turb, None)
    vals = [r.number(g, k, "air.gust", ge=0, le=3600) for k in names[:-1]]
    vel = r.vector(g["velocity_ned_mps"], "air.gust.velocity_ned_mps")
    if vel is not None and np.linalg.norm(vel) > 15.0:
        r.err("air.gust.velocity_ned_mps", f"a {np.linalg.norm(vel):.1f} m/s gust is beyond what a small carrier survives (limit 15 m/s)")
        vel = None
    if vel is None or any(v is None for v in vals):
        return AirConfig(turb, None)
    return AirConfig(turb, GustConfig(*map(float, vals), tuple(float(x) for x in vel)))
