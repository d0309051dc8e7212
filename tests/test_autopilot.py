"""The carrier autopilot on the JSBSim X8: tracking a target that moves in time (phase matters),
with and without a cable pull and wind, the fallback when targets stop, and the type_mask cases.

The tracking error is the 3-D distance of the tow hook from the time-parametrised target, also
split into along-track, cross-track and vertical parts; measured figures are printed (pytest -s)
and written beside each bound (bounds are about twice the measured value: the runs are
deterministic, the margin is for other JSBSim and numpy builds).
A sandbox (tmp cwd) per test checks that nothing is written into the working directory.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from harness import circle, fly_target, inclined_orbit, perturbed_airframe, pull_towards

from nonstop_mav.carriers.autopilot.airframe import Table1D, ThrustMap, solve_demand
from nonstop_mav.carriers.autopilot.fixed_wing import AutopilotConfig, FixedWingAutopilot
from nonstop_mav.carriers.base import Carrier, Setpoint
from nonstop_mav.carriers.jsbsim_carrier import JSBSimCarrier, default_autopilot_config

G = 9.80665


pytestmark = pytest.mark.usefixtures("sandbox")  # a fresh cwd per test, left empty


def _report(name, run, t0, t1):
    st = run.stats(t0, t1)
    print(f"{name}: 3-D RMS {st['rms_m']:.3f} m, max {st['max_m']:.3f} m | along RMS {st['along_rms_m']:.3f} "
          f"max {st['along_max_m']:.3f} | cross RMS {st['cross_rms_m']:.3f} max {st['cross_max_m']:.3f} | "
          f"vertical RMS {st['vertical_rms_m']:.3f} max {st['vertical_max_m']:.3f} | airspeed "
          f"{st['airspeed_min_mps']:.2f}-{st['airspeed_max_mps']:.2f} m/s")
    return st


def test_the_jsbsim_carrier_implements_the_interface():
    car = JSBSimCarrier()
    assert isinstance(car, Carrier) and car.dt_s == pytest.approx(1.0 / 120.0)
    target, _ = circle()
    st = car.reset(*target(0.0), np.zeros(3), 5.0)
    assert st.time_s == 5.0 and st.mode == "OFFBOARD"
    np.testing.assert_allclose(st.hook_pos_ned_m, target(0.0)[0], atol=1e-6)
    np.testing.assert_allclose(st.hook_vel_ned_mps, target(0.0)[1], atol=1e-6)
    st = car.step(np.zeros(3))
    assert st.time_s == pytest.approx(5.0 + car.dt_s) and car.state is st


def test_circle_60m_16mps_five_laps_after_one_to_converge():
    """Started 28 m off the target and flying the wrong way; one lap to converge, then five laps
    measured."""
    target, T = circle()
    car = JSBSimCarrier()
    car.reset(np.array([40.0, -20.0, -95.0]), np.array([18.0, 0.0, 0.0]), np.zeros(3), np.zeros(3), 0.0)
    run = fly_target(car, target, 6.0 * T, reset=False)
    st = _report("circle 60 m / 16 m/s, laps 2-6", run, T, 6 * T)
    # measured 0.064 m and 0.318 m, the capture's tail in the second lap (0.168 m and 0.605 m with
    # the guidance before docs/guidance.md's design)
    assert st["rms_m"] <= 0.13 and st["max_m"] <= 0.65
    assert all(m == "OFFBOARD" for m in run.modes)


def test_reset_starts_in_the_planned_state_without_a_transient():
    """Reset onto the circle (and onto the loaded inclined orbit): the carrier is already flying the
    planned acceleration, so the error stays at centimetres from the first step."""
    target, T = circle()
    car = JSBSimCarrier()
    circ = fly_target(car, target, 2.0)
    assert car.trim_residual < 1e-4
    assert circ.stats()["max_m"] < 0.004  # measured 0.0018 m
    orbit, _ = inclined_orbit()
    force = pull_towards((0.0, 0.0, -60.0), 6.0)
    run = fly_target(car, orbit, 2.0, force)
    print(f"start transient, first 2 s: circle max {circ.stats()['max_m']:.4f} m; loaded orbit max {run.stats()['max_m']:.3f} m "
          "(the trim holds the planned acceleration; the orbit's changing bank is not in it)")
    assert run.stats()["max_m"] < 0.016  # measured 0.008 m (0.113 m with the guidance before)


def test_setpoints_at_10_hz_stay_phase_locked():
    """The autopilot extrapolates each setpoint along its velocity and acceleration, so a 10 Hz
    stream tracks as well as one per control step."""
    target, T = circle()
    run = fly_target(JSBSimCarrier(), target, 2.0 * T, setpoint_period_s=0.1)
    st = _report("circle, setpoints at 10 Hz", run, 0.0, 2 * T)
    assert st["rms_m"] < 0.018 and abs(st["along_mean_m"]) < 0.011  # measured 0.009 m and 0.0055 m


def test_circle_in_a_steady_5mps_crosswind():
    target, T = circle()
    car = JSBSimCarrier(wind_ned_mps=(0.0, 5.0, 0.0))  # air moving east across the circle
    run = fly_target(car, target, 6.0 * T)
    st = _report("circle in a 5 m/s crosswind, laps 2-6", run, T, 6 * T)
    assert st["rms_m"] <= 0.014 and st["max_m"] <= 0.025  # measured 0.007 m and 0.012 m (0.267 m and 0.447 m before)
    assert st["airspeed_min_mps"] > car.figures.stall_speed_mps * 1.1


def test_inclined_elliptic_orbit_with_a_6N_pull_down_and_inwards():
    """The designer-like orbit: speed 15 to 20.5 m/s, climb and descent to 8 deg, a 6 N cable
    pulling towards a load 40 m below the centre (down and inwards), fed forward from the hook's
    load cell; airspeed never below 14 m/s."""
    orbit, T = inclined_orbit()
    force = pull_towards((0.0, 0.0, -60.0), 6.0)
    car = JSBSimCarrier()
    run = fly_target(car, orbit, 6.0 * T, force)
    st = _report("inclined elliptic orbit, 6 N pull, laps 2-6", run, T, 6 * T)
    assert st["rms_m"] <= 0.014 and st["max_m"] <= 0.022  # measured 0.007 m and 0.011 m (0.237 m and 0.385 m before)
    assert run.airspeed_mps.min() >= 14.0  # measured 14.96 m/s


def test_tracking_survives_a_wrong_airframe_model():
    """The controller's model off by what a real identification might miss (perturbed_airframe:
    lift -10 %, drag +25 %, control power -20 %, inertia +25 %, thrust -15 %, mass +5 %, ...):
    the integrators take it up and the loaded orbit still meets its bounds."""
    # the controller flies the wrong model, the plant is the X8 (setting car.airframe after the
    # carrier is built reached no controller: the test flew the true model and could not fail)
    car = JSBSimCarrier(controller_factory=lambda am, fig: FixedWingAutopilot(perturbed_airframe(am), default_autopilot_config(fig)))
    assert car.controller.model != car.airframe
    orbit, T = inclined_orbit()
    run = fly_target(car, orbit, 4.0 * T, pull_towards((0.0, 0.0, -60.0), 6.0))
    st = _report("inclined orbit, 6 N pull, wrong model, laps 2-4", run, T, 4 * T)
    # measured 0.021 m and 0.044 m, three times the true model's 0.007 and 0.011 m: the
    # acceleration loop takes the model's errors up (the guidance before: 0.653 m and 1.152 m)
    assert st["rms_m"] <= 0.042 and st["max_m"] <= 0.09


def test_targets_stopping_switch_to_loiter_around_the_last_one():
    """Setpoints stop: after the timeout the carrier circles the last target at its loiter radius
    and airspeed, at the target's height, and never slows towards a stall."""
    target, _ = circle()
    car = JSBSimCarrier(wind_ned_mps=(3.0, 0.0, 0.0))
    fly_target(car, target, 20.0)
    last = target(car.state.time_s - car.dt_s)[0]
    t_stop = car.state.time_s
    cfg = car.controller.cfg
    states = []
    for _ in range(int(90.0 / car.dt_s)):
        car.set_setpoint(None)
        states.append(car.step(np.zeros(3)))
    modes = [(s.time_s - t_stop, s.mode) for s in states]
    assert all(m == "OFFBOARD" for t, m in modes if t < cfg.setpoint_timeout_s - 0.02)
    assert all(m == "LOITER" for t, m in modes if t > cfg.setpoint_timeout_s + 0.02)
    late = [s for s in states if s.time_s - t_stop > 40.0]
    r = [np.linalg.norm((s.hook_pos_ned_m - last)[:2]) for s in late]
    alt = [s.hook_pos_ned_m[2] - last[2] for s in late]
    va = [s.airspeed_mps for s in states]
    print(f"loiter: radius {min(r):.2f}-{max(r):.2f} m (set {cfg.loiter_radius_m}), height error "
          f"{min(alt):+.2f}..{max(alt):+.2f} m, airspeed {min(va):.2f}-{max(va):.2f} m/s")
    assert abs(min(r) - cfg.loiter_radius_m) < 0.4 and abs(max(r) - cfg.loiter_radius_m) < 0.4  # measured 59.83-60.14 m
    assert max(abs(a) for a in alt) < 0.06  # measured 0.03 m
    assert min(va) > 1.3 * car.figures.stall_speed_mps  # a limit: 12.1 m/s; measured 13.68 m/s
    # a new setpoint resumes tracking
    car.set_setpoint(Setpoint(car.state.time_s, *target(car.state.time_s)))
    assert car.step(np.zeros(3)).mode == "OFFBOARD"


def test_position_only_setpoints_track_a_moving_target():
    """type_mask with velocity and acceleration ignored (what PX4 offboard sends): the autopilot
    estimates the target's motion from successive positions."""
    target, T = circle()
    car = JSBSimCarrier()
    car.reset(*target(0.0), np.zeros(3), 0.0)
    errs = []
    for k in range(int(3 * T / car.dt_s)):
        t = car.state.time_s
        if k % 12 == 0:  # 10 Hz
            car.set_setpoint(Setpoint(t, pos_ned_m=target(t)[0]))
        st = car.step(np.zeros(3))
        errs.append(np.linalg.norm(st.hook_pos_ned_m - target(st.time_s)[0]))
    rms = float(np.sqrt(np.mean(np.square(errs[int(T / car.dt_s):]))))
    print(f"position-only setpoints at 10 Hz: RMS {rms:.3f} m, max {max(errs):.3f} m")
    assert rms < 0.01 and max(errs) < 0.5  # measured 0.004 m and 0.259 m (the first setpoints, before the stream's motion is known)


def test_velocity_only_setpoints_hold_the_velocity():
    car = JSBSimCarrier()
    car.reset(np.array([0.0, 0.0, -100.0]), np.array([17.0, 0.0, 0.0]), np.zeros(3), np.zeros(3))
    v_cmd = np.array([0.0, 17.0, -1.0])  # turn east and climb at 1 m/s
    for _ in range(int(30.0 / car.dt_s)):
        car.set_setpoint(Setpoint(car.state.time_s, vel_ned_mps=v_cmd))
        st = car.step(np.zeros(3))
    np.testing.assert_allclose(st.hook_vel_ned_mps, v_cmd, atol=0.025)  # measured at most 0.012 m/s off


def test_a_stationary_position_target_is_circled():
    car = JSBSimCarrier()
    car.reset(np.array([0.0, 0.0, -100.0]), np.array([17.0, 0.0, 0.0]), np.zeros(3), np.zeros(3))
    point = np.array([200.0, 100.0, -110.0])
    for _ in range(int(80.0 / car.dt_s)):
        car.set_setpoint(Setpoint(car.state.time_s, pos_ned_m=point))
        st = car.step(np.zeros(3))
        assert st.airspeed_mps > 1.3 * car.figures.stall_speed_mps
    assert np.linalg.norm((st.hook_pos_ned_m - point)[:2]) == pytest.approx(car.controller.cfg.loiter_radius_m, abs=0.005)  # measured 0.0023 m off
    assert st.hook_pos_ned_m[2] == pytest.approx(point[2], abs=0.007)  # measured 0.0035 m off


# --- the controller's pieces, without JSBSim ---------------------------------------------------------------


def test_table_inverse_and_thrust_map():
    t = Table1D((-0.2, 0.0, 0.2, 0.3), (-0.5, 0.1, 0.9, 0.8))
    assert t.inverse(0.5, -0.2, 0.2) == pytest.approx(0.1)
    assert t.inverse(2.0, -0.2, 0.2) == 0.2 and t.inverse(-9.0, -0.2, 0.2) == -0.2
    # a propeller that brakes hardest at part throttle: the search starts there
    tm = ThrustMap((10.0, 20.0), (0.0, 0.5, 1.0), ((0.0, -1.0, 9.0), (0.0, -2.0, 5.0)))
    assert tm.throttle_for(10.0, 4.0) == pytest.approx(0.75)
    assert tm.throttle_for(15.0, -5.0) == 0.5
    assert tm.thrust(15.0, 0.75) == pytest.approx(0.5 * (4.0 + 1.5))


def test_level_and_turning_demands_match_the_closed_forms():
    am = JSBSimCarrier().airframe
    cfg = AutopilotConfig().demand_limits
    V, rho = 16.0, 1.225
    q = 0.5 * rho * V * V
    d = solve_demand(am, cfg, (0.0, 0.0, -G), (0.0, 0.0, 0.0), (V, 0.0, 0.0), q)
    assert d.bank_rad == pytest.approx(0.0, abs=1e-12)
    assert d.lift_n == pytest.approx(am.mass_kg * G)
    # coordinated turn: tan(bank) = a_lat / g, lift = m sqrt(g^2 + a^2)
    a = V * V / 60.0
    d = solve_demand(am, cfg, (0.0, a, -G), (0.0, a, 0.0), (V, 0.0, 0.0), q)
    assert math.tan(d.bank_rad) == pytest.approx(a / G)
    assert d.lift_n == pytest.approx(am.mass_kg * math.hypot(a, G))
    assert d.omega_ned_rps[2] == pytest.approx(a / V)  # the flight path turns at a / V
    # a cable pulling down and inwards is fed forward: less bank, more lift
    F = np.array([0.0, 4.0, 3.0])
    f = (0.0, a - F[1] / am.mass_kg, -G - F[2] / am.mass_kg)
    d2 = solve_demand(am, cfg, f, (0.0, a, 0.0), (V, 0.0, 0.0), q)
    assert d2.bank_rad < d.bank_rad and d2.lift_n > am.mass_kg * G


def test_the_bank_limit_holds_in_flight_against_an_absurd_target():
    """A target far away, fast and accelerating asks for more than the airframe should give: the
    autopilot's bank limit, not the demand, decides how far the JSBSim aircraft rolls. With the
    limit at 30 deg the flown roll stays near it; the same target with the limit lifted to 80 deg
    rolls the aircraft to 55 deg (measured; the acceleration limit caps the demand there)."""
    target = (np.array([-500.0, 3000.0, -900.0]), np.array([40.0, 0.0, -20.0]), np.array([0.0, 30.0, 0.0]))

    def max_roll_deg(bank_max_deg):
        def factory(am, fig):
            return FixedWingAutopilot(am, dataclasses.replace(default_autopilot_config(fig), bank_max_rad=math.radians(bank_max_deg)))
        car = JSBSimCarrier(controller_factory=factory)
        car.reset(np.array([0.0, 0.0, -100.0]), np.array([17.0, 0.0, 0.0]), np.zeros(3), np.zeros(3))
        roll, speed = [], []
        for _ in range(int(40.0 / car.dt_s)):
            car.set_setpoint(Setpoint(car.state.time_s, *target))
            st = car.step(np.zeros(3))
            roll.append(abs(st.roll_rad))
            speed.append(st.airspeed_mps)
            assert abs(car.controller.diagnostics.bank_cmd_rad) <= math.radians(bank_max_deg) + 1e-12
        return math.degrees(max(roll)), min(speed), car.controller.cfg

    roll30, vmin, cfg = max_roll_deg(30.0)
    roll80, _, _ = max_roll_deg(80.0)
    print(f"absurd target: max roll {roll30:.2f} deg with a 30 deg limit, {roll80:.2f} deg with 80 deg; airspeed min {vmin:.2f} m/s")
    assert 28.0 <= roll30 <= 35.0  # measured 32.71 deg: the limit binds, a body-roll overshoot of 2.7 deg
    assert roll80 > 45.0  # measured 54.78 deg: without the limit the same flight rolls far beyond 35
    assert vmin > cfg.airspeed_min_mps  # measured 15.57 m/s against the 10.71 m/s floor
