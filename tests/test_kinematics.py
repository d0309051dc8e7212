"""Carrier kinematics and constraint checks against hand-computed cases."""

import numpy as np
import pytest

from nonstop_mav.paper.periodic import TrigSeries
from nonstop_mav.physics.cable import CableSpec
from nonstop_mav.physics.constants import GRAVITY_MPS2
from nonstop_mav.planner.kinematics import Orbit, TimeLaw, team_kinematics


def cone_forces(T, beta, s, sign=1.0):
    """One cable force of constant tension on a horizontal cone (NED, up is -z)."""
    q = np.stack([np.sin(beta) * np.cos(sign * s), np.sin(beta) * np.sin(sign * s), -np.cos(beta) * np.ones_like(s)], -1)
    dq = np.stack([-sign * np.sin(beta) * np.sin(sign * s), sign * np.sin(beta) * np.cos(sign * s), 0 * s], -1)
    ddq = np.stack([-np.sin(beta) * np.cos(sign * s), -np.sin(beta) * np.sin(sign * s), 0 * s], -1)
    return T * q[:, None], T * dq[:, None], T * ddq[:, None]


def one_carrier(T=8.0, beta=np.radians(50), ell=60.0, omega=0.3, mass=3.0, wind=np.zeros(3), sign=1.0):
    s = np.linspace(0, 2 * np.pi, 73)
    u, du, ddu = cone_forces(T, beta, s, sign)
    kin = team_kinematics(u, du, ddu, np.zeros((1, 3)), np.array([ell]), None, np.full(s.shape, omega),
                          np.zeros(s.shape), np.zeros(3), np.eye(3), wind, mass)
    return s, kin


def test_horizontal_circle_gives_the_textbook_bank():
    beta, ell, omega = np.radians(50), 60.0, 0.3
    R, V = ell * np.sin(beta), ell * np.sin(beta) * omega
    _, kin = one_carrier(T=1e-6 * 8, beta=beta, ell=ell, omega=omega, mass=1e6)  # cable force negligible
    np.testing.assert_allclose(kin.airspeed_mps, V, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(kin.acc_ned_mps2, axis=-1), V**2 / R, rtol=1e-12)
    np.testing.assert_allclose(kin.bank_rad, np.arctan(V**2 / (GRAVITY_MPS2 * R)), rtol=1e-9)
    np.testing.assert_allclose(kin.flight_path_rad, 0.0, atol=1e-12)
    np.testing.assert_allclose(kin.along_track_acc_mps2, 0.0, atol=1e-12)
    np.testing.assert_allclose(kin.load_factor, np.hypot(1.0, V**2 / (GRAVITY_MPS2 * R)), rtol=1e-9)
    # north -> east with growing phase is a right-hand (clockwise from above) turn: bank > 0.
    assert np.all(kin.bank_rad > 0)
    _, kin_left = one_carrier(T=8e-6, mass=1e6, sign=-1.0)
    assert np.all(kin_left.bank_rad < 0)


def test_cable_pull_enters_the_turn_force_balance():
    # The cable pulls the carrier down and inward with T: lift must add T cos(beta) upward
    # and the turn needs T sin(beta) less inward force.
    T, beta, ell, omega, mass = 8.0, np.radians(50), 60.0, 0.3, 3.0
    R, V = ell * np.sin(beta), ell * np.sin(beta) * omega
    _, kin = one_carrier(T=T, beta=beta, ell=ell, omega=omega, mass=mass)
    inward = V**2 / R - T * np.sin(beta) / mass
    up = GRAVITY_MPS2 + T * np.cos(beta) / mass
    np.testing.assert_allclose(kin.bank_rad, np.arctan2(inward, up), rtol=1e-9)
    np.testing.assert_allclose(kin.tension_n, T, rtol=1e-12)


def test_airspeed_is_air_relative():
    wind = np.array([3.0, -4.0, 0.0])
    s, kin = one_carrier(wind=wind)
    np.testing.assert_allclose(kin.airspeed_mps, np.linalg.norm(kin.vel_ned_mps - wind, axis=-1), rtol=1e-12)
    # Flying into the wind is slower through the air than downwind: ground speed is fixed.
    assert kin.airspeed_mps.max() - kin.airspeed_mps.min() == pytest.approx(2 * 5.0, rel=1e-2)


def test_time_law_inverts_and_sets_the_period():
    tl = TimeLaw(TrigSeries(np.array([3.0, 0.3, -0.2, 0.1, 0.05])))
    assert tl.period_s == pytest.approx(2 * np.pi * 3.0)
    s = np.linspace(-3, 20, 200)
    np.testing.assert_allclose(tl.phase_of_time(tl.time_of_phase(s)), s, atol=1e-12)
    eps = 1e-6
    np.testing.assert_allclose((tl.time_of_phase(s + eps) - tl.time_of_phase(s - eps)) / (2 * eps), tl.tau(s), rtol=1e-7)
    assert tl.time_of_phase(np.array([2 * np.pi]))[0] == pytest.approx(tl.period_s)


def test_velocity_and_acceleration_are_time_derivatives_of_position():
    """The whole chain (forces, stretch, rotation, non-uniform time law) against finite differences."""
    rng = np.random.default_rng(7)
    n = 4
    coef = rng.normal(size=(5, n, 3))
    coef[0, :, 2] -= 8.0  # cables pull upward: tensions stay well away from zero
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    lengths = np.array([50.0, 60, 70, 80])
    orbit = Orbit(b_frd_m=rng.normal(size=(n, 3)), force=TrigSeries(coef), length_m=lengths, cables=CableSpec(lengths, 5.0, 1.0),
                  stretch_planned=True, time_law=TimeLaw(TrigSeries(np.array([2.5, 0.2, 0.1]))),
                  load_pos_ned_m=np.array([10.0, -5.0, -40.0]), R_ned_from_frd=R, wind_ned_mps=np.zeros(3), carrier_mass_kg=3.0)
    t = np.linspace(0.0, 2 * orbit.period_s, 97)
    h = 1e-4
    k0, kp, km = orbit.at_time(t), orbit.at_time(t + h), orbit.at_time(t - h)
    np.testing.assert_allclose((kp.pos_ned_m - km.pos_ned_m) / (2 * h), k0.vel_ned_mps, atol=1e-5 * np.abs(k0.vel_ned_mps).max())
    np.testing.assert_allclose((kp.vel_ned_mps - km.vel_ned_mps) / (2 * h), k0.acc_ned_mps2, atol=1e-5 * np.abs(k0.acc_ned_mps2).max())
    # Stretched cable: the hook sits at rest length + T / k from the attachment.
    att = orbit.attachment_ned_m()
    np.testing.assert_allclose(np.linalg.norm(k0.pos_ned_m - att, axis=-1), lengths + k0.tension_n / 5.0, rtol=1e-12)
