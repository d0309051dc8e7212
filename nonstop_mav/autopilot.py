"""The carrier's own fixed-wing flight controller: a moving position target in, surfaces out.

Pure Python on floats (no JSBSim, no numpy in the loop: it runs at the simulation rate for every
carrier). The structure, outermost first:

1. Target. A time-parametrised target (pos, vel, acc in local NED), as SET_POSITION_TARGET_LOCAL
   _NED carries it, extrapolated from the setpoint's time to now, so a carrier stays phase-locked
   between setpoints. Missing fields follow the type_mask: velocity and acceleration left out
   are estimated from the stream of setpoints (differences of positions or velocities); no
   position -> velocity tracking; a (nearly) stationary position is circled.
   When setpoints stop for `setpoint_timeout_s`, mode LOITER: a circle around the last target
   at a safe airspeed, flown as a path (no phase), in the direction the carrier was turning.
2. Guidance. The commanded acceleration is the target's, plus PID on the position error in the
   target's path axes (along-track, cross-track, vertical), so a constant offset on an orbit is
   integrated away in the axis it belongs to. Along-track error matters most for the load.
3. Force split. The specific force the airframe must produce is a_cmd - g - F_hook / m (the cable
   force is fed forward, as a load cell at the hook would measure it). Its component along the
   air-relative velocity is the total-energy-rate demand, met by thrust (plus the drag the model
   predicts); the rest is the lift vector, whose direction is the wind-axis bank angle and whose
   magnitude is the angle of attack through the lift curve. So thrust controls total energy and
   pitch (angle of attack) controls its split between height and speed, as in TECS, but in one
   vector equation that also holds in climbing turns with a cable pulling.
4. Attitude. Bank about the air velocity and angle of attack are held by proportional loops that
   produce body-rate commands, on top of the rotation rate of the commanded flight path. Rolling
   about the air velocity (not the body axis) is the turn coordination of a rudderless airframe;
   the rudder output damps sideslip for airframes that have one.
5. Rates. Dynamic inversion of the airframe's own moment model (the published coefficients)
   gives elevator and aileron, with a small integrator each against model error.
Limits: bank, angle of attack (i.e. a lift-coefficient ceiling), airspeed floor and ceiling (the
speed floor takes precedence over position), throttle range, surface travel.

Conventions: NED, body FRD, SI. Outputs are JSBSim-style normalised commands: aileron > 0 rolls
right, elevator > 0 is trailing edge down (nose down), rudder > 0 yaws right, throttle in [0, 1].
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, field
from typing import NamedTuple

G_MPS2 = 9.80665


# --- small float helpers (numpy per call would cost more than the whole control law) -------------------


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _add(a, b, s=1.0):
    return (a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2])


def _scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def _norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def _unit(a, fallback=(1.0, 0.0, 0.0)):
    n = _norm(a)
    return _scale(a, 1.0 / n) if n > 1e-9 else fallback


def _clip(x, lo, hi):
    return lo if x < lo else hi if x > hi else x


def rotation_ned_from_frd(roll: float, pitch: float, yaw: float):
    """Rows of R_ned_from_frd (3-2-1 Euler), as nested tuples."""
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


def _mul_t(R, v):
    return (R[0][0] * v[0] + R[1][0] * v[1] + R[2][0] * v[2],
            R[0][1] * v[0] + R[1][1] * v[1] + R[2][1] * v[2],
            R[0][2] * v[0] + R[1][2] * v[1] + R[2][2] * v[2])


@dataclass(frozen=True)
class Table1D:
    """Piecewise-linear y(x), clamped at the ends (as JSBSim tables)."""

    x: tuple[float, ...]
    y: tuple[float, ...]

    def __call__(self, v: float) -> float:
        x, y = self.x, self.y
        if v <= x[0]:
            return y[0]
        if v >= x[-1]:
            return y[-1]
        i = bisect_right(x, v) - 1
        t = (v - x[i]) / (x[i + 1] - x[i])
        return y[i] + t * (y[i + 1] - y[i])

    def inverse(self, target: float, lo: float, hi: float) -> float:
        """x in [lo, hi] with y(x) = target, for y rising on [lo, hi]; clamped to the ends."""
        ya, yhi = self(lo), self(hi)
        if target <= ya:
            return lo
        if target >= yhi:
            return hi
        x, y = self.x, self.y
        i = bisect_right(x, lo)
        xa = lo
        while True:  # walk the segments up from lo until y passes the target
            xb, yb = (x[i], y[i]) if i < len(x) and x[i] < hi else (hi, yhi)
            if yb >= target:
                return xa + (target - ya) * (xb - xa) / (yb - ya)
            xa, ya, i = xb, yb, i + 1


@dataclass(frozen=True)
class ThrustMap:
    """Steady propeller thrust (N) over airspeed (m/s) x throttle (0..1); rising in throttle
    above the throttle of strongest windmill braking."""

    airspeeds_mps: tuple[float, ...]
    throttles: tuple[float, ...]
    thrust_n: tuple[tuple[float, ...], ...]  # [airspeed][throttle]

    def thrust(self, airspeed: float, throttle: float) -> float:
        v = self.airspeeds_mps
        i = _clip(bisect_right(v, airspeed) - 1, 0, len(v) - 2)
        t = _clip((airspeed - v[i]) / (v[i + 1] - v[i]), 0.0, 1.0)
        row = [a + t * (b - a) for a, b in zip(self.thrust_n[i], self.thrust_n[i + 1])]
        return Table1D(self.throttles, tuple(row))(throttle)

    def throttle_for(self, airspeed: float, thrust_n: float) -> float:
        v = self.airspeeds_mps
        i = _clip(bisect_right(v, airspeed) - 1, 0, len(v) - 2)
        t = _clip((airspeed - v[i]) / (v[i + 1] - v[i]), 0.0, 1.0)
        row = [a + t * (b - a) for a, b in zip(self.thrust_n[i], self.thrust_n[i + 1])]
        th = self.throttles
        # a windmilling propeller brakes hardest at some part throttle (at zero the ESC stops
        # it): below that throttle thrust is not rising, so the search starts there
        k0 = min(range(len(row)), key=row.__getitem__)
        if thrust_n <= row[k0]:
            return th[k0]
        for k in range(k0, len(th) - 1):
            if thrust_n <= row[k + 1]:
                return th[k] + (thrust_n - row[k]) / (row[k + 1] - row[k]) * (th[k + 1] - th[k])
        return th[-1]


@dataclass(frozen=True)
class AirframeModel:
    """What the controller knows about its airframe (SI; coefficients as the aircraft model's).

    Coefficient names follow the usual convention: rates are non-dimensional (p b / 2V, q c / 2V,
    r b / 2V); de, da are the virtual elevator and aileron (rad, elevator trailing edge down and
    aileron roll-right positive); cd_de2 multiplies de^2. inertia_kgm2 = (Ixx, Iyy, Izz, Ixz) with
    Ixz the product of inertia (the tensor holds -Ixz). hook_frd_m: tow hook relative to the CG.
    """

    mass_kg: float
    wing_area_m2: float
    span_m: float
    chord_m: float
    inertia_kgm2: tuple[float, float, float, float]
    cl_alpha: Table1D
    cl_de: float
    cd_alpha: Table1D
    cd_de2: float
    cm_alpha: Table1D
    cm_q: float
    cm_de: float
    croll_beta: float
    croll_p: float
    croll_r: float
    croll_da: float
    cy_beta: float
    cy_p: float
    cy_r: float
    surface_max_rad: float
    alpha_stall_rad: float
    thrust_map: ThrustMap
    hook_frd_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class AutopilotConfig:
    """Gains (1/s, 1/s^2, 1/s^3) and limits (rad, m/s, normalised)."""

    # guidance, per path axis (along, cross, vertical): natural frequency about 0.6 rad/s
    kp_path: tuple[float, float, float] = (0.40, 0.40, 0.40)
    kd_path: tuple[float, float, float] = (1.10, 1.10, 1.10)
    ki_path: tuple[float, float, float] = (0.04, 0.04, 0.04)
    integral_limit_m: float = 25.0
    integral_zone_m: float = 3.0
    accel_limit_mps2: float = 12.0
    # attitude (wind-axis bank, angle of attack) and body rates
    k_bank: float = 3.0
    k_alpha: float = 5.0
    rate_ff_tau_s: float = 0.1
    k_rate: tuple[float, float, float] = (14.0, 14.0, 4.0)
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


class Measurement(NamedTuple):
    """The controller's inputs (an estimator's output on a real aircraft; truth in simulation).

    hook_pos_ned_m, hook_vel_ned_mps: the tow hook; vel_ned_mps: CG over ground; rpy_rad,
    pqr_rps: attitude (3-2-1) and body rates (FRD); airspeed_mps (true), qbar_pa (dynamic
    pressure, what the pitot measures), alpha_rad, beta_rad; wind_ned_mps: wind estimate;
    hook_force_ned_n: the cable force on the carrier (load cell).
    """

    time_s: float
    hook_pos_ned_m: tuple[float, float, float]
    hook_vel_ned_mps: tuple[float, float, float]
    vel_ned_mps: tuple[float, float, float]
    rpy_rad: tuple[float, float, float]
    pqr_rps: tuple[float, float, float]
    airspeed_mps: float
    qbar_pa: float
    alpha_rad: float
    beta_rad: float
    wind_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    hook_force_ned_n: tuple[float, float, float] = (0.0, 0.0, 0.0)


class Commands(NamedTuple):
    """Normalised surface and throttle commands (JSBSim conventions, see module docstring)."""

    aileron: float
    elevator: float
    rudder: float
    throttle: float


class Target(NamedTuple):
    """A target point at one instant (NED)."""

    pos_ned_m: tuple[float, float, float] | None
    vel_ned_mps: tuple[float, float, float]
    acc_ned_mps2: tuple[float, float, float]


class Demand(NamedTuple):
    """The flight state that realises a specific-force demand (used by the controller and by a
    carrier's reset): wind-axis bank, angle of attack, thrust, and the feed-forward body rates."""

    bank_rad: float
    alpha_rad: float
    thrust_n: float
    elevator_rad: float
    lift_n: float
    x_wind: tuple[float, float, float]
    y_wind0: tuple[float, float, float]
    z_wind0: tuple[float, float, float]
    omega_ned_rps: tuple[float, float, float]


def wind_axes(v_air_ned):
    """x along the air velocity; y0, z0 the wings-level right and down axes (no bank)."""
    x = _unit(v_air_ned)
    down = (0.0, 0.0, 1.0)
    z0 = _unit(_add(down, x, -_dot(down, x)), (0.0, 0.0, 1.0))
    return x, _cross(z0, x), z0


def body_axes(d: Demand):
    """Body x, y, z (NED) of zero sideslip at the demand's bank and angle of attack."""
    mu, a = d.bank_rad, d.alpha_rad
    cm, sm = math.cos(mu), math.sin(mu)
    yw = _add(_scale(d.y_wind0, cm), d.z_wind0, sm)
    zw = _add(_scale(d.y_wind0, -sm), d.z_wind0, cm)
    ca, sa = math.cos(a), math.sin(a)
    return _add(_scale(d.x_wind, ca), zw, -sa), yw, _add(_scale(d.x_wind, sa), zw, ca)


def euler_from_axes(xb, yb, zb):
    """3-2-1 Euler angles of the body whose axes (in NED) are xb, yb, zb."""
    return math.atan2(yb[2], zb[2]), math.asin(_clip(-xb[2], -1.0, 1.0)), math.atan2(xb[1], xb[0])


def solve_demand(model: AirframeModel, cfg: AutopilotConfig, f_req_ned, a_ned, v_air_ned, qbar_pa: float,
                 thrust_guess_n: float = 0.0, elevator_guess_rad: float = 0.0, limit: bool = True,
                 passes: int = 2) -> Demand:
    """Bank, angle of attack and thrust that produce the specific force f_req_ned (m/s^2, NED).

    a_ned is the commanded acceleration (for the flight-path rotation rate); v_air_ned the air
    velocity; qbar_pa the dynamic pressure. With limit, bank and angle of attack are clipped.
    Thrust tilts with alpha and the elevator adds lift, so the split is iterated `passes` times
    from the guesses (the last step's, in flight; one pass leaves the crosswind circle's
    vertical error 30 % larger).
    """
    m, S = model.mass_kg, model.wing_area_m2
    V = max(_norm(v_air_ned), 1.0)
    xw, yw0, zw0 = wind_axes(v_air_ned)
    f_along = _dot(f_req_ned, xw)
    f_perp = _add(f_req_ned, xw, -f_along)
    fy, fz = _dot(f_perp, yw0), -_dot(f_perp, zw0)  # lateral and "upward" parts
    mu = math.atan2(fy, fz) if (fy * fy + fz * fz) > 1e-6 else 0.0
    if limit:
        mu = _clip(mu, -cfg.bank_max_rad, cfg.bank_max_rad)
    lift = m * (fy * math.sin(mu) + fz * math.cos(mu))
    q = max(qbar_pa, 1.0)
    alpha = 0.0
    thrust = thrust_guess_n
    de = elevator_guess_rad
    for _ in range(passes):
        cl = (lift - thrust * math.sin(alpha)) / (q * S) - model.cl_de * de
        if limit:
            cl = max(cl, cfg.cl_min)
        alpha = model.cl_alpha.inverse(cl, cfg.alpha_min_rad, cfg.alpha_max_rad if limit else model.alpha_stall_rad)
        drag = q * S * (model.cd_alpha(alpha) + model.cd_de2 * de * de)
        thrust = (m * f_along + drag) / math.cos(alpha)
        de = -(model.cm_alpha(alpha)) / model.cm_de
    a_perp = _add(a_ned, xw, -_dot(a_ned, xw))
    omega = _cross(xw, _scale(a_perp, 1.0 / V))  # rotation rate of the flight path
    return Demand(mu, alpha, thrust, de, lift, xw, yw0, zw0, omega)


def path_axes(vel_ned, fallback):
    """Along-track, cross-track (right), vertical (down-ish) unit vectors of a target velocity."""
    t = _unit(vel_ned, _unit(fallback))
    down = (0.0, 0.0, 1.0)
    v = _unit(_add(down, t, -_dot(down, t)), (0.0, 0.0, 1.0))
    return t, _cross(v, t), v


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
    int_rate: list = field(default_factory=lambda: [0.0, 0.0])
    thrust_n: float = 0.0
    elevator_rad: float = 0.0
    throttle_offset: float = 0.0
    bank_offset: float = 0.0
    alpha_offset: float = 0.0
    prev_cmd: tuple | None = None
    bank_rate_ff: float = 0.0
    alpha_rate_ff: float = 0.0
    last_time: float | None = None


class FixedWingAutopilot:
    """Tracks a moving position target with a fixed-wing airframe (see the module docstring).

    set_setpoint(...) whenever a target arrives; update(measurement) at the control rate returns
    Commands. `mode` is "OFFBOARD" while targets arrive and "LOITER" after the timeout.
    """

    def __init__(self, model: AirframeModel, config: AutopilotConfig | None = None) -> None:
        self.model = model
        self.cfg = config or AutopilotConfig()
        self._s = _State()
        self.last_debug: dict = {}

    @property
    def mode(self) -> str:
        return self._s.mode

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
            s.int_path = [0.0, 0.0, 0.0]
        s.mode = "OFFBOARD"

    def target(self, t: float) -> Target:
        """The target at time t in OFFBOARD mode: the setpoint extrapolated along its motion."""
        s = self._s
        vel, acc = s.sp_vel, s.sp_acc
        dt = t - s.sp_time
        v_t = _add(vel, acc, dt)
        if s.sp_pos is None:
            return Target(None, v_t, acc)
        return Target(_add(_add(s.sp_pos, vel, dt), acc, 0.5 * dt * dt), v_t, acc)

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
        wt = _dot(w, tangent)
        Va = cfg.loiter_airspeed_mps
        vg = wt + math.sqrt(max(Va * Va - _dot(w, w) + wt * wt, 1.0))  # ground speed giving Va
        return Target((c[0] + R * cn, c[1] + R * sn, c[2]), _scale(tangent, vg), (-vg * vg / R * cn, -vg * vg / R * sn, 0.0))

    def _enter_loiter(self, meas: Measurement) -> None:
        s = self._s
        center = s.sp_pos if (s.mode == "OFFBOARD" and s.sp_pos is not None) else meas.hook_pos_ned_m
        rel = _add(meas.hook_pos_ned_m, center, -1.0)
        turn = rel[0] * meas.vel_ned_mps[1] - rel[1] * meas.vel_ned_mps[0]
        s.loiter_dir = 1.0 if turn >= 0.0 else -1.0
        s.loiter_center = center
        s.int_path = [0.0, 0.0, 0.0]
        s.mode = "LOITER"

    # --- the control law ---

    def update(self, meas: Measurement) -> Commands:
        s, cfg, model = self._s, self.cfg, self.model
        t = meas.time_s
        dt = 0.0 if s.last_time is None else max(t - s.last_time, 0.0)
        s.last_time = t
        if s.mode == "OFFBOARD" and t - s.sp_arrival > cfg.setpoint_timeout_s:
            self._enter_loiter(meas)
        elif s.mode == "INIT":
            self._enter_loiter(meas)
        tgt = self._loiter_target(meas) if s.mode == "LOITER" else self.target(t)
        if s.mode == "OFFBOARD" and _norm(tgt.vel_ned_mps) < cfg.min_target_speed_mps and tgt.pos_ned_m is not None:
            # A (nearly) stationary point cannot be held by a fixed wing: circle it instead.
            s.loiter_center = tgt.pos_ned_m
            tgt = self._loiter_target(meas)

        # 2. guidance in path axes
        ax = path_axes(tgt.vel_ned_mps, meas.vel_ned_mps)
        e_p = _add(tgt.pos_ned_m, meas.hook_pos_ned_m, -1.0) if tgt.pos_ned_m is not None else (0.0, 0.0, 0.0)
        e_v = _add(tgt.vel_ned_mps, meas.hook_vel_ned_mps, -1.0)
        a_cmd = tgt.acc_ned_mps2
        lim = cfg.integral_limit_m
        e_path = []
        for i in range(3):
            ep, ev = _dot(e_p, ax[i]), _dot(e_v, ax[i])
            e_path.append(ep)
            if tgt.pos_ned_m is not None and s.mode == "OFFBOARD" and abs(ep) < cfg.integral_zone_m:
                # integrate only near the target: a large capture error must not wind it up
                s.int_path[i] = _clip(s.int_path[i] + ep * dt, -lim, lim)
            a_i = cfg.kp_path[i] * ep + cfg.kd_path[i] * ev + cfg.ki_path[i] * s.int_path[i]
            a_cmd = _add(a_cmd, ax[i], a_i)
        na = _norm(a_cmd)
        if na > cfg.accel_limit_mps2:
            a_cmd = _scale(a_cmd, cfg.accel_limit_mps2 / na)

        # 3. force split: thrust along the air velocity, lift across it
        m = model.mass_kg
        F = meas.hook_force_ned_n
        f_req = (a_cmd[0] - F[0] / m, a_cmd[1] - F[1] / m, a_cmd[2] - G_MPS2 - F[2] / m)
        v_air = _add(meas.vel_ned_mps, meas.wind_ned_mps, -1.0)
        V = meas.airspeed_mps
        xw = _unit(v_air)
        # airspeed envelope first: a speed deficit is an along-track demand that overrides position
        if V < cfg.airspeed_min_mps:
            f_req = _add(f_req, xw, cfg.k_airspeed_floor * (cfg.airspeed_min_mps - V))
        elif V > cfg.airspeed_max_mps:
            f_req = _add(f_req, xw, -cfg.k_airspeed_ceiling * (V - cfg.airspeed_max_mps))
        # A rudderless turn carries sideslip: its side force (published C_Y terms) and the thrust
        # line, now off the air velocity, push sideways across the lift plane. The lift vector
        # only has to supply the rest.
        R = rotation_ned_from_frd(*meas.rpy_rad)
        p, q, r = meas.pqr_rps
        qS = max(meas.qbar_pa, 1.0) * model.wing_area_m2
        Vs = max(V, 1.0)
        b2v, c2v = model.span_m / (2.0 * Vs), model.chord_m / (2.0 * Vs)
        xb, zb = (R[0][0], R[1][0], R[2][0]), (R[0][2], R[1][2], R[2][2])
        lift_dir = _unit(_add(zb, xw, -_dot(zb, xw)), (0.0, 0.0, 1.0))  # wind z: body "down" across the airflow
        yw = _cross(lift_dir, xw)
        side = qS * (model.cy_beta * meas.beta_rad + (model.cy_p * p + model.cy_r * r) * b2v) + s.thrust_n * _dot(xb, yw)
        f_req = _add(f_req, yw, -side / m)
        d = solve_demand(model, cfg, f_req, a_cmd, v_air, meas.qbar_pa, s.thrust_n, s.elevator_rad)
        s.thrust_n, s.elevator_rad = d.thrust_n, d.elevator_rad
        throttle = _clip(model.thrust_map.throttle_for(V, d.thrust_n) + s.throttle_offset, cfg.throttle_min, cfg.throttle_max)

        # 4. attitude: measured wind-axis bank from the body's lift direction
        mu_meas = math.atan2(-_dot(lift_dir, d.y_wind0), _dot(lift_dir, d.z_wind0))
        # the commands' own rates feed forward (an orbit of changing curvature banks continuously)
        if dt > 0.0 and s.prev_cmd is not None:
            k = min(1.0, dt / cfg.rate_ff_tau_s)
            s.bank_rate_ff += k * (_wrap(d.bank_rad - s.prev_cmd[0]) / dt - s.bank_rate_ff)
            s.alpha_rate_ff += k * ((d.alpha_rad - s.prev_cmd[1]) / dt - s.alpha_rate_ff)
        s.prev_cmd = (d.bank_rad, d.alpha_rad)
        mu_dot = cfg.k_bank * _wrap(d.bank_rad + s.bank_offset - mu_meas) + s.bank_rate_ff
        alpha_dot = cfg.k_alpha * (d.alpha_rad + s.alpha_offset - meas.alpha_rad) + s.alpha_rate_ff
        omega_c = _add(d.omega_ned_rps, xw, mu_dot)
        p_c, q_c, r_c = _mul_t(R, omega_c)
        q_c += alpha_dot

        # 5. rate loops by inversion of the moment model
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
            s.int_rate[0] = _clip(s.int_rate[0] + cfg.ki_rate[0] * (p_c - p) * dt, -il, il)
            s.int_rate[1] = _clip(s.int_rate[1] - cfg.ki_rate[1] * (q_c - q) * dt, -il, il)
        da += s.int_rate[0]
        de += s.int_rate[1]
        dmax = model.surface_max_rad
        de = _clip(de, -(dmax - cfg.roll_reserve_frac * dmax), dmax - cfg.roll_reserve_frac * dmax)
        room = dmax - abs(de)
        da = _clip(da, -room, room)
        # turn coordination for airframes with a rudder (positive = right pedal): yaw into the
        # sideslip (beta > 0: air from the right) and make up the commanded yaw rate
        rudder = _clip(cfg.k_rudder_beta * meas.beta_rad + cfg.k_rudder_rate * (r_c - r), -1.0, 1.0)
        self.last_debug = {"a_cmd": a_cmd, "e_path": tuple(e_path), "bank_cmd": d.bank_rad, "bank": mu_meas,
                           "alpha_cmd": d.alpha_rad, "thrust_cmd": d.thrust_n, "mode": s.mode,
                           "target_pos": tgt.pos_ned_m, "target_vel": tgt.vel_ned_mps}
        return Commands(aileron=da / dmax, elevator=de / dmax, rudder=rudder, throttle=throttle)

    def preload(self, commands: Commands, meas: Measurement) -> None:
        """Set the integrators so the next update(meas) returns `commands` (a trimmed start):
        whatever the moment and thrust models miss at the trim point starts out integrated."""
        s = self._s
        s.int_rate, s.int_path, s.throttle_offset = [0.0, 0.0], [0.0, 0.0, 0.0], 0.0
        s.bank_offset = s.alpha_offset = s.bank_rate_ff = s.alpha_rate_ff = 0.0
        s.prev_cmd = None
        for _ in range(2):  # the second pass sees the warm-started force split the next update will
            s.last_time = None
            c = self.update(meas)
        # the lift and side-force models miss the trimmed bank and angle of attack by a little:
        # keep that difference as a bias so the loops start exactly where the trim put them
        dbg = self.last_debug
        s.bank_offset = _wrap(dbg["bank"] - dbg["bank_cmd"])
        s.alpha_offset = meas.alpha_rad - dbg["alpha_cmd"]
        s.last_time = None
        c = self.update(meas)
        dmax = self.model.surface_max_rad
        il = self.cfg.rate_integral_limit_rad
        s.int_rate = [_clip((commands.aileron - c.aileron) * dmax, -il, il), _clip((commands.elevator - c.elevator) * dmax, -il, il)]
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
        acc = _scale(_add(v2, v1, -1.0), 1.0 / (t2 - t1))
    vel = vels[-1][1] if vels and vels[-1][0] == hist[-1][0] else None
    if vel is None and len(poss) >= 2 and poss[-1][0] > poss[-2][0]:
        (t1, p1), (t2, p2) = poss[-2:]
        vel = _scale(_add(p2, p1, -1.0), 1.0 / (t2 - t1))  # chord velocity, at the midpoint
        if len(poss) == 3 and poss[0][0] < t1:
            t0, p0 = poss[0]
            v01 = _scale(_add(p1, p0, -1.0), 1.0 / (t1 - t0))
            a = _scale(_add(vel, v01, -1.0), 2.0 / (t2 - t0))
            if not vels:
                acc = a
            vel = _add(vel, a, 0.5 * (t2 - t1))  # parabola slope at the newest point
    return (vel if vel is not None else zero), acc


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi
