"""Load and cable dynamics: conservation laws, statics, slack, step convergence, the paper's
own simulation reproduced, and the coupled flight with JSBSim carriers."""

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from nonstop_mav.carriers.ideal import FixedCarrier, IdealCarrier
from nonstop_mav.mission import load_mission
from nonstop_mav.paper import PAPER_CABLE_DAMPING_NS_PER_M, PAPER_CABLE_STIFFNESS_N_PER_M, PAPER_LOAD_INERTIA_KGM2, PAPER_LOAD_MASS_KG, paper_setup_orbit
from nonstop_mav.plan import make_plan
from nonstop_mav.sim.cables import Cables, cable_tensions
from nonstop_mav.sim.flight import cables_for, flight_metrics, load_params, make_carriers, quasi_static_offset, simulate_orbit, write_csv
from nonstop_mav.sim.loop import Simulation
from nonstop_mav.sim.rigid import LoadParams, LoadState, R_to_quat, quat_to_R

ROOT = Path(__file__).resolve().parents[1]


def anchored(b, hooks, load, cables, dt=1e-3, substeps=1, state=None):
    carriers = [FixedCarrier(dt) for _ in hooks]
    sim = Simulation(load, b, cables, carriers, substeps=substeps)
    st = state or LoadState(np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))
    sim.start(st, 0.0, hooks, np.zeros_like(hooks), np.zeros_like(hooks))
    return sim


def test_free_load_conserves_energy_and_momentum():
    J = np.array([[0.3, 0.02, 0.0], [0.02, 0.5, 0.01], [0.0, 0.01, 0.9]])
    load = LoadParams(2.0, J, gravity_mps2=0.0)
    b = np.array([[1.0, 0, 0], [0, 1.0, 0], [-1.0, 0, 0]])
    hooks = b * 0.1  # hooks inside the attachment ring: every cable slack for the whole run
    R0 = quat_to_R(np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2]))
    st = LoadState(np.zeros(3), np.array([0.01, -0.02, 0.005]), R_to_quat(R0), np.array([0.8, -1.3, 2.1]))
    sim = anchored(b, hooks, load, Cables(np.full(3, 50.0), 100.0, 1.0), state=st)

    def invariants(s):
        R = s.R_ned_from_frd
        return 0.5 * s.omega_frd_rps @ J @ s.omega_frd_rps, R @ J @ s.omega_frd_rps, 2.0 * s.vel_ned_mps

    E0, H0, p0 = invariants(st)
    for _ in range(3000):
        rec = sim.step()
    E1, H1, p1 = invariants(rec.load)
    assert abs(E1 - E0) <= 1e-9 * E0
    assert np.linalg.norm(H1 - H0) <= 1e-9 * np.linalg.norm(H0)
    np.testing.assert_allclose(p1, p0, atol=1e-15)
    np.testing.assert_allclose(rec.load.pos_ned_m, st.vel_ned_mps * 3.0, rtol=1e-12)
    assert sim.events.slack_events == 0 and np.all(rec.tension_n == 0)


def test_hanging_load_settles_to_the_analytic_static_tensions():
    # Square load hanging from four anchors offset outward: by symmetry the settled load sits
    # level below the anchors, each tension T = k (L - L0) with 4 T (h + dz) / L = m g.
    m, k, L0, a, h = 3.0, 400.0, 2.0, 0.6, 1.9
    b = np.array([[0.5, 0.5, 0], [-0.5, 0.5, 0], [-0.5, -0.5, 0], [0.5, -0.5, 0]])
    hooks = b + np.array([a, a, -h]) * np.sign(np.c_[b[:, :2], np.full(4, 1.0)])
    load = LoadParams(m, np.diag([0.2, 0.2, 0.35]))
    sim = anchored(b, hooks, load, Cables(np.full(4, L0), k, 40.0), dt=2e-3)
    for _ in range(10000):
        rec = sim.step()
    horiz = np.hypot(a, a)

    def balance(dz):
        L = np.hypot(horiz, h + dz)
        return 4 * k * (L - L0) * (h + dz) / L - m * 9.80665

    dz = brentq(balance, -0.5, 0.5)
    T = k * (np.hypot(horiz, h + dz) - L0)
    np.testing.assert_allclose(rec.tension_n, T, rtol=1e-6)
    assert rec.load.pos_ned_m[2] == pytest.approx(dz, abs=1e-6)
    assert np.linalg.norm(rec.load.vel_ned_mps) < 1e-6


def test_slack_cable_transmits_no_force():
    c = Cables(np.array([10.0, 10.0, 10.0]), 200.0, 50.0)
    attach = np.zeros((3, 3))
    hooks = np.array([[9.0, 0, 0], [10.001, 0, 0], [10.001, 0, 0]])
    vel = np.array([[5.0, 0, 0], [0.0, 0, 0], [-5.0, 0, 0]])  # the last one shortens fast
    T, u, taut = cable_tensions(attach, np.zeros((3, 3)), hooks, vel, c)
    assert T[0] == 0.0 and not taut[0]  # slack, even while lengthening
    assert T[1] == pytest.approx(200.0 * 0.001)
    assert T[2] == 0.0 and taut[2]  # the damper would push: clipped to zero, never a push
    # Thrown upward towards its anchors, the load slackens all three cables (each counted)
    # and flies freely under gravity until they catch it again.
    b = np.array([[1.0, 0, 0], [0, 1.0, 0], [-1.0, 0, 0]])
    load = LoadParams(1.0, np.eye(3) * 0.1)
    st = LoadState(np.zeros(3), np.array([0.0, 0.0, -3.0]), np.array([1.0, 0, 0, 0]), np.zeros(3))
    sim = anchored(b, b + [0, 0, -1.001], load, Cables(np.full(3, 1.0), 300.0, 0.0), state=st)
    vz = []
    for _ in range(800):
        rec = sim.step()
        vz.append((rec.load.vel_ned_mps[2], bool(rec.taut.any())))
    ev = sim.events  # undamped, it bounces: every cable goes slack and re-tensions in step
    assert ev.slack_events >= 3 and ev.retension_events >= 3 and len(set(ev.per_cable_slack)) == 1
    taut = np.array([t for _, t in vz])
    first = np.argmax(~taut)
    end = first + np.argmax(taut[first:])
    free = [v for v, _ in vz[first:end]]  # the first free flight
    assert len(free) > 500
    accel = np.diff(free) / 1e-3
    np.testing.assert_allclose(accel[1:-1], 9.80665, rtol=1e-9)  # nothing but gravity


@pytest.fixture(scope="module")
def paper_runs():
    """The paper's simulation: ideal carriers, 10 periods, both setups (seed with the largest
    minimum planned tension of the 20 baseline seeds)."""
    out = {}
    for setup, seed in (("n5", 0), ("n10", 10)):
        orbit = paper_setup_orbit(setup, seed)
        load = LoadParams(PAPER_LOAD_MASS_KG, PAPER_LOAD_INERTIA_KGM2 * np.eye(3))
        cables = cables_for(orbit, PAPER_CABLE_STIFFNESS_N_PER_M, PAPER_CABLE_DAMPING_NS_PER_M)
        log = simulate_orbit(orbit, load, cables, [IdealCarrier(dt_s=4e-3) for _ in range(orbit.n)], 10 * orbit.period_s, substeps=2)
        out[setup] = (orbit, cables, log, flight_metrics(log, orbit))
    return out


@pytest.mark.parametrize("setup", ["n5", "n10"])
def test_paper_simulation_holds_the_load(paper_runs, setup):
    orbit, cables, log, m = paper_runs[setup]
    assert m["sim_time_s"] >= 10 * orbit.period_s - 1e-6
    assert m["load_position_error_m"]["max"] < 0.02
    assert m["load_attitude_error_deg"]["max"] < 1.0
    # The load sits slightly low: the cables are longer than planned under load.
    assert m["load_vertical_offset_m"]["mean"] > 0


@pytest.mark.parametrize("setup", ["n5", "n10"])
def test_paper_vertical_offset_is_explained_by_cable_length_errors(paper_runs, setup):
    orbit, cables, log, m = paper_runs[setup]
    pred = quasi_static_offset(log, orbit, cables.stiffness_n_per_m, cables.rest_length_m)
    after = log.time_s > orbit.period_s
    dz = log.load_pos_ned_m[after, 2] - orbit.load_pos_ned_m[2]
    assert abs(pred[after, 2].mean() - dz.mean()) < 0.15 * abs(dz.mean())
    assert np.sqrt(np.mean((pred[after, 2] - dz) ** 2)) < 0.3 * np.sqrt(np.mean(dz**2))


def test_fixed_wing_load_step_converges():
    """Halving the step (carriers and load) changes the flown load pose by < 1 mm and 0.05 deg."""
    m = load_mission(ROOT / "missions" / "n10.yaml")
    plan = make_plan(m)
    res = []
    for dt in (1 / 120, 1 / 240):
        cables = cables_for(plan.orbit, m.cables.stiffness_n_per_m, m.cables.damping_ns_per_m)
        log = simulate_orbit(plan.orbit, load_params(m), cables, make_carriers("kinematic", m, dt_s=dt), 8.0, substeps=2)
        res.append(log)
    a, b = res
    ta = a.time_s[::1]
    pb = np.array([np.interp(ta, b.time_s, b.load_pos_ned_m[:, j]) for j in range(3)]).T
    assert np.abs(a.load_pos_ned_m - pb).max() < 1e-3
    qb = np.array([np.interp(ta, b.time_s, b.load_quat_wxyz[:, j]) for j in range(4)]).T
    ang = [np.degrees(np.arccos(np.clip(abs(qa @ q2) / np.linalg.norm(q2), -1, 1)) * 2) for qa, q2 in zip(a.load_quat_wxyz, qb)]
    assert max(ang) < 0.05


@pytest.fixture(scope="module")
def n5_jsbsim(tmp_path_factory):
    m = load_mission(ROOT / "missions" / "n5.yaml")
    plan = make_plan(m)
    cables = cables_for(plan.orbit, m.cables.stiffness_n_per_m, m.cables.damping_ns_per_m)
    log = simulate_orbit(plan.orbit, load_params(m), cables, make_carriers("jsbsim", m), 5 * plan.orbit.period_s, substeps=2)
    return m, plan, cables, log, flight_metrics(log, plan.orbit)


def test_n5_with_jsbsim_carriers_holds_the_load(n5_jsbsim, tmp_path):
    m, plan, cables, log, met = n5_jsbsim
    assert met["sim_time_s"] >= 5 * plan.orbit.period_s - 0.01
    assert met["airspeed_mps"]["min"] >= m.aircraft.airspeed_min_mps  # no stall
    assert met["slack_events"] == 0 and met["tension_n"]["min"] > 0
    assert met["tension_n"]["max"] <= m.aircraft.tension_max_n
    assert met["load_position_error_m"]["max"] < 2.0
    assert met["load_attitude_error_deg"]["max"] < 10.0
    # No start-up transient: the first second has no jolt (the flight starts in the planned
    # state), and while the autopilots' integrators settle in the first period the load stays
    # within 10 % of its steady-state worst.
    pe = np.linalg.norm(log.load_pos_ned_m - plan.orbit.load_pos_ned_m, axis=1)
    assert pe[log.time_s < 1.0].max() < 0.1 * met["load_position_error_m"]["max"]
    assert pe[log.time_s < plan.orbit.period_s].max() <= 1.1 * met["load_position_error_m"]["max"]
    write_csv(log, tmp_path / "flight.csv", decimate=12)
    lines = (tmp_path / "flight.csv").read_text().splitlines()
    assert lines[0].startswith("time_s,load_n_m") and "c4_tension_n" in lines[0]
    assert len(lines) == 1 + len(range(0, len(log.time_s), 12))


def test_n5_load_tilt_follows_the_plans_sensitivity(n5_jsbsim):
    """What limits the load: its tilt is the static response to the carriers' errors along
    their cables (DESIGN.md section 3), predicted from the flown carrier errors alone."""
    m, plan, cables, log, met = n5_jsbsim
    pred = quasi_static_offset(log, plan.orbit, cables.stiffness_n_per_m, cables.rest_length_m)
    after = log.time_s > plan.orbit.period_s
    tilt_pred = np.degrees(np.linalg.norm(pred[after, 3:], axis=1))
    assert 0.6 * met["load_attitude_error_deg"]["rms"] < np.sqrt(np.mean(tilt_pred**2)) < 1.4 * met["load_attitude_error_deg"]["rms"]
