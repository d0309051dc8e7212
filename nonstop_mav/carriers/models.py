"""Aircraft model files: where they are found and what they say, without the JSBSim runtime.

Models live in JSBSim's own layout, NAME/NAME.xml with Engines/ and Systems/ beside it (plus
NAME/figures.yaml, the model's stated performance). They are searched, first match wins, in:

1. each folder of the environment variable NONSTOP_MAV_AIRCRAFT_PATH (os.pathsep-separated),
2. the models shipped with nonstop_mav: the repository's aircraft/ folder, which `pip install .`
   installs as the package data nonstop_mav/aircraft (an editable install or a source checkout
   reads the repository folder itself).

This module reads the XML with the standard library only, so reading a mission (which checks
its aircraft model and takes the carrier mass from it) needs no JSBSim. JSBSim's units appear
here because these are JSBSim's files; everything returned is SI.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from ..errors import InputError

FT_M = 0.3048
IN_M = 0.0254
LBF_N = 4.4482216152605
LBFFT_NM = LBF_N * FT_M
PSF_PA = LBF_N / FT_M**2
SLUG_KG = LBF_N / FT_M
AIRCRAFT_PATH_ENV = "NONSTOP_MAV_AIRCRAFT_PATH"


class AircraftModelError(InputError):
    """A model that is missing, unreadable, does not load cleanly in JSBSim, or cannot fly the
    state asked of it (bad input: one line for the user, exit code 2)."""


class TrimError(AircraftModelError):
    """The airframe has no trim for the state asked of it: airspeed, load factor or cable force
    beyond its envelope (a campaign's world can put a plan there; a single flight reports it as
    bad input)."""


_PACKAGE_DIR = Path(__file__).resolve().parents[1]


def shipped_models_dir() -> Path:
    """The folder of the models shipped with the package: nonstop_mav/aircraft when installed,
    else the aircraft/ folder beside the package in a source checkout."""
    installed = _PACKAGE_DIR / "aircraft"
    return installed if installed.is_dir() else _PACKAGE_DIR.parent / "aircraft"


def search_path(aircraft_dir: str | Path | None = None) -> list[Path]:
    """Folders searched for models: aircraft_dir alone if given, else the environment's, then
    the shipped models."""
    if aircraft_dir is not None:
        return [Path(aircraft_dir).resolve()]
    env = [Path(p).resolve() for p in os.environ.get(AIRCRAFT_PATH_ENV, "").split(os.pathsep) if p]
    return env + [shipped_models_dir()]


def _models_in(d: Path) -> list[str]:
    if not d.is_dir():
        return []
    return sorted(p.name for p in d.iterdir() if (p / f"{p.name}.xml").is_file())


def available_models(aircraft_dir: str | Path | None = None) -> list[str]:
    """Names NAME of every model NAME/NAME.xml on the search path (sorted, each once)."""
    return sorted({name for d in search_path(aircraft_dir) for name in _models_in(d)})


def model_dir(model: str, aircraft_dir: str | Path | None = None) -> Path:
    """The folder NAME/ of `model`: the first on the search path; AircraftModelError if none."""
    for d in search_path(aircraft_dir):
        if (d / model / f"{model}.xml").is_file():
            return d / model
    raise AircraftModelError(f"unknown aircraft model {model!r}; available: {available_models(aircraft_dir)} "
                             f"(searched {', '.join(str(d) for d in search_path(aircraft_dir))})")


def _parse(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise AircraftModelError(f"{path}: not a readable JSBSim model file ({e})") from None


@dataclass(frozen=True)
class ModelFigures:
    """Key figures of an aircraft model, for the planner's consistency checks.

    mass_kg (empty weight plus point masses), span_m, wing_area_m2, chord_m and hook_frd_m (tow
        hook relative to the CG, body FRD) come from NAME.xml; the performance figures (m/s, level
    flight, no cable unless stated) from NAME/figures.yaml, where each one says how it was obtained.
    excess_thrust_by_airspeed_mps2 and braking_by_airspeed_mps2: (airspeed m/s, m/s^2) pairs of
    the along-track specific force the propulsion can add or take away in level flight (empty
    when the model does not state them).
    """

    name: str
    mass_kg: float
    span_m: float
    wing_area_m2: float
    chord_m: float
    hook_frd_m: tuple[float, float, float]
    stall_speed_mps: float
    max_level_speed_mps: float
    cruise_speed_mps: float
    climb_rate_quarter_weight_pull_mps: float
    bank_max_rad: float
    excess_thrust_by_airspeed_mps2: tuple[tuple[float, float], ...] = ()
    braking_by_airspeed_mps2: tuple[tuple[float, float], ...] = ()


_LEN = {"M": 1.0, "FT": FT_M, "IN": IN_M}
_AREA = {"M2": 1.0, "FT2": FT_M**2}
_MASS = {"KG": 1.0, "LBS": 0.45359237}


def _num(el: ET.Element, tag: str, units: dict[str, float], default_unit: str) -> float:
    e = el.find(tag)
    if e is None:
        raise AircraftModelError(f"<{tag}> missing under <{el.tag}>")
    return float(e.text) * units[e.get("unit", default_unit)]


def _location(el: ET.Element) -> np.ndarray:
    f = _LEN[el.get("unit", "IN")]
    return np.array([float(el.find(a).text) * f for a in "xyz"])


def model_figures(model: str, aircraft_dir: str | Path | None = None) -> ModelFigures:
    """Read the key figures of `model` (no JSBSim run needed); AircraftModelError naming what is
    missing or malformed."""
    d = model_dir(model, aircraft_dir)
    try:
        return _figures(model, d)
    except (AttributeError, KeyError, TypeError, ValueError) as e:
        raise AircraftModelError(f"{model}: model files are incomplete ({type(e).__name__}: {e})") from None


def _figures(model: str, d: Path) -> ModelFigures:
    root = _parse(d / f"{model}.xml")
    metrics, mb = root.find("metrics"), root.find("mass_balance")
    cg = _location(mb.find("location[@name='CG']"))
    hook = root.find("external_reactions/force[@name='hook']")
    if hook is None:
        raise AircraftModelError(f"{model}: no external_reactions force named 'hook'")
    r = _location(hook.find("location")) - cg
    try:
        perf = yaml.safe_load((d / "figures.yaml").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        raise AircraftModelError(f"{model}: cannot read figures.yaml ({e})") from None
    mass_kg = _num(mb, "emptywt", _MASS, "LBS") + sum(_num(pm, "weight", _MASS, "LBS") for pm in mb.findall("pointmass"))
    fig = ModelFigures(
        name=model,
        mass_kg=mass_kg,
        span_m=_num(metrics, "wingspan", _LEN, "FT"),
        wing_area_m2=_num(metrics, "wingarea", _AREA, "FT2"),
        chord_m=_num(metrics, "chord", _LEN, "FT"),
        hook_frd_m=(-r[0], r[1], -r[2]),  # structural (x aft, z up) -> body FRD
        stall_speed_mps=float(perf["stall_speed_mps"]["value"]),
        max_level_speed_mps=float(perf["max_level_speed_mps"]["value"]),
        cruise_speed_mps=float(perf["cruise_speed_mps"]["value"]),
        climb_rate_quarter_weight_pull_mps=float(perf["climb_rate_quarter_weight_pull_mps"]["value"]),
        bank_max_rad=math.radians(float(perf["bank_max_deg"]["value"])),
        excess_thrust_by_airspeed_mps2=_by_airspeed(perf, "excess_thrust_by_airspeed_mps2"),
        braking_by_airspeed_mps2=_by_airspeed(perf, "braking_by_airspeed_mps2"),
    )
    checked = {f: getattr(fig, f) for f in ("mass_kg", "span_m", "wing_area_m2", "chord_m", "stall_speed_mps", "max_level_speed_mps",
                                            "cruise_speed_mps", "climb_rate_quarter_weight_pull_mps", "bank_max_rad")}
    checked.update({f"{key} at {v:g} m/s": x for key in ("excess_thrust_by_airspeed_mps2", "braking_by_airspeed_mps2")
                    for v, x in getattr(fig, key)})
    for name, value in checked.items():
        if not (math.isfinite(value) and value > 0):
            raise AircraftModelError(f"{model}: {name} must be a finite number > 0, got {value!r}")
    return fig


def _by_airspeed(perf: dict, key: str) -> tuple[tuple[float, float], ...]:
    """A {airspeed: value} figure as sorted (airspeed, value) pairs; () when the model has none."""
    if key not in perf:
        return ()
    return tuple(sorted((float(v), float(x)) for v, x in perf[key]["value"].items()))


_INERTIA = {"KG*M2": 1.0, "SLUG*FT2": 14.593902937 * FT_M**2}
_REFERENCE_PROPS = {"aero/qbar-psf", "metrics/Sw-sqft", "metrics/bw-ft", "metrics/cbarw-ft"}
_TERM_NAMES = {
    # (axis, sorted non-reference factors) -> coefficient name; "alpha-table" marks C(alpha)
    ("LIFT", ("alpha-table",)): "cl_alpha", ("LIFT", ("aero/ci2vel", "velocities/q-aero-rad_sec")): "cl_q",
    ("LIFT", ("elevator",)): "cl_de",
    ("DRAG", ("alpha-table",)): "cd_alpha", ("DRAG", ("elevator", "elevator")): "cd_de2",
    ("PITCH", ("alpha-table",)): "cm_alpha", ("PITCH", ("aero/ci2vel", "velocities/q-aero-rad_sec")): "cm_q",
    ("PITCH", ("elevator",)): "cm_de",
    ("ROLL", ("aero/beta-rad",)): "croll_beta", ("ROLL", ("aero/bi2vel", "velocities/p-aero-rad_sec")): "croll_p",
    ("ROLL", ("aero/bi2vel", "velocities/r-aero-rad_sec")): "croll_r", ("ROLL", ("aileron",)): "croll_da",
    ("YAW", ("aero/beta-rad",)): "cn_beta", ("YAW", ("aero/bi2vel", "velocities/p-aero-rad_sec")): "cn_p",
    ("YAW", ("aero/bi2vel", "velocities/r-aero-rad_sec")): "cn_r", ("YAW", ("aileron",)): "cn_da",
    ("YAW", ("rudder",)): "cn_dr", ("SIDE", ("aero/beta-rad",)): "cy_beta",
    ("SIDE", ("aero/bi2vel", "velocities/p-aero-rad_sec")): "cy_p", ("SIDE", ("aero/bi2vel", "velocities/r-aero-rad_sec")): "cy_r",
    ("SIDE", ("aileron",)): "cy_da", ("DRAG", ("aero/beta-rad",)): "cd_beta", ("DRAG", ("aero/beta-rad", "aero/beta-rad")): "cd_beta2",
}


def _factor_name(prop: str) -> str:
    for surface in ("elevator", "aileron", "rudder"):
        if surface in prop:
            return surface
    return prop


def _terms(product: ET.Element, outer: tuple[str, ...] = ()):
    """(coefficient or table, factor names) for each term of a JSBSim <product>."""
    props = outer + tuple(_factor_name(p.text.strip()) for p in product.findall("property") if p.text.strip() not in _REFERENCE_PROPS)
    value = product.find("value")
    coef = float(value.text) if value is not None else 1.0
    table = product.find("table")
    total = product.find("sum")
    if table is not None:
        if table.find("independentVar").text.strip() != "aero/alpha-rad":
            raise AircraftModelError("only tables in aero/alpha-rad are understood")
        rows = [list(map(float, line.split())) for line in table.find("tableData").text.strip().splitlines()]
        yield (tuple(r[0] for r in rows), tuple(coef * r[1] for r in rows)), ("alpha-table",) + props
    elif total is not None:
        for sub in total.findall("product"):
            for c, f in _terms(sub, props):
                yield (coef * c if isinstance(c, float) else c), f
    else:
        yield coef, props


def aero_coefficients(model: str, aircraft_dir: str | Path | None = None) -> dict:
    """The aircraft's aerodynamic coefficients and inertia, read back from NAME.xml (see
    _aero_coefficients); AircraftModelError naming what is missing or not understood."""
    try:
        return _aero_coefficients(model, aircraft_dir)
    except (AttributeError, KeyError, TypeError, ValueError) as e:
        raise AircraftModelError(f"{model}: aerodynamics or mass balance incomplete ({type(e).__name__}: {e})") from None


def _aero_coefficients(model: str, aircraft_dir: str | Path | None = None) -> dict:
    """The aircraft's aerodynamic coefficients and inertia, read back from NAME.xml.

    Keys: cl_alpha, cd_alpha, cm_alpha (each (alpha_rad tuple, value tuple)), cl_q, cl_de,
    cd_de2, cm_q, cm_de, croll_*, cn_*, cy_beta (missing terms are 0), inertia_kgm2 (Ixx, Iyy,
    Izz, Ixz). Only the function shapes this project's models use are understood; anything else
    raises, so the controller never silently flies on a partial model.
    """
    root = _parse(model_dir(model, aircraft_dir) / f"{model}.xml")
    out: dict = {name: 0.0 for name in _TERM_NAMES.values()}
    for axis in root.find("aerodynamics").findall("axis"):
        for fn in axis.findall("function"):
            for c, factors in _terms(fn.find("product")):
                key = (axis.get("name"), tuple(sorted(factors)))
                if key not in _TERM_NAMES:
                    raise AircraftModelError(f"{model}: aerodynamic term {key} not understood")
                out[_TERM_NAMES[key]] = c
    mb = root.find("mass_balance")
    out["inertia_kgm2"] = tuple(_num(mb, t, _INERTIA, "SLUG*FT2") for t in ("ixx", "iyy", "izz", "ixz"))
    return out
