"""A JSBSim fixed-wing aircraft flown by the project's autopilot, behind the Carrier interface.

Positions refer to the tow hook. reset() puts the aircraft straight into the flight state that
flies the planned acceleration against the planned cable force: attitude, body rates, surfaces
and throttle are trimmed on the JSBSim model itself (a Newton iteration on JSBSim's own force
and moment balance) and the propeller is brought to its steady speed, so the load simulation
sees no start-up transient. step() feeds the cable force to the hook, runs the autopilot on the
current state and advances JSBSim one dt.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Callable

import numpy as np

from ..autopilot import (
    G_MPS2,
    AirframeModel,
    AutopilotConfig,
    Commands,
    FixedWingAutopilot,
    Measurement,
    Table1D,
    ThrustMap,
    body_axes,
    euler_from_axes,
    path_axes,
    rotation_ned_from_frd,
    solve_demand,
)
from ..frames import GeodeticOrigin
from ..jsbsim_boundary import JSBSimAircraft, JSBSimModelError, ModelFigures, aero_coefficients, model_figures
from .base import Carrier, CarrierState, Setpoint

DEFAULT_MODEL = "skywalker_x8"
DEFAULT_ORIGIN = GeodeticOrigin(47.3977, 8.5456, 488.0)
_PROBE_ALT_M = 100.0


def _probe_surface_max(ac: JSBSimAircraft) -> float:
    """Full elevator command -> elevon deflection (rad): the travel as the FCS implements it."""
    ac.set_controls(0.0, 1.0, 0.0, 0.0)
    ac.set_state((0.0, 0.0, -_PROBE_ALT_M), (16.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    return ac.read().elevon_rad[0]


def _measure_thrust_map(ac: JSBSimAircraft) -> ThrustMap:
    """Steady thrust over airspeed x throttle, measured on the JSBSim propulsion model itself."""
    speeds = tuple(float(v) for v in range(6, 37, 2))
    throttles = tuple(round(0.1 * k, 1) for k in range(11))
    rows = []
    for V in speeds:
        row = []
        for th in throttles:
            ac.set_controls(0.0, 0.0, 0.0, th)
            ac.set_state((0.0, 0.0, -_PROBE_ALT_M), (V, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
            ac.spin_up()
            row.append(ac.read().thrust_n)
        rows.append(tuple(row))
    return ThrustMap(speeds, throttles, tuple(rows))


@lru_cache(maxsize=8)
def _airframe(model: str, aircraft_dir: str, dt_s: float) -> tuple[AirframeModel, ModelFigures]:
    """The autopilot's airframe model: coefficients read back from the XML, surface travel and
    the thrust map measured on a scratch JSBSim instance (cached per model)."""
    fig = model_figures(model, aircraft_dir)
    c = aero_coefficients(model, aircraft_dir)
    ac = JSBSimAircraft(model, DEFAULT_ORIGIN, aircraft_dir, dt_s)
    cl = Table1D(*c["cl_alpha"])
    rising = [(a, v) for a, v in zip(cl.x, cl.y) if math.radians(-10) <= a <= math.radians(30)]
    am = AirframeModel(
        mass_kg=fig.mass_kg, wing_area_m2=fig.wing_area_m2, span_m=fig.span_m, chord_m=fig.chord_m,
        inertia_kgm2=c["inertia_kgm2"], cl_alpha=cl, cl_de=c["cl_de"],
        cd_alpha=Table1D(*c["cd_alpha"]), cd_de2=c["cd_de2"], cm_alpha=Table1D(*c["cm_alpha"]), cm_q=c["cm_q"],
        cm_de=c["cm_de"], croll_beta=c["croll_beta"], croll_p=c["croll_p"], croll_r=c["croll_r"], croll_da=c["croll_da"],
        cy_beta=c["cy_beta"], cy_p=c["cy_p"], cy_r=c["cy_r"],
        surface_max_rad=_probe_surface_max(ac), alpha_stall_rad=max(rising, key=lambda t: t[1])[0],
        thrust_map=_measure_thrust_map(ac), hook_frd_m=fig.hook_frd_m,
    )
    return am, fig


def default_autopilot_config(fig: ModelFigures) -> AutopilotConfig:
    """Limits from the model's figures: 15 % margin over stall (the angle-of-attack limit is the
    stall protection; the speed floor trades height for speed), 5 % under the top speed."""
    return AutopilotConfig(
        bank_max_rad=fig.bank_max_rad,
        airspeed_min_mps=1.15 * fig.stall_speed_mps,
        airspeed_max_mps=0.95 * fig.max_level_speed_mps,
        loiter_airspeed_mps=fig.cruise_speed_mps,
    )


@dataclass(frozen=True)
class TrimPoint:
    """A trimmed flight state: commands (normalised), attitude rpy_rad, alpha_rad, beta_rad,
    thrust_n, current_a, elevon_rad (left, right) and the force/moment residual."""

    commands: Commands
    rpy_rad: tuple[float, float, float]
    alpha_rad: float
    beta_rad: float
    thrust_n: float
    current_a: float
    elevon_rad: tuple[float, float]
    residual: float


@dataclass(frozen=True)
class TrackingRun:
    """A flown target: per step time_s (n,), hook position error err_ned_m (n, 3) (flown minus
    target), the same split into err_path_m (n, 3) = (along-track, cross-track right, vertical
    down) of the target's velocity, airspeed_mps (n,), modes (n,)."""

    time_s: np.ndarray
    err_ned_m: np.ndarray
    err_path_m: np.ndarray
    airspeed_mps: np.ndarray
    modes: tuple[str, ...]

    def stats(self, t_from_s: float = 0.0, t_to_s: float = np.inf) -> dict:
        """RMS and max of the 3-D error and RMS/max |.| per path axis over [t_from, t_to)."""
        sel = (self.time_s >= t_from_s) & (self.time_s < t_to_s)
        e3 = np.linalg.norm(self.err_ned_m[sel], axis=1)
        ep = self.err_path_m[sel]
        out = {"rms_m": float(np.sqrt(np.mean(e3**2))), "max_m": float(e3.max()),
               "airspeed_min_mps": float(self.airspeed_mps[sel].min()), "airspeed_max_mps": float(self.airspeed_mps[sel].max())}
        for i, name in enumerate(("along", "cross", "vertical")):
            out[f"{name}_rms_m"] = float(np.sqrt(np.mean(ep[:, i] ** 2)))
            out[f"{name}_max_m"] = float(np.abs(ep[:, i]).max())
            out[f"{name}_mean_m"] = float(ep[:, i].mean())
        return out


TargetFn = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]
ForceFn = Callable[[float, np.ndarray], np.ndarray]


def fly_target(carrier: Carrier, target: TargetFn, duration_s: float, hook_force: ForceFn | None = None,
               setpoint_period_s: float | None = None, t0_s: float = 0.0, reset: bool = True) -> TrackingRun:
    """Fly `carrier` after a time-parametrised target for duration_s and record the errors.

    target(t) -> (pos_ned_m, vel_ned_mps, acc_ned_mps2) of the hook; hook_force(t, hook_pos_ned_m)
    -> the force on the carrier (N, NED; default none). Setpoints (pos, vel and acc, all three)
    are sent every setpoint_period_s (default: every step). With reset, the carrier starts in
    the target's state at t0_s.
    """
    force = hook_force or (lambda t, p: np.zeros(3))
    if reset:
        p, v, a = target(t0_s)
        carrier.reset(p, v, a, force(t0_s, p), t0_s)
    period = setpoint_period_s or carrier.dt_s
    n = int(round(duration_s / carrier.dt_s))
    ts, err, errp, va, modes = np.empty(n), np.empty((n, 3)), np.empty((n, 3)), np.empty(n), []
    next_sp = carrier.state.time_s
    for k in range(n):
        st = carrier.state
        t = st.time_s
        if t >= next_sp - 1e-9:
            carrier.set_setpoint(Setpoint(t, *target(t)))
            next_sp += period
        st = carrier.step(force(t, st.hook_pos_ned_m))
        p, v, _ = target(st.time_s)
        e = st.hook_pos_ned_m - p
        ax = path_axes(tuple(v), tuple(st.vel_ned_mps))
        ts[k], err[k], va[k] = st.time_s, e, st.airspeed_mps
        errp[k] = (float(np.dot(e, ax[0])), float(np.dot(e, ax[1])), float(np.dot(e, ax[2])))
        modes.append(st.mode)
    return TrackingRun(ts, err, errp, va, tuple(modes))


# --- reference targets of the designer's character (tests, benchmarks) ---------------------------------------


def circle(radius_m=60.0, speed_mps=16.0, alt_m=100.0):
    """A horizontal circle flown clockwise (seen from above) at constant speed; period."""
    w = speed_mps / radius_m

    def target(t):
        c, s = math.cos(w * t), math.sin(w * t)
        return (np.array([radius_m * c, radius_m * s, -alt_m]), np.array([-speed_mps * s, speed_mps * c, 0.0]),
                np.array([-speed_mps * w * c, -speed_mps * w * s, 0.0]))
    return target, 2.0 * math.pi / w


def inclined_orbit(a_m=56.0, b_m=50.0, inclination_deg=8.0, mean_speed_mps=16.8, speed_swing_mps=2.6, alt_m=100.0):
    """An ellipse in a plane tilted by inclination_deg (climb and descent within +-8 deg), flown
    with a periodic time law that is slowest at the top: speed 15.0 to 20.5 m/s, bank up to 35
    deg, roughly trading speed for height as a good designer's orbit would. A negative
    speed_swing_mps makes it fastest at the top instead, an orbit that must shed energy faster
    than drag allows on the way down. Returns (target, period).
    """
    i = math.radians(inclination_deg)
    e1, e2 = np.array([1.0, 0.0, 0.0]), np.array([0.0, math.cos(i), -math.sin(i)])
    c = np.array([0.0, 0.0, -alt_m])
    om = mean_speed_mps / math.sqrt(a_m * b_m)
    eps = speed_swing_mps / mean_speed_mps

    def target(t):
        tau = om * t
        s, sd, sdd = tau + eps * math.cos(tau), om * (1.0 - eps * math.sin(tau)), -om * om * eps * math.cos(tau)
        p = a_m * math.cos(s) * e1 + b_m * math.sin(s) * e2
        dp = -a_m * math.sin(s) * e1 + b_m * math.cos(s) * e2
        ddp = -a_m * math.cos(s) * e1 - b_m * math.sin(s) * e2
        return c + p, dp * sd, ddp * sd * sd + dp * sdd
    return target, 2.0 * math.pi / om


def pull_towards(point_ned_m, tension_n):
    """A cable of constant tension pulling the hook towards a point (the load below the orbit)."""
    point = np.asarray(point_ned_m, float)

    def force(t, hook_pos_ned_m):
        d = point - hook_pos_ned_m
        return tension_n * d / np.linalg.norm(d)
    return force


def perturbed_airframe(am: AirframeModel) -> AirframeModel:
    """The controller's model off by what a real identification might miss: lift -10 %, drag
    +25 %, pitch stiffness +20 %, control power -20 %, roll damping +20 %, side force -30 %,
    inertia +25 %, thrust -15 %, mass +5 % (for robustness tests)."""
    return dataclasses.replace(
        am, mass_kg=1.05 * am.mass_kg, inertia_kgm2=tuple(1.25 * v for v in am.inertia_kgm2),
        cl_alpha=Table1D(am.cl_alpha.x, tuple(0.9 * v for v in am.cl_alpha.y)),
        cd_alpha=Table1D(am.cd_alpha.x, tuple(1.25 * v for v in am.cd_alpha.y)),
        cm_alpha=Table1D(am.cm_alpha.x, tuple(1.2 * v for v in am.cm_alpha.y)),
        cm_de=0.8 * am.cm_de, croll_da=0.8 * am.croll_da, croll_p=1.2 * am.croll_p, cy_beta=0.7 * am.cy_beta,
        thrust_map=ThrustMap(am.thrust_map.airspeeds_mps, am.thrust_map.throttles,
                             tuple(tuple(0.85 * v for v in row) for row in am.thrust_map.thrust_n)))


class JSBSimCarrier(Carrier):
    """A JSBSim aircraft with the project's autopilot; positions refer to its tow hook.

    model: folder name under aircraft/ (or aircraft_dir); origin: the local NED origin;
    wind_ned_mps: steady wind (air velocity over ground, NED). CarrierState.extra carries
    alpha_rad, beta_rad, rpm, current_a, thrust_n, elevon_rad, the autopilot's commands and the
    target it tracked (target_pos_ned_m, target_vel_ned_mps).
    """

    def __init__(self, model: str = DEFAULT_MODEL, origin: GeodeticOrigin = DEFAULT_ORIGIN,
                 aircraft_dir: str | Path | None = None, dt_s: float = 1.0 / 120.0,
                 wind_ned_mps=(0.0, 0.0, 0.0), config: AutopilotConfig | None = None, fdm_steps: int = 1) -> None:
        """dt_s: the autopilot's (and this carrier's) step; JSBSim runs fdm_steps times per step."""
        adir = str(Path(aircraft_dir).resolve()) if aircraft_dir is not None else None
        self.fdm_steps = int(fdm_steps)
        self.airframe, self.figures = _airframe(model, adir, dt_s / self.fdm_steps)
        self.aircraft = JSBSimAircraft(model, origin, adir, dt_s / self.fdm_steps)
        self.dt_s = dt_s
        self.config = config or default_autopilot_config(self.figures)
        self.autopilot = FixedWingAutopilot(self.airframe, self.config)
        self.wind_ned_mps = (0.0, 0.0, 0.0)
        self.set_wind(wind_ned_mps)
        self._hook_force = (0.0, 0.0, 0.0)
        self._commands = Commands(0.0, 0.0, 0.0, 0.0)
        self._state: CarrierState | None = None
        self.trim_residual: float = float("nan")

    def set_wind(self, wind_ned_mps) -> None:
        self.wind_ned_mps = tuple(float(v) for v in wind_ned_mps)
        self.aircraft.set_wind_ned_mps(self.wind_ned_mps)

    # --- interface ---

    def reset(self, pos_ned_m, vel_ned_mps, acc_ned_mps2, hook_force_ned_n, time_s: float = 0.0) -> CarrierState:
        self._commands = self.trim(pos_ned_m, vel_ned_mps, acc_ned_mps2, hook_force_ned_n, time_s).commands
        self.autopilot = FixedWingAutopilot(self.airframe, self.config)
        # hold the planned state as the target until the first setpoint arrives
        self.autopilot.set_setpoint(time_s, pos_ned_m, vel_ned_mps, acc_ned_mps2, arrival_time_s=time_s)
        self._observe()
        self.autopilot.preload(self._commands, self._measurement())
        self._state = self._carrier_state()
        return self._state

    def set_setpoint(self, sp: Setpoint | None) -> None:
        if sp is None:
            return  # nothing arrived: the autopilot's timeout takes over
        self.autopilot.set_setpoint(sp.time_s, sp.pos_ned_m, sp.vel_ned_mps, sp.acc_ned_mps2,
                                    arrival_time_s=self.aircraft.time_s)

    def step(self, hook_force_ned_n) -> CarrierState:
        if self._state is None:
            raise RuntimeError("reset() the carrier first")
        f = (float(hook_force_ned_n[0]), float(hook_force_ned_n[1]), float(hook_force_ned_n[2]))
        if f != self._hook_force:
            self._hook_force = f
            self.aircraft.set_hook_force_ned_n(f)
        c = self.autopilot.update(self._measurement())  # the load cell reads this step's force
        self._commands = c
        self.aircraft.set_controls(c.aileron, c.elevator, c.rudder, c.throttle)
        for _ in range(self.fdm_steps):
            self.aircraft.step()
        self._observe()
        self._state = self._carrier_state()
        return self._state

    @property
    def state(self) -> CarrierState:
        if self._state is None:
            raise RuntimeError("reset() the carrier first")
        return self._state

    # --- internals ---

    def _observe(self) -> None:
        """Read JSBSim once and place the hook (NED position and velocity) from the CG state."""
        s = self.aircraft.read()
        R = rotation_ned_from_frd(*s.rpy_rad)
        r = self.airframe.hook_frd_m
        w = s.pqr_rps
        wxr = (w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2], w[0] * r[1] - w[1] * r[0])
        pos = tuple(s.pos_ned_m[i] + R[i][0] * r[0] + R[i][1] * r[1] + R[i][2] * r[2] for i in range(3))
        vel = tuple(s.vel_ned_mps[i] + R[i][0] * wxr[0] + R[i][1] * wxr[1] + R[i][2] * wxr[2] for i in range(3))
        self._obs = (s, pos, vel)

    def _measurement(self) -> Measurement:
        s, pos, vel = self._obs
        return Measurement(time_s=s.time_s, hook_pos_ned_m=pos, hook_vel_ned_mps=vel, vel_ned_mps=s.vel_ned_mps,
                           rpy_rad=s.rpy_rad, pqr_rps=s.pqr_rps, airspeed_mps=s.airspeed_mps, qbar_pa=s.qbar_pa,
                           alpha_rad=s.alpha_rad, beta_rad=s.beta_rad, wind_ned_mps=self.wind_ned_mps,
                           hook_force_ned_n=self._hook_force)

    def _carrier_state(self) -> CarrierState:
        s, pos, vel = self._obs
        c = self._commands
        dbg = self.autopilot.last_debug
        return CarrierState(
            time_s=s.time_s, hook_pos_ned_m=np.array(pos), hook_vel_ned_mps=np.array(vel),
            vel_ned_mps=np.array(s.vel_ned_mps), airspeed_mps=s.airspeed_mps,
            roll_rad=s.rpy_rad[0], pitch_rad=s.rpy_rad[1], yaw_rad=s.rpy_rad[2], throttle=c.throttle,
            mode=self.autopilot.mode,
            extra={"alpha_rad": s.alpha_rad, "beta_rad": s.beta_rad, "pqr_rps": s.pqr_rps, "rpm": s.rpm, "current_a": s.current_a,
                   "thrust_n": s.thrust_n, "elevon_rad": s.elevon_rad, "commands": c,
                   "target_pos_ned_m": dbg.get("target_pos"), "target_vel_ned_mps": dbg.get("target_vel")},
        )

    def trim(self, pos_ned_m, vel_ned_mps, acc_ned_mps2, hook_force_ned_n, time_s: float = 0.0,
             iterations: int = 8) -> "TrimPoint":
        """Put the aircraft in the state that flies acc_ned_mps2 at the given hook position and
        velocity against hook_force_ned_n, solved on JSBSim itself; the aircraft is left there.

        Unknowns: roll, pitch, yaw, elevator, aileron, throttle. Equations: the body-axis specific
        force JSBSim computes (aerodynamics, thrust and the cable force) equals a - g, and its
        angular accelerations vanish (the body rates are those of the flight-path rotation).
        Start: the autopilot's own inversion.
        Raises JSBSimModelError when no trim exists (e.g. below the stall speed or beyond full
        throttle); self.trim_residual is the final residual norm.
        """
        hook_pos, hook_vel, acc = (np.asarray(v, float) for v in (pos_ned_m, vel_ned_mps, acc_ned_mps2))
        self._hook_force = tuple(float(v) for v in hook_force_ned_n)
        self.aircraft.set_hook_force_ned_n(self._hook_force)
        ac, am, cfg = self.aircraft, self.airframe, self.config
        m = am.mass_kg
        F = self._hook_force
        f_req = (acc[0] - F[0] / m, acc[1] - F[1] / m, acc[2] - G_MPS2 - F[2] / m)  # from aero + thrust
        sf_ned = np.array([acc[0], acc[1], acc[2] - G_MPS2])
        v_air = tuple(hook_vel - np.asarray(self.wind_ned_mps))
        # first guess from the point-mass inversion; density from JSBSim at the planned height
        ac.set_controls(0.0, 0.0, 0.0, 0.5)
        ac.set_state(hook_pos, hook_vel, (0.0, 0.0, math.atan2(v_air[1], v_air[0])), (0.0, 0.0, 0.0), time_s)
        qbar = ac.read().qbar_pa
        d = solve_demand(am, cfg, f_req, tuple(acc), v_air, qbar, limit=False)
        d = solve_demand(am, cfg, f_req, tuple(acc), v_air, qbar, d.thrust_n, d.elevator_rad, limit=False)
        rpy0 = euler_from_axes(*body_axes(d))
        throttle0 = am.thrust_map.throttle_for(math.sqrt(sum(v * v for v in v_air)), d.thrust_n)
        dmax = am.surface_max_rad
        x = np.array([*rpy0, d.elevator_rad / dmax, 0.0, throttle0])
        r_hook = np.asarray(am.hook_frd_m)
        omega_ned = np.asarray(d.omega_ned_rps)

        def residual(x):
            R = np.asarray(rotation_ned_from_frd(*x[:3]))
            w_b = R.T @ omega_ned
            pos_cg = hook_pos - R @ r_hook
            vel_cg = hook_vel - R @ np.cross(w_b, r_hook)
            ac.set_controls(float(x[4]), float(x[3]), 0.0, float(np.clip(x[5], 0.0, 1.0)))
            ac.set_state(pos_cg, vel_cg, x[:3], w_b)
            ac.spin_up(tol_rpm=0.01)
            s = ac.read()
            # the accelerometer (JSBSim's total force) includes the cable: it must read a - g
            return np.r_[np.asarray(s.specific_force_frd_mps2) - R.T @ sf_ned, s.pqr_dot_rps2]

        res = residual(x)
        steps = np.array([1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4])
        for _ in range(iterations):
            if np.linalg.norm(res) < 1e-6:
                break
            J = np.empty((6, 6))
            for k in range(6):
                xk = x.copy()
                xk[k] += steps[k]
                J[:, k] = (residual(xk) - res) / steps[k]
            dx = np.linalg.lstsq(J, -res, rcond=None)[0]
            x = x + dx
            x[3:5] = np.clip(x[3:5], -1.0, 1.0)
            x[5] = np.clip(x[5], 0.0, 1.0)
            res = residual(x)
        self.trim_residual = float(np.linalg.norm(res))
        if self.trim_residual > 1e-3:
            raise JSBSimModelError(f"cannot trim for the planned state (residual {self.trim_residual:.3g}): "
                                   f"airspeed, load factor or cable force beyond the aircraft's envelope")
        ac.time_s = float(time_s)
        s = ac.read()
        return TrimPoint(Commands(aileron=float(x[4]), elevator=float(x[3]), rudder=0.0, throttle=float(x[5])),
                         s.rpy_rad, s.alpha_rad, s.beta_rad, s.thrust_n, s.current_a, s.elevon_rad, self.trim_residual)
