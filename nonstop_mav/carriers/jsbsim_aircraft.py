"""The JSBSim runtime boundary: the only module that imports JSBSim or sees its property names.

Everything crossing this boundary is SI and local NED at a geodetic origin; inside it JSBSim
works in ft, lbf, slug and its own frames. Property access goes through cached property nodes
(a fraction of a microsecond each). Positions come from JSBSim's ECEF position through an exact
rigid transform, so they agree with nonstop_mav.physics.geodesy to rounding. Models are found
on the aircraft search path (carriers.models).
"""

from __future__ import annotations

import math
import threading
from pathlib import Path
from typing import NamedTuple

import jsbsim
import numpy as np

from ..physics.air import SEVERITY_POE_INDEX, TURBULENCE_MODELS, DrydenPoint, GustConfig, TurbulenceConfig, gust_factor
from ..physics.geodesy import GeodeticOrigin, ecef_to_ned_transform, ned_to_geodetic
from .models import FT_M, LBF_N, LBFFT_NM, PSF_PA, SLUG_KG, AircraftModelError, model_dir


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
    """A quiet FGFDMExec with `model` loaded, stepping at dt_s; raises AircraftModelError.

    Returns (fdm, warnings): the warnings JSBSim logged while loading (a clean model has none).
    """
    d = model_dir(model, aircraft_dir).parent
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
    msgs = [" ".join(t.split()) for _, t in rec.records[n0:]]  # JSBSim's own line breaks: one line each
    del rec.records[n0:]
    if not ok:
        raise AircraftModelError(" ".join(f"JSBSim could not load {model!r} from {d}: {err} {' | '.join(msgs)}".split()))
    fdm.set_dt(dt_s)
    return fdm, msgs


# --- one aircraft in SI -------------------------------------------------------------------------------------


class AircraftState(NamedTuple):
    """One JSBSim sample in SI.

    pos_ned_m / vel_ned_mps: CG in local NED at the origin (m, m/s over ground);
    rpy_rad: 3-2-1 Euler angles of body FRD in NED; pqr_rps: body rates (FRD, rad/s);
    airspeed_mps, qbar_pa, alpha_rad, beta_rad: air-relative; specific_force_frd_mps2: non-gravitational
    force per unit mass (what an accelerometer reads), body FRD; pqr_dot_rps2: body angular
    accelerations; hook_force_frd_n, hook_moment_frd_nm: the external force and its moment
    about the CG as JSBSim applies them (body FRD); rpm, thrust_n, current_a: propulsion;
    elevon_rad: (left, right) deflection, trailing edge down positive; wind_ned_mps: the total air
    velocity over ground at the aircraft (NED, m/s): steady wind + turbulence + gust, the wind
    JSBSim's aerodynamics used for this sample (atmosphere/total-wind-*, which FGWinds sums in NED).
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
    wind_ned_mps: tuple[float, float, float]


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
    "twn": "atmosphere/total-wind-north-fps", "twe": "atmosphere/total-wind-east-fps",
    "twd": "atmosphere/total-wind-down-fps",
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
    # FGWinds' user gust (NED), summed into the total wind every step: carries our own turbulence
    # and the discrete gust, both timed here
    "gn": "atmosphere/gust-north-fps", "ge": "atmosphere/gust-east-fps", "gd": "atmosphere/gust-down-fps",
    "psiw": "atmosphere/psiw-rad", "turb_type": "atmosphere/turb-type",
    "turb_w20": "atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps",
    "turb_sev": "atmosphere/turbulence/milspec/severity", "turb_seed": "atmosphere/randomseed",
    "hagl": "position/h-agl-ft",  # read by step() for our own turbulence, not by read()
}
# JSBSim's FGWinds::tType: 0 none, 3 ttMilspec (MIL-STD-1797A first-order forms), 4 ttTustin
_JSBSIM_TURB_TYPE = {"none": 0, "dryden": 3, "tustin": 4}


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
            raise AircraftModelError(f"{model}: properties missing: {missing}")
        e0, R = ecef_to_ned_transform(origin)
        self._ecef0_ft = tuple(float(v) / FT_M for v in e0)
        self._R = tuple(tuple(float(v) for v in row) for row in R)
        self.mass_kg = self._r["mass"].get_double_value() * SLUG_KG
        self._w["ic_terrain"].set_double_value(origin.alt_m / FT_M)
        self.time_s = 0.0
        self._turb: DrydenPoint | None = None  # our own turbulence (generator "own")
        self._field = None  # the flight's one turbulence field: (x, y, z, t) -> NED m/s (set_turbulence_field)
        self._jsb_turb_type = 0  # JSBSim's own turbulence model (generator "jsbsim"), 0: off
        self._gust: GustConfig | None = None
        self._turb_ned_mps = (0.0, 0.0, 0.0)  # own turbulence's latest value (m/s NED)
        self._extra_ft = (0.0, 0.0, 0.0)  # what the gust properties hold (ft/s): own turbulence + gust
        self._quiet = False  # JSBSim's turbulence switched off for the initial state (see rerun_ic)
        self._w["turb_type"].set_double_value(0)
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
        if self._turb is not None:
            self._turb.set_mean_wind_ned_mps(wind_ned_mps)
        wn, we, _ = self._wind_ft
        self.fdm["ic/vw-mag-fps"] = math.hypot(wn, we)
        self.fdm["ic/vw-dir-deg"] = math.degrees(math.atan2(we, wn))
        self._apply_wind()

    def set_turbulence(self, model: str, severity: str = "moderate", seed: int = 0,
                       wind_at_20ft_mps: float | None = None, generator: str = "own") -> None:
        """Turbulence at this aircraft: model "none", "dryden" or "tustin"; severity "light",
        "moderate" or "severe" (the wind at 20 ft: 15, 30, 45 kt) unless wind_at_20ft_mps (m/s)
        is given; seed: this aircraft's seed (same seed, same series).

        generator "own" (the default): a physics.air.DrydenPoint seeded with `seed`, stepped with
        this aircraft's airspeed and height above ground, written into JSBSim's wind each step
        (the load's generator is the same class, so both share the statistics). Both models give
        the exact Dryden process here. generator "jsbsim": JSBSim's own FGWinds filter,
        atmosphere/turb-type 3 (Milspec) for "dryden", 4 for "tustin", seeded through
        atmosphere/randomseed (a generator for the winds alone). JSBSim's has three faults the
        tests measure: it evaluates the MIL-F-8785C height laws at the height above sea level
        (at a 488 m origin a carrier 60 m up gets the 1000-2000 ft blend: sigma_w 2.6 m/s
        instead of 1.5), its Milspec v and w are first order (4/3 of the Dryden spectrum at high
        frequency), and its Tustin filter turns NaN forever when run_ic runs it with dt = 0 (so
        rerun_ic switches it off around run_ic). Its filters start at rest; ours stationary.
        Either way the initial state (set_state, rerun_ic, spin_up, hence the trim) sees the
        steady wind and the gust only; the turbulence resumes, from its kept state, at step().
        """
        if model not in TURBULENCE_MODELS:
            raise ValueError(f"turbulence model {model!r} not one of {TURBULENCE_MODELS}")
        if generator not in ("own", "jsbsim"):
            raise ValueError(f"turbulence generator {generator!r} not 'own' or 'jsbsim'")
        cfg = TurbulenceConfig(model, severity, wind_at_20ft_mps)
        self._turb, self._jsb_turb_type, self._turb_ned_mps, self._quiet = None, 0, (0.0, 0.0, 0.0), False
        self._field = None
        if model != "none" and generator == "own":
            wind = tuple(v * FT_M for v in self._wind_ft)
            h_m = self._w["hagl"].get_double_value() * FT_M
            self._turb = DrydenPoint(cfg, h_m, wind, seed)
            # a zero step reads the stationary initial value without advancing it
            self._turb_ned_mps = self._turb.step_ned(0.0, self._r["vt"].get_double_value() * FT_M, h_m)
        elif model != "none":
            self._jsb_turb_type = _JSBSIM_TURB_TYPE[model]
            w = self._w
            w["turb_seed"].set_double_value(int(seed) & 0x7FFFFFFF)  # JSBSim's seed is an int
            w["turb_w20"].set_double_value(cfg.w20_mps / FT_M)
            w["turb_sev"].set_double_value(SEVERITY_POE_INDEX[severity])
        self._w["turb_type"].set_double_value(self._jsb_turb_type)
        self._extra_ft = self._extra_at(self.time_s)
        self._apply_wind()

    def set_turbulence_field(self, sampler) -> None:
        """Fly through the flight's one turbulence field: sampler(x_m, y_m, z_m, t_s) -> the
        turbulence (NED, m/s) at a point (local NED, m) and flight time (s), evaluated every step
        at the CG (None: none). Replaces this aircraft's own generator."""
        self._turb, self._jsb_turb_type, self._quiet = None, 0, False
        self._w["turb_type"].set_double_value(0)
        self._field = sampler
        if sampler is not None:
            x, y, z = self._pos_ned()
            self._turb_ned_mps = tuple(sampler(x, y, z, self.time_s))
        else:
            self._turb_ned_mps = (0.0, 0.0, 0.0)
        self._extra_ft = self._extra_at(self.time_s)
        self._apply_wind()

    def _pos_ned(self) -> tuple[float, float, float]:
        """The CG's position (local NED, m) from JSBSim's ECEF position (three reads)."""
        r, R, e0 = self._r, self._R, self._ecef0_ft
        dx, dy, dz = (r["ex"].get_double_value() - e0[0], r["ey"].get_double_value() - e0[1], r["ez"].get_double_value() - e0[2])
        return (FT_M * (R[0][0] * dx + R[0][1] * dy + R[0][2] * dz), FT_M * (R[1][0] * dx + R[1][1] * dy + R[1][2] * dz),
                FT_M * (R[2][0] * dx + R[2][1] * dy + R[2][2] * dz))

    def set_gust(self, start_s: float, rise_s: float, hold_s: float, fall_s: float, velocity_ned_mps) -> None:
        """A discrete 1 - cos gust (physics.air.GustConfig) on this aircraft's clock (time_s, the
        flight's clock): added to the wind from start_s, peak velocity_ned_mps (NED, m/s).

        Applied here through JSBSim's user gust (atmosphere/gust-*), not its cosine-gust, whose
        clock starts when its start flag is written and is reset by JSBSim's model reset; this
        way every carrier and the load evaluate the same physics.air.gust_velocity_ned_mps at
        the same flight time."""
        self._gust = GustConfig(float(start_s), float(rise_s), float(hold_s), float(fall_s),
                                tuple(float(v) for v in velocity_ned_mps))
        self._extra_ft = self._extra_at(self.time_s)
        self._apply_wind()

    def _extra_at(self, t_s: float, with_turbulence: bool = True) -> tuple[float, float, float]:
        """Own turbulence (its latest value) + gust at flight time t_s, in ft/s NED (what the
        gust properties get)."""
        tn, te, td = self._turb_ned_mps if with_turbulence else (0.0, 0.0, 0.0)
        g = self._gust
        if g is not None:
            f = gust_factor(t_s, g)
            if f:
                gv = g.velocity_ned_mps
                tn, te, td = tn + f * gv[0], te + f * gv[1], td + f * gv[2]
        return (tn / FT_M, te / FT_M, td / FT_M)

    def _apply_wind(self) -> None:
        w = self._w
        if self._jsb_turb_type:
            # JSBSim's turbulence axes follow psiw, which its Run() updates only while the north
            # wind is nonzero; set it from the mean wind (this also rewrites the horizontal wind,
            # written again just below)
            wn, we, _ = self._wind_ft
            if wn or we:
                w["psiw"].set_double_value(math.atan2(we, wn))
        for k, v in zip(("wn", "we", "wd"), self._wind_ft):
            w[k].set_double_value(v)
        for k, v in zip(("gn", "ge", "gd"), self._extra_ft):
            w[k].set_double_value(v)

    # --- initial state ---

    def set_state(self, pos_ned_m, vel_ned_mps, rpy_rad, pqr_rps, time_s: float | None = None) -> None:
        """Place the CG at pos_ned_m with ground velocity vel_ned_mps, attitude rpy_rad (3-2-1,
        local NED at the aircraft) and body rates pqr_rps, with the control surfaces already at
        their commanded positions. The propeller keeps its speed (see spin_up)."""
        want = np.asarray(pos_ned_m, float)
        if time_s is not None:
            self.time_s = float(time_s)  # first: the gust is re-applied at this time by rerun_ic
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

    def rerun_ic(self) -> None:
        """Re-apply the stored initial state (actuators jump to their commands in trim mode).

        The initial state sits in the steady wind and the gust at time_s, without turbulence,
        which resumes at the next step() from its kept state. Two reasons: the trim evaluates
        JSBSim's forces at the initial state over and over (spin_up runs JSBSim, and JSBSim's
        turbulence filter would move between evaluations and defeat the Newton iteration), and
        run_ic runs every JSBSim model once with dt = 0, where FGWinds' Tustin filter divides by
        tan(dt / 2 tau) and would hold NaN from then on. With atmosphere/turb-type 0 FGWinds
        zeroes its turbulence output but keeps its filter states.
        """
        self._hush()
        self.fdm.set_trim_status(True)
        self.fdm.run_ic()
        self.fdm.set_trim_status(False)
        self._extra_ft = self._extra_at(self.time_s, with_turbulence=False)
        self._apply_wind()

    def _hush(self) -> None:
        """Switch JSBSim's turbulence off until the next step() (see rerun_ic)."""
        if self._jsb_turb_type and not self._quiet:
            self._w["turb_type"].set_double_value(0)
            self._quiet = True

    def spin_up(self, tol_rpm: float = 0.05, max_steps: int = 2000, min_steps: int = 36) -> int:
        """Bring the propeller to its steady speed for the current throttle and initial state.

        JSBSim's own steady-state search (used by its trim) marches the propeller with a 0.5 s
        step, which diverges for a small electric propeller whose spin-up time constant is
        about 0.1 s. Here the propeller is stepped at the real dt while the airframe is put
        back to the initial state before every step, so only the rotor state evolves. From rest
        the first steps barely move (the motor's power is ~0 at 0 rpm), hence min_steps (0.3 s)
        before the first convergence check. Returns the number of steps taken.
        """
        self._hush()
        rpm = self._r["rpm"]
        last = rpm.get_double_value()
        for k in range(max_steps):
            self.fdm.run()
            self.rerun_ic()
            now = rpm.get_double_value()
            if k + 1 >= min_steps and abs(now - last) < tol_rpm:
                return k + 1
            last = now
        raise AircraftModelError(f"{self.model}: propeller did not settle in {max_steps} steps")

    # --- stepping and reading ---

    def step(self) -> None:
        """Advance one dt. FGWinds runs after the state is propagated, so the wind written here
        belongs to the state at the end of the step (time_s + dt): the gust is evaluated there,
        our own turbulence advanced to there with the airspeed and height at the start."""
        t_next = self.time_s + self.dt_s
        if self._quiet:
            self._w["turb_type"].set_double_value(self._jsb_turb_type)
            self._quiet = False
        if self._turb is not None or self._gust is not None or self._field is not None:
            if self._field is not None:
                x, y, z = self._pos_ned()
                self._turb_ned_mps = self._field(x, y, z, t_next)
            elif self._turb is not None:
                self._turb_ned_mps = self._turb.step_ned(self.dt_s, self._r["vt"].get_double_value() * FT_M,
                                                         self._w["hagl"].get_double_value() * FT_M)
            ex = self._extra_at(t_next)
            if ex != self._extra_ft:
                self._extra_ft = ex
                w = self._w
                w["gn"].set_double_value(ex[0])
                w["ge"].set_double_value(ex[1])
                w["gd"].set_double_value(ex[2])
        self.fdm.run()
        self.time_s = t_next

    def read(self) -> AircraftState:
        (ex, ey, ez, vn, ve, vd, phi, theta, psi, p, q, r, vt, alpha, beta, fx, fy, fz, pd, qd, rd,
         hx, hy, hz, hl, hm, hn, rpm, thrust, amps, el, er, m_slug, qbar, twn, twe, twd) = [g() for g in self._getters]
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
            wind_ned_mps=(twn * FT_M, twe * FT_M, twd * FT_M),
        )

    def imu(self) -> tuple[float, float, float, float, float, float]:
        """Body rates (rad/s, FRD) and specific force (m/s^2, FRD) now: what an IMU samples,
        read alone (7 properties) between the control steps."""
        r, m = self._r, self._r["mass"].get_double_value()
        return (r["p"].get_double_value(), r["q"].get_double_value(), r["r"].get_double_value(),
                r["fx"].get_double_value() / m * FT_M, r["fy"].get_double_value() / m * FT_M, r["fz"].get_double_value() / m * FT_M)

    def get(self, prop: str) -> float:
        """Any JSBSim property, unconverted (for tests and diagnostics only)."""
        return self.fdm[prop]
