"""The skywalker_x8 JSBSim model: it loads cleanly, trims, flies the figures it states, and its tow
hook applies the force and moment a hand computation gives.

Every test runs in its own temporary working directory and checks that JSBSim wrote nothing there.
The flight tests use plain PI loops on the JSBSim boundary (not the autopilot), 500 m above sea
level, as figures.yaml states them; measured figures are printed (pytest -s shows them) and
written beside each bound: the JSBSim flight against figures.yaml's independent point-performance
derivation (derive_figures.py).
"""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from nonstop_mav.carriers.jsbsim_aircraft import JSBSimAircraft, make_fdm
from nonstop_mav.carriers.jsbsim_carrier import JSBSimCarrier
from nonstop_mav.carriers.models import (
    AIRCRAFT_PATH_ENV,
    AircraftModelError,
    available_models,
    model_dir,
    model_figures,
    shipped_models_dir,
)
from nonstop_mav.errors import InputError
from nonstop_mav.mission import parse_mission
from nonstop_mav.physics.geodesy import GeodeticOrigin, geodetic_to_ned
from nonstop_mav.physics.rotations import euler_to_R

ROOT = Path(__file__).resolve().parents[1]
MODEL = "skywalker_x8"
SEA_LEVEL = GeodeticOrigin(47.3977, 8.5456, 0.0)
ALT_M = 500.0  # the altitude figures.yaml refers to
G = 9.80665


pytestmark = pytest.mark.usefixtures("sandbox")  # a fresh cwd per test, left empty


@pytest.fixture(scope="module")
def figures():
    return model_figures(MODEL)


def test_model_is_listed_and_loads_without_warnings():
    assert MODEL in available_models()
    fdm, warnings = make_fdm(MODEL)
    assert warnings == []
    assert fdm.get_model_name() == MODEL


def test_unknown_or_broken_models_raise_clearly(tmp_path_factory):
    with pytest.raises(AircraftModelError, match="unknown aircraft model 'no_such_plane'.*skywalker_x8"):
        make_fdm("no_such_plane")
    d = tmp_path_factory.mktemp("planes")
    (d / "broken").mkdir()
    (d / "broken" / "broken.xml").write_text("<fdm_config name='broken'><metrics></metrics></fdm_config>")
    assert available_models(d) == ["broken"]
    with pytest.raises(AircraftModelError, match="could not load 'broken'"):
        make_fdm("broken", d)


def test_models_are_found_on_the_documented_search_path(tmp_path_factory, monkeypatch):
    """NONSTOP_MAV_AIRCRAFT_PATH folders come first, then the shipped models: a renamed copy of
    the X8 in a folder of one's own loads in JSBSim and flies a mission."""
    planes = tmp_path_factory.mktemp("planes")
    shutil.copytree(shipped_models_dir() / MODEL, planes / "my_x8")
    (planes / "my_x8" / f"{MODEL}.xml").rename(planes / "my_x8" / "my_x8.xml")
    monkeypatch.setenv(AIRCRAFT_PATH_ENV, f"{tmp_path_factory.mktemp('empty')}{os.pathsep}{planes}")
    assert available_models() == ["my_x8", MODEL]
    assert model_dir("my_x8") == planes / "my_x8" and model_dir(MODEL) == shipped_models_dir() / MODEL
    fdm, warnings = make_fdm("my_x8")
    assert warnings == []
    d = yaml.safe_load((ROOT / "missions" / "n5.yaml").read_text())
    d["aircraft"]["model"] = "my_x8"
    assert parse_mission(d).aircraft.mass_kg == pytest.approx(3.364)
    monkeypatch.delenv(AIRCRAFT_PATH_ENV)
    with pytest.raises(InputError, match="no aircraft model 'my_x8' on the aircraft search path"):
        parse_mission(d)


def test_key_figures_come_from_the_model_files(figures):
    assert figures.mass_kg == pytest.approx(3.364)
    assert figures.span_m == pytest.approx(2.1)
    assert figures.wing_area_m2 == pytest.approx(0.75)
    assert figures.hook_frd_m == pytest.approx((0.0, 0.0, 0.05))  # 5 cm below the CG
    # the planner's consistency figures are physically ordered
    assert figures.stall_speed_mps < figures.cruise_speed_mps < figures.max_level_speed_mps


def test_positions_agree_with_the_shared_wgs84_frames():
    """The boundary reads position from JSBSim's ECEF through an exact rigid transform; JSBSim's
    own geodetic latitude, longitude and height must give the same NED point (physics.geodesy)."""
    ac = JSBSimAircraft(MODEL, GeodeticOrigin(47.3977, 8.5456, 488.0))
    for p in [(0.0, 0.0, -100.0), (350.0, -220.0, -60.0), (-1500.0, 2500.0, -300.0)]:
        ac.set_state(p, (16.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        np.testing.assert_allclose(ac.read().pos_ned_m, p, atol=1e-6)
        geo = geodetic_to_ned(ac.origin, ac.get("position/lat-geod-deg"), ac.get("position/long-gc-deg"),
                              ac.get("position/geod-alt-ft") * 0.3048)
        np.testing.assert_allclose(geo, p, atol=1e-3)


def test_hook_force_and_moment_are_what_the_cross_product_gives():
    """A LOCAL (NED) force at a structural-frame location: JSBSim's body force must be R^T F and
    its moment about the CG r x F with r in body FRD (structural x aft, z up flipped)."""
    ac = JSBSimAircraft(MODEL, SEA_LEVEL)
    r_frd = np.array(model_figures(MODEL).hook_frd_m)
    rng = np.random.default_rng(3)
    for _ in range(6):
        rpy = rng.uniform([-0.8, -0.4, -np.pi], [0.8, 0.4, np.pi])
        f_ned = rng.normal(0.0, 8.0, 3)
        ac.set_hook_force_ned_n(f_ned)
        ac.set_state((0.0, 0.0, -ALT_M), (15.0, 0.0, 0.0), rpy, (0.0, 0.0, 0.0))
        s = ac.read()
        R = euler_to_R(*s.rpy_rad)
        f_frd = R.T @ f_ned
        np.testing.assert_allclose(s.hook_force_frd_n, f_frd, atol=1e-9)
        np.testing.assert_allclose(s.hook_moment_frd_nm, np.cross(r_frd, f_frd), atol=1e-9)
        # a hook below the CG: a forward pull pitches the nose up (positive M)
    ac.set_hook_force_ned_n((10.0, 0.0, 0.0))
    ac.set_state((0.0, 0.0, -ALT_M), (15.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert ac.read().hook_moment_frd_nm[1] == pytest.approx(10.0 * 0.05)


def test_elevon_travel_and_rate_limits():
    ac = JSBSimAircraft(MODEL, SEA_LEVEL)
    ac.set_controls(0.0, 0.0, 0.0, 0.5)
    ac.set_state((0.0, 0.0, -ALT_M), (16.0, 0.0, 0.0), (0.0, 0.05, 0.0), (0.0, 0.0, 0.0))
    ac.set_controls(0.7, 0.6, 0.0, 0.5)  # left elevon asked for 1.3 (beyond travel), right -0.1
    travel, rate = math.radians(25.0), 7.48
    left = []
    for _ in range(24):
        ac.step()
        left.append(ac.read().elevon_rad[0])
    steps = np.diff([0.0] + left)
    assert steps[0] == pytest.approx(rate * ac.dt_s, rel=1e-3)  # servo rate limit
    assert max(left) == pytest.approx(travel, abs=1e-4)  # clipped at full travel
    assert ac.read().elevon_rad[1] == pytest.approx(-0.1 * travel, abs=1e-4)


def test_propeller_spins_up_from_rest_smoothly_and_runs_steadily():
    """From a stopped propeller at 16 m/s: no overshoot, steady within half a second, and steady
    rpm (no step-to-step oscillation) at the 120 Hz step."""
    ac = JSBSimAircraft(MODEL, SEA_LEVEL)
    ac.set_controls(0.0, 0.0, 0.0, 0.8)
    ac.set_state((0.0, 0.0, -ALT_M), (16.0, 0.0, 0.0), (0.0, 0.05, 0.0), (0.0, 0.0, 0.0))
    assert ac.read().rpm == 0.0
    rpm = []
    for _ in range(120):  # one second with the airframe pinned to its initial state
        ac.fdm.run()
        ac.rerun_ic()
        rpm.append(ac.read().rpm)
    rpm = np.array(rpm)
    final = rpm[-1]
    assert final == pytest.approx(7902.5, abs=1.0)  # measured 7902.47 rpm (throttle 0.8 at 16 m/s)
    assert np.all(np.diff(rpm) >= -1e-6)  # monotonic: no overshoot, no ringing
    assert np.argmax(rpm > 0.99 * final) < 56  # within 0.47 s: measured 28 steps (0.23 s)
    assert np.ptp(rpm[-30:]) < 0.002  # measured 0.0011 rpm over the last quarter second
    ac.spin_up()  # the reset path lands on the same steady speed
    assert ac.read().rpm == pytest.approx(final, abs=1e-4)  # measured 6e-6 rpm apart


def _carrier():
    return JSBSimCarrier(MODEL, origin=SEA_LEVEL)


def _level(V):
    return (0.0, 0.0, -ALT_M), (V, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)


def test_trims_level_at_min_cruise_and_max_speed(figures):
    car = _carrier()
    results = {}
    for name, V in (("V_min", 1.05 * figures.stall_speed_mps), ("cruise", figures.cruise_speed_mps),
                    ("V_max", 0.98 * figures.max_level_speed_mps)):
        tp = car.trim(*_level(V))
        results[name] = tp
        assert tp.residual < 6e-7  # measured 2.9e-7 at V_min, 3.6e-8 and 1.6e-8
        c = tp.commands
        assert 0.0 <= c.throttle <= 1.0 and abs(c.elevator) <= 1.0 and abs(c.aileron) < 0.05  # measured 0.026 (the propeller's torque)
        assert abs(tp.rpy_rad[0]) < 1e-3 and abs(tp.beta_rad) < 3e-3  # wings level, no sideslip: measured 0.45e-3 and 1.4e-3 rad
        # the trimmed state stays put for a second with the controls held
        ac = car.aircraft
        s0 = ac.read()
        for _ in range(120):
            ac.step()
        s1 = ac.read()
        assert abs(s1.airspeed_mps - s0.airspeed_mps) < 7e-6 * V  # measured 3.6e-6 V at worst
        assert abs(s1.pos_ned_m[2] - s0.pos_ned_m[2]) < 1.6e-4  # measured 0.08 mm at worst
        print(f"trim {name} {V:.2f} m/s: alpha {math.degrees(tp.alpha_rad):.2f} deg, elevator {c.elevator:+.3f} "
              f"({math.degrees(0.5 * sum(tp.elevon_rad)):+.1f} deg), throttle {c.throttle:.3f}, "
              f"thrust {tp.thrust_n:.2f} N, {tp.current_a:.1f} A")
    # the elevator trims up as speed falls, the throttle rises towards the top speed
    assert results["V_min"].commands.elevator < results["cruise"].commands.elevator < results["V_max"].commands.elevator
    assert results["V_max"].commands.throttle > 0.9
    with pytest.raises(AircraftModelError):
        car.trim(*_level(0.92 * figures.stall_speed_mps))  # beyond elevon travel
    with pytest.raises(AircraftModelError):
        car.trim(*_level(1.04 * figures.max_level_speed_mps))  # beyond full throttle


# --- flight tests: simple loops, steady states measured --------------------------------------------------


def _fly(car, seconds, law, pull=None, tail_s=10.0):
    """Fly `law(state, t) -> (aileron, elevator, throttle)` with the hook force pull(state) (N,
    NED; default none); return the states of the last tail_s."""
    ac = car.aircraft
    n = int(seconds / ac.dt_s)
    tail = []
    for k in range(n):
        s = ac.read()
        ac.set_hook_force_ned_n(pull(s) if pull else (0.0, 0.0, 0.0))
        a, e, t = law(s, k * ac.dt_s)
        ac.set_controls(a, e, 0.0, t)
        ac.step()
        if k >= n - int(tail_s / ac.dt_s):
            tail.append(ac.read())
    return tail


def _wings_level(s):
    return float(np.clip(-2.0 * s.rpy_rad[0] - 0.3 * s.pqr_rps[0], -0.5, 0.5))


def test_stall_speed_matches_the_stated_figure(figures):
    """The elevator runs to full trailing-edge-up travel (the X8's angle-of-attack limit) and a
    slow climb-rate loop on the throttle keeps the flight level: the aircraft settles at its lowest
    level-flight speed (a lightly damped phugoid remains; two of its periods are averaged)."""
    car = _carrier()
    tp = car.trim(*_level(11.0))
    e0, st = tp.commands.elevator, {"i": tp.commands.throttle}
    dt = car.aircraft.dt_s

    def law(s, t):
        climb = -s.vel_ned_mps[2]
        st["i"] -= 0.05 * climb * dt
        return _wings_level(s), e0 + (-1.0 - e0) * min(t / 10.0, 1.0), float(np.clip(st["i"] - 0.2 * climb, 0.0, 1.0))

    tail = _fly(car, 100.0, law, tail_s=40.0)
    v = np.mean([s.airspeed_mps for s in tail])
    climb = -np.mean([s.vel_ned_mps[2] for s in tail])
    alpha = np.degrees(np.mean([s.alpha_rad for s in tail]))
    print(f"measured stall speed {v:.2f} m/s (alpha {alpha:.1f} deg, mean climb {climb:+.3f} m/s); stated {figures.stall_speed_mps}")
    assert abs(climb) < 0.05
    assert v == pytest.approx(figures.stall_speed_mps, rel=0.015)  # measured 9.37 against 9.31 m/s, 0.6 %


def _pitch_hold(s, theta_ref):
    return float(np.clip(-1.5 * (theta_ref - s.rpy_rad[1]) + 0.3 * s.pqr_rps[1], -1.0, 1.0))


def test_max_level_speed_matches_the_stated_figure(figures):
    """Full throttle, altitude held with the elevator: the aircraft settles at its top speed."""
    car = _carrier()
    car.trim(*_level(24.0))
    st = {"i": 0.0}

    dt = car.aircraft.dt_s

    def law(s, t):
        h, climb = -s.pos_ned_m[2], -s.vel_ned_mps[2]
        st["i"] += 0.002 * (ALT_M - h) * dt
        theta_ref = 0.02 * (ALT_M - h) - 0.05 * climb + st["i"]
        return _wings_level(s), _pitch_hold(s, theta_ref), 1.0

    tail = _fly(car, 90.0, law)
    v = np.mean([s.airspeed_mps for s in tail])
    sink = np.mean([s.vel_ned_mps[2] for s in tail])
    amps = np.mean([s.current_a for s in tail])
    print(f"measured max level speed {v:.2f} m/s (sink {sink:+.3f} m/s, {amps:.1f} A); stated {figures.max_level_speed_mps}")
    assert abs(sink) < 0.05
    assert v == pytest.approx(figures.max_level_speed_mps, rel=0.005)  # measured 27.12 against 27.12 m/s


def _climb(pull):
    """Full throttle at 16 m/s airspeed, held with the elevator; (climb rate, airspeed) in m/s."""
    car = _carrier()
    car.trim(*_level(16.0))
    st = {"theta": 0.05}
    dt = car.aircraft.dt_s

    def law(s, t):
        st["theta"] += 0.04 * (s.airspeed_mps - 16.0) * dt  # too fast: pitch up
        theta_ref = st["theta"] + 0.08 * (s.airspeed_mps - 16.0)
        return _wings_level(s), _pitch_hold(s, theta_ref), 1.0

    tail = _fly(car, 60.0, law, pull)
    return -np.mean([s.vel_ned_mps[2] for s in tail]), np.mean([s.airspeed_mps for s in tail])


def test_climb_rate_with_a_quarter_weight_pull_matches_the_stated_figure(figures):
    """W/4 pulling straight down (the stated case); then pulling 45 deg down and aft, which also
    costs thrust: the X8 must still climb."""
    quarter = 0.25 * figures.mass_kg * G
    climb, v = _climb(lambda s: (0.0, 0.0, quarter))
    print(f"measured climb rate with W/4 pulling down {climb:.2f} m/s at {v:.2f} m/s; stated {figures.climb_rate_quarter_weight_pull_mps}")
    assert v == pytest.approx(16.0, abs=0.1)
    assert climb == pytest.approx(figures.climb_rate_quarter_weight_pull_mps, rel=0.05)  # measured 5.22 against 5.35 m/s, 2.4 %
    def aft_down(s):  # 45 deg below the horizontal, against the horizontal flight direction
        vh = np.array([s.vel_ned_mps[0], s.vel_ned_mps[1], 0.0])
        return quarter / math.sqrt(2.0) * (np.array([0.0, 0.0, 1.0]) - vh / np.linalg.norm(vh))

    climb_aft, v = _climb(aft_down)
    print(f"measured climb rate with W/4 pulling 45 deg down and aft {climb_aft:.2f} m/s at {v:.2f} m/s")
    assert climb_aft > 1.6  # measured 3.27 m/s
