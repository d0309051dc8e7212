"""What a small fixed-wing autopilot measures: sensor configuration with sourced defaults, and
the sensor models that turn a carrier's true state into seeded, noisy, biased, delayed readings.

Sensors: GNSS (position and velocity; RTK or plain), IMU (gyro and accelerometer), barometer,
pitot-static (differential pressure), magnetometer and a tow-hook load cell. Every random draw
comes from numpy Generators the carrier seeds (same seed -> same readings, bit for bit).

Frames and units: local NED, body FRD, SI; magnetic field in microtesla. The GNSS antenna and
the IMU sit at the CG (lever arms left out). The IMU model measures body rates relative to the
Earth (JSBSim's p, q, r): the Earth's rate (7.3e-5 rad/s) is left out of the gyro and of the
estimator alike. YAML keys of a mission's sensor section are the field names below.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..physics.rotations import rotvec_to_R
from ..physics.constants import (
    AIR_DENSITY_SEA_LEVEL_KGPM3,
    GRAVITY_MPS2,
)

_G0 = GRAVITY_MPS2  # for figures quoted in g
_CEP_TO_SIGMA = 1.0 / 1.1774  # circular error probable of a circular Gaussian = 1.1774 sigma per axis


@dataclass(frozen=True)
class GnssConfig:
    """GNSS receiver: per-axis 1-sigma errors, output rate and latency (time of validity to
    delivery). correlation_time_s: a position error that wanders as a first-order Gauss-Markov
    process with this correlation time (0: white, as an RTK fix)."""

    # u-blox ZED-F9P datasheet (UBX-17051259): RTK horizontal accuracy 0.01 m + 1 ppm CEP; at a
    # 1 km baseline that is 0.011 m CEP, i.e. 0.0093 m per axis
    horizontal_sigma_m: float = 0.011 * _CEP_TO_SIGMA
    # ZED-F9P datasheet gives vertical RTK accuracy 0.01 m + 1 ppm (R50); taken here as twice the
    # horizontal sigma, the usual vertical-to-horizontal ratio of GNSS (not verified here)
    vertical_sigma_m: float = 0.02
    # ZED-F9P datasheet: velocity accuracy 0.05 m/s (50 %), taken as 1-sigma per axis (not verified here)
    velocity_sigma_mps: float = 0.05
    # ZED-F9P: RTK navigation update rate up to 20 Hz (datasheet, not verified here); 10 Hz is the
    # rate PX4/ArduPilot setups typically configure with all constellations
    rate_hz: float = 10.0
    # output latency of a u-blox PVT solution: a few tens of ms (not in the datasheet; assumption)
    latency_s: float = 0.05
    correlation_time_s: float = 0.0  # an RTK fixed solution: errors white at 10 Hz (assumption)


@dataclass(frozen=True)
class ImuConfig:
    """MEMS IMU, sampled (averaged) over each control step. Noise densities give the white noise;
    bias instability is a first-order Gauss-Markov bias of that sigma and bias_correlation_time_s;
    turn-on residuals are the constant bias left after the start-up calibration."""

    # Bosch BMI088 gyro noise density 0.014 dps/sqrt(Hz) (datasheet typical, as Bosch's FAE quotes
    # it on community.bosch-sensortec.com)
    gyro_noise_density_rps_per_rthz: float = math.radians(0.014)
    # BMI088 gyro bias stability 2 deg/h (datasheet; not verified here)
    gyro_bias_instability_rps: float = math.radians(2.0 / 3600.0)
    # residual after the pre-flight rest calibration and warm-up drift: assumption (the zero-rate
    # offset before calibration is +-1 dps in the datasheet)
    gyro_turn_on_bias_sigma_rps: float = math.radians(0.05)
    # BMI088 accelerometer noise density 175 ug/sqrt(Hz) at +-3 g (datasheet; not verified here)
    accel_noise_density_mps2_per_rthz: float = 175e-6 * _G0
    # accelerometer bias instability ~40 ug: typical of this MEMS class (Allan minimum), assumption
    accel_bias_instability_mps2: float = 40e-6 * _G0
    # residual after a six-position calibration and thermal compensation, ~2 mg: assumption
    accel_turn_on_bias_sigma_mps2: float = 2e-3 * _G0
    bias_correlation_time_s: float = 100.0  # of the bias instability (assumption)


@dataclass(frozen=True)
class BaroConfig:
    """Barometric altimeter: altitude noise, rate, turn-on offset (removed by the estimator's
    alignment against GNSS) and a slow random-walk drift (weather, temperature)."""

    # TE MS5611-01BA03 datasheet: "high resolution module, 10 cm" (OSR 4096)
    noise_sigma_m: float = 0.10
    rate_hz: float = 20.0  # MS5611 runs at up to ~100 Hz (ArduPilot's driver); fused at 20 Hz
    # MS5611 absolute accuracy +-1.5 mbar at 25 C, about +-12 m (datasheet; not verified here)
    offset_sigma_m: float = 12.0
    # drift about 0.5 m in half an hour of flight (pressure weather + sensor temperature): assumption
    drift_m_per_rts: float = 0.012


@dataclass(frozen=True)
class PitotConfig:
    """Pitot-static differential pressure sensor: noise, zero offset, scale error (sensor span
    and the probe's installation error together), rate. Indicated airspeed from 2 dp / rho0,
    true airspeed with the density of the ISA at the estimated altitude."""

    # Sensirion SDP33 (+-1500 Pa): noise ~0.5 Pa at 20 Hz with its averaging (not verified here)
    noise_sigma_pa: float = 0.5
    # SDP3x datasheet: "no drift, no offset"; zero-point accuracy 0.2 Pa (not verified here)
    offset_sigma_pa: float = 0.2
    # residual probe/installation error after an airspeed-ratio calibration, 1 % in dp: assumption
    scale_sigma_frac: float = 0.01
    rate_hz: float = 20.0


def _default_field_ned_ut() -> tuple[float, float, float]:
    # NOAA WMM2020 near Zurich (47.4 N, 8.5 E): total 48.2 uT, inclination 63.5 deg, declination
    # +3.0 deg (from the WMM calculator, not verified here)
    F, inc, dec = 48.2, math.radians(63.5), math.radians(3.0)
    h = F * math.cos(inc)
    return (h * math.cos(dec), h * math.sin(dec), F * math.sin(inc))


@dataclass(frozen=True)
class MagConfig:
    """3-axis magnetometer: white noise, a residual hard-iron bias after calibration, rate, and
    the Earth's field at the site (NED, what the estimator compares against)."""

    # PNI RM3100 noise ~15 nT at 200 cycle counts (datasheet; not verified here)
    noise_sigma_ut: float = 0.015
    # residual hard iron after compass calibration, motor currents included: assumption
    hard_iron_sigma_ut: float = 0.5
    rate_hz: float = 10.0
    field_ned_ut: tuple[float, float, float] = field(default_factory=_default_field_ned_ut)


@dataclass(frozen=True)
class LoadCellConfig:
    """Tow-hook load cell: tension MAGNITUDE with noise, zero offset and scale error, seen
    through a first-order filter of bandwidth_hz (the bridge ADC's averaging)."""

    # a 5 kg-class S-beam (e.g. FUTEK LSB200) on a 24-bit bridge ADC (HX711 at 80 SPS): noise of a
    # few 0.01 % of 50 N full scale (not verified here)
    noise_sigma_n: float = 0.05
    bandwidth_hz: float = 10.0  # HX711 80 SPS with a moving average: ~10 Hz (assumption)
    offset_sigma_n: float = 0.1  # zeroed on the ground, thermal zero shift in flight (assumption)
    scale_sigma_frac: float = 0.005  # span after a calibration with a known weight (assumption)


@dataclass(frozen=True)
class SensorConfig:
    """A carrier's sensor suite; mag or load_cell None: not fitted. rtk() is the default suite,
    gnss() the same with a plain (non-RTK) GNSS receiver."""

    gnss: GnssConfig = field(default_factory=GnssConfig)
    imu: ImuConfig = field(default_factory=ImuConfig)
    baro: BaroConfig = field(default_factory=BaroConfig)
    pitot: PitotConfig = field(default_factory=PitotConfig)
    mag: MagConfig | None = field(default_factory=MagConfig)
    load_cell: LoadCellConfig | None = field(default_factory=LoadCellConfig)



@dataclass(frozen=True)
class LoadSensorConfig:
    """The load's own GNSS-aided INS: its estimated pose and velocity, sent on the load's own
    radio link at rate_hz, latency_s after the time it is valid for; 1-sigma errors per axis
    (white from one output to the next); link_loss_frac: the share of its messages the radio
    loses. perfect(): the truth at the same rate, no latency, no loss (the ideal world)."""

    # RTK position as the carriers' receiver (u-blox ZED-F9P datasheet, see GnssConfig)
    horizontal_sigma_m: float = 0.011 * _CEP_TO_SIGMA
    vertical_sigma_m: float = 0.02
    velocity_sigma_mps: float = 0.05
    # roll, pitch and heading of a small dual-antenna GNSS/INS: 0.2 deg (assumption; such units'
    # datasheets give 0.05-0.5 deg, not verified here)
    attitude_sigma_deg: float = 0.2
    # its angular rate, measured with the pose (the INS's bias-corrected gyro, averaged to the
    # output rate): MEMS gyro noise as the carriers' (BMI088, 0.014 dps/sqrt(Hz)) over 10 Hz plus a
    # residual bias, 0.05 deg/s (assumption)
    rate_sigma_dps: float = 0.05
    rate_hz: float = 10.0
    latency_s: float = 0.1  # solution computed, packed and sent: assumption
    link_loss_frac: float = 0.0

    @staticmethod
    def perfect() -> "LoadSensorConfig":
        return LoadSensorConfig(0.0, 0.0, 0.0, 0.0, 0.0, 10.0, 0.0, 0.0)


def _rtk_suite() -> SensorConfig:
    """The default suite: RTK GNSS (SensorConfig.rtk())."""
    return SensorConfig()


def _plain_gnss_suite() -> SensorConfig:
    """The default suite with a plain GNSS receiver (SensorConfig.gnss())."""
    # ZED-F9P without corrections: PVT horizontal accuracy 1.5 m CEP (datasheet); vertical taken
    # as about twice; the error wanders with a correlation time of about a minute (atmosphere and
    # multipath; assumption)
    return SensorConfig(gnss=GnssConfig(horizontal_sigma_m=1.5 * _CEP_TO_SIGMA, vertical_sigma_m=2.5,
                                        velocity_sigma_mps=0.05, rate_hz=10.0, latency_s=0.05, correlation_time_s=60.0))


# The presets are attached after the dataclass is built: the plain-GNSS preset shares its name
# with the `gnss` field, and an instance's field (set in __init__) shadows the class's function.
SensorConfig.rtk = staticmethod(_rtk_suite)
SensorConfig.gnss = staticmethod(_plain_gnss_suite)


# --- air data -------------------------------------------------------------------------------------------


def airspeeds_from_dp(dp_pa: float, rho_kgpm3: float) -> tuple[float, float]:
    """(indicated, true) airspeed in m/s from a differential pressure (incompressible pitot)."""
    d = max(dp_pa, 0.0)
    return math.sqrt(2.0 * d / AIR_DENSITY_SEA_LEVEL_KGPM3), math.sqrt(2.0 * d / rho_kgpm3)


# --- the sensor models -------------------------------------------------------------------------------------


class Truth(NamedTuple):
    """What the sensors see of the aircraft at one instant: CG position and velocity (NED),
    R_ned_from_frd (rows), body rates (FRD), specific force (FRD, what an accelerometer measures)
    and the dynamic pressure the pitot feels; imu_mean: the body rates and specific force (6,
    FRD) averaged over the control step just flown, as an IMU that integrates at its own rate
    reports them (None: the trapezoid of the step's end points is taken)."""

    time_s: float
    pos_ned_m: tuple[float, float, float]
    vel_ned_mps: tuple[float, float, float]
    R_rows: tuple
    pqr_rps: tuple[float, float, float]
    specific_force_frd_mps2: tuple[float, float, float]
    qbar_pa: float
    imu_mean: tuple | None = None


class GnssFix(NamedTuple):
    """A GNSS solution valid at time_s (delivered latency_s later)."""

    time_s: float
    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray


class Readings(NamedTuple):
    """One control step's readings. gyro_rps, accel_mps2: the IMU averaged over the step just
    flown (FRD); gnss: fixes delivered this step (possibly none); baro_alt_m, pitot_dp_pa,
    mag_frd_ut: None when that sensor has no new sample."""

    time_s: float
    gyro_rps: list[float]
    accel_mps2: list[float]
    gnss: tuple[GnssFix, ...]
    baro_alt_m: float | None
    pitot_dp_pa: float | None
    mag_frd_ut: list[float] | None


class _Clock:
    """Samples at rate_hz on the carrier's step grid, the first at t0_s."""

    def __init__(self, t0_s: float, rate_hz: float) -> None:
        self.period = 1.0 / rate_hz
        self.next = t0_s

    def due(self, t_s: float) -> bool:
        if t_s >= self.next - 1e-9:
            self.next += self.period * max(1.0, math.floor((t_s - self.next) / self.period + 1e-9) + 1.0)
            return True
        return False


def _gm_step(x: np.ndarray, sigma, tau_s: float, dt_s: float, n: np.ndarray) -> np.ndarray:
    """One step of a first-order Gauss-Markov process of stationary sigma (white if tau_s <= 0)."""
    if tau_s <= 0.0:
        return sigma * n
    a = math.exp(-dt_s / tau_s)
    return a * x + sigma * math.sqrt(1.0 - a * a) * n


class SensorSuite:
    """A carrier's sensors on one seed. Construct at the first true state (turn-on biases are
    drawn then); call sample(truth) once per control step and load_cell(tension) before each
    control update."""

    def __init__(self, cfg: SensorConfig, seed: np.random.SeedSequence, dt_s: float, truth0: Truth) -> None:
        self.cfg, self.dt_s = cfg, float(dt_s)
        ss = seed.spawn(6) if hasattr(seed, "spawn") else np.random.SeedSequence(seed).spawn(6)
        self._rng_imu, self._rng_gnss, self._rng_baro, self._rng_pitot, self._rng_mag, self._rng_lc = (
            np.random.default_rng(s) for s in ss)
        imu, t0 = cfg.imu, truth0.time_s
        r = self._rng_imu
        self.gyro_bias_rps = imu.gyro_turn_on_bias_sigma_rps * r.standard_normal(3)
        self.accel_bias_mps2 = imu.accel_turn_on_bias_sigma_mps2 * r.standard_normal(3)
        self._bias0 = np.r_[self.gyro_bias_rps, self.accel_bias_mps2]
        gm_sigma = np.r_[np.full(3, imu.gyro_bias_instability_rps), np.full(3, imu.accel_bias_instability_mps2)]
        self._imu_gm = gm_sigma * r.standard_normal(6)  # gyro (3), accel (3): drawn stationary
        # Gauss-Markov step b <- a b + c n and the white noise of a step's average, as one
        # affine map of 12 normals
        tau = imu.bias_correlation_time_s
        a = math.exp(-dt_s / tau) if tau > 0.0 else 0.0
        self._gm_a, self._gm_c = a, gm_sigma * math.sqrt(1.0 - a * a)
        self._white = np.r_[np.full(3, imu.gyro_noise_density_rps_per_rthz), np.full(3, imu.accel_noise_density_mps2_per_rthz)] / math.sqrt(dt_s)
        self._last = np.array([*truth0.pqr_rps, *truth0.specific_force_frd_mps2])
        g = cfg.gnss
        self._gnss_clock = _Clock(t0, g.rate_hz)
        self._gnss_sig = np.array([g.horizontal_sigma_m, g.horizontal_sigma_m, g.vertical_sigma_m])
        self._gnss_err = self._gnss_sig * self._rng_gnss.standard_normal(3)
        self._gnss_queue: list[GnssFix] = []
        b = cfg.baro
        self._baro_clock = _Clock(t0, b.rate_hz)
        self.baro_offset_m = b.offset_sigma_m * self._rng_baro.standard_normal()
        p = cfg.pitot
        self._pitot_clock = _Clock(t0, p.rate_hz)
        self.pitot_offset_pa = p.offset_sigma_pa * self._rng_pitot.standard_normal()
        self.pitot_scale = 1.0 + p.scale_sigma_frac * self._rng_pitot.standard_normal()
        self._mag_clock = None
        if cfg.mag is not None:
            self._mag_clock = _Clock(t0, cfg.mag.rate_hz)
            self.mag_bias_ut = cfg.mag.hard_iron_sigma_ut * self._rng_mag.standard_normal(3)
            self._field = np.asarray(cfg.mag.field_ned_ut, float)
        self._tension = None
        if cfg.load_cell is not None:
            lc = cfg.load_cell
            self.load_cell_offset_n = lc.offset_sigma_n * self._rng_lc.standard_normal()
            self.load_cell_scale = 1.0 + lc.scale_sigma_frac * self._rng_lc.standard_normal()
            self._lc_alpha = 1.0 - math.exp(-2.0 * math.pi * lc.bandwidth_hz * dt_s)
        self.baro_alt_m = None  # the last readings, for whoever needs them between samples
        self.pitot_dp_pa = None

    def sample(self, truth: Truth) -> Readings:
        """The readings at the end of a control step of truth.time_s."""
        t = truth.time_s
        # IMU: averaged over the step (trapezoid of the true end points), bias, white noise
        now = np.array([*truth.pqr_rps, *truth.specific_force_frd_mps2])
        n = self._rng_imu.standard_normal(12)
        self._imu_gm = self._gm_a * self._imu_gm + self._gm_c * n[6:]
        mean = 0.5 * (self._last + now) if truth.imu_mean is None else np.asarray(truth.imu_mean)
        meas = (mean + self._imu_gm + self._bias0 + self._white * n[:6]).tolist()
        self._last = now
        gyro, accel = meas[:3], meas[3:]
        # GNSS: sampled on its clock, delivered after its latency
        g = self.cfg.gnss
        if self._gnss_clock.due(t):
            r = self._rng_gnss.standard_normal(6)
            if g.correlation_time_s > 0.0:
                self._gnss_err = _gm_step(self._gnss_err, self._gnss_sig, g.correlation_time_s, 1.0 / g.rate_hz, r[:3])
            else:
                self._gnss_err = self._gnss_sig * r[:3]
            self._gnss_queue.append(GnssFix(t, np.asarray(truth.pos_ned_m) + self._gnss_err,
                                            np.asarray(truth.vel_ned_mps) + g.velocity_sigma_mps * r[3:]))
        fixes = ()
        if self._gnss_queue and t >= self._gnss_queue[0].time_s + g.latency_s - 1e-9:
            fixes = tuple(f for f in self._gnss_queue if t >= f.time_s + g.latency_s - 1e-9)
            self._gnss_queue = self._gnss_queue[len(fixes):]
        baro = None
        if self._baro_clock.due(t):
            b = self.cfg.baro
            nb = self._rng_baro.standard_normal(2)
            self.baro_offset_m += b.drift_m_per_rts * math.sqrt(self._baro_clock.period) * nb[1]
            baro = self.baro_alt_m = -truth.pos_ned_m[2] + self.baro_offset_m + b.noise_sigma_m * nb[0]
        dp = None
        if self._pitot_clock.due(t):
            p = self.cfg.pitot
            dp = self.pitot_dp_pa = self.pitot_scale * truth.qbar_pa + self.pitot_offset_pa + p.noise_sigma_pa * self._rng_pitot.standard_normal()
        mag = None
        if self._mag_clock is not None and self._mag_clock.due(t):
            R = truth.R_rows
            f = self._field
            m_b = np.array([R[0][i] * f[0] + R[1][i] * f[1] + R[2][i] * f[2] for i in range(3)])
            mag = (m_b + self.mag_bias_ut + self.cfg.mag.noise_sigma_ut * self._rng_mag.standard_normal(3)).tolist()
        return Readings(t, gyro, accel, fixes, baro, dp, mag)

    def load_cell(self, tension_n: float) -> float | None:
        """The load cell's filtered tension (N) after one more control step at tension_n; None
        without a load cell."""
        lc = self.cfg.load_cell
        if lc is None:
            return None
        raw = self.load_cell_scale * tension_n + self.load_cell_offset_n + lc.noise_sigma_n * self._rng_lc.standard_normal()
        self._tension = raw if self._tension is None else self._tension + self._lc_alpha * (raw - self._tension)
        return self._tension


# --- the load's own sensing ---------------------------------------------------------------------------


class LoadReading(NamedTuple):
    """One output of the load's GNSS/INS: valid at valid_s, delivered at deliver_s (s, the flight's
    clock); position, velocity, attitude and angular rate (rad/s), NED, all of the same instant."""

    valid_s: float
    deliver_s: float
    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    R_ned_from_frd: np.ndarray
    omega_ned_rps: np.ndarray


class LoadSensor:
    """The load's GNSS/INS (LoadSensorConfig): sample() with the true state every step makes a
    reading at rate_hz, with its errors drawn from the seed; delivered(t) hands over the readings
    whose latency has passed. The link's losses are the radio's (mavlink.udp.LinkImpairment)."""

    def __init__(self, cfg: LoadSensorConfig, seed: int):
        self.cfg = cfg
        self.rng = np.random.default_rng([int(seed), 100])  # stream 100: the load's (carriers use 0..n-1)
        self.next_s = 0.0
        self.queue: list[LoadReading] = []

    def sample(self, time_s: float, pos_ned_m, vel_ned_mps, R_ned_from_frd, omega_ned_rps=(0.0, 0.0, 0.0)) -> None:
        """The true state at time_s (NED; omega_ned_rps the load's angular rate) makes a reading
        when one is due."""
        c = self.cfg
        if time_s + 1e-9 < self.next_s:
            return
        self.next_s = max(self.next_s + 1.0 / c.rate_hz, time_s)
        n = self.rng.standard_normal(12)
        pos = np.asarray(pos_ned_m, float) + n[:3] * (c.horizontal_sigma_m, c.horizontal_sigma_m, c.vertical_sigma_m)
        vel = np.asarray(vel_ned_mps, float) + n[3:6] * c.velocity_sigma_mps
        R = rotvec_to_R(n[6:9] * math.radians(c.attitude_sigma_deg)) @ np.asarray(R_ned_from_frd, float)  # error in NED
        omega = np.asarray(omega_ned_rps, float) + n[9:] * math.radians(c.rate_sigma_dps)
        self.queue.append(LoadReading(time_s, time_s + c.latency_s, pos, vel, R, omega))

    def delivered(self, time_s: float) -> list[LoadReading]:
        out = []
        while self.queue and self.queue[0].deliver_s <= time_s + 1e-9:
            out.append(self.queue.pop(0))
        return out
