"""The JSBSim boundary: the only module that imports JSBSim or sees its units and property names.

Everything crossing this boundary is SI and local NED at a geodetic origin; inside it JSBSim
works in ft, lbf, slug and its own frames. Property access goes through cached property nodes
(a fraction of a microsecond each). Positions come from JSBSim's ECEF position through an exact
rigid transform, so they agree with nonstop_mav.frames to rounding.

Aircraft live in JSBSim's own layout, aircraft/NAME/NAME.xml with Engines/ and Systems/ beside
it, in the repository's aircraft/ folder unless an override folder is given.
"""

from __future__ import annotations

import math
import threading
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import jsbsim
import numpy as np
import yaml

import nonstop_mav

from .frames import GeodeticOrigin, ecef_to_ned_transform, ned_to_geodetic

FT_M = 0.3048
IN_M = 0.0254
LBF_N = 4.4482216152605
LBFFT_NM = LBF_N * FT_M
PSF_PA = LBF_N / FT_M**2
G0_MPS2 = 9.80665

DEFAULT_AIRCRAFT_DIR = Path(nonstop_mav.__file__).resolve().parents[1] / "aircraft"


class JSBSimModelError(RuntimeError):
    """A model that is missing, does not load, or loads with warnings."""


def aircraft_dir_or_default(aircraft_dir: str | Path | None) -> Path:
    return Path(aircraft_dir).resolve() if aircraft_dir is not None else DEFAULT_AIRCRAFT_DIR


def available_models(aircraft_dir: str | Path | None = None) -> list[str]:
    """Names NAME of the folders NAME/ holding NAME/NAME.xml in aircraft_dir (sorted)."""
    d = aircraft_dir_or_default(aircraft_dir)
    if not d.is_dir():
        return []
    return sorted(p.name for p in d.iterdir() if (p / f"{p.name}.xml").is_file())


class _LogRecorder(jsbsim.FGLogger):
    """Keeps JSBSim's warnings and errors (as text) and drops everything below WARN."""

    def __init__(self) -> None:
        super().__init__()
        self.records: list[tuple[int, str]] = []
        self._level = None
        self._text: list[str] = []

    def set_level(self, level) -> None:
        self._level, self._text = int(level), []

    def file_location(self, filename: str, line: int) -> None:
        self._text.append(f"{filename}:{line}: ")

    def message(self, message: str) -> None:
        self._text.append(message)

    def format(self, format) -> None:
        pass

    def flush(self) -> None:
        if self._level is not None and int(jsbsim.LogLevel.WARN) <= self._level < int(jsbsim.LogLevel.STDOUT):
            self.records.append((self._level, "".join(self._text).strip()))
        self._level, self._text = None, []


_tls = threading.local()


def _recorder() -> _LogRecorder:
    """The thread's JSBSim logger, installed once; JSBSim's console chatter is silenced too."""
    rec = getattr(_tls, "recorder", None)
    if rec is None:
        jsbsim.FGJSBBase().debug_lvl = 0
        rec = _LogRecorder()
        jsbsim.set_logger(rec)
        _tls.recorder = rec
    return rec


def make_fdm(model: str, aircraft_dir: str | Path | None = None, dt_s: float = 1.0 / 120.0):
    """A quiet FGFDMExec with `model` loaded, stepping at dt_s; raises JSBSimModelError.

    Returns (fdm, warnings): the warnings JSBSim logged while loading (a clean model has none).
    """
    d = aircraft_dir_or_default(aircraft_dir)
    names = available_models(d)
    if model not in names:
        raise JSBSimModelError(f"unknown aircraft model {model!r} in {d}; available: {names}")
    rec = _recorder()
    n0 = len(rec.records)
    fdm = jsbsim.FGFDMExec(str(d.parent), None)
    fdm.disable_output()  # some models otherwise write CSV files into the cwd
    fdm.set_aircraft_path(str(d))
    try:
        ok = fdm.load_model(model)
    except jsbsim.BaseError as e:  # JSBSim raises for some malformed files
        ok, err = False, str(e)
    else:
        err = ""
    msgs = [t for _, t in rec.records[n0:]]
    del rec.records[n0:]
    if not ok:
        raise JSBSimModelError(f"JSBSim could not load {model!r} from {d}: {err} {' | '.join(msgs)}".strip())
    fdm.set_dt(dt_s)
    return fdm, msgs


# --- the model's key figures, read from its files --------------------------------------------------------


@dataclass(frozen=True)
class ModelFigures:
    """Key figures of an aircraft model, for the planner's consistency checks.

    mass_kg (empty weight plus point masses), span_m, wing_area_m2, chord_m and hook_frd_m (tow
    hook relative to the CG, body FRD) come from NAME.xml; the performance figures (m/s, level flight, ISA sea level, no cable
    unless stated) from NAME/figures.yaml, where each one says how it was obtained.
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


_LEN = {"M": 1.0, "FT": FT_M, "IN": IN_M}
_AREA = {"M2": 1.0, "FT2": FT_M**2}
_MASS = {"KG": 1.0, "LBS": 0.45359237}


def _num(el: ET.Element, tag: str, units: dict[str, float], default_unit: str) -> float:
    e = el.find(tag)
    if e is None:
        raise JSBSimModelError(f"<{tag}> missing under <{el.tag}>")
    return float(e.text) * units[e.get("unit", default_unit)]


def _location(el: ET.Element) -> np.ndarray:
    f = _LEN[el.get("unit", "IN")]
    return np.array([float(el.find(a).text) * f for a in "xyz"])


def model_figures(model: str, aircraft_dir: str | Path | None = None) -> ModelFigures:
    """Read the key figures of `model` (no JSBSim run needed)."""
    d = aircraft_dir_or_default(aircraft_dir) / model
    if not (d / f"{model}.xml").is_file():
        raise JSBSimModelError(f"unknown aircraft model {model!r} in {d.parent}; available: {available_models(d.parent)}")
    root = ET.parse(d / f"{model}.xml").getroot()
    metrics, mb = root.find("metrics"), root.find("mass_balance")
    cg = _location(mb.find("location[@name='CG']"))
    hook = root.find("external_reactions/force[@name='hook']")
    if hook is None:
        raise JSBSimModelError(f"{model}: no external_reactions force named 'hook'")
    r = _location(hook.find("location")) - cg
    perf = yaml.safe_load((d / "figures.yaml").read_text())
    mass_kg = _num(mb, "emptywt", _MASS, "LBS") + sum(_num(pm, "weight", _MASS, "LBS") for pm in mb.findall("pointmass"))
    return ModelFigures(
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
    )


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
            raise JSBSimModelError("only tables in aero/alpha-rad are understood")
        rows = [list(map(float, line.split())) for line in table.find("tableData").text.strip().splitlines()]
        yield (tuple(r[0] for r in rows), tuple(coef * r[1] for r in rows)), ("alpha-table",) + props
    elif total is not None:
        for sub in total.findall("product"):
            for c, f in _terms(sub, props):
                yield (coef * c if isinstance(c, float) else c), f
    else:
        yield coef, props


def aero_coefficients(model: str, aircraft_dir: str | Path | None = None) -> dict:
    """The aircraft's aerodynamic coefficients and inertia, read back from NAME.xml.

    Keys: cl_alpha, cd_alpha, cm_alpha (each (alpha_rad tuple, value tuple)), cl_q, cl_de,
    cd_de2, cm_q, cm_de, croll_*, cn_*, cy_beta (missing terms are 0), inertia_kgm2 (Ixx, Iyy,
    Izz, Ixz). Only the function shapes this project's models use are understood; anything else
    raises, so the controller never silently flies on a partial model.
    """
    root = ET.parse(aircraft_dir_or_default(aircraft_dir) / model / f"{model}.xml").getroot()
    out: dict = {name: 0.0 for name in _TERM_NAMES.values()}
    for axis in root.find("aerodynamics").findall("axis"):
        for fn in axis.findall("function"):
            for c, factors in _terms(fn.find("product")):
                key = (axis.get("name"), tuple(sorted(factors)))
                if key not in _TERM_NAMES:
                    raise JSBSimModelError(f"{model}: aerodynamic term {key} not understood")
                out[_TERM_NAMES[key]] = c
    mb = root.find("mass_balance")
    out["inertia_kgm2"] = tuple(_num(mb, t, _INERTIA, "SLUG*FT2") for t in ("ixx", "iyy", "izz", "ixz"))
    return out


# --- one aircraft in SI -------------------------------------------------------------------------------------


class AircraftState(NamedTuple):
    """One JSBSim sample in SI.

    pos_ned_m / vel_ned_mps: CG in local NED at the origin (m, m/s over ground);
    rpy_rad: 3-2-1 Euler angles of body FRD in NED; pqr_rps: body rates (FRD, rad/s);
    airspeed_mps, qbar_pa, alpha_rad, beta_rad: air-relative; specific_force_frd_mps2: non-gravitational
    force per unit mass (what an accelerometer reads), body FRD; pqr_dot_rps2: body angular
    accelerations; hook_force_frd_n, hook_moment_frd_nm: the external force and its moment
    about the CG as JSBSim applies them (body FRD); rpm, thrust_n, current_a: propulsion;
    elevon_rad: (left, right) deflection, trailing edge down positive.
    """

    time_s: float
    pos_ned_m: tuple[float, float, float]
    vel_ned_mps: tuple[float, float, float]
    rpy_rad: tuple[float, float, float]
    pqr_rps: tuple[float, float, float]
    airspeed_mps: float
    qbar_pa: float
    alpha_rad: float
    beta_rad: float
    specific_force_frd_mps2: tuple[float, float, float]
    pqr_dot_rps2: tuple[float, float, float]
    hook_force_frd_n: tuple[float, float, float]
    hook_moment_frd_nm: tuple[float, float, float]
    rpm: float
    thrust_n: float
    current_a: float
    elevon_rad: tuple[float, float]


_READ = {
    "ex": "position/ecef-x-ft", "ey": "position/ecef-y-ft", "ez": "position/ecef-z-ft",
    "vn": "velocities/v-north-fps", "ve": "velocities/v-east-fps", "vd": "velocities/v-down-fps",
    "phi": "attitude/phi-rad", "theta": "attitude/theta-rad", "psi": "attitude/psi-rad",
    "p": "velocities/p-rad_sec", "q": "velocities/q-rad_sec", "r": "velocities/r-rad_sec",
    "vt": "velocities/vt-fps", "alpha": "aero/alpha-rad", "beta": "aero/beta-rad",
    "fx": "forces/fbx-total-lbs", "fy": "forces/fby-total-lbs", "fz": "forces/fbz-total-lbs",
    "pd": "accelerations/pdot-rad_sec2", "qd": "accelerations/qdot-rad_sec2", "rd": "accelerations/rdot-rad_sec2",
    "hx": "forces/fbx-external-lbs", "hy": "forces/fby-external-lbs", "hz": "forces/fbz-external-lbs",
    "hl": "moments/l-external-lbsft", "hm": "moments/m-external-lbsft", "hn": "moments/n-external-lbsft",
    "rpm": "propulsion/engine/propeller-rpm", "thrust": "propulsion/engine/thrust-lbs",
    "amps": "propulsion/engine/current-amperes",
    "el": "fcs/x8/left-elevon-pos-rad", "er": "fcs/x8/right-elevon-pos-rad",
    "mass": "inertia/mass-slugs", "qbar": "aero/qbar-psf",
}
_WRITE = {
    "ail": "fcs/aileron-cmd-norm", "elev": "fcs/elevator-cmd-norm", "rud": "fcs/rudder-cmd-norm",
    "thr": "fcs/throttle-cmd-norm",
    "hook_mag": "external_reactions/hook/magnitude", "hook_x": "external_reactions/hook/x",
    "hook_y": "external_reactions/hook/y", "hook_z": "external_reactions/hook/z",
    "wn": "atmosphere/wind-north-fps", "we": "atmosphere/wind-east-fps", "wd": "atmosphere/wind-down-fps",
    "ic_lat": "ic/lat-geod-deg", "ic_lon": "ic/long-gc-deg", "ic_h": "ic/h-sl-ft",
    "ic_vn": "ic/vn-fps", "ic_ve": "ic/ve-fps", "ic_vd": "ic/vd-fps",
    "ic_phi": "ic/phi-rad", "ic_theta": "ic/theta-rad", "ic_psi": "ic/psi-true-rad",
    "ic_p": "ic/p-rad_sec", "ic_q": "ic/q-rad_sec", "ic_r": "ic/r-rad_sec",
    "ic_terrain": "ic/terrain-elevation-ft",
}


class JSBSimAircraft:
    """One JSBSim aircraft in SI units and local NED at `origin` (on the ground).

    Time is kept here (JSBSim's own clock does not restart on run_ic). The engine runs from the
    start; after set_state() the propeller must be brought to speed with spin_up().
    """

    def __init__(self, model: str, origin: GeodeticOrigin, aircraft_dir: str | Path | None = None,
                 dt_s: float = 1.0 / 120.0) -> None:
        self.model = model
        self.origin = origin
        self.dt_s = dt_s
        self.fdm, self.load_warnings = make_fdm(model, aircraft_dir, dt_s)
        pm = self.fdm.get_property_manager()
        self._r = {k: pm.get_node(p) for k, p in _READ.items()}
        self._getters = [n.get_double_value for n in self._r.values()]  # in _READ's order (see read)
        self._w = {k: pm.get_node(p) for k, p in _WRITE.items()}
        missing = [p for k, p in {**_READ, **_WRITE}.items() if not ({**self._r, **self._w}[k])]
        if missing:
            raise JSBSimModelError(f"{model}: properties missing: {missing}")
        e0, R = ecef_to_ned_transform(origin)
        self._ecef0_ft = tuple(float(v) / FT_M for v in e0)
        self._R = tuple(tuple(float(v) for v in row) for row in R)
        self.mass_kg = self._r["mass"].get_double_value() * LBF_N / FT_M  # slug -> kg
        self._w["ic_terrain"].set_double_value(origin.alt_m / FT_M)
        self.time_s = 0.0
        self.set_wind_ned_mps((0.0, 0.0, 0.0))
        self.fdm["propulsion/set-running"] = -1

    # --- inputs ---

    def set_controls(self, aileron: float, elevator: float, rudder: float, throttle: float) -> None:
        """Normalised commands: aileron > 0 rolls right, elevator > 0 is trailing edge down
        (nose down), rudder > 0 yaws right (the X8 has none), throttle in [0, 1]."""
        w = self._w
        w["ail"].set_double_value(aileron)
        w["elev"].set_double_value(elevator)
        w["rud"].set_double_value(rudder)
        w["thr"].set_double_value(throttle)

    def set_hook_force_ned_n(self, f_ned_n) -> None:
        """The force on the aircraft at its tow hook (N, local NED), held until changed."""
        fx, fy, fz = (float(v) for v in f_ned_n)
        mag = math.sqrt(fx * fx + fy * fy + fz * fz)
        w = self._w
        if mag > 0.0:
            # JSBSim applies magnitude * (x, y, z) and does not renormalise at run time.
            w["hook_x"].set_double_value(fx / mag)
            w["hook_y"].set_double_value(fy / mag)
            w["hook_z"].set_double_value(fz / mag)
        w["hook_mag"].set_double_value(mag / LBF_N)

    def set_wind_ned_mps(self, wind_ned_mps) -> None:
        """Steady wind, the velocity of the air over ground (m/s, NED: toward where it blows).

        run_ic() overwrites JSBSim's wind with the initial-condition wind, so the horizontal
        wind is set there too (ic/vw-dir-deg is the direction the air moves toward, as measured
        here); JSBSim has no initial vertical wind, so that part is re-applied after each run_ic
        and acts from the next step on.
        """
        self._wind_ft = tuple(float(v) / FT_M for v in wind_ned_mps)
        wn, we, _ = self._wind_ft
        self.fdm["ic/vw-mag-fps"] = math.hypot(wn, we)
        self.fdm["ic/vw-dir-deg"] = math.degrees(math.atan2(we, wn))
        self._apply_wind()

    def _apply_wind(self) -> None:
        for k, v in zip(("wn", "we", "wd"), self._wind_ft):
            self._w[k].set_double_value(v)

    # --- initial state ---

    def set_state(self, pos_ned_m, vel_ned_mps, rpy_rad, pqr_rps, time_s: float | None = None) -> None:
        """Place the CG at pos_ned_m with ground velocity vel_ned_mps, attitude rpy_rad (3-2-1,
        local NED at the aircraft) and body rates pqr_rps, with the control surfaces already at
        their commanded positions. The propeller keeps its speed (see spin_up)."""
        want = np.asarray(pos_ned_m, float)
        w = self._w
        for k, v in zip(("ic_vn", "ic_ve", "ic_vd"), vel_ned_mps):
            w[k].set_double_value(float(v) / FT_M)
        for k, v in zip(("ic_phi", "ic_theta", "ic_psi"), rpy_rad):
            w[k].set_double_value(float(v))
        for k, v in zip(("ic_p", "ic_q", "ic_r"), pqr_rps):
            w[k].set_double_value(float(v))
        # JSBSim's ic/h-sl-ft is not exactly the WGS-84 geodetic height (3 mm apart here): place
        # the aircraft, read back its ECEF position and correct once.
        aim = want
        for _ in range(2):
            lat, lon, alt = ned_to_geodetic(self.origin, aim)
            w["ic_lat"].set_double_value(float(lat))
            w["ic_lon"].set_double_value(float(lon))
            w["ic_h"].set_double_value(float(alt) / FT_M)
            self.rerun_ic()
            aim = aim + (want - np.asarray(self.read().pos_ned_m))
        if time_s is not None:
            self.time_s = float(time_s)

    def rerun_ic(self) -> None:
        """Re-apply the stored initial state (actuators jump to their commands in trim mode)."""
        self.fdm.set_trim_status(True)
        self.fdm.run_ic()
        self.fdm.set_trim_status(False)
        self._apply_wind()

    def spin_up(self, tol_rpm: float = 0.05, max_steps: int = 2000, min_steps: int = 36) -> int:
        """Bring the propeller to its steady speed for the current throttle and initial state.

        JSBSim's own steady-state search (used by its trim) marches the propeller with a 0.5 s
        step, which diverges for a small electric propeller whose spin-up time constant is
        about 0.1 s. Here the propeller is stepped at the real dt while the airframe is put
        back to the initial state before every step, so only the rotor state evolves. From rest
        the first steps barely move (the motor's power is ~0 at 0 rpm), hence min_steps (0.3 s)
        before the first convergence check. Returns the number of steps taken.
        """
        rpm = self._r["rpm"]
        last = rpm.get_double_value()
        for k in range(max_steps):
            self.fdm.run()
            self.rerun_ic()
            now = rpm.get_double_value()
            if k + 1 >= min_steps and abs(now - last) < tol_rpm:
                return k + 1
            last = now
        raise JSBSimModelError(f"{self.model}: propeller did not settle in {max_steps} steps")

    # --- stepping and reading ---

    def step(self) -> None:
        self.fdm.run()
        self.time_s += self.dt_s

    def read(self) -> AircraftState:
        (ex, ey, ez, vn, ve, vd, phi, theta, psi, p, q, r, vt, alpha, beta, fx, fy, fz, pd, qd, rd,
         hx, hy, hz, hl, hm, hn, rpm, thrust, amps, el, er, m_slug, qbar) = [g() for g in self._getters]
        dx, dy, dz = ex - self._ecef0_ft[0], ey - self._ecef0_ft[1], ez - self._ecef0_ft[2]
        R = self._R
        return AircraftState(
            time_s=self.time_s,
            pos_ned_m=(FT_M * (R[0][0] * dx + R[0][1] * dy + R[0][2] * dz), FT_M * (R[1][0] * dx + R[1][1] * dy + R[1][2] * dz),
                       FT_M * (R[2][0] * dx + R[2][1] * dy + R[2][2] * dz)),
            # Local NED at the aircraft; it differs from the origin's by ~1e-5 rad per 60 m.
            vel_ned_mps=(vn * FT_M, ve * FT_M, vd * FT_M),
            rpy_rad=(phi, theta, psi),
            pqr_rps=(p, q, r),
            airspeed_mps=vt * FT_M,
            qbar_pa=qbar * PSF_PA,
            alpha_rad=alpha,
            beta_rad=beta,
            # forces/fb*-total-lbs holds every force but weight: what an accelerometer measures
            specific_force_frd_mps2=(fx / m_slug * FT_M, fy / m_slug * FT_M, fz / m_slug * FT_M),
            pqr_dot_rps2=(pd, qd, rd),
            hook_force_frd_n=(hx * LBF_N, hy * LBF_N, hz * LBF_N),
            hook_moment_frd_nm=(hl * LBFFT_NM, hm * LBFFT_NM, hn * LBFFT_NM),
            rpm=rpm,
            thrust_n=thrust * LBF_N,
            current_a=amps,
            elevon_rad=(el, er),
        )

    def get(self, prop: str) -> float:
        """Any JSBSim property, unconverted (for tests and diagnostics only)."""
        return self.fdm[prop]
