"""The carriers' sensors, onboard estimator and model error, on recorded JSBSim flights.

One flight (module fixture): a JSBSim X8 on a 60 m / 16 m/s circle in a 3 m/s crosswind with a
constant 4 N cable pull towards a load 40 m below, 90 s, flying on its RTK sensor suite and
estimator. From it: the filter's consistency (NEES of position, velocity and attitude against
chi-square intervals), wind convergence, and tracking against the same flight on the truth.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.stats import chi2

from harness import circle, pull_towards

from nonstop_mav.carriers.autopilot.airframe import path_axes
from nonstop_mav.carriers.base import Setpoint
from nonstop_mav.carriers.estimator import attitude_error_ned
from nonstop_mav.carriers.factory import make_carriers
from nonstop_mav.carriers.jsbsim_carrier import DEFAULT_ORIGIN, JSBSimCarrier
from nonstop_mav.carriers.model_error import ModelErrorConfig, perturb_airframe
from nonstop_mav.carriers.sensing import SensorConfig, SensorSuite, Truth
from nonstop_mav.physics.rotations import euler_to_R

DT = 1.0 / 60.0
WIND = (0.0, 3.0, 0.0)
LOAD = np.array([0.0, 0.0, -60.0])
DURATION_S = 90.0

pytestmark = pytest.mark.usefixtures("sandbox")


def _carrier(**kw):
    return JSBSimCarrier(dt_s=DT, fdm_steps=2, wind_ned_mps=WIND, **kw)


def _fly(car, duration_s=DURATION_S):
    """Fly the circle with the cable pull; record truth, estimate and hook error per step."""
    target, _ = circle()
    force = pull_towards(LOAD, 4.0)
    p, v, a = target(0.0)
    car.reset(p, v, a, force(0.0, p), 0.0)
    car.set_cable_anchor(LOAD)
    rec = {k: [] for k in ("t", "p", "v", "R", "p_est", "v_est", "R_est", "P", "wind_est", "err_path", "nav")}
    for _ in range(int(round(duration_s / car.dt_s))):
        t = car.state.time_s
        car.set_setpoint(Setpoint(t, *target(t)))
        st = car.step(force(t, car.state.hook_pos_ned_m))
        tp, tv, _ = target(st.time_s)
        e = st.hook_pos_ned_m - tp
        ax = path_axes(tuple(tv), tuple(st.vel_ned_mps))
        rec["t"].append(st.time_s)
        rec["err_path"].append([float(np.dot(e, ax[i])) for i in range(3)])
        if car.nav is not None:
            s = car._obs[0]  # the truth, for the test only
            rec["p"].append(s.pos_ned_m)
            rec["v"].append(s.vel_ned_mps)
            rec["R"].append(euler_to_R(*s.rpy_rad))
            rec["p_est"].append(car.nav.p)
            rec["v_est"].append(car.nav.v)
            rec["R_est"].append(car.nav.R)
            rec["P"].append(car.nav.P.copy())
            rec["wind_est"].append(car.nav.wind)
            rec["nav"].append(st.nav)
    return {k: (np.array(v) if k != "nav" else v) for k, v in rec.items()}


def _path_rms(rec, t0_s):
    sel = rec["t"] >= t0_s
    return np.sqrt(np.mean(rec["err_path"][sel] ** 2, axis=0))


@pytest.fixture(scope="module")
def flights():
    est = _fly(_carrier(sensors=SensorConfig.rtk(), seed=3))
    truth = _fly(_carrier())
    return est, truth


# --- the sensors ---------------------------------------------------------------------------------------------


def test_sensors_produce_their_configured_noise():
    """A still aircraft (constant truth) read for 200 s: each sensor's scatter about its own mean
    is its configured sigma (tolerances ~4 sampling sigmas of a standard deviation)."""
    cfg = SensorConfig.rtk()
    R = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    truth = Truth(0.0, (1.0, 2.0, -100.0), (16.0, 0.0, 0.0), R, (0.01, -0.02, 0.03), (0.0, 0.0, -9.8), 150.0)
    suite = SensorSuite(cfg, np.random.SeedSequence(7), DT, truth)
    gyro, acc, gp, gv, baro, dp, lc = [], [], [], [], [], [], []
    for k in range(1, int(200.0 / DT)):
        rd = suite.sample(truth._replace(time_s=k * DT))
        gyro.append(rd.gyro_rps)
        acc.append(rd.accel_mps2)
        gp += [f.pos_ned_m for f in rd.gnss]
        gv += [f.vel_ned_mps for f in rd.gnss]
        baro += [rd.baro_alt_m] if rd.baro_alt_m is not None else []
        dp += [rd.pitot_dp_pa] if rd.pitot_dp_pa is not None else []
        lc.append(suite.load_cell(5.0))
    std = lambda x: np.std(np.asarray(x), axis=0, ddof=1)  # noqa: E731
    g, imu = cfg.gnss, cfg.imu
    np.testing.assert_allclose(std(gp), [g.horizontal_sigma_m, g.horizontal_sigma_m, g.vertical_sigma_m], rtol=0.1)
    np.testing.assert_allclose(std(gv), g.velocity_sigma_mps, rtol=0.1)
    # a step's average of white noise: density / sqrt(dt)
    np.testing.assert_allclose(std(gyro), imu.gyro_noise_density_rps_per_rthz / math.sqrt(DT), rtol=0.05)
    np.testing.assert_allclose(std(acc), imu.accel_noise_density_mps2_per_rthz / math.sqrt(DT), rtol=0.05)
    # the mean is the truth plus the turn-on bias
    np.testing.assert_allclose(np.mean(gyro, 0) - truth.pqr_rps, suite.gyro_bias_rps, atol=5e-5)
    assert len(gp) == pytest.approx(200.0 * g.rate_hz, abs=2)
    # the baro wanders by its drift (0.17 m in 200 s), on top of its 0.1 m noise: difference it
    assert np.std(np.diff(baro), ddof=1) / math.sqrt(2.0) == pytest.approx(cfg.baro.noise_sigma_m, rel=0.1)
    assert np.std(dp, ddof=1) == pytest.approx(cfg.pitot.noise_sigma_pa, rel=0.1)
    # the load cell: first-order filtered white noise, sigma sqrt(a / (2 - a)) of the raw
    a = 1.0 - math.exp(-2.0 * math.pi * cfg.load_cell.bandwidth_hz * DT)
    assert np.std(lc[600:], ddof=1) == pytest.approx(cfg.load_cell.noise_sigma_n * math.sqrt(a / (2.0 - a)), rel=0.15)
    assert np.mean(lc) == pytest.approx(suite.load_cell_scale * 5.0 + suite.load_cell_offset_n, abs=0.01)


def test_plain_gnss_errors_wander_with_their_correlation_time():
    cfg = SensorConfig.gnss()
    R = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    truth = Truth(0.0, (0.0, 0.0, -100.0), (16.0, 0.0, 0.0), R, (0.0, 0.0, 0.0), (0.0, 0.0, -9.8), 150.0)
    suite = SensorSuite(cfg, np.random.SeedSequence(11), DT, truth)
    e = []
    for k in range(1, int(600.0 / DT)):
        e += [f.pos_ned_m - truth.pos_ned_m for f in suite.sample(truth._replace(time_s=k * DT)).gnss]
    e = np.array(e)[:, 0]
    # lag-1 correlation of a Gauss-Markov process sampled at 10 Hz: exp(-0.1 / 60) = 0.9983
    rho = np.corrcoef(e[:-1], e[1:])[0, 1]
    assert rho == pytest.approx(math.exp(-0.1 / 60.0), abs=0.003)
    # the increments carry sigma sqrt(1 - rho^2) (whatever the slow wander of 10 minutes)
    assert np.std(np.diff(e)) == pytest.approx(cfg.gnss.horizontal_sigma_m * math.sqrt(2 * (1 - math.exp(-0.1 / 60.0))), rel=0.1)


# --- the estimator on the recorded flight -----------------------------------------------------------------


def _nees(err, cov):
    return np.einsum("ni,nij,nj->n", err, np.linalg.inv(cov), err)


def test_the_estimate_is_consistent_with_its_covariance(flights):
    """Average NEES of position, velocity and attitude (3 dof each) over 27 samples 3 s apart
    (t = 10..88 s; the errors' correlation time is a few seconds, so closer samples would not
    be independent) inside the two-sided 99 % chi-square interval of their mean."""
    rec, _ = flights
    idx = np.arange(int(round(10.0 / DT)) - 1, len(rec["t"]), int(round(3.0 / DT)))
    P = rec["P"][idx]
    e_p = (rec["p_est"] - rec["p"])[idx]
    e_v = (rec["v_est"] - rec["v"])[idx]
    e_th = np.array([attitude_error_ned(rec["R"][k], rec["R_est"][k]) for k in idx])
    n = len(idx)
    lo, hi = chi2.ppf(0.005, 3 * n) / n, chi2.ppf(0.995, 3 * n) / n
    nees = {name: float(np.mean(_nees(e, P[:, s, s]))) for name, e, s in
            (("position", e_p, slice(0, 3)), ("velocity", e_v, slice(3, 6)), ("attitude", e_th, slice(6, 9)))}
    rms = {name: np.sqrt(np.mean(e ** 2, axis=0)) for name, e in (("p_m", e_p), ("v_mps", e_v), ("att_deg", np.degrees(e_th)))}
    print(f"NEES over {n} samples (99 % interval {lo:.2f}..{hi:.2f}): " + ", ".join(f"{k} {v:.2f}" for k, v in nees.items()))
    print("RMS errors: " + ", ".join(f"{k} {np.round(v, 4)}" for k, v in rms.items()))
    for name, value in nees.items():
        assert lo <= value <= hi, f"{name} NEES {value:.2f}"
    # measured: position 2.55, velocity 2.42, attitude 2.50 (interval 1.92..4.35)
    assert np.all(rms["p_m"] < 0.011) and np.all(rms["att_deg"] < 0.25)  # measured <= 0.0055 m, <= 0.127 deg


def test_the_wind_estimate_converges_to_the_true_wind(flights):
    rec, _ = flights
    late = rec["t"] >= 60.0
    err = rec["wind_est"][late] - np.array(WIND[:2])
    err_mag = np.linalg.norm(err, axis=1)
    print(f"wind error, last 30 s: mean {np.round(err.mean(0), 3)} m/s, RMS {np.sqrt(np.mean(err_mag ** 2)):.3f} m/s, max {err_mag.max():.3f}")
    # the pitot's scale error (0.5 % in airspeed, 0.08 m/s) and the X8's sideslip bound it
    assert np.sqrt(np.mean(err_mag ** 2)) < 0.2  # measured 0.113 m/s
    assert err_mag.max() < 0.28  # measured 0.142 m/s
    nav = rec["nav"][-1]
    assert nav.pos_sigma_m.shape == (3,) and np.all(nav.pos_sigma_m < 0.02)


def test_the_autopilot_tracks_on_the_estimate(flights):
    """The same circle and pull on the estimate and on the truth: along/cross/vertical RMS after
    the first lap (t >= 24 s)."""
    est, truth = flights
    r_est, r_true = _path_rms(est, 24.0), _path_rms(truth, 24.0)
    print(f"tracking RMS along/cross/vertical: on the estimate {np.round(r_est, 3)} m, on the truth {np.round(r_true, 3)} m")
    assert np.all(r_est < [0.018, 0.014, 0.018])  # measured 0.009, 0.007, 0.009 m
    assert np.all(r_true < [0.004, 0.006, 0.006])  # measured 0.001, 0.003, 0.003 m
    # flying on its own estimate costs the carrier under a centimetre: measured 0.008, 0.004, 0.006 m
    assert np.all(r_est - r_true < 0.012)


def test_the_same_seed_gives_bit_identical_estimates():
    a = _fly(_carrier(sensors=SensorConfig.rtk(), seed=5), 6.0)
    b = _fly(_carrier(sensors=SensorConfig.rtk(), seed=5), 6.0)
    c = _fly(_carrier(sensors=SensorConfig.rtk(), seed=6), 6.0)
    assert np.array_equal(a["p_est"], b["p_est"]) and np.array_equal(a["R_est"], b["R_est"])
    assert np.array_equal(a["err_path"], b["err_path"])
    assert not np.array_equal(a["p_est"], c["p_est"])
    # a fleet: carrier i on the stream [seed, i]; the same as a carrier built on that stream
    fleet = make_carriers("jsbsim", 2, model="skywalker_x8", origin=DEFAULT_ORIGIN, wind_ned_mps=np.array(WIND),
                          sensors=SensorConfig.rtk(), seed=5)
    solo = JSBSimCarrier(dt_s=DT, fdm_steps=2, wind_ned_mps=WIND, sensors=SensorConfig.rtk(), seed=[5, 1])
    f1, s1 = _fly(fleet[1], 2.0), _fly(solo, 2.0)
    f0 = _fly(fleet[0], 2.0)
    assert np.array_equal(f1["p_est"], s1["p_est"]) and not np.array_equal(f0["p_est"], f1["p_est"])


def test_without_sensors_the_carrier_reports_no_estimate():
    car = _carrier()
    target, _ = circle()
    st = car.reset(*target(0.0), np.zeros(3), 0.0)
    assert st.nav is None and car.step(np.zeros(3)).nav is None


# --- model error -------------------------------------------------------------------------------------------


def test_model_error_draws_the_configured_spread_per_seed():
    am = JSBSimCarrier().airframe
    cfg = ModelErrorConfig()
    draws = [perturb_airframe(am, cfg, [1, i]) for i in range(400)]
    mass = np.array([d.mass_kg / am.mass_kg for d in draws])
    drag = np.array([d.cd_alpha.y[0] / am.cd_alpha.y[0] for d in draws])
    thrust = np.array([d.thrust_map.thrust_n[-1][-1] / am.thrust_map.thrust_n[-1][-1] for d in draws])
    for x, s in ((mass, cfg.mass_sigma_frac), (drag, cfg.drag_sigma_frac), (thrust, cfg.thrust_sigma_frac)):
        assert np.std(x - 1.0) == pytest.approx(s, rel=0.15) and abs(np.mean(x - 1.0)) < 4 * s / 20
    assert perturb_airframe(am, cfg, [1, 3]) == draws[3]  # a pure function of the seed
    # the slope of the lift curve scales about the zero-alpha lift
    d = draws[0]
    k = (d.cl_alpha(0.1) - d.cl_alpha(0.0)) / (am.cl_alpha(0.1) - am.cl_alpha(0.0))
    assert d.cl_alpha(0.0) == pytest.approx(am.cl_alpha(0.0)) and k != 1.0


def test_the_carrier_flies_on_sensors_with_a_wrong_model():
    """Sensors and a model error together: the autopilot's model is not the plant's, and the
    circle with its pull still tracks within about twice the truth-fed figures."""
    car = _carrier(sensors=SensorConfig.rtk(), model_error=ModelErrorConfig(), seed=4)
    assert car.controller_airframe != car.airframe and car.controller.model == car.controller_airframe
    rec = _fly(car, 48.0)
    r = _path_rms(rec, 24.0)
    print(f"on the estimate with model error: along/cross/vertical RMS {np.round(r, 3)} m")
    # measured 0.105, 0.124, 0.144 m: along, the drag and thrust errors; across, the synthetic
    # sideslip's 0.5 deg bias through the model's side force (0.046 m on the filter's sideslip,
    # which in turbulence costs far more: see JSBSimCarrier._synthetic_beta)
    assert np.all(r < [0.21, 0.25, 0.29])
    assert dataclasses.replace(SensorConfig.rtk(), load_cell=None).load_cell is None
