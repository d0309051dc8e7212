"""A JSBSim fixed-wing aircraft flown by a pluggable controller, behind the Carrier interface.

Positions refer to the tow hook. reset() puts the aircraft straight into the flight state that
flies the planned acceleration against the planned cable force: attitude, body rates, surfaces
and throttle are trimmed on the JSBSim model itself (a Newton iteration on JSBSim's own force
and moment balance) and the propeller is brought to its steady speed, so the load simulation
sees no start-up transient. step() feeds the cable force to the hook, runs the controller on the
current state and advances JSBSim one dt. The controller is the project's fixed-wing autopilot
unless a controller factory is given (autopilot.base.Controller is the interface).

With a SensorConfig the controller flies on what the aircraft measures: every step the sensor
models (carriers.sensing) read the JSBSim state and the onboard filter (carriers.estimator)
turns their readings into the controller's Measurement; nothing true reaches the control path
after reset. Trim and the controller's preload use the true state: it is the aircraft's settled
initial condition, which the filter starts converged on (plus an error from its initial
covariance). With a ModelErrorConfig the controller's airframe model differs from the plant's.
Without either, the controller reads the true state (bit-identical to a carrier built without).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Callable

import numpy as np

from ..physics.air import AirConfig
from ..physics.flight_air import FlightAir
from ..physics.constants import GRAVITY_MPS2
from ..physics.geodesy import GeodeticOrigin
from ..physics.rotations import euler_to_R_rows
from .autopilot.airframe import AirframeModel, DemandLimits, Table1D, ThrustMap, body_axes, euler_from_axes, solve_demand
from .autopilot.base import Commands, Controller, Measurement
from .autopilot.fixed_wing import AutopilotConfig, FixedWingAutopilot
from .base import AeroState, Carrier, CarrierState, Setpoint
from .estimator import EstimatorConfig, NavFilter
from .jsbsim_aircraft import JSBSimAircraft
from .model_error import ModelErrorConfig, perturb_airframe
from .models import ModelFigures, TrimError, aero_coefficients, model_dir, model_figures
from .sensing import SensorConfig, SensorSuite, Truth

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


def airframe_model(model: str = DEFAULT_MODEL, aircraft_dir: str | Path | None = None,
                   dt_s: float = 1.0 / 120.0) -> tuple[AirframeModel, ModelFigures]:
    """The airframe model and figures a carrier's autopilot flies `model` by (what a companion
    computer that guides it needs as well)."""
    return _airframe(model, str(model_dir(model, aircraft_dir).parent), dt_s)


ControllerFactory = Callable[[AirframeModel, ModelFigures], Controller]
"""Builds a carrier's controller from what is known of its airframe (called at every reset)."""


def default_autopilot_config(fig: ModelFigures) -> AutopilotConfig:
    """Limits from the model's figures: 15 % margin over stall (the angle-of-attack limit is the
    stall protection; the speed floor trades height for speed), 5 % under the top speed."""
    return AutopilotConfig(
        bank_max_rad=fig.bank_max_rad,
        airspeed_min_mps=1.15 * fig.stall_speed_mps,
        airspeed_max_mps=0.95 * fig.max_level_speed_mps,
        loiter_airspeed_mps=fig.cruise_speed_mps,
    )


def fixed_wing_autopilot(airframe: AirframeModel, fig: ModelFigures) -> Controller:
    """The default controller: the project's fixed-wing autopilot with the model's limits."""
    return FixedWingAutopilot(airframe, default_autopilot_config(fig))


def _accel_ned(R, f_frd) -> tuple[float, float, float]:
    """The acceleration over ground (NED, m/s^2) an accelerometer's specific force f_frd
    (body FRD, m/s^2) means at attitude R (body to NED, rows): R f + g."""
    return (R[0][0] * f_frd[0] + R[0][1] * f_frd[1] + R[0][2] * f_frd[2],
            R[1][0] * f_frd[0] + R[1][1] * f_frd[1] + R[1][2] * f_frd[2],
            R[2][0] * f_frd[0] + R[2][1] * f_frd[1] + R[2][2] * f_frd[2] + GRAVITY_MPS2)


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


class JSBSimCarrier(Carrier):
    """A JSBSim aircraft flown by a controller; positions refer to its tow hook.

    model: a model on the aircraft search path (or in aircraft_dir); origin: the local NED
    origin; wind_ned_mps: steady wind (air velocity over ground, NED); controller_factory:
    builds the controller from the airframe model and the model's figures at every reset
    (default: fixed_wing_autopilot). CarrierState.aero carries the air data and propulsion.
    sensors: fly on sensors and the onboard estimator (None: on the truth); estimator: the
    filter's tuning; model_error: the controller's model differs from the plant (None: it is
    the plant's); seed: an int or a sequence of ints (make_carriers gives carrier i [seed, i]),
    from which the model error and every sensor's noise are drawn. CarrierState.nav carries the
    estimate when sensors are on.
    """

    def __init__(self, model: str = DEFAULT_MODEL, origin: GeodeticOrigin = DEFAULT_ORIGIN,
                 aircraft_dir: str | Path | None = None, dt_s: float = 1.0 / 120.0,
                 wind_ned_mps=(0.0, 0.0, 0.0), controller_factory: ControllerFactory = fixed_wing_autopilot,
                 fdm_steps: int = 1, sensors: SensorConfig | None = None, model_error: ModelErrorConfig | None = None,
                 seed=0, estimator: EstimatorConfig | None = None, autopilot: dict | None = None) -> None:
        """dt_s: the controller's (and this carrier's) step; JSBSim runs fdm_steps times per step;
        autopilot: AutopilotConfig fields that override the controller's (a flight stack's
        semantics and parameters, mavlink/dialects.py; the controller must have a `cfg`)."""
        # the folder the model is found in (the search path resolved once), which also keys the
        # cached airframe model: another folder's model of the same name is another airframe
        adir = str(model_dir(model, aircraft_dir).parent)
        self.fdm_steps = int(fdm_steps)
        self.airframe, self.figures = _airframe(model, adir, dt_s / self.fdm_steps)
        self.aircraft = JSBSimAircraft(model, origin, adir, dt_s / self.fdm_steps)
        self.dt_s = dt_s
        self.origin = origin
        self.sensors, self.model_error, self.estimator_config = sensors, model_error, estimator
        # independent streams: the model error, the sensors, the filter's initial error
        self._seeds = np.random.SeedSequence(seed).spawn(3)
        self._suite: SensorSuite | None = None
        self.nav: NavFilter | None = None
        self._anchor: np.ndarray | None = None
        self._force_dir0 = np.zeros(3)
        self._planned_pull = None
        self._tension_meas: float | None = None
        self._gusty = False  # the air varies (turbulence, gust): a truth-fed controller reads the local wind
        self.controller_factory = controller_factory
        self._tuned = dict(autopilot or {})
        self._believed = self.controller_airframe  # the model the controller and the synthetic air data use
        self.controller = self._new_controller()
        self.wind_ned_mps = (0.0, 0.0, 0.0)
        self.set_wind(wind_ned_mps)
        self._hook_force = (0.0, 0.0, 0.0)
        self._commands = Commands(0.0, 0.0, 0.0, 0.0)
        self._air_wind: tuple[float, float, float] | None = None
        self._state: CarrierState | None = None
        self.trim_residual: float = float("nan")

    @property
    def controller_airframe(self) -> AirframeModel:
        """The airframe model the controller flies by: the plant's, or with model error drawn
        from this carrier's seed (the same draw at every reset)."""
        if self.model_error is None:
            return self.airframe
        return perturb_airframe(self.airframe, self.model_error, self._seeds[0])

    def _new_controller(self) -> Controller:
        c = self.controller_factory(self._believed, self.figures)
        if self._tuned:
            if not isinstance(getattr(c, "cfg", None), AutopilotConfig):
                raise ValueError(f"{type(c).__name__} has no AutopilotConfig to set {', '.join(self._tuned)} on")
            c.cfg = dataclasses.replace(c.cfg, **self._tuned)
        return c

    def autopilot_settings(self) -> dict:
        cfg = getattr(self.controller, "cfg", None)
        if not isinstance(cfg, AutopilotConfig):
            return {}
        return {**dataclasses.asdict(cfg), "airspeed_trim_mps": cfg.trim_airspeed_mps}

    def tune(self, **fields) -> None:
        self._tuned.update(fields)
        self.controller.cfg = dataclasses.replace(self.controller.cfg, **fields)

    def set_planned_pull(self, pull) -> None:
        """pull(time_s) -> the line's pull ON this carrier the plan expects (3,) NED, N, as the
        companion that holds the plan computes it: the load cell's tension is taken along it (a
        loaded line pulls along its own tangent, not the chord to the load), and without a load
        cell it is fed forward whole (its integrators alone could not take up a 10 N pull: n5
        lost its load within 5 s); overrides set_cable_anchor."""
        self._planned_pull = pull

    def set_cable_anchor(self, anchor_ned_m) -> None:
        """The cable's far end (NED): the load cell's tension is taken along the line from the
        estimated hook to it. Until set, the direction of the planned force at reset."""
        self._anchor = None if anchor_ned_m is None else np.asarray(anchor_ned_m, float).copy()

    def set_air(self, air: AirConfig, seed: int, flight_air: FlightAir | None = None) -> None:
        """Turbulence and a gust over the steady wind, in the aircraft's JSBSim world: the
        flight's one field (flight_air) when it has one, else this aircraft's own generator seeded
        with `seed` (the turbulence's intensity resolved as flight_air has it, or named); a
        controller on the truth then reads the local wind (turbulence included), one on sensors
        estimates it."""
        t = air.turbulence
        if flight_air is not None and flight_air.one_field:
            self.aircraft.set_turbulence_field(flight_air.turbulence_at)
        elif t is not None:
            t = flight_air.turbulence if flight_air is not None and flight_air.turbulence is not None else t
            if t.model != "none":
                t = t.resolved(self.wind_ned_mps, max(-self.aircraft.read().pos_ned_m[2], 1.0))
            self.aircraft.set_turbulence(t.model, t.severity, seed, t.wind_at_20ft_mps)
        if air.gust is not None:
            g = air.gust
            self.aircraft.set_gust(g.start_s, g.rise_s, g.hold_s, g.fall_s, g.velocity_ned_mps)
        self._gusty = (t is not None and t.model != "none") or air.gust is not None

    def set_wind(self, wind_ned_mps) -> None:
        self.wind_ned_mps = tuple(float(v) for v in wind_ned_mps)
        self.aircraft.set_wind_ned_mps(self.wind_ned_mps)

    # --- interface ---

    def reset(self, pos_ned_m, vel_ned_mps, acc_ned_mps2, hook_force_ned_n, time_s: float = 0.0) -> CarrierState:
        self._commands = self.trim(pos_ned_m, vel_ned_mps, acc_ned_mps2, hook_force_ned_n, time_s).commands
        self.controller = self._new_controller()
        # hold the planned state as the target until the first setpoint arrives
        self.controller.set_setpoint(time_s, pos_ned_m, vel_ned_mps, acc_ned_mps2, arrival_time_s=time_s)
        self._observe()
        # The preload sets the controller's integrators as a settled flight in this state would
        # have them: the commands the aircraft is trimmed at, against what the controller
        # measures (its estimate when it flies on sensors, not the truth).
        if self.sensors is not None:
            self._start_sensing()
            meas = self._nav_measurement()
        else:
            meas = self._measurement()
        self.controller.preload(self._commands, meas)
        self._state = self._carrier_state()
        return self._state

    def _start_sensing(self) -> None:
        """Sensors switched on, the filter started converged on the trimmed state; the same
        seed gives the same turn-on biases and noise at every reset."""
        s = self._obs[0]
        F = np.asarray(self._hook_force)
        nf = float(np.linalg.norm(F))
        self._force_dir0 = F / nf if nf > 0.0 else np.zeros(3)
        self._suite = SensorSuite(self.sensors, self._seeds[1], self.dt_s, self._truth())
        self._imu_last = self.aircraft.imu()
        self.nav = NavFilter(self.sensors, self.dt_s, self.airframe.hook_frd_m, math.radians(self.origin.lat_deg),
                             self.origin.alt_m, self.estimator_config)
        self.nav.initialise(s.time_s, s.pos_ned_m, s.vel_ned_mps, s.rpy_rad, self.wind_ned_mps,
                            np.random.default_rng(self._seeds[2]))
        self._tension_meas = self._suite.load_cell(nf)
        self._readings = self._suite.sample(self._truth())
        self.nav.start(self._readings)

    def set_setpoint(self, sp: Setpoint | None) -> None:
        if sp is None:
            return  # nothing arrived: the controller's timeout takes over
        if sp.settings:
            self.tune(**sp.settings)
        if sp.attitude is not None:
            self.controller.set_attitude_target(sp.time_s, *sp.attitude, arrival_time_s=self.aircraft.time_s)
        elif sp.pos_ned_m is not None or sp.vel_ned_mps is not None or sp.acc_ned_mps2 is not None:
            self.controller.set_setpoint(sp.time_s, sp.pos_ned_m, sp.vel_ned_mps, sp.acc_ned_mps2,
                                        arrival_time_s=self.aircraft.time_s)

    def step(self, hook_force_ned_n) -> CarrierState:
        if self._state is None:
            raise RuntimeError("reset() the carrier first")
        f = (float(hook_force_ned_n[0]), float(hook_force_ned_n[1]), float(hook_force_ned_n[2]))
        if f != self._hook_force:
            self._hook_force = f
            self.aircraft.set_hook_force_ned_n(f)
        if self._suite is None:
            meas = self._measurement()  # the load cell reads this step's force
        else:
            self._tension_meas = self._suite.load_cell(math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]))
            meas = self._nav_measurement()
        c = self.controller.update(meas)
        self._air_wind = meas.wind_ned_mps
        self._commands = c
        self.aircraft.set_controls(c.aileron, c.elevator, c.rudder, c.throttle)
        if self._suite is None:
            for _ in range(self.fdm_steps):
                self.aircraft.step()
            self._observe()
        else:
            # the IMU integrates over the whole step, JSBSim's steps inside it included: a mean of
            # the step's end points alone aliases the turbulence's fast lift changes into the
            # filter's velocity (light turbulence: 0.04 m of height error instead of 0.006)
            acc = [0.5 * v for v in self._imu_last]
            for k in range(self.fdm_steps):
                self.aircraft.step()
                if k < self.fdm_steps - 1:
                    acc = [a + v for a, v in zip(acc, self.aircraft.imu())]
            self._observe()
            now = self.aircraft.imu()
            self._imu_last = now
            self._readings = self._suite.sample(self._truth((*(a + 0.5 * v for a, v in zip(acc, now)),), self.fdm_steps))
            self.nav.step(self._readings)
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
        R = euler_to_R_rows(*s.rpy_rad)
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
                           alpha_rad=s.alpha_rad, beta_rad=s.beta_rad,
                           wind_ned_mps=s.wind_ned_mps if self._gusty else self.wind_ned_mps, hook_force_ned_n=self._hook_force,
                           accel_ned_mps2=_accel_ned(euler_to_R_rows(*s.rpy_rad), s.specific_force_frd_mps2))

    def _truth(self, imu_sum=None, steps: int = 1) -> Truth:
        """What the sensors see (the CG state JSBSim computed); imu_sum: the trapezoid sum of the
        IMU's samples over the step's `steps` JSBSim steps (None: only the end points known)."""
        s = self._obs[0]
        return Truth(s.time_s, s.pos_ned_m, s.vel_ned_mps, euler_to_R_rows(*s.rpy_rad), s.pqr_rps,
                     s.specific_force_frd_mps2, s.qbar_pa, None if imu_sum is None else tuple(v / steps for v in imu_sum))

    def _nav_measurement(self) -> Measurement:
        """The controller's inputs from the estimator, the sensors and the plan only: hook,
        velocity, attitude and rates from the filter; airspeed and qbar from the pitot; angle of
        attack and sideslip synthetic (_synthetic_alpha, _synthetic_beta), the wind of the
        instant from them; the load cell's tension along the plan's pull (set_planned_pull; else
        towards the cable anchor). Without a load cell the plan's pull is fed forward whole: the
        alternative, accelerometer minus the model's aerodynamic and thrust force, inherits the
        model error, which is of the cable force's own size (a few percent of the 30 N lift is
        a newton or more)."""
        nav = self.nav
        hp, hv = nav.hook_tuples()
        F = (0.0, 0.0, 0.0)
        planned = None if self._planned_pull is None else self._planned_pull(nav.time_s)
        if self._tension_meas is None and planned is not None:
            F = (float(planned[0]), float(planned[1]), float(planned[2]))
        elif self._tension_meas is not None:
            a = self._anchor
            if planned is not None:
                d = planned
            elif a is not None:
                d = (a[0] - hp[0], a[1] - hp[1], a[2] - hp[2])
            else:
                d = tuple(self._force_dir0)
            nd = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            if nd > 0.0:
                T = max(self._tension_meas, 0.0) / nd
                F = (float(T * d[0]), float(T * d[1]), float(T * d[2]))
        qbar = float(max(nav.dp_pa, 0.0))
        V = float(nav.airspeed_mps)
        alpha = self._synthetic_alpha(qbar, F)
        beta = self._synthetic_beta(qbar, F, V)
        # The air velocity now: the pitot's speed along the body axes turned by the synthetic
        # angle of attack and sideslip; the filter's wind lags every gust, this does not. The controller gets it as the wind of this instant (ground velocity less air).
        ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
        Rr = nav._R
        vb_air = (V * ca * cb, V * sb, V * sa * cb)
        vg = nav._v
        w = tuple(vg[i] - (Rr[i][0] * vb_air[0] + Rr[i][1] * vb_air[1] + Rr[i][2] * vb_air[2]) for i in range(3))
        fb, ba = self._readings.accel_mps2, nav._ba
        return Measurement(time_s=nav.time_s, hook_pos_ned_m=hp, hook_vel_ned_mps=hv, vel_ned_mps=tuple(vg),
                           rpy_rad=nav.rpy_rad, pqr_rps=nav._omega, airspeed_mps=V, qbar_pa=qbar, alpha_rad=alpha,
                           beta_rad=beta, wind_ned_mps=w, hook_force_ned_n=F,
                           accel_ned_mps2=_accel_ned(Rr, (fb[0] - ba[0], fb[1] - ba[1], fb[2] - ba[2])))

    def _synthetic_beta(self, qbar_pa: float, cable_ned_n, airspeed_mps: float) -> float:
        """The sideslip without a vane, as _synthetic_alpha does it: the side force the lateral
        accelerometer measures (less the cable's pull) through the model's side-force
        coefficients, beta = (Y / (q S) - (C_Y_p p + C_Y_r r) b / 2V) / C_Y_beta. The filter's
        wind gives none: it takes the mean sideslip as zero (the X8 flies its turns at 2.8 deg)
        and misses every lateral gust; fed that, the roll and side-force feed-forward missed by
        3 deg RMS and light turbulence cost n5 1.3 m of load error instead of 0.3 m."""
        am = self._believed
        qS = qbar_pa * am.wing_area_m2
        if qS < 1.0 or am.cy_beta == 0.0:
            return 0.0
        fy = self._readings.accel_mps2[1] - self.nav._ba[1]
        Rr = self.nav._R
        cable_y = Rr[0][1] * cable_ned_n[0] + Rr[1][1] * cable_ned_n[1] + Rr[2][1] * cable_ned_n[2]
        p, _, r = self.nav._omega
        b2v = am.span_m / (2.0 * max(airspeed_mps, 1.0))
        cy = (am.mass_kg * fy - cable_y) / qS - (am.cy_p * p + am.cy_r * r) * b2v
        return max(-0.5, min(0.5, cy / am.cy_beta))

    def _synthetic_alpha(self, qbar_pa: float, cable_ned_n) -> float:
        """The angle of attack without a vane: the lift coefficient the accelerometer and the
        pitot measure, through the controller's lift curve. The estimated air velocity's angle
        (taken only where the pitot reads no dynamic pressure) lags every gust by the wind estimate's time constant, and in light turbulence
        its error (a 1.3 m/s gust is 4 deg) sends the angle-of-attack loop after air that is not
        there (measured on n5: 1.8 m along-track and 2.6 m vertical RMS instead of 0.19 and 0.39
        m on the true angle); lift answers the real angle at once. Lift here is minus the body-z
        force of the air (the accelerometer's specific force, bias-corrected, times the model's
        mass, less the cable's pull from the load cell): its drag share at the angle of attack
        (under 1 %) and the pitch rate's lift are left out."""
        am = self._believed
        S = am.wing_area_m2
        if qbar_pa * S < 1.0:
            ub, _, wb = self.nav.air_velocity_frd()
            return math.atan2(wb, ub)
        fz = self._readings.accel_mps2[2] - self.nav._ba[2]
        Rr = self.nav._R
        cable_z = Rr[0][2] * cable_ned_n[0] + Rr[1][2] * cable_ned_n[1] + Rr[2][2] * cable_ned_n[2]
        cl = -(am.mass_kg * fz - cable_z) / (qbar_pa * S) - am.cl_de * self._commands.elevator * am.surface_max_rad
        return am.cl_alpha.inverse(cl, math.radians(-10.0), am.alpha_stall_rad)

    def _carrier_state(self) -> CarrierState:
        s, pos, vel = self._obs
        return CarrierState(
            time_s=s.time_s, hook_pos_ned_m=np.array(pos), hook_vel_ned_mps=np.array(vel),
            vel_ned_mps=np.array(s.vel_ned_mps), airspeed_mps=s.airspeed_mps,
            roll_rad=s.rpy_rad[0], pitch_rad=s.rpy_rad[1], yaw_rad=s.rpy_rad[2], body_rates_frd_rps=s.pqr_rps,
            throttle=self._commands.throttle, mode=self.controller.mode, target_pos_ned_m=self.controller.target_pos_ned_m,
            aero=AeroState(s.alpha_rad, s.beta_rad, s.rpm, s.thrust_n, s.current_a, s.elevon_rad),
            wind_ned_mps=np.array(s.wind_ned_mps) if self._gusty else None,
            nav=None if self.nav is None else self.nav.estimate(),
            air_wind_ned_mps=self._air_wind, load_cell_n=self._tension_meas,
        )

    def trim(self, pos_ned_m, vel_ned_mps, acc_ned_mps2, hook_force_ned_n, time_s: float = 0.0,
             iterations: int = 8) -> "TrimPoint":
        """Put the aircraft in the state that flies acc_ned_mps2 at the given hook position and
        velocity against hook_force_ned_n, solved on JSBSim itself; the aircraft is left there.

        Unknowns: roll, pitch, yaw, elevator, aileron, throttle. Equations: the body-axis specific
        force JSBSim computes (aerodynamics, thrust and the cable force) equals a - g, and its
        angular accelerations vanish (the body rates are those of the flight-path rotation).
        Start: the point-mass inversion (autopilot.airframe.solve_demand).
        Raises TrimError when no trim exists (e.g. below the stall speed or beyond full
        throttle); self.trim_residual is the final residual norm.
        """
        hook_pos, hook_vel, acc = (np.asarray(v, float) for v in (pos_ned_m, vel_ned_mps, acc_ned_mps2))
        self._hook_force = tuple(float(v) for v in hook_force_ned_n)
        self.aircraft.set_hook_force_ned_n(self._hook_force)
        ac, am = self.aircraft, self.airframe
        limits = DemandLimits.of_airframe(am)
        m = am.mass_kg
        F = self._hook_force
        f_req = (acc[0] - F[0] / m, acc[1] - F[1] / m, acc[2] - GRAVITY_MPS2 - F[2] / m)  # from aero + thrust
        sf_ned = np.array([acc[0], acc[1], acc[2] - GRAVITY_MPS2])
        v_air = tuple(hook_vel - np.asarray(self.wind_ned_mps))
        # first guess from the point-mass inversion; density from JSBSim at the planned height
        ac.set_controls(0.0, 0.0, 0.0, 0.5)
        ac.set_state(hook_pos, hook_vel, (0.0, 0.0, math.atan2(v_air[1], v_air[0])), (0.0, 0.0, 0.0), time_s)
        qbar = ac.read().qbar_pa
        d = solve_demand(am, limits, f_req, tuple(acc), v_air, qbar)
        d = solve_demand(am, limits, f_req, tuple(acc), v_air, qbar, d.thrust_n, d.elevator_rad)
        rpy0 = euler_from_axes(*body_axes(d))
        throttle0 = am.thrust_map.throttle_for(math.sqrt(sum(v * v for v in v_air)), d.thrust_n)
        dmax = am.surface_max_rad
        x = np.array([*rpy0, d.elevator_rad / dmax, 0.0, throttle0])
        r_hook = np.asarray(am.hook_frd_m)
        omega_ned = np.asarray(d.omega_ned_rps)

        def residual(x):
            R = np.asarray(euler_to_R_rows(*x[:3]))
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
            raise TrimError(f"cannot trim for the planned state (residual {self.trim_residual:.3g}): "
                                   f"airspeed, load factor or cable force beyond the aircraft's envelope")
        ac.time_s = float(time_s)
        s = ac.read()
        return TrimPoint(Commands(aileron=float(x[4]), elevator=float(x[3]), rudder=0.0, throttle=float(x[5])),
                         s.rpy_rad, s.alpha_rad, s.beta_rad, s.thrust_n, s.current_a, s.elevon_rad, self.trim_residual)
