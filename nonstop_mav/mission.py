"""Mission files (YAML): parsing and validation into a frozen Mission.

Every problem in a file is reported as one line naming the key path and the reason
(`load.mass_kg: must be > 0, got -2`); all of them are collected before raising one
InputError, so a user fixes a file in one pass.
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import PchipInterpolator

from .carriers.model_error import ModelErrorConfig
from .carriers.models import AircraftModelError, available_models, model_figures, search_path
from .carriers.sensing import LoadSensorConfig, SensorConfig
from .errors import InputError
from .files import parse_yaml, read_text
from .mavlink.dialects import DIALECTS
from .mavlink.conventions import GCS_DEFAULT, LOAD_SYSID, SETPOINT_RATE_HZ_DEFAULT, parse_udp_endpoint
from .paper.geometry import GeometryError, Lemma1Warning, make_grasp
from .physics.air import AirConfig, GustConfig, TurbulenceConfig, dryden_parameters
from .physics.geodesy import GeodeticOrigin
from .physics.line import ElasticSpec, LineSpec, elastic_length_m
from .physics.rotations import euler_to_R

METHODS = ("fixed-wing", "paper")
REST_LENGTHS = ("given", "pretensioned")
WORLDS = ("realistic", "ideal")
"""The simulated world: "realistic" (the default: sensors and an onboard estimator, model error,
turbulence, lines with weight and drag) or "ideal" (the laboratory world, for comparison:
perfect sensing, the plant's own model, the steady wind only, straight massless lines)."""
SENSOR_PRESETS = {"rtk": SensorConfig.rtk, "gnss": SensorConfig.gnss}

DEFAULT_LINE = LineSpec(diameter_m=0.0003, mass_kg_per_m=5.5e-5, axial_stiffness_n=2900.0, axial_damping_ns=1.8,
                        cd_normal=1.1, cd_tangential=0.01)
"""The line of a mission that names none: 0.3 mm UHMWPE (Dyneema) braid. Why this one: drag
and weight grow with the diameter and both are first-order here (100 m swept at 18 m/s drags
about 15 N at 2 mm, 3.6 N at 0.5 mm, 2.2 N at 0.3 mm), and the line's bow under its drag is
what turbulence works on: a gust that changes the drag changes the bow, the bow the chord, and
the chord the elastic's stretch. Measured on n5 in light turbulence (benchmarks/world_ablation.py
rows, 1.5 periods): on 0.5 mm line the elastic dropped to 0.15 N and the load was lost (0.48 m,
13 deg RMS); on 0.3 mm it held (0.36 m, 8.9 deg, tensions 4.9-11 N). Figures: fibre density
0.97 g/cm^3 with a braid filling ~80 % of its circle -> 0.055 g/m; EA ~ 2.9 kN, half of what
the fibres' 109-132 GPa would give (DSM Dyneema SK75 fact sheet), since a braid stretches more
than its fibres; breaking load (fibre tenacity ~3.5 N/tex at ~55 tex, braid efficiency ~65 %)
~ 125 N, 9 times the largest planned tension; axial damping 1.8 N s per unit strain rate, a
light structural damping that keeps the lumped chain's axial modes from ringing; Cn 1.1
(kite-power tether models use 1.0-1.2), skin friction 0.01."""

DEFAULT_ELASTIC = ElasticSpec(stiffness_length_n=25.0, damping_length_ns=7.0, mass_kg_per_m=0.007, diameter_m=0.003)
"""The in-line elastic of a mission that names none: 3 mm shock cord at the load end, cut to the
length that gives the mission's cables.stiffness_n_per_m (about 4.2 m for 5 N/m on 100 m of the
default line, stretched 2.3 m at 14 N: 56 % strain, inside a shock cord's working range). Why:
the soft line is what keeps a carrier's metre of tracking error from yanking the load (today's
missions plan with 5 N/m), and no line is that soft by itself (100 m of the braid is 29 N/m).
Figures: EA 25 N (a 3 mm cord doubles its length at about 25 N), 7 g/m, and damping 7 N s per
unit strain rate (1.7 N s/m on a 4.2 m piece, about the 1.5 N s/m the missions' cables were flown with)."""


MAX_TEAM = LOAD_SYSID - 1
"""The largest team: carrier i is MAVLink system i + 1, below the load node's system id (the
streamer is 245 and ground stations 255, so ids, not ports, set the limit)."""


@dataclass(frozen=True)
class LoadConfig:
    """The rigid load. inertia_kgm2 is the 3x3 tensor about the CoM in the load FRD frame."""

    mass_kg: float
    inertia_kgm2: np.ndarray
    position_ned_m: np.ndarray
    attitude_rpy_deg: np.ndarray
    attachments_frd_m: np.ndarray
    drag_area_m2: float = 0.0  # C_D * A for the load's own drag (0: none)

    @property
    def n(self) -> int:
        return self.attachments_frd_m.shape[0]

    @property
    def R_ned_from_frd(self) -> np.ndarray:
        return euler_to_R(*np.radians(self.attitude_rpy_deg))


@dataclass(frozen=True)
class CableConfig:
    """Cables: unstretched length per carrier, or a range the designer may choose from.

    rest_length: "given" flies length_m as the rest length literally; "pretensioned" (only
    meaningful for a plan that ignores stretch, method paper) shortens each line by its
    planned phase-0 tension over k, so the planned length carries the planned tension at the
    start and the stretch offset the paper discusses is hidden.
    """

    length_m: np.ndarray | None  # (n,) fixed rest lengths, or None with a range
    length_range_m: tuple[float, float] | None
    stiffness_n_per_m: float
    damping_ns_per_m: float
    rest_length: str = "given"
    line: LineSpec | None = None  # the line's material (None: straight and massless, the ideal world)
    elastic: ElasticSpec | None = None  # the in-line elastic at the load end, cut to give stiffness_n_per_m


@dataclass(frozen=True)
class AirspeedLimit:
    """A limit that depends on airspeed, given at airspeeds_mps (one point: a flat limit).

    In between it is the monotone cubic through the points (PCHIP: it never overshoots, so a
    positive table stays positive), held at the end values beyond them: smooth enough that the
    margins built on it stay smooth functions of the orbit phase, as the certified minima need.
    """

    airspeeds_mps: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self):
        v, x = np.asarray(self.airspeeds_mps, float), np.asarray(self.values, float)
        fit = PchipInterpolator(v, x, extrapolate=False) if len(v) > 1 else None
        object.__setattr__(self, "_fit", fit)
        object.__setattr__(self, "_range", (float(v.min()), float(v.max())))

    def at(self, airspeed_mps):
        if self._fit is None:
            return np.full_like(np.asarray(airspeed_mps, float), self.values[0])
        return self._fit(np.clip(airspeed_mps, *self._range))


@dataclass(frozen=True)
class AircraftConfig:
    """Operating limits of one carrier type; airspeed_min_mps already includes the stall margin.

    excess_thrust_max_mps2 and braking_max_mps2 bound the along-track specific force the
    propulsion must supply ((thrust - drag) / m): at most the excess thrust, at least minus the
    braking, each as a function of airspeed. By default they are the model's own figures less
    propulsion_reserve, the share kept back for the autopilot's corrections: 45 % by default,
    which at the X8's cruise speed leaves the braking (1.75 m/s^2 available) at the 1.0 m/s^2
    the shipped missions were planned and flown with before the model's propeller covered
    windmilling.
    """

    model: str
    airspeed_min_mps: float
    airspeed_max_mps: float
    bank_max_deg: float
    flight_path_angle_max_deg: float
    tension_max_n: float
    separation_min_m: float
    altitude_min_agl_m: float
    tension_min_n: float
    mass_kg: float
    excess_thrust_max_mps2: AirspeedLimit  # (max thrust - drag) / m: climbing and speeding up
    braking_max_mps2: AirspeedLimit  # (drag - lowest thrust) / m: how fast it can shed energy
    propulsion_reserve: float = 0.45
    stall_floor_mps: float = 0.0  # the autopilot's stall margin, 1.15 x the model's stall speed (0: unknown)


@dataclass(frozen=True)
class TrackingBudget:
    """How far from its plan each carrier may fly while every limit must still hold: its hook
    along_cable_m along its cable and across_cable_m across it (m), its airspeed against the mean
    wind airspeed_mps off the planned one (m/s), its bank bank_deg beyond the planned one (deg).

    The defaults are of_air: what the X8 carriers with the designed guidance (docs/guidance.md)
    measurably fly in the mission's air, with headroom. along_cable_m 0.26 holds the load
    controller's moves (their limit) and the carriers' own error (0.03-0.05 m at worst in the
    light breeze, benchmarks/tracking_budget.py); across_cable_m 0.45 (0.04-0.09 m measured up
    to sigma_u 0.6 m/s); airspeed_mps 0.13 against the mean wind (0.05-0.06 m/s: gusts are the
    air's, not the tracking's, judged against the stall margin instead, GUST_SIGMAS); bank_deg the
    bank the guidance spends beyond the plan on gusts, 3 + 7 sigma_u deg (measured 3.2 deg in calm
    air, 5.0 at sigma_u 0.29, 6.4 at 0.56, 11.6 at 1.1 m/s).
    "nominal" (all zero) is the orbit itself, for comparison. check_orbit holds the plan to it;
    the designer plans for it (a plan it cannot keep is refused, with advice)."""

    along_cable_m: float = 0.26
    across_cable_m: float = 0.45
    airspeed_mps: float = 0.13
    bank_deg: float = 3.0
    gust_mps: float = 0.0  # the gust (m/s) below the planned airspeed the stall margin must still cover

    @staticmethod
    def nominal() -> "TrackingBudget":
        return TrackingBudget(0.0, 0.0, 0.0, 0.0)

    @staticmethod
    def of_air(sigma_u_mps: float) -> "TrackingBudget":
        """The budget in air of horizontal turbulence sigma_u_mps (m/s, at the team's height)."""
        s = float(sigma_u_mps)
        return TrackingBudget(bank_deg=round(3.0 + BANK_DEG_PER_SIGMA * s, 2), gust_mps=round(GUST_SIGMAS * s, 3))


BANK_DEG_PER_SIGMA = 7.0
"""The bank (deg) the designed guidance spends beyond the plan per m/s of the air's sigma_u, at
worst over a flight (TrackingBudget.of_air)."""
STALL_MARGIN = 1.15
"""The autopilot's airspeed floor over the model's stall speed (carriers.jsbsim_carrier's default
autopilot limits)."""
GUST_SIGMAS = 4.0
"""A gust the plan allows for: this many sigma_u below the planned airspeed, the instantaneous
airspeed must keep the autopilot's stall margin (1.15 times the stall speed)."""


def air_sigma_u_mps(air: AirConfig, wind_ned_mps, height_m: float) -> float:
    """The air's horizontal turbulence sigma (m/s) at height_m (m above ground): MIL-F-8785C's
    sigma_u of its resolved intensity (0 without turbulence)."""
    t = air.turbulence
    if t is None or t.model == "none":
        return 0.0
    return float(dryden_parameters(height_m, t.resolved(wind_ned_mps, height_m).w20_mps)[0][0])


def planning_height_m(load: "LoadConfig", cables: "CableConfig") -> float:
    """Where the plan takes the air's intensity before it knows the orbit (m above ground): the
    load's height plus 0.7 of the mean cable length (lines about 45 deg up)."""
    L = cables.length_m if cables.length_m is not None else np.asarray(cables.length_range_m, float)
    return float(-load.position_ned_m[2] + 0.7 * float(np.mean(L)))


@dataclass(frozen=True)
class DesignConfig:
    """method: "fixed-wing" (the designer) or "paper" (the paper's linear solution);
    period_s (method paper only): the orbit period in s, or "airspeed" for the uniform time
    law whose geometric-mean carrier speed is mid-band; None: the paper's 2 pi s."""

    method: str = "fixed-wing"
    harmonics: int | None = None  # lambda(s) harmonics; None: chosen by the designer
    time_law_harmonics: int = 2
    tilt_sensitivity_max_deg_per_m: float = 60.0  # load tilt per metre of carrier error along a cable
    period_s: float | str | None = None
    tracking_budget: TrackingBudget = TrackingBudget()
    tracking_budget_source: str = "air"  # "air": TrackingBudget.of_air for the mission's air; "mission": as written; "nominal"


@dataclass(frozen=True)
class FailsafeSpec:
    """The companions' cooperative failsafe (carriers/companion.py): takeover_s of ground-link
    silence before a companion flies the plan itself, hold_s of that before the team's safe
    action, which lowers the formation by descent_m ("floor": as far as the carriers' altitude
    floor allows, less 2 m) at descent_mps."""

    takeover_s: float = 0.25
    hold_s: float = 60.0
    descent_m: float | str = "floor"
    descent_mps: float = 0.5


@dataclass(frozen=True)
class SafetySpec:
    """The load's safety envelope: beyond either error (anywhere in the flight) the load is lost."""

    load_position_error_max_m: float = 2.0
    load_attitude_error_max_deg: float = 30.0


@dataclass(frozen=True)
class FlightConfig:
    """duration_s, setpoint_rate_hz; carriers, gcs: MAVLink connection strings; signing: the
    team's key file, "auto" (the file given by `fly --signing`, else a new key for the flight) or
    "off"; failsafe and safety: see FailsafeSpec and SafetySpec; dialect: the flight stack the
    carriers speak and fly, "generic", "px4" or "ardupilot" (mavlink/dialects.py)."""

    duration_s: float = 120.0
    setpoint_rate_hz: float = SETPOINT_RATE_HZ_DEFAULT
    carriers: tuple[str, ...] | None = None  # MAVLink connection strings, one per carrier
    gcs: str | None = GCS_DEFAULT
    signing: str = "auto"
    failsafe: FailsafeSpec = FailsafeSpec()
    safety: SafetySpec = SafetySpec()
    dialect: str = "generic"


@dataclass(frozen=True)
class RouteLeg:
    """One leg of a route. kind "hold": the load held still for duration_s (or periods of the
    hold's orbit); kind "move": the load carried by by_ned_m (NED, m) at speed_mps over ground
    ("max": the fastest the plan can carry it), starting and ending at rest."""

    kind: str
    duration_s: float | None = None
    periods: float | None = None
    by_ned_m: np.ndarray | None = None
    speed_mps: float | str | None = None


@dataclass(frozen=True)
class RouteConfig:
    """The load's route (planner.route): legs in order, the load's largest acceleration over
    ground while the team speeds up or slows down (m/s^2), and the fewest orbit periods a
    transition between two legs' orbits takes."""

    legs: tuple[RouteLeg, ...]
    accel_max_mps2: float = 0.1
    transition_periods_min: float = 2.0


@dataclass(frozen=True)
class Mission:
    name: str
    seed: int
    origin: GeodeticOrigin
    load: LoadConfig
    cables: CableConfig
    aircraft: AircraftConfig
    wind_ned_mps: np.ndarray
    design: DesignConfig
    flight: FlightConfig
    source: dict = field(default_factory=dict, repr=False, compare=False)  # the parsed YAML
    world: str = "realistic"
    sensors: SensorConfig | None = None  # None: perfect sensing
    model_error: ModelErrorConfig | None = None  # None: the autopilot's model is the plant
    air: AirConfig = AirConfig(None, None)  # turbulence and gusts over the steady wind
    load_sensors: LoadSensorConfig = LoadSensorConfig.perfect()  # the load's own pose sensing
    load_control: bool = False  # the team corrects its orbits from the load's measured pose (control.load)
    route: RouteConfig | None = None  # None: one hold at load.position_ned_m

    @property
    def n(self) -> int:
        return self.load.n


class _Reader:
    """Collects one line per problem while walking the YAML tree."""

    def __init__(self) -> None:
        self.errors: list[str] = []

    def err(self, path: str, msg: str) -> None:
        self.errors.append(f"{path}: {msg}")

    def section(self, d: Any, path: str, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict | None:
        if not isinstance(d, dict):
            self.err(path, f"must be a mapping, got {_kind(d)}")
            return None
        for k in d:
            if k not in required and k not in optional:
                self.err(f"{path}.{k}" if path else str(k), f"unknown key (expected one of: {', '.join(required + optional)})")
        for k in required:
            if k not in d:
                self.err(f"{path}.{k}" if path else k, "missing")
        return d

    def number(self, d: dict, key: str, path: str, *, default: Any = ..., gt=None, ge=None, lt=None, le=None, integer=False):
        p = f"{path}.{key}" if path else key
        if key not in d:
            return None if default is ... else default
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.err(p, f"must be {'an integer' if integer else 'a number'}, got {_kind(v)}")
            return None
        if integer and not isinstance(v, int):
            self.err(p, f"must be an integer, got {v!r}")
            return None
        if not math.isfinite(v):
            self.err(p, f"must be finite, got {v!r}")
            return None
        for bound, ok, word in ((gt, lambda: v > gt, ">"), (ge, lambda: v >= ge, ">="), (lt, lambda: v < lt, "<"), (le, lambda: v <= le, "<=")):
            if bound is not None and not ok():
                shown = repr(bound) if bound == round(bound, 4) else f"{bound:.4g}"  # 1/3 as 0.3333
                self.err(p, f"must be {word} {shown}, got {v!r}")
                return None
        return v

    def vector(self, v: Any, path: str, size: int | None = 3) -> np.ndarray | None:
        if not isinstance(v, (list, tuple)) or (size is not None and len(v) != size):
            self.err(path, f"must be a list of {size} numbers, got {_kind(v)}")
            return None
        bad = [x for x in v if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x)]
        if bad:
            self.err(path, f"must contain only finite numbers, got {bad[0]!r}")
            return None
        return np.array(v, dtype=float)

    def string(self, d: dict, key: str, path: str, default: Any = ...) -> str | None:
        p = f"{path}.{key}" if path else key
        if key not in d:
            return None if default is ... else default
        if not isinstance(d[key], str) or not d[key]:
            self.err(p, f"must be a non-empty string, got {_kind(d[key])}")
            return None
        return d[key]


def _udpout(r: _Reader, path: str, s: str) -> bool:
    """A connection string the streamer or the telemetry can send to: udpout:HOST:PORT."""
    try:
        kind, _, _ = parse_udp_endpoint(s)
    except ValueError as e:
        r.err(path, str(e))
        return False
    if kind != "udpout":
        r.err(path, f"must be udpout:HOST:PORT (nonstop-mav sends to it), got {s!r}")
        return False
    return True


def _number_or_numeric_string(v: Any) -> float | None:
    """v as a float if it is a number, or a string that is one (not a boolean); else None."""
    if isinstance(v, bool):
        return None
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return None
    return None


def _kind(v: Any) -> str:
    if v is None:
        return "nothing"
    if isinstance(v, bool):
        return f"a boolean ({v})"
    if isinstance(v, (list, tuple)):
        return f"a list of {len(v)}"
    if isinstance(v, dict):
        return "a mapping"
    if isinstance(v, str):
        return f"the string {v!r}"
    return repr(v)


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

    name = r.string(top, "name", "")
    if name is not None and (name in (".", "..") or any(c in name for c in "/\\\0") or len(name) > 100):
        r.err("name", f"must be a plain name (it names the output folder): no path separators or NUL, at most 100 characters, got {name!r}")
    seed = r.number(top, "seed", "", integer=True, ge=0)

    origin = None
    o = r.section(top.get("origin"), "origin", ("lat_deg", "lon_deg", "alt_m")) if "origin" in top else None
    if o is not None:
        lat = r.number(o, "lat_deg", "origin", ge=-90, le=90)
        lon = r.number(o, "lon_deg", "origin", ge=-180, le=180)
        alt = r.number(o, "alt_m", "origin", ge=-500, le=9000)
        if None not in (lat, lon, alt):
            origin = GeodeticOrigin(float(lat), float(lon), float(alt))

    load = _parse_load(r, top.get("load")) if "load" in top else None
    n = load.n if load is not None else None
    cables = _parse_cables(r, top.get("cables"), n) if "cables" in top else None
    aircraft = _parse_aircraft(r, top.get("aircraft")) if "aircraft" in top else None

    wind = np.zeros(3)
    if "wind" in top:
        wd = r.section(top["wind"], "wind", ("ned_mps",))
        if wd is not None and "ned_mps" in wd:
            v = r.vector(wd["ned_mps"], "wind.ned_mps")
            if v is not None:
                if np.linalg.norm(v) > 20.0:
                    r.err("wind.ned_mps", f"a {np.linalg.norm(v):.1f} m/s wind is beyond any small fixed-wing carrier (limit 20 m/s)")
                wind = v

    design = DesignConfig()
    budget_overrides: dict[str, float] = {}
    if "design" in top:
        dd = r.section(top["design"], "design", (), ("method", "harmonics", "time_law_harmonics", "tilt_sensitivity_max_deg_per_m", "period_s",
                                                         "tracking_budget"))
        if dd is not None:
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
                    if bd is not None:  # the values given; the rest from the air (below)
                        vals = {f: r.number(bd, f, "design.tracking_budget", ge=0, le=100) for f in names if f in bd}
                        if all(v is not None for v in vals.values()):
                            budget_overrides = {f: float(v) for f, v in vals.items()}
            design = DesignConfig(method=method or "fixed-wing", harmonics=h, time_law_harmonics=th if th is not None else 2,
                                  tilt_sensitivity_max_deg_per_m=float(tilt or DesignConfig.tilt_sensitivity_max_deg_per_m),
                                  period_s=period, tracking_budget=budget, tracking_budget_source=budget_source)

    flight = FlightConfig()
    if "flight" in top:
        fd = r.section(top["flight"], "flight", (), ("duration_s", "setpoint_rate_hz", "carriers", "gcs", "signing", "failsafe", "safety", "dialect"))
        if fd is not None:
            dur = r.number(fd, "duration_s", "flight", default=FlightConfig.duration_s, gt=0, le=86400)
            rate = r.number(fd, "setpoint_rate_hz", "flight", default=FlightConfig.setpoint_rate_hz, gt=0, le=500)
            carriers = None
            if "carriers" in fd:
                c = fd["carriers"]
                if not isinstance(c, list) or not all(isinstance(x, str) and x for x in c):
                    r.err("flight.carriers", f"must be a list of MAVLink connection strings, got {_kind(c)}")
                elif n is not None and len(c) != n:
                    r.err("flight.carriers", f"has {len(c)} entries but the load has {n} attachments")
                elif len(set(c)) != len(c):
                    r.err("flight.carriers", "two carriers share one connection string")
                elif all(_udpout(r, f"flight.carriers[{i}]", x) for i, x in enumerate(c)):
                    carriers = tuple(c)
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
            failsafe, safety = FailsafeSpec(), SafetySpec()
            if "failsafe" in fd:
                fs = r.section(fd["failsafe"], "flight.failsafe", (), ("takeover_s", "hold_s", "descent_m", "descent_mps"))
                if fs is not None:
                    desc = fs.get("descent_m", "floor")
                    if desc != "floor":
                        desc = r.number(fs, "descent_m", "flight.failsafe", ge=0, le=1000)
                    failsafe = FailsafeSpec(
                        takeover_s=float(r.number(fs, "takeover_s", "flight.failsafe", default=0.25, gt=0, le=0.9) or 0.25),
                        hold_s=float(r.number(fs, "hold_s", "flight.failsafe", default=60.0, ge=0, le=86400) or 0.0),
                        descent_m=desc if desc is not None else 0.0,
                        descent_mps=float(r.number(fs, "descent_mps", "flight.failsafe", default=0.5, gt=0, le=5) or 0.5))
            if "safety" in fd:
                sf = r.section(fd["safety"], "flight.safety", (), ("load_position_error_max_m", "load_attitude_error_max_deg"))
                if sf is not None:
                    safety = SafetySpec(
                        float(r.number(sf, "load_position_error_max_m", "flight.safety", default=2.0, gt=0, le=1e4) or 2.0),
                        float(r.number(sf, "load_attitude_error_max_deg", "flight.safety", default=30.0, gt=0, le=180) or 30.0))
            flight = FlightConfig(duration_s=float(dur or FlightConfig.duration_s), setpoint_rate_hz=float(rate or FlightConfig.setpoint_rate_hz),
                                  carriers=carriers, gcs=gcs, signing=signing or "auto", failsafe=failsafe, safety=safety,
                                  dialect=dialect if dialect in DIALECTS else "generic")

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
    lc = top.get("load_control", "off")
    if not (isinstance(lc, bool) or (isinstance(lc, str) and lc in ("on", "off"))):  # YAML 1.1 reads a bare on / off as true / false
        r.err("load_control", f"must be on or off, got {lc!r}")
    load_control = lc in ("on", True)
    if cables is not None and ideal:
        cables = dataclasses.replace(cables, line=None, elastic=None)
    if cables is not None and cables.line is not None and cables.elastic is not None:
        lengths = cables.length_m if cables.length_m is not None else np.array(cables.length_range_m)
        try:
            elastic_length_m(cables.stiffness_n_per_m, lengths, cables.line, cables.elastic)
        except ValueError as e:
            r.err("cables.stiffness_n_per_m", str(e))
    if cables is not None and cables.rest_length == "pretensioned" and design.method != "paper":
        r.err("cables.rest_length", "pretensioned is only for method paper: a fixed-wing plan already places each hook "
                                    "so that its line carries the planned tension")
    route = _parse_route(r, top["route"]) if "route" in top else None
    if r.errors:
        raise InputError(r.errors)
    if design.tracking_budget_source != "nominal":  # what the carriers fly in this air (TrackingBudget.of_air), with the mission's own values
        budget = TrackingBudget.of_air(air_sigma_u_mps(air, wind, planning_height_m(load, cables)))
        design = dataclasses.replace(design, tracking_budget=dataclasses.replace(budget, **budget_overrides))
    return Mission(name=name, seed=int(seed), origin=origin, load=load, cables=cables, aircraft=aircraft,
                   wind_ned_mps=wind, design=design, flight=flight, source=data, world=world, sensors=sensors,
                   model_error=model_error, air=air, load_sensors=load_sensors or LoadSensorConfig(), load_control=load_control,
                   route=route)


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


def in_world(m: Mission, world: str | None) -> Mission:
    """The mission in `world` (`--world`: "realistic" or "ideal"; None: the mission's own). The
    ideal world is the same mission with perfect sensing, the plant's own model, no turbulence
    or gusts and straight massless lines; a plan made in it says so (its embedded mission does)."""
    if world is None or world == m.world:
        return m
    return parse_mission(_with_world(m.source, world))


def _parse_dataclass(r: _Reader, d: Any, path: str, base):
    """`base` (a frozen dataclass) with the fields a YAML mapping gives: numbers finite, inside
    the bounds _field_bounds gives by the field's name and unit; nested dataclasses recursively
    ("none" or null only for a field that may be off, one typed `... | None`). Returns None
    (errors recorded) on any problem."""
    if not isinstance(d, dict):
        r.err(path, f"must be a mapping, got {_kind(d)}")
        return None
    flds = {f.name: f for f in fields(base)}
    changes, n_err = {}, len(r.errors)
    for k, v in d.items():
        p = f"{path}.{k}"
        if k not in flds:
            r.err(p, f"unknown key (expected one of: {', '.join(flds)})")
            continue
        cur = getattr(base, k)
        if v is None or (v == "none" and not isinstance(cur, str)):  # a string field may take "none" as a value
            if "None" not in str(flds[k].type):
                r.err(p, f"must be {'a mapping' if dataclasses.is_dataclass(cur) else 'given'}, got {_kind(v)} (it cannot be switched off)")
                continue
            changes[k] = None
        elif dataclasses.is_dataclass(cur) or (cur is None and isinstance(v, dict)):
            cls_base = cur if cur is not None else _optional_default(base, k)
            if cls_base is None:
                r.err(p, "cannot be switched on here")
                continue
            changes[k] = _parse_dataclass(r, v, p, cls_base)
        elif isinstance(cur, tuple):
            vec = r.vector(v, p, size=len(cur))
            changes[k] = None if vec is None else tuple(float(x) for x in vec)
        elif isinstance(cur, str):
            changes[k] = r.string(d, k, path)
        elif isinstance(cur, bool):
            if not isinstance(v, bool):
                r.err(p, f"must be true or false, got {_kind(v)}")
            changes[k] = v
        else:
            if isinstance(v, str) and _number_or_numeric_string(v) is not None:
                r.err(p, f"must be a number, got the string {v!r} (YAML reads 1e6 as text: write 1.0e+6)")
                continue
            x = r.number(d, k, path, **_field_bounds(k))
            changes[k] = None if x is None else (int(x) if isinstance(cur, int) else float(x))
    if len(r.errors) > n_err:
        return None
    try:
        return dataclasses.replace(base, **changes)
    except (ValueError, TypeError, ZeroDivisionError) as e:
        r.err(path, str(e))
        return None


def _field_bounds(name: str) -> dict:
    """The range a world setting may take, from its name and unit: rates above zero, error
    fractions below a third (a 3-sigma draw must not flip a sign), latencies within a second,
    the line's and elastic's sizes within what a small carrier could tow."""
    if name.endswith("_hz"):
        return {"gt": 0.0, "le": 1000.0}
    if name == "link_loss_frac":  # a radio's loss, not an error's size: anything short of a dead link
        return {"ge": 0.0, "lt": 1.0}
    if name.endswith("_frac"):
        return {"ge": 0.0, "le": 1.0 / 3.0}
    if name.endswith("latency_s"):
        return {"ge": 0.0, "le": 1.0}
    special = {"diameter_m": {"gt": 0.0, "le": 0.02}, "mass_kg_per_m": {"ge": 0.0, "le": 0.1},
               "axial_stiffness_n": {"gt": 0.0, "le": 2e5}, "stiffness_length_n": {"gt": 0.0, "le": 2e5},
               "cd_normal": {"ge": 0.0, "le": 3.0}, "cd_tangential": {"ge": 0.0, "le": 0.5},
               "wind_at_20ft_mps": {"ge": 0.0, "le": 30.0}}
    return special.get(name, {"ge": 0.0, "le": 1e6})


def _optional_default(base, name: str):
    """The default instance of an optional nested config that is off in `base` (for a YAML
    mapping that switches it on): the class's own `default_<name>()` if it has one."""
    make = getattr(type(base), f"default_{name}", None)
    return make() if make is not None else None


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


DEFAULT_TURBULENCE = TurbulenceConfig(model="dryden", severity="wind")
"""The air of a mission that names none: Dryden turbulence of the intensity the mission's own
mean wind implies (MIL-F-8785C's profile: TurbulenceConfig "wind"), in one frozen field."""


LOAD_DRAG_AREA_2KG_M2 = 0.05
"""C_D A of the shipped 2 kg load (m^2): a 25 x 25 x 15 cm payload broadside (C_D 1.05, about
0.04 m^2; Hoerner's cube) and its thin spreader frame (about 0.01 m^2)."""


def default_drag_area_m2(mass_kg: float) -> float:
    """The load's C_D A when a mission names none (m^2): the shipped 2 kg load's, scaled as a load
    of its density (area as the mass to the 2/3)."""
    return LOAD_DRAG_AREA_2KG_M2 * (mass_kg / 2.0) ** (2.0 / 3.0)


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
    thrust = _airspeed_limit(r, d, "excess_thrust_max_mps2", figures, "excess_thrust_by_airspeed_mps2", keep)
    brake = _airspeed_limit(r, d, "braking_max_mps2", figures, "braking_by_airspeed_mps2", keep)
    if len(r.errors) > n_err:
        return None
    return AircraftConfig(model=model, airspeed_min_mps=float(vmin), airspeed_max_mps=float(vmax), bank_max_deg=float(bank),
                          flight_path_angle_max_deg=float(fpa), tension_max_n=float(tmax), separation_min_m=float(sep),
                          altitude_min_agl_m=float(alt), tension_min_n=float(0.1 * tmax if tmin is None else tmin),
                          mass_kg=float(mass), excess_thrust_max_mps2=thrust, braking_max_mps2=brake,
                          propulsion_reserve=float(reserve),
                          stall_floor_mps=STALL_MARGIN * figures.stall_speed_mps if figures is not None else 0.0)


def _airspeed_limit(r: _Reader, d: dict, key: str, figures, figure: str, keep: float) -> AirspeedLimit | None:
    """A number (flat), a mapping {airspeed_mps: value}, or, when absent, the model's figure
    times `keep` (1 - the propulsion reserve)."""
    p = f"aircraft.{key}"
    if key not in d:
        pairs = getattr(figures, figure, ()) if figures is not None else ()
        if figures is not None and not pairs:
            r.err(p, f"missing, and the aircraft model states no {figure} in its figures.yaml")
        return AirspeedLimit(tuple(v for v, _ in pairs), tuple(keep * x for _, x in pairs)) if pairs else None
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
