"""A carrier's onboard navigation filter: an error-state extended Kalman filter on the IMU,
corrected by GNSS, barometer, pitot, a zero-sideslip pseudo-measurement and magnetometer heading.

Nominal state: CG position and velocity (local NED), attitude (unit quaternion, body FRD in
NED), gyro and accelerometer biases (FRD), horizontal wind (NE; the vertical wind is taken as
zero) and the barometer's offset. Error state (18): dp, dv, dtheta (attitude error in NED:
R_true = (I + [dtheta]x) R_est), dbg, dba, dwind (2), dbaro. Conventions: SI, NED, FRD.

Prediction runs every control step on the step's averaged IMU sample (trapezoid rule in
velocity, mid-step attitude in the specific-force rotation), with WGS-84 normal gravity and
the Coriolis term. Slow sensors are fused at their own rates as sequential scalar updates
(cheap: no matrix inverse). GNSS arrives latency_s late: it is compared against the buffered
state at its time of validity, and the error at that time is related to the current one by
dp(t_m) = dp(t) - L dv(t) (L the age); corrections also shift the buffer, so later delayed
fixes see a consistent history. The airspeed fixes the wind along the air velocity; the
zero-sideslip pseudo-measurement fixes it across. The X8 has no rudder and turns with a
steady sideslip (2.8 deg mean on a 60 m circle at 16 m/s, measured): fused as a full update,
that correlated error pulls the yaw by about a degree, so the pseudo-measurement corrects the
wind only (a consider update) with a sigma that covers the real sideslip.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..physics.constants import isa_density_kgpm3
from .base import NavEstimate
from .sensing import Readings, SensorConfig, airspeeds_from_dp

N_STATE = 18
_P, _V, _TH, _BG, _BA, _W, _BB = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15), slice(15, 17), 17
_OMEGA_EARTH_RPS = 7.292115e-5  # WGS-84


@dataclass(frozen=True)
class EstimatorConfig:
    """The filter's own tuning (the sensor noise figures come from the SensorConfig).

    accel_extra_noise_mps2_per_rthz, gyro_extra_noise_rps_per_rthz: process noise on velocity
    and attitude beyond the IMU's own (the step-averaged IMU against the plant's integrator); wind_walk:
    random walk of the horizontal wind; sideslip_sigma_rad: noise of the zero-sideslip
    pseudo-measurement (PX4's EKF2 uses 0.3 rad; here 0.1 rad, twice the X8's sideslip in turns); heading_*: magnetometer heading fusion; init_*: the 1-sigma of the
    converged filter at reset (what the pre-flight alignment leaves).
    """

    # measured on JSBSim flights (tests/test_estimator.py): the velocity errors are consistent
    # on the accelerometer's own noise; the attitude needs about twice the gyro's density (the
    # plant's integration against the filter's step-averaged IMU in turns: NEES 2.50 at 5e-4; it
    # took 1e-3 while the IMU averaged only the step's two end points, not JSBSim's steps inside)
    accel_extra_noise_mps2_per_rthz: float = 0.0
    gyro_extra_noise_rps_per_rthz: float = 5e-4
    wind_walk_mps_per_rts: float = 0.05
    sideslip_sigma_rad: float = 0.1
    heading_sigma_rad: float = math.radians(3.0)
    air_data_rate_hz: float = 10.0
    heading_rate_hz: float = 1.0
    init_pos_sigma_m: float = 0.02
    init_vel_sigma_mps: float = 0.03
    init_tilt_sigma_rad: float = math.radians(0.3)
    init_yaw_sigma_rad: float = math.radians(1.0)
    init_wind_sigma_mps: float = 0.3
    init_baro_sigma_m: float = 0.1  # the alignment's: one baro sample against the estimated height


def normal_gravity_mps2(lat_rad: float, alt_m: float) -> float:
    """WGS-84 normal (effective, centrifugal included) gravity: Somigliana's formula with the
    free-air height correction."""
    s2 = math.sin(lat_rad) ** 2
    g0 = 9.7803253359 * (1.0 + 0.00193185265241 * s2) / math.sqrt(1.0 - 0.00669437999013 * s2)
    return g0 - 3.086e-6 * alt_m


def _quat_mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def _quat_exp(rx, ry, rz):
    """Unit quaternion of the rotation vector (rx, ry, rz)."""
    a = math.sqrt(rx * rx + ry * ry + rz * rz)
    if a < 1e-12:
        return (1.0, 0.5 * rx, 0.5 * ry, 0.5 * rz)
    s = math.sin(0.5 * a) / a
    return (math.cos(0.5 * a), s * rx, s * ry, s * rz)


def _quat_rows(q) -> tuple:
    """R_ned_from_frd of a unit quaternion, as nested tuples of floats."""
    w, x, y, z = q
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def _euler_quat(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = (math.cos(0.5 * roll), math.sin(0.5 * roll), math.cos(0.5 * pitch),
                              math.sin(0.5 * pitch), math.cos(0.5 * yaw), math.sin(0.5 * yaw))
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _mul(R, u):
    return (R[0][0] * u[0] + R[0][1] * u[1] + R[0][2] * u[2], R[1][0] * u[0] + R[1][1] * u[1] + R[1][2] * u[2],
            R[2][0] * u[0] + R[2][1] * u[1] + R[2][2] * u[2])


def _mul_t(R, u):
    return (R[0][0] * u[0] + R[1][0] * u[1] + R[2][0] * u[2], R[0][1] * u[0] + R[1][1] * u[1] + R[2][1] * u[2],
            R[0][2] * u[0] + R[1][2] * u[1] + R[2][2] * u[2])


def attitude_error_ned(R_true: np.ndarray, R_est: np.ndarray) -> np.ndarray:
    """The NED rotation vector dtheta with R_true = exp([dtheta]x) R_est (rad)."""
    E = R_true @ R_est.T
    c = max(-1.0, min(1.0, 0.5 * (np.trace(E) - 1.0)))
    a = math.acos(c)
    v = np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
    return 0.5 * v if a < 1e-9 else v * (a / (2.0 * math.sin(a)))


class NavFilter:
    """The error-state EKF of one carrier (see the module docstring).

    sensors: the suite's configuration (noise figures for the filter); dt_s: the control step;
    hook_frd_m: the tow hook relative to the CG; lat_rad, alt_msl_m: the site (gravity and the
    ISA density's reference height: NED down 0 is alt_msl_m above sea level).
    """

    def __init__(self, sensors: SensorConfig, dt_s: float, hook_frd_m, lat_rad: float, alt_msl_m: float,
                 cfg: EstimatorConfig | None = None) -> None:
        self.sensors, self.cfg, self.dt_s = sensors, cfg or EstimatorConfig(), float(dt_s)
        c, imu, g = self.cfg, sensors.imu, sensors.gnss
        self._hook = tuple(float(x) for x in hook_frd_m)
        self.alt0_m = float(alt_msl_m)
        self._g = (0.0, 0.0, normal_gravity_mps2(lat_rad, alt_msl_m))
        w2 = 2.0 * _OMEGA_EARTH_RPS
        self._two_omega = (w2 * math.cos(lat_rad), 0.0, -w2 * math.sin(lat_rad))
        # continuous process noise (per second) on the error state's diagonal
        q = np.zeros(N_STATE)
        q[_V] = imu.accel_noise_density_mps2_per_rthz ** 2 + c.accel_extra_noise_mps2_per_rthz ** 2
        q[_TH] = imu.gyro_noise_density_rps_per_rthz ** 2 + c.gyro_extra_noise_rps_per_rthz ** 2
        q[_BG] = 2.0 * imu.gyro_bias_instability_rps ** 2 / imu.bias_correlation_time_s
        q[_BA] = 2.0 * imu.accel_bias_instability_mps2 ** 2 / imu.bias_correlation_time_s
        q[_W] = c.wind_walk_mps_per_rts ** 2
        q[_BB] = sensors.baro.drift_m_per_rts ** 2
        self._qd = q * self.dt_s
        # a wandering GNSS error is fused as white noise with one independent sample per 2 tau
        infl = max(1.0, 2.0 * g.correlation_time_s * g.rate_hz)
        self._r_gnss_pos = np.array([g.horizontal_sigma_m, g.horizontal_sigma_m, g.vertical_sigma_m]) ** 2 * infl
        self._r_gnss_vel = g.velocity_sigma_mps ** 2
        self._F = np.eye(N_STATE)
        self._F[_P, _V] = np.eye(3) * self.dt_s
        self._buf: deque = deque(maxlen=int(math.ceil(g.latency_s / self.dt_s + 1e-9)) + 3)
        self._heading_period = 1.0 / c.heading_rate_hz
        self._air_period = 1.0 / c.air_data_rate_hz
        self.P = np.zeros((N_STATE, N_STATE))

    # --- start ---

    def initialise(self, time_s: float, pos_ned_m, vel_ned_mps, rpy_rad, wind_ned_mps, rng: np.random.Generator) -> None:
        """Start converged on the given (true) state plus an error drawn from the initial
        covariance; biases start at zero (their sigma is the sensors' turn-on residual)."""
        c, imu = self.cfg, self.sensors.imu
        sig = np.r_[np.full(3, c.init_pos_sigma_m), np.full(3, c.init_vel_sigma_mps),
                    c.init_tilt_sigma_rad, c.init_tilt_sigma_rad, c.init_yaw_sigma_rad,
                    np.full(3, imu.gyro_turn_on_bias_sigma_rps), np.full(3, imu.accel_turn_on_bias_sigma_mps2),
                    np.full(2, c.init_wind_sigma_mps), c.init_baro_sigma_m]
        self.P = np.diag(sig ** 2)
        e = (sig * rng.standard_normal(N_STATE)).tolist()
        self._p = [float(pos_ned_m[i]) + e[i] for i in range(3)]
        self._v = [float(vel_ned_mps[i]) + e[3 + i] for i in range(3)]
        self._q = _quat_mul(_quat_exp(*e[6:9]), _euler_quat(*rpy_rad))
        self._R = _quat_rows(self._q)
        self._bg = [0.0, 0.0, 0.0]
        self._ba = [0.0, 0.0, 0.0]
        self._wind = [float(wind_ned_mps[0]) + e[15], float(wind_ned_mps[1]) + e[16]]
        self.baro_bias = None  # aligned on the first baro sample (start)
        self.time_s = float(time_s)
        self._omega = (0.0, 0.0, 0.0)
        self.dp_pa = None
        va = [self._v[0] - self._wind[0], self._v[1] - self._wind[1], self._v[2]]
        self.airspeed_mps = math.sqrt(va[0] ** 2 + va[1] ** 2 + va[2] ** 2)
        self._next_heading = self._next_air = time_s
        self._buf.clear()
        self._buf.append((self.time_s, list(self._p), list(self._v)))

    def start(self, rd: Readings) -> None:
        """Take the readings at the initial state without a prediction: the baro offset is
        aligned against the estimated height, the air data and body rates are read."""
        self._omega = tuple(rd.gyro_rps[i] - self._bg[i] for i in range(3))
        if rd.baro_alt_m is not None:
            self.baro_bias = rd.baro_alt_m + self._p[2]
        if rd.pitot_dp_pa is not None:
            self.dp_pa = rd.pitot_dp_pa
            self.airspeed_mps = airspeeds_from_dp(rd.pitot_dp_pa, isa_density_kgpm3(self.alt0_m - self._p[2]))[1]

    # --- the state, as arrays (NED, FRD, SI) ---

    @property
    def p(self) -> np.ndarray:
        """CG position (NED)."""
        return np.array(self._p)

    @property
    def v(self) -> np.ndarray:
        """CG velocity (NED)."""
        return np.array(self._v)

    @property
    def R(self) -> np.ndarray:
        """R_ned_from_frd."""
        return np.array(self._R)

    @property
    def gyro_bias_rps(self) -> np.ndarray:
        return np.array(self._bg)

    @property
    def accel_bias_mps2(self) -> np.ndarray:
        return np.array(self._ba)

    @property
    def wind(self) -> np.ndarray:
        """Horizontal wind (N, E)."""
        return np.array(self._wind)

    @property
    def wind_ned(self) -> np.ndarray:
        return np.array([self._wind[0], self._wind[1], 0.0])

    @property
    def omega_frd(self) -> np.ndarray:
        """Bias-corrected body rates of the last IMU sample."""
        return np.array(self._omega)

    # --- one control step ---

    def step(self, rd: Readings) -> None:
        """Predict over the step just flown with its IMU sample, then fuse what arrived."""
        self._predict(rd.gyro_rps, rd.accel_mps2, rd.time_s)
        self._dx = np.zeros(N_STATE)
        fused = False
        for fix in rd.gnss:
            self._fuse_gnss(fix)
            fused = True
        if rd.baro_alt_m is not None:
            if self.baro_bias is None:
                self.baro_bias = rd.baro_alt_m + self._p[2]
            else:
                h = np.zeros(N_STATE)
                h[2], h[_BB] = -1.0, 1.0
                self._fuse(h, rd.baro_alt_m - (-self._p[2] + self.baro_bias), self.sensors.baro.noise_sigma_m ** 2)
                fused = True
        if rd.pitot_dp_pa is not None:
            self.dp_pa = rd.pitot_dp_pa
            rho = isa_density_kgpm3(self.alt0_m - self._p[2])
            self.airspeed_mps = airspeeds_from_dp(rd.pitot_dp_pa, rho)[1]
            if rd.time_s >= self._next_air - 1e-9:
                self._next_air += self._air_period
                self._fuse_air(rho)
                fused = True
        if rd.mag_frd_ut is not None and rd.time_s >= self._next_heading - 1e-9:
            self._next_heading += self._heading_period
            self._fuse_heading(rd.mag_frd_ut)
            fused = True
        if fused:
            self._inject(self._dx)
        bg = self._bg
        self._omega = (rd.gyro_rps[0] - bg[0], rd.gyro_rps[1] - bg[1], rd.gyro_rps[2] - bg[2])

    def _predict(self, gyro, accel, t_s: float) -> None:
        dt = self.dt_s
        bg, ba = self._bg, self._ba
        q = _quat_mul(self._q, _quat_exp((gyro[0] - bg[0]) * dt, (gyro[1] - bg[1]) * dt, (gyro[2] - bg[2]) * dt))
        n = 1.0 / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        self._q = q = (q[0] * n, q[1] * n, q[2] * n, q[3] * n)
        R0, R1 = self._R, _quat_rows(q)
        self._R = R1
        Rm = tuple(tuple(0.5 * (a + b) for a, b in zip(r0, r1)) for r0, r1 in zip(R0, R1))  # mid-step attitude
        fn = _mul(Rm, (accel[0] - ba[0], accel[1] - ba[1], accel[2] - ba[2]))
        v0, p0, g = self._v, self._p, self._g
        cor = _cross(self._two_omega, v0)
        v1 = [v0[i] + (fn[i] + g[i] - cor[i]) * dt for i in range(3)]
        self._p = [p0[i] + 0.5 * dt * (v0[i] + v1[i]) for i in range(3)]
        self._v = v1
        F = self._F
        a0, a1, a2 = fn[0] * dt, fn[1] * dt, fn[2] * dt
        F[3:6, 6:9] = ((0.0, a2, -a1), (-a2, 0.0, a0), (a1, -a0, 0.0))  # -[f_ned]x dt
        mR = np.array(Rm) * (-dt)
        F[3:6, 12:15] = mR
        F[6:9, 9:12] = mR
        P = F @ self.P @ F.T
        P.flat[:: N_STATE + 1] += self._qd
        self.P = P
        self.time_s = float(t_s)
        self._buf.append((self.time_s, list(self._p), list(self._v)))

    # --- measurement updates (sequential scalars, accumulated in self._dx) ---

    def _fuse(self, h: np.ndarray, innov: float, r: float, only: slice | None = None) -> None:
        """One scalar measurement; `only`: correct just these states (a consider update, for a
        pseudo-measurement whose error is not white: the others keep their estimate and the
        covariance takes the suboptimal gain in Joseph form)."""
        Ph = self.P @ h
        s = float(h @ Ph) + r
        k = Ph / s
        if only is None:
            self._dx += k * (innov - float(h @ self._dx))
            self.P -= np.outer(k, Ph)
            return
        kk = np.zeros(N_STATE)
        kk[only] = k[only]
        self._dx += kk * (innov - float(h @ self._dx))
        kP = np.outer(kk, Ph)
        self.P += s * np.outer(kk, kk) - kP - kP.T

    def _fuse_gnss(self, fix) -> None:
        # the buffered state at the fix's time of validity (the buffer is on the same step grid)
        ent = min(self._buf, key=lambda e: abs(e[0] - fix.time_s))
        L = self.time_s - ent[0]
        for i in range(3):
            h = np.zeros(N_STATE)
            h[i], h[3 + i] = 1.0, -L
            self._fuse(h, float(fix.pos_ned_m[i]) - ent[1][i], self._r_gnss_pos[i])
        for i in range(3):
            h = np.zeros(N_STATE)
            h[3 + i] = 1.0
            self._fuse(h, float(fix.vel_ned_mps[i]) - ent[2][i], self._r_gnss_vel)

    def _fuse_air(self, rho: float) -> None:
        """Airspeed (the pitot's true airspeed) and zero sideslip, both against v - wind."""
        pc = self.sensors.pitot
        v, w = self._v, self._wind
        va = (v[0] - w[0], v[1] - w[1], v[2])
        V = math.sqrt(va[0] ** 2 + va[1] ** 2 + va[2] ** 2)
        if V < 3.0:
            return
        u = (va[0] / V, va[1] / V, va[2] / V)
        sig_dp2 = pc.noise_sigma_pa ** 2 + pc.offset_sigma_pa ** 2
        r_va = sig_dp2 / (rho * V) ** 2 + (0.5 * pc.scale_sigma_frac * V) ** 2
        h = np.zeros(N_STATE)
        h[3:6] = u
        h[15], h[16] = -u[0], -u[1]
        self._fuse(h, self.airspeed_mps - V, r_va)
        R = self._R
        yb = (R[0][1], R[1][1], R[2][1])
        h = np.zeros(N_STATE)
        h[3:6] = yb
        h[6:9] = _cross(yb, va)
        h[15], h[16] = -yb[0], -yb[1]
        self._fuse(h, -(yb[0] * va[0] + yb[1] * va[1] + yb[2] * va[2]), (V * self.cfg.sideslip_sigma_rad) ** 2, _W)

    def _fuse_heading(self, mag_frd_ut) -> None:
        """Tilt-compensated magnetic heading (with the estimated roll and pitch) against yaw."""
        fld = self.sensors.mag.field_ned_ut
        R = self._R
        m = _mul(R, mag_frd_ut)
        yaw = math.atan2(R[1][0], R[0][0])
        cy, sy = math.cos(yaw), math.sin(yaw)
        mx, my = cy * m[0] + sy * m[1], -sy * m[0] + cy * m[1]
        yaw_meas = math.atan2(-my, mx) + math.atan2(fld[1], fld[0])
        innov = (yaw_meas - yaw + math.pi) % (2.0 * math.pi) - math.pi
        tp = -R[2][0] / max(math.sqrt(1.0 - R[2][0] ** 2), 1e-6)  # tan(pitch)
        h = np.zeros(N_STATE)
        h[6], h[7], h[8] = tp * cy, tp * sy, 1.0
        self._fuse(h, innov, self.cfg.heading_sigma_rad ** 2)

    def _inject(self, dx: np.ndarray) -> None:
        d = dx.tolist()
        self._p = [self._p[i] + d[i] for i in range(3)]
        self._v = [self._v[i] + d[3 + i] for i in range(3)]
        q = _quat_mul(_quat_exp(d[6], d[7], d[8]), self._q)
        n = 1.0 / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        self._q = (q[0] * n, q[1] * n, q[2] * n, q[3] * n)
        self._R = _quat_rows(self._q)
        self._bg = [self._bg[i] + d[9 + i] for i in range(3)]
        self._ba = [self._ba[i] + d[12 + i] for i in range(3)]
        self._wind = [self._wind[0] + d[15], self._wind[1] + d[16]]
        if self.baro_bias is not None:
            self.baro_bias += d[17]
        for _, p, v in self._buf:  # the history moves with the correction
            for i in range(3):
                p[i] += d[i]
                v[i] += d[3 + i]
        self.P = 0.5 * (self.P + self.P.T)

    # --- outputs ---

    @property
    def rpy_rad(self) -> tuple[float, float, float]:
        R = self._R
        return (math.atan2(R[2][1], R[2][2]), math.asin(max(-1.0, min(1.0, -R[2][0]))), math.atan2(R[1][0], R[0][0]))

    def hook_tuples(self) -> tuple[tuple, tuple]:
        """Estimated tow-hook position and velocity (NED), as float tuples."""
        R, r, p, v = self._R, self._hook, self._p, self._v
        rp = _mul(R, r)
        rv = _mul(R, _cross(self._omega, r))
        return (p[0] + rp[0], p[1] + rp[1], p[2] + rp[2]), (v[0] + rv[0], v[1] + rv[1], v[2] + rv[2])

    def hook(self) -> tuple[np.ndarray, np.ndarray]:
        """Estimated tow-hook position and velocity (NED)."""
        hp, hv = self.hook_tuples()
        return np.array(hp), np.array(hv)

    def air_velocity_frd(self) -> tuple[float, float, float]:
        """Estimated air-relative velocity in estimated body axes (no vertical wind)."""
        v, w = self._v, self._wind
        return _mul_t(self._R, (v[0] - w[0], v[1] - w[1], v[2]))

    def estimate(self) -> NavEstimate:
        hp, hv = self.hook_tuples()
        sd = np.sqrt(self.P.diagonal())
        return NavEstimate(hook_pos_ned_m=np.array(hp), hook_vel_ned_mps=np.array(hv), rpy_rad=self.rpy_rad,
                           pqr_rps=self._omega, airspeed_mps=float(self.airspeed_mps), wind_ned_mps=self.wind_ned,
                           pos_sigma_m=sd[_P], vel_sigma_mps=sd[_V], att_sigma_rad=sd[_TH])
