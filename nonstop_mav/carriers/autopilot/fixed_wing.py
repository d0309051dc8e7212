"""The carrier's own fixed-wing flight controller: a moving position target in, surfaces out.

Pure Python on floats (no JSBSim, no numpy in the loop: it runs at the control rate of every
carrier). It implements autopilot.base.Controller. The structure, outermost first:

1. Target. A time-parametrised target (pos, vel, acc in local NED), as SET_POSITION_TARGET_LOCAL
   _NED carries it, extrapolated from the setpoint's time to now, so a carrier stays phase-locked
   between setpoints. Missing fields follow the type_mask: velocity and acceleration left out
   are estimated from the stream of setpoints (differences of positions or velocities); no
   position -> velocity tracking; a (nearly) stationary position is circled.
   When setpoints stop for `setpoint_timeout_s`, mode LOITER: a circle around the last target
   at a safe airspeed, flown as a path (no phase), in the direction the carrier was turning.
2. Guidance. The commanded acceleration is the target's, plus PID on the position error in the
   target's path axes (along-track, cross-track, vertical), plus the acceleration loop's
   integrator: the measured acceleration (accelerometer turned to NED, plus gravity) is driven to
   the commanded one per path axis, so a gust, the cable's pull or the model's error in lift,
   drag or thrust is taken out at the acceleration loop's bandwidth (incremental, INDI-style),
   not through the position error. The gains are designed on the linear model of path_loop.py
   (docs/guidance.md: poles, margins, what they do at the orbit's harmonics and the load's
   modes). Integrators stop while a limit (bank, angle of attack, throttle, the airspeed
   envelope, the acceleration limit) holds the demand back: no wind-up.
3. Force split. The specific force the airframe must produce is a_cmd - g - F_hook / m (the cable
   force is fed forward, as a load cell at the hook would measure it). Its component along the
   air-relative velocity is the total-energy-rate demand, met by thrust (plus the drag the model
   predicts); the rest is the lift vector, whose direction is the wind-axis bank angle and whose
   magnitude is the angle of attack through the lift curve. So thrust controls total energy and
   pitch (angle of attack) controls its split between height and speed, as in TECS, but in one
   vector equation that also holds in climbing turns with a cable pulling.
4. Attitude. Bank about the air velocity and angle of attack are held by proportional loops that
   produce body-rate commands, on top of the rotation rate of the commanded flight path and the
   bank rate the target's own motion asks for (the feed-forward of the plan's changing turn; a
   feed-forward of the whole command's rate, feedback included, made the bank loop resonate at
   1 Hz with a gain of 2). Rolling
   about the air velocity (not the body axis) is the turn coordination of a rudderless airframe;
   the rudder output damps sideslip for airframes that have one.
5. Rates. Dynamic inversion of the airframe's own moment model (the published coefficients)
   gives elevator and aileron, with a small integrator each against model error.
Limits: bank, angle of attack (i.e. a lift-coefficient ceiling), airspeed floor and ceiling (the
speed floor takes precedence over position), throttle range, surface travel.

Conventions: NED, body FRD, SI; outputs as autopilot.base.Commands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from ...physics.constants import GRAVITY_MPS2
from ...physics.rotations import euler_to_R_rows
from .airframe import AirframeModel, DemandLimits, path_axes, solve_demand
from .base import Commands, Controller, Measurement
from .vec import add, clip, cross3, dot, mul_t, norm, scale, unit


@dataclass(frozen=True)
class AutopilotConfig:
    """Gains (1/s, 1/s^2, 1/s^3) and limits (rad, m/s, normalised)."""

    # guidance, per path axis (along, cross, vertical): PID on the hook's position and the
    # acceleration loop's integrator ka (path_loop.py, docs/guidance.md: crossover GUIDANCE_DESIGN)
    kp_path: tuple[float, float, float] = (2.2, 1.4, 2.2)
    kd_path: tuple[float, float, float] = (2.5, 2.0, 2.5)
    ki_path: tuple[float, float, float] = (0.22, 0.14, 0.22)
    ka_path: tuple[float, float, float] = (3.0, 3.0, 4.0)
    integral_limit_m: float = 25.0
    integral_zone_m: float = 3.0
    accel_integral_limit_mps2: float = 3.0  # the most the acceleration loop may add (a fifth of g and some)
    accel_limit_mps2: float = 12.0
    # attitude (wind-axis bank, angle of attack) and body rates
    k_bank: float = 8.0
    k_alpha: float = 8.0
    rate_ff: str = "target"  # the bank rate fed forward: the target's own ("target") or the whole command's ("command": LEGACY_GUIDANCE)
    rate_ff_tau_s: float = 0.1
    k_rate: tuple[float, float, float] = (24.0, 24.0, 4.0)
    ki_rate: tuple[float, float] = (0.5, 0.5)
    rate_integral_limit_rad: float = 0.1
    k_rudder_beta: float = 1.0
    k_rudder_rate: float = 0.1
    # limits
    bank_max_rad: float = math.radians(45.0)
    alpha_max_rad: float = math.radians(12.0)
    alpha_min_rad: float = math.radians(-10.0)
    cl_min: float = -0.3
    airspeed_min_mps: float = 12.0
    airspeed_max_mps: float = 26.0
    k_airspeed_floor: float = 2.0
    k_airspeed_ceiling: float = 1.0
    throttle_min: float = 0.0
    throttle_max: float = 1.0
    roll_reserve_frac: float = 0.25
    # target handling and fallback
    setpoint_timeout_s: float = 1.0
    loiter_radius_m: float = 60.0
    loiter_airspeed_mps: float = 16.0
    min_target_speed_mps: float = 8.0
    # setpoint semantics (what the flight stack honours, mavlink/dialects.py): "track" follows
    # position, velocity and acceleration in time; "path" is PX4's fixed-wing offboard: the path
    # through the setpoint tangent to its horizontal velocity, its curvature from the normal
    # acceleration, the altitude from its position, at the trim airspeed (PX4's FW_AIRSPD_TRIM:
    # its path mode takes no speed from the setpoint nor from MAV_CMD_DO_CHANGE_SPEED)
    guidance: str = "track"
    airspeed_trim_mps: float | None = None  # "path": the airspeed flown (None: loiter_airspeed_mps)
    # attitude targets (ArduPlane GUIDED's SET_ATTITUDE_TARGET): roll and pitch held with these
    # time constants (ArduPlane's RLL2SRV_TCONST, PTCH2SRV_TCONST), lapsing after the timeout
    attitude_tconst_s: tuple[float, float] = (0.5, 0.5)
    attitude_timeout_s: float = 3.0

    @property
    def trim_airspeed_mps(self) -> float:
        """The airspeed "path" guidance flies: airspeed_trim_mps, else the loiter airspeed."""
        return self.airspeed_trim_mps or self.loiter_airspeed_mps

    @property
    def demand_limits(self) -> DemandLimits:
        return DemandLimits(self.bank_max_rad, self.alpha_min_rad, self.alpha_max_rad, self.cl_min)


LEGACY_GUIDANCE = {"kp_path": (0.40, 0.40, 0.40), "kd_path": (1.10, 1.10, 1.10), "ki_path": (0.04, 0.04, 0.04),
                   "ka_path": (0.0, 0.0, 0.0), "k_bank": 3.0, "k_alpha": 5.0, "k_rate": (14.0, 14.0, 4.0), "rate_ff": "command"}
"""The guidance before docs/guidance.md's design (main 7c1c752), for comparison: the path loop at
0.08 Hz (poles about -0.16 and -0.47 +/- 0.17j rad/s, on n5's first orbit harmonics), no
acceleration loop, bank 3/s and angle of attack 5/s with the whole command's rates fed forward."""
GUIDANCES = {"designed": {}, "legacy": LEGACY_GUIDANCE}
"""The carrier guidance a mission or campaign may name (AutopilotConfig fields over the defaults)."""


class Target(NamedTuple):
    """A target point at one instant (NED)."""

    pos_ned_m: tuple[float, float, float] | None
    vel_ned_mps: tuple[float, float, float]
    acc_ned_mps2: tuple[float, float, float]


class Diagnostics(NamedTuple):
    """What the last update computed (SI, NED): commanded acceleration, position error in path
    axes (along, cross, vertical), commanded and measured wind-axis bank, commanded angle of
    attack and thrust, and the target it tracked."""

    a_cmd_ned_mps2: tuple[float, float, float]
    e_path_m: tuple[float, float, float]
    bank_cmd_rad: float
    bank_rad: float
    alpha_cmd_rad: float
    thrust_cmd_n: float
    target_pos_ned_m: tuple[float, float, float] | None
    target_vel_ned_mps: tuple[float, float, float]


@dataclass
class _State:
    mode: str = "INIT"
    sp_pos: tuple | None = None
    sp_vel: tuple | None = None
    sp_acc: tuple | None = None
    sp_time: float = 0.0
    sp_arrival: float = -1e9
    hist: list = field(default_factory=list)  # last three setpoints (time, pos, vel), for estimates
    loiter_center: tuple | None = None
    loiter_dir: float = 1.0
    int_path: list = field(default_factory=lambda: [0.0, 0.0, 0.0])
    int_accel: list = field(default_factory=lambda: [0.0, 0.0, 0.0])  # the acceleration loop's D, path axes (m/s^2)
    int_rate: list = field(default_factory=lambda: [0.0, 0.0])
    thrust_n: float = 0.0
    elevator_rad: float = 0.0
    throttle_offset: float = 0.0
    bank_offset: float = 0.0
    alpha_offset: float = 0.0
    prev_bank_ff: float | None = None
    bank_rate_ff: float = 0.0
    alpha_rate_ff: float = 0.0
    prev_cmd: tuple | None = None  # the last command's bank and angle of attack (rate_ff "command")
    last_time: float | None = None
    att: tuple | None = None  # attitude target (roll_rad, pitch_rad, throttle)
    att_arrival: float = -1e9


class FixedWingAutopilot(Controller):
    """Tracks a moving position target with a fixed-wing airframe (see the module docstring).

    set_setpoint(...) whenever a target arrives; update(measurement) at the control rate returns
    Commands. `mode` is "OFFBOARD" while targets arrive and "LOITER" after the timeout.
    """

    def __init__(self, model: AirframeModel, config: AutopilotConfig | None = None) -> None:
        self.model = model
        self.cfg = config or AutopilotConfig()
        self._s = _State()
        self.diagnostics: Diagnostics | None = None
        self.last_demand = None

    @property
    def mode(self) -> str:
        return self._s.mode

    @property
    def target_pos_ned_m(self):
        return None if self.diagnostics is None else self.diagnostics.target_pos_ned_m

    # --- targets ---

    def set_setpoint(self, time_s: float, pos_ned_m=None, vel_ned_mps=None, acc_ned_mps2=None,
                     arrival_time_s: float | None = None) -> None:
        """A new target valid at time_s; any field may be None (MAVLink type_mask).

        arrival_time_s: when it was received (defaults to time_s); the timeout counts from it.
        """
        s = self._s
        if s.hist and time_s <= s.hist[-1][0]:
            s.hist = []  # time went back (a reset): the stream's history no longer applies
        s.hist = (s.hist + [(float(time_s), pos_ned_m, vel_ned_mps)])[-3:]
        s.sp_pos = tuple(float(v) for v in pos_ned_m) if pos_ned_m is not None else None
        s.sp_vel = tuple(float(v) for v in vel_ned_mps) if vel_ned_mps is not None else None
        s.sp_acc = tuple(float(v) for v in acc_ned_mps2) if acc_ned_mps2 is not None else None
        if s.sp_vel is None or s.sp_acc is None:  # fields the type_mask leaves out: from the stream
            v_est, a_est = _stream_motion(s.hist)
            s.sp_vel = s.sp_vel or v_est
            s.sp_acc = s.sp_acc or a_est
        s.sp_time = float(time_s)
        s.sp_arrival = float(time_s if arrival_time_s is None else arrival_time_s)
        if s.mode != "OFFBOARD":
            s.int_path, s.int_accel = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        s.mode = "OFFBOARD"
        s.att = None

    def set_attitude_target(self, time_s: float, roll_rad: float, pitch_rad: float, throttle: float,
                            arrival_time_s: float | None = None) -> None:
        """Hold roll and pitch (rad, 3-2-1 Euler) and throttle (0..1) until the next target or
        the attitude timeout (counted from arrival_time_s, default time_s); then loiter."""
        s, cfg = self._s, self.cfg
        lim = cfg.bank_max_rad
        s.att = (clip(float(roll_rad), -lim, lim), clip(float(pitch_rad), -math.radians(30.0), math.radians(30.0)),
                 clip(float(throttle), cfg.throttle_min, cfg.throttle_max))
        s.att_arrival = float(time_s if arrival_time_s is None else arrival_time_s)
        s.mode = "OFFBOARD"

    def target(self, t: float, meas: Measurement | None = None) -> Target:
        """The target at time t in OFFBOARD mode: the setpoint extrapolated along its motion
        ("track"), or the point of the setpoint's path nearest the hook ("path", needs meas)."""
        s = self._s
        if self.cfg.guidance == "path" and meas is not None and s.sp_pos is not None:
            if math.hypot(s.sp_vel[0], s.sp_vel[1]) < 1.0:  # a position alone: PX4 loiters about it
                s.loiter_center = s.sp_pos
                return self._loiter_target(meas)
            return self._path_target(meas)
        vel, acc = s.sp_vel, s.sp_acc
        dt = t - s.sp_time
        v_t = add(vel, acc, dt)
        if s.sp_pos is None:
            return Target(None, v_t, acc)
        return Target(add(add(s.sp_pos, vel, dt), acc, 0.5 * dt * dt), v_t, acc)

    def _path_target(self, meas: Measurement) -> Target:
        """PX4's fixed-wing path setpoint: the arc through the setpoint's position tangent to its
        horizontal velocity, of the curvature its acceleration's normal part gives, at the setpoint's
        altitude; the target is the arc's point nearest the hook (so no along-track error), moving
        at the ground speed that gives the trim airspeed in the estimated wind."""
        s, cfg = self._s, self.cfg
        p, v, a = s.sp_pos, s.sp_vel, s.sp_acc
        th = unit((v[0], v[1], 0.0))
        v2 = v[0] * v[0] + v[1] * v[1]
        ah = (a[0], a[1], 0.0)
        an = add(ah, th, -dot(ah, th))
        kappa = norm(an) / max(v2, 1.0)
        x = meas.hook_pos_ned_m
        if kappa < 1e-4:  # straight: radius over 10 km
            along = (x[0] - p[0]) * th[0] + (x[1] - p[1]) * th[1]
            q, tangent, centre_dir, R = (p[0] + along * th[0], p[1] + along * th[1]), th, None, None
        else:
            R = 1.0 / kappa
            nrm = unit(an)
            c = (p[0] + R * nrm[0], p[1] + R * nrm[1])
            d = unit((x[0] - c[0], x[1] - c[1], 0.0), (-nrm[0], -nrm[1], 0.0))
            sgn = 1.0 if (nrm[1] * th[0] - nrm[0] * th[1]) >= 0.0 else -1.0  # which way round the arc runs
            q, tangent, centre_dir = (c[0] + R * d[0], c[1] + R * d[1]), (-d[1] * sgn, d[0] * sgn, 0.0), (-d[0], -d[1], 0.0)
        Va = clip(cfg.trim_airspeed_mps, cfg.airspeed_min_mps, cfg.airspeed_max_mps)
        w = meas.wind_ned_mps
        wt = w[0] * tangent[0] + w[1] * tangent[1]
        vg = wt + math.sqrt(max(Va * Va - (w[0] * w[0] + w[1] * w[1]) + wt * wt, 1.0))
        acc = (0.0, 0.0, 0.0) if centre_dir is None else scale(centre_dir, vg * vg / R)
        # PX4's TECS follows a moving altitude setpoint with the rate its trajectory generator
        # differentiates from it (the setpoint's own vz is ignored): here the rate of the stream's z
        zs = [(t_, p_[2]) for t_, p_, _ in s.hist if p_ is not None]
        zdot = (zs[-1][1] - zs[-2][1]) / (zs[-1][0] - zs[-2][0]) if len(zs) >= 2 and zs[-1][0] > zs[-2][0] else 0.0
        return Target((q[0], q[1], p[2]), (tangent[0] * vg, tangent[1] * vg, zdot), acc)

    def _loiter_target(self, meas: Measurement) -> Target:
        """Phase-free circle around the loiter centre at the loiter airspeed."""
        s, cfg = self._s, self.cfg
        c = s.loiter_center
        rn, re = meas.hook_pos_ned_m[0] - c[0], meas.hook_pos_ned_m[1] - c[1]
        th = math.atan2(re, rn) if rn * rn + re * re > 1.0 else math.atan2(meas.vel_ned_mps[1], meas.vel_ned_mps[0]) - s.loiter_dir * math.pi / 2
        R = cfg.loiter_radius_m
        cn, sn = math.cos(th), math.sin(th)
        tangent = (-sn * s.loiter_dir, cn * s.loiter_dir, 0.0)
        w = meas.wind_ned_mps
        wt = dot(w, tangent)
        Va = cfg.loiter_airspeed_mps
        vg = wt + math.sqrt(max(Va * Va - dot(w, w) + wt * wt, 1.0))  # ground speed giving Va
        return Target((c[0] + R * cn, c[1] + R * sn, c[2]), scale(tangent, vg), (-vg * vg / R * cn, -vg * vg / R * sn, 0.0))

    def _enter_loiter(self, meas: Measurement) -> None:
        s = self._s
        center = s.sp_pos if (s.mode == "OFFBOARD" and s.sp_pos is not None) else meas.hook_pos_ned_m
        rel = add(meas.hook_pos_ned_m, center, -1.0)
        turn = rel[0] * meas.vel_ned_mps[1] - rel[1] * meas.vel_ned_mps[0]
        s.loiter_dir = 1.0 if turn >= 0.0 else -1.0
        s.loiter_center = center
        s.int_path, s.int_accel = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        s.mode = "LOITER"

    # --- the control law ---

    def update(self, meas: Measurement) -> Commands:
        s, cfg, model = self._s, self.cfg, self.model
        t = meas.time_s
        dt = 0.0 if s.last_time is None else max(t - s.last_time, 0.0)
        s.last_time = t
        if s.mode == "OFFBOARD" and s.att is not None:
            if t - s.att_arrival <= cfg.attitude_timeout_s:
                return self._attitude_update(meas, dt)
            s.att, s.sp_pos = None, None  # lapsed: loiter where it is, as ArduPlane's guided point
            self._enter_loiter(meas)
        if s.mode == "OFFBOARD" and t - s.sp_arrival > cfg.setpoint_timeout_s:
            self._enter_loiter(meas)
        elif s.mode == "INIT":
            self._enter_loiter(meas)
        tgt = self._loiter_target(meas) if s.mode == "LOITER" else self.target(t, meas)
        if s.mode == "OFFBOARD" and norm(tgt.vel_ned_mps) < cfg.min_target_speed_mps and tgt.pos_ned_m is not None:
            # A (nearly) stationary point cannot be held by a fixed wing: circle it instead.
            s.loiter_center = tgt.pos_ned_m
            tgt = self._loiter_target(meas)

        # 2. guidance in path axes: PID on the position error over the target's acceleration,
        # plus the acceleration loop's integrator
        ax = path_axes(tgt.vel_ned_mps, meas.vel_ned_mps)
        e_p = add(tgt.pos_ned_m, meas.hook_pos_ned_m, -1.0) if tgt.pos_ned_m is not None else (0.0, 0.0, 0.0)
        e_v = add(tgt.vel_ned_mps, meas.hook_vel_ned_mps, -1.0)
        a_guid = tgt.acc_ned_mps2
        e_path = []
        for i in range(3):
            ep, ev = dot(e_p, ax[i]), dot(e_v, ax[i])
            e_path.append(ep)
            a_i = cfg.kp_path[i] * ep + cfg.kd_path[i] * ev + cfg.ki_path[i] * s.int_path[i]
            a_guid = add(a_guid, ax[i], a_i)
        accel_loop = meas.accel_ned_mps2 is not None and s.mode == "OFFBOARD"
        a_cmd = a_guid
        if accel_loop:
            for i in range(3):
                a_cmd = add(a_cmd, ax[i], s.int_accel[i])
        na = norm(a_cmd)
        held = na > cfg.accel_limit_mps2  # a limit holds the demand back: the integrators wait
        if held:
            a_cmd = scale(a_cmd, cfg.accel_limit_mps2 / na)

        # 3. force split: thrust along the air velocity, lift across it
        m = model.mass_kg
        F = meas.hook_force_ned_n
        f_req = (a_cmd[0] - F[0] / m, a_cmd[1] - F[1] / m, a_cmd[2] - GRAVITY_MPS2 - F[2] / m)
        v_air = add(meas.vel_ned_mps, meas.wind_ned_mps, -1.0)
        V = meas.airspeed_mps
        xw = unit(v_air)
        # airspeed envelope first: a speed deficit is an along-track demand that overrides position
        if V < cfg.airspeed_min_mps:
            f_req = add(f_req, xw, cfg.k_airspeed_floor * (cfg.airspeed_min_mps - V))
            held = True
        elif V > cfg.airspeed_max_mps:
            f_req = add(f_req, xw, -cfg.k_airspeed_ceiling * (V - cfg.airspeed_max_mps))
            held = True
        # A rudderless turn carries sideslip: its side force (published C_Y terms) and the thrust
        # line, now off the air velocity, push sideways across the lift plane. The lift vector
        # only has to supply the rest.
        R = euler_to_R_rows(*meas.rpy_rad)
        p, q, r = meas.pqr_rps
        qS = max(meas.qbar_pa, 1.0) * model.wing_area_m2
        Vs = max(V, 1.0)
        b2v, c2v = model.span_m / (2.0 * Vs), model.chord_m / (2.0 * Vs)
        xb, zb = (R[0][0], R[1][0], R[2][0]), (R[0][2], R[1][2], R[2][2])
        lift_dir = unit(add(zb, xw, -dot(zb, xw)), (0.0, 0.0, 1.0))  # wind z: body "down" across the airflow
        yw = cross3(lift_dir, xw)
        side = qS * (model.cy_beta * meas.beta_rad + (model.cy_p * p + model.cy_r * r) * b2v) + s.thrust_n * dot(xb, yw)
        f_req = add(f_req, yw, -side / m)
        d = solve_demand(model, cfg.demand_limits, f_req, a_cmd, v_air, meas.qbar_pa, s.thrust_n, s.elevator_rad)
        s.thrust_n, s.elevator_rad = d.thrust_n, d.elevator_rad
        self.last_demand = d  # what a companion turns into an attitude target
        throttle_raw = model.thrust_map.throttle_for(V, d.thrust_n) + s.throttle_offset
        throttle = clip(throttle_raw, cfg.throttle_min, cfg.throttle_max)
        lim = cfg.demand_limits
        held = (held or throttle != throttle_raw or abs(d.bank_rad) >= lim.bank_max_rad - 1e-9
                or d.alpha_rad >= lim.alpha_max_rad - 1e-9 or d.alpha_rad <= lim.alpha_min_rad + 1e-9)
        if not held and dt > 0.0 and tgt.pos_ned_m is not None and s.mode == "OFFBOARD":
            il, al = cfg.integral_limit_m, cfg.accel_integral_limit_mps2
            for i in range(3):
                if abs(e_path[i]) < cfg.integral_zone_m:  # only near the target: a capture error must not wind it up
                    s.int_path[i] = clip(s.int_path[i] + e_path[i] * dt, -il, il)
                if accel_loop:
                    s.int_accel[i] = clip(s.int_accel[i] + cfg.ka_path[i] * dot(add(a_guid, meas.accel_ned_mps2, -1.0), ax[i]) * dt, -al, al)

        # 4. attitude: measured wind-axis bank from the body's lift direction
        mu_meas = math.atan2(-dot(lift_dir, d.y_wind0), dot(lift_dir, d.z_wind0))
        # the bank the target's own motion asks for (its acceleration against gravity, in its path
        # axes) changes along an orbit of changing curvature: its rate is fed forward
        k = min(1.0, dt / cfg.rate_ff_tau_s) if dt > 0.0 else 0.0
        if cfg.rate_ff == "target":
            g_t = (tgt.acc_ned_mps2[0], tgt.acc_ned_mps2[1], tgt.acc_ned_mps2[2] - GRAVITY_MPS2)
            bank_ff = math.atan2(dot(g_t, ax[1]), -dot(g_t, ax[2]))
            if dt > 0.0 and s.prev_bank_ff is not None:
                s.bank_rate_ff += k * (_wrap(bank_ff - s.prev_bank_ff) / dt - s.bank_rate_ff)
            s.prev_bank_ff = bank_ff
        else:  # the whole command's rates, feedback included (LEGACY_GUIDANCE: it resonates at 1 Hz)
            if dt > 0.0 and s.prev_cmd is not None:
                s.bank_rate_ff += k * (_wrap(d.bank_rad - s.prev_cmd[0]) / dt - s.bank_rate_ff)
                s.alpha_rate_ff += k * ((d.alpha_rad - s.prev_cmd[1]) / dt - s.alpha_rate_ff)
            s.prev_cmd = (d.bank_rad, d.alpha_rad)
        mu_dot = cfg.k_bank * _wrap(d.bank_rad + s.bank_offset - mu_meas) + s.bank_rate_ff
        alpha_dot = cfg.k_alpha * (d.alpha_rad + s.alpha_offset - meas.alpha_rad) + s.alpha_rate_ff
        omega_c = add(d.omega_ned_rps, xw, mu_dot)
        p_c, q_c, r_c = mul_t(R, omega_c)
        q_c += alpha_dot

        da, de, rudder = self._surfaces(meas, R, (p_c, q_c, r_c), qS, b2v, c2v, dt)
        self.diagnostics = Diagnostics(a_cmd, tuple(e_path), d.bank_rad, mu_meas, d.alpha_rad, d.thrust_n,
                                       tgt.pos_ned_m, tgt.vel_ned_mps)
        dmax = model.surface_max_rad
        return Commands(aileron=da / dmax, elevator=de / dmax, rudder=rudder, throttle=throttle)

    def _surfaces(self, meas: Measurement, R, rates_c, qS: float, b2v: float, c2v: float, dt: float):
        """Stage 5: elevator, aileron (rad) and rudder (normalised) for the commanded body rates
        (rad/s, FRD), by inversion of the airframe's moment model with an integrator each."""
        s, cfg, model = self._s, self.cfg, self.model
        p, q, r = meas.pqr_rps
        p_c, q_c, r_c = rates_c
        Ixx, Iyy, Izz, Ixz = model.inertia_kgm2
        kr = cfg.k_rate
        pd_c, qd_c, rd_c = kr[0] * (p_c - p), kr[1] * (q_c - q), kr[2] * (r_c - r)
        # Euler's equations with the product of inertia: moments for the commanded accelerations
        L_m = Ixx * pd_c - Ixz * rd_c + (Izz - Iyy) * q * r - Ixz * p * q
        M_m = Iyy * qd_c + (Ixx - Izz) * p * r + Ixz * (p * p - r * r)
        cl_req = L_m / (qS * model.span_m)
        cm_req = M_m / (qS * model.chord_m)
        da = (cl_req - model.croll_beta * meas.beta_rad - model.croll_p * p * b2v - model.croll_r * r * b2v) / model.croll_da
        de = (cm_req - model.cm_alpha(meas.alpha_rad) - model.cm_q * q * c2v) / model.cm_de
        il = cfg.rate_integral_limit_rad
        if dt > 0.0:
            # a persistent rate deficit means the moment model is off: integrate a surface offset
            s.int_rate[0] = clip(s.int_rate[0] + cfg.ki_rate[0] * (p_c - p) * dt, -il, il)
            s.int_rate[1] = clip(s.int_rate[1] - cfg.ki_rate[1] * (q_c - q) * dt, -il, il)
        da += s.int_rate[0]
        de += s.int_rate[1]
        dmax = model.surface_max_rad
        de = clip(de, -(dmax - cfg.roll_reserve_frac * dmax), dmax - cfg.roll_reserve_frac * dmax)
        room = dmax - abs(de)
        da = clip(da, -room, room)
        # turn coordination for airframes with a rudder (positive = right pedal): yaw into the
        # sideslip (beta > 0: air from the right) and make up the commanded yaw rate
        rudder = clip(cfg.k_rudder_beta * meas.beta_rad + cfg.k_rudder_rate * (r_c - r), -1.0, 1.0)
        return da, de, rudder

    def _attitude_update(self, meas: Measurement, dt: float) -> Commands:
        """Hold the attitude target: roll and pitch errors through first-order time constants,
        the coordinated turn's yaw rate for the bank, to body rates, to surfaces; throttle as
        commanded (ArduPlane GUIDED with SET_ATTITUDE_TARGET)."""
        s, cfg, model = self._s, self.cfg, self.model
        roll_c, pitch_c, throttle = s.att
        phi, theta, _ = meas.rpy_rad
        V = max(meas.airspeed_mps, 1.0)
        phi_dot = _wrap(roll_c - phi) / cfg.attitude_tconst_s[0]
        theta_dot = (pitch_c - theta) / cfg.attitude_tconst_s[1]
        sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
        p, q, r = meas.pqr_rps
        # the turn the aircraft is in (a cable's pull makes it differ from g tan(roll) / V)
        psi_dot = (q * sp + r * cp) / max(ct, 0.1)
        rates_c = (phi_dot - st * psi_dot, cp * theta_dot + sp * ct * psi_dot, -sp * theta_dot + cp * ct * psi_dot)
        R = euler_to_R_rows(*meas.rpy_rad)
        qS = max(meas.qbar_pa, 1.0) * model.wing_area_m2
        da, de, rudder = self._surfaces(meas, R, rates_c, qS, model.span_m / (2.0 * V), model.chord_m / (2.0 * V), dt)
        dmax = model.surface_max_rad
        self.diagnostics = Diagnostics((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), roll_c, phi, pitch_c - theta, 0.0, None, meas.vel_ned_mps)
        return Commands(aileron=da / dmax, elevator=de / dmax, rudder=rudder, throttle=throttle)

    def preload(self, commands: Commands, meas: Measurement) -> None:
        """Set the integrators so the next update(meas) returns `commands` (a trimmed start):
        whatever the moment and thrust models miss at the trim point starts out integrated."""
        s = self._s
        s.int_rate, s.int_path, s.int_accel, s.throttle_offset = [0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.0
        s.bank_offset = s.alpha_offset = s.bank_rate_ff = s.alpha_rate_ff = 0.0
        s.prev_bank_ff, s.prev_cmd = None, None
        for _ in range(2):  # the second pass sees the warm-started force split the next update will
            s.last_time = None
            c = self.update(meas)
        # the lift and side-force models miss the trimmed bank and angle of attack by a little:
        # keep that difference as a bias so the loops start exactly where the trim put them
        dg = self.diagnostics
        s.bank_offset = _wrap(dg.bank_rad - dg.bank_cmd_rad)
        s.alpha_offset = meas.alpha_rad - dg.alpha_cmd_rad
        s.last_time = None
        c = self.update(meas)
        dmax = self.model.surface_max_rad
        il = self.cfg.rate_integral_limit_rad
        s.int_rate = [clip((commands.aileron - c.aileron) * dmax, -il, il), clip((commands.elevator - c.elevator) * dmax, -il, il)]
        s.throttle_offset = commands.throttle - c.throttle
        s.last_time = None


def _stream_motion(hist):
    """Velocity and acceleration at the newest setpoint, from the stream itself: for fields the
    type_mask leaves out. Velocities difference to an acceleration; positions fit a parabola."""
    zero = (0.0, 0.0, 0.0)
    vels = [(t, v) for t, _, v in hist if v is not None]
    poss = [(t, p) for t, p, _ in hist if p is not None]
    acc = zero
    if len(vels) >= 2 and vels[-1][0] > vels[-2][0]:
        (t1, v1), (t2, v2) = vels[-2:]
        acc = scale(add(v2, v1, -1.0), 1.0 / (t2 - t1))
    vel = vels[-1][1] if vels and vels[-1][0] == hist[-1][0] else None
    if vel is None and len(poss) >= 2 and poss[-1][0] > poss[-2][0]:
        (t1, p1), (t2, p2) = poss[-2:]
        vel = scale(add(p2, p1, -1.0), 1.0 / (t2 - t1))  # chord velocity, at the midpoint
        if len(poss) == 3 and poss[0][0] < t1:
            t0, p0 = poss[0]
            v01 = scale(add(p1, p0, -1.0), 1.0 / (t1 - t0))
            a = scale(add(vel, v01, -1.0), 2.0 / (t2 - t0))
            if not vels:
                acc = a
            vel = add(vel, a, 0.5 * (t2 - t1))  # parabola slope at the newest point
    return (vel if vel is not None else zero), acc


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi
