"""Load and cable dynamics: conservation laws, statics, slack, step convergence, the paper's
own simulation reproduced, and the coupled flight with JSBSim carriers."""

import signal
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.optimize import brentq

from harness import ideal_mission

from nonstop_mav.carriers.factory import make_carriers
from nonstop_mav.carriers.ideal import FixedCarrier
from nonstop_mav.mission import parse_mission
from nonstop_mav.physics.cable import CableSpec
from nonstop_mav.physics.rotations import R_to_quat, quat_to_R
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.planner.stiffness import cable_damping_matrix, cable_stiffness_terms, fastest_rate, quasi_static_offset
from nonstop_mav.sim.cables import cable_tensions
from nonstop_mav.sim.fleet import LocalFleet
from nonstop_mav.sim.load import LoadSim, auto_substeps
from nonstop_mav.sim.log import write_csv
from nonstop_mav.sim.loop import Start, simulate, simulate_orbit
from nonstop_mav.sim.metrics import flight_metrics
from nonstop_mav.sim.rigid import LoadParams, LoadState

ROOT = Path(__file__).resolve().parents[1]


def anchored(b, hooks, load, cables, steps, dt=1e-3, substeps=1, state=None, observers=()):
    """The load on cables to fixed anchors, flown `steps` steps through the one loop."""
    fleet = LocalFleet([FixedCarrier(dt) for _ in hooks])
    sim = LoadSim(load, b, cables, dt, substeps=substeps)
    st = state or LoadState(np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))
    z = np.zeros_like(hooks)
    return simulate(fleet, sim, Start(0.0, st, hooks, z, z), steps * dt, observers=observers), sim


def test_free_load_conserves_energy_and_momentum():
    J = np.array([[0.3, 0.02, 0.0], [0.02, 0.5, 0.01], [0.0, 0.01, 0.9]])
    load = LoadParams(2.0, J, gravity_mps2=0.0)
    b = np.array([[1.0, 0, 0], [0, 1.0, 0], [-1.0, 0, 0]])
    hooks = b * 0.1  # hooks inside the attachment ring: every cable slack for the whole run
    R0 = quat_to_R(np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2]))
    st = LoadState(np.zeros(3), np.array([0.01, -0.02, 0.005]), R_to_quat(R0), np.array([0.8, -1.3, 2.1]))
    log, sim = anchored(b, hooks, load, CableSpec(np.full(3, 50.0), 100.0, 1.0), 3000, state=st)
    rec = sim.last

    def invariants(s):
        R = s.R_ned_from_frd
        return 0.5 * s.omega_frd_rps @ J @ s.omega_frd_rps, R @ J @ s.omega_frd_rps, 2.0 * s.vel_ned_mps

    E0, H0, p0 = invariants(st)
    E1, H1, p1 = invariants(rec.load)
    assert abs(E1 - E0) <= 1e-9 * E0
    assert np.linalg.norm(H1 - H0) <= 1e-9 * np.linalg.norm(H0)
    np.testing.assert_allclose(p1, p0, atol=1e-15)
    np.testing.assert_allclose(rec.load.pos_ned_m, st.vel_ned_mps * 3.0, rtol=1e-12)
    assert sim.events.slack_events == 0 and np.all(rec.tension_n == 0)


def test_ctrl_c_ends_the_flight_between_two_steps_with_every_observer_and_column_complete():
    """A SIGINT that arrives inside a step (here: in the first observer of step 40) ends the flight
    after that step: the second observer saw it too, every log column has one row per step, and
    the default handler is back. Raised mid-step (the old loop), the second observer missed
    step 40 and a Ctrl-C in the recorder left its columns of unequal lengths."""
    seen = {"first": 0, "second": 0}

    def first(rec):
        seen["first"] += 1
        if seen["first"] == 40:
            signal.raise_signal(signal.SIGINT)  # its handler runs here, inside the step

    def second(rec):
        seen["second"] += 1

    load = LoadParams(2.0, np.diag([0.3, 0.5, 0.9]))
    b = np.array([[1.0, 0, 0], [-0.5, 0.8, 0], [-0.5, -0.8, 0]])
    hooks = b + np.array([0.0, 0.0, -2.0])
    log, _ = anchored(b, hooks, load, CableSpec(np.full(3, 2.0), 5000.0, 1.0), 1000, observers=(first, second))
    assert log.interrupted
    assert seen == {"first": 40, "second": 40}
    assert {len(log.time_s), len(log.load_pos_ned_m), len(log.tension_n), len(log.airspeed_mps)} == {41}  # the start and 40 steps
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_hanging_load_settles_to_the_analytic_static_tensions():
    # Square load hanging from four anchors offset outward: by symmetry the settled load sits
    # level below the anchors, each tension T = k (L - L0) with 4 T (h + dz) / L = m g.
    m, k, L0, a, h = 3.0, 400.0, 2.0, 0.6, 1.9
    b = np.array([[0.5, 0.5, 0], [-0.5, 0.5, 0], [-0.5, -0.5, 0], [0.5, -0.5, 0]])
    hooks = b + np.array([a, a, -h]) * np.sign(np.c_[b[:, :2], np.full(4, 1.0)])
    load = LoadParams(m, np.diag([0.2, 0.2, 0.35]))
    _, sim = anchored(b, hooks, load, CableSpec(np.full(4, L0), k, 40.0), 10000, dt=2e-3)
    rec = sim.last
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
    c = CableSpec(np.array([10.0, 10.0, 10.0]), 200.0, 50.0)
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
    vz = []
    _, sim = anchored(b, b + [0, 0, -1.001], load, CableSpec(np.full(3, 1.0), 300.0, 0.0), 800, state=st,
                      observers=(lambda rec: vz.append((rec.load.vel_ned_mps[2], bool(rec.taut.any()))),))
    ev = sim.events  # undamped, it bounces: every cable goes slack and re-tensions in step
    assert ev.slack_events >= 3 and ev.retension_events >= 3 and len(set(ev.per_cable_slack)) == 1
    taut = np.array([t for _, t in vz])
    first = np.argmax(~taut)
    end = first + np.argmax(taut[first:])
    free = [v for v, _ in vz[first:end]]  # the first free flight
    assert len(free) > 500
    accel = np.diff(free) / 1e-3
    np.testing.assert_allclose(accel[1:-1], 9.80665, rtol=1e-9)  # nothing but gravity


def light_wide_ring(lean_m=40.0):
    """A 2 kg, 0.06 kg m^2 load on a 1.2 m ring of five 20 N/m, 6 N s/m lines, 60 m below hooks
    leaning out by lean_m (the mission set's ring5-medium-wind, whose roll damping rate
    c sum (r x d)_x^2 / J is a few hundred per second)."""
    ang = np.radians(72.0 * np.arange(5))
    b = 1.2 * np.c_[np.cos(ang), np.sin(ang), np.zeros(5)]
    hooks = b + np.c_[lean_m * np.cos(ang), lean_m * np.sin(ang), np.full(5, -60.0)]
    L0 = np.linalg.norm(hooks - b, axis=1) - 0.3
    return b, hooks, LoadParams(2.0, np.diag([0.06, 0.06, 0.1])), CableSpec(L0, 20.0, 6.0)


def test_the_step_rule_sees_the_loads_rotational_damping():
    # Vertical lines: roll decouples from every other motion by the ring's symmetry, so its
    # eigenvalues are the roots of J th'' + c sum y^2 th' + K_roll th = 0.
    b, hooks, load, cables = light_wide_ring(lean_m=0.0)
    d = np.tile([0.0, 0.0, -1.0], (5, 1))
    K = cable_stiffness_terms(d, np.full(5, 6.0), np.full(5, 60.0), b, 20.0).sum(0)
    C = cable_damping_matrix(d, b, cables.damping_ns_per_m)
    J = 0.06
    c_roll = 6.0 * np.sum(b[:, 1] ** 2)
    assert C[3, 3] == pytest.approx(c_roll) and np.abs(C[3, [0, 1, 2, 4, 5]]).max() < 1e-12
    fast = 0.5 * (c_roll / J + np.sqrt((c_roll / J) ** 2 - 4 * K[3, 3] / J))
    assert fastest_rate(K, C, load.mass_kg, load.inertia_frd_kgm2) == pytest.approx(fast, rel=1e-9)  # 357 1/s
    st = LoadState(np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))
    assert auto_substeps(load, b, cables, st, hooks, 1 / 60) == int(np.ceil(fast / 60))


def test_a_light_wide_load_stays_stable_at_the_auto_step():
    """The step rule once counted only the translational damping c n / m (15 1/s): RK4 stepped
    this load's roll damping (247 1/s here) at one substep, and in flight at 1/120 s the lines
    chattered between 0 and 20 N while the plan promised 5.5-7 N."""
    b, hooks, load, cables = light_wide_ring()
    tilted = LoadState(np.array([0.0, 0.0, 0.05]), np.zeros(3), np.array([0.9998, 0.02, 0.0, 0.0]), np.zeros(3))
    late = {}
    for substeps in (None, 1, 8):
        log, sim = anchored(b, hooks, load, cables, 300, dt=1 / 60, substeps=substeps, state=tilted)
        late[substeps] = log.tension_n[-120:]
    settled = late[None]
    assert np.abs(settled - late[8]).max() < 1e-6  # converged: measured 1.5e-10 N from 8 substeps
    assert 4.6 < settled.min() and settled.max() < 4.8  # measured 4.687 - 4.746 N, the load still swinging slowly
    assert late[1].min() == 0.0  # one substep: the same load goes unstable and its lines slacken


def fly_mission(m, kind, periods, substeps=2, plan=None):
    """Plan a mission (unless its plan is given) and fly it in process (carriers of `kind`,
    setpoints straight from the plan)."""
    plan = make_plan(m) if plan is None else plan
    o = plan.orbit
    fleet = LocalFleet(make_carriers(kind, m.n, model=m.aircraft.model, origin=m.origin, wind_ned_mps=m.wind_ned_mps), o)
    log = simulate_orbit(o, LoadParams.of(m.load), fleet, periods * o.period_s, substeps=substeps)
    return plan, log, flight_metrics(log, o)


@pytest.fixture(scope="module")
def paper_runs():
    """The paper's simulation from its missions (missions/paper-n5.yaml, paper-n10.yaml): ideal
    carriers, 5 of the paper's 10 periods of 2 pi s (every largest error is reached within them:
    measured the same to the last digit over 10); the cables at their literal 0.8 m rest length,
    and for n5 also pretensioned (shortened to carry the planned tension at the start)."""
    out = {}
    for name, rest in (("paper-n5", "given"), ("paper-n5", "pretensioned"), ("paper-n10", "given")):
        d = yaml.safe_load((ROOT / "missions" / f"{name}.yaml").read_text())
        d["cables"]["rest_length"] = rest
        out[name, rest] = fly_mission(parse_mission(d), "ideal", 5)
    return out


PAPER_CASES = [("paper-n5", "given"), ("paper-n5", "pretensioned"), ("paper-n10", "given")]
OFFSET_BOUNDS = {  # (mean, RMS) of the prediction's error relative to the flown offset: about twice the measured
    ("paper-n5", "given"): (0.028, 0.035),          # measured 1.25 %, 1.60 % (over 10 periods 1.38 %, 1.76 %)
    ("paper-n5", "pretensioned"): (0.05, 0.06),     # measured 2.45 %, 3.01 % (3.00 %, 3.56 %)
    ("paper-n10", "given"): (0.08, 0.17),           # measured 3.60 %, 7.80 % (3.95 %, 8.47 %): its slack events are outside a linear model
}


def test_the_paper_mission_holds_the_load_as_the_paper_says(paper_runs):
    """The paper's n = 5 setup as a mission, rest length literal: within 2 cm and 1 deg, no slack."""
    plan, log, m = paper_runs["paper-n5", "given"]
    pre = paper_runs["paper-n5", "pretensioned"][2]
    print(f"paper-n5: {m['load_position_error_m']['max'] * 1e3:.2f} mm, {m['load_attitude_error_deg']['max']:.3f} deg, "
          f"{m['slack_events']} slack, sits low {m['load_vertical_offset_m']['mean'] * 1e3:.2f} mm "
          f"(pretensioned {pre['load_vertical_offset_m']['mean'] * 1e3:.2f} mm)")
    assert plan.orbit.period_s == pytest.approx(2 * np.pi) and not plan.orbit.stretch_planned
    assert np.all(plan.orbit.cables.rest_length_m == 0.8)
    assert m["sim_time_s"] >= 5 * plan.orbit.period_s - 1e-6
    assert m["load_position_error_m"]["max"] < 0.02  # measured 16.09 mm (the paper's bound: 2 cm)
    assert m["load_attitude_error_deg"]["max"] < 1.0  # measured 0.581 deg (the paper's bound: 1 deg)
    assert m["slack_events"] == 0  # measured 0: all five cables start exactly at their rest length and catch once
    # The load sits low by the stretch the plan ignored: 0.5 kg on five 700 N/m lines.
    assert 2.0e-3 < m["load_vertical_offset_m"]["mean"] < 5.0e-3  # measured 3.64 mm (3.28 mm over 10 periods)
    pre = paper_runs["paper-n5", "pretensioned"][2]
    assert pre["slack_events"] == 0 and pre["load_vertical_offset_m"]["mean"] < 0.6 * m["load_vertical_offset_m"]["mean"]  # measured 1.72 mm (1.36 mm)


@pytest.mark.parametrize("case", PAPER_CASES, ids=["-".join(c) for c in PAPER_CASES])
def test_paper_vertical_offset_is_explained_by_cable_length_errors(paper_runs, case):
    """The quasi-static response to each cable's length error (the ideal carriers' tracking error
    along it plus the stretch the plan ignored) predicts the flown vertical offset."""
    plan, log, m = paper_runs[case]
    orbit = plan.orbit
    pred = quasi_static_offset(orbit, log.time_s, log.hook_pos_ned_m)
    after = log.time_s > orbit.period_s
    dz = log.load_pos_ned_m[after, 2] - orbit.load_pos_ned_m[2]
    mean_bound, rms_bound = OFFSET_BOUNDS[case]
    print(f"{case}: prediction off by {abs(pred[after, 2].mean() - dz.mean()) / abs(dz.mean()):.2%} mean, "
          f"{np.sqrt(np.mean((pred[after, 2] - dz) ** 2)) / np.sqrt(np.mean(dz**2)):.2%} RMS")
    assert abs(pred[after, 2].mean() - dz.mean()) < mean_bound * abs(dz.mean())
    assert np.sqrt(np.mean((pred[after, 2] - dz) ** 2)) < rms_bound * np.sqrt(np.mean(dz**2))


def test_the_paper_ring_holds_the_load_though_its_lines_go_slack(paper_runs):
    """The paper's n = 10 draw plans only 0.046 N of minimum tension: flown, lines go slack now
    and then (the paper's A does not promise more), and the load still holds. (The draw is of
    the coefficients in the null-space basis, whose pivoted QR breaks the ring's ties by last
    bits: 0.30 N where the earlier figures were measured.)"""
    plan, log, m = paper_runs["paper-n10", "given"]
    print(f"paper-n10: tension min {plan.problem1.tension_min_n:.4f} N planned; {m['load_position_error_m']['max'] * 1e3:.2f} mm, "
          f"{m['load_attitude_error_deg']['max']:.3f} deg, {m['slack_events']} slack events")
    assert plan.problem1.tension_min_n == pytest.approx(0.0463, abs=0.001)
    assert m["load_position_error_m"]["max"] < 0.016 and m["load_attitude_error_deg"]["max"] < 0.3  # measured 7.96 mm, 0.134 deg (0.141 over 10 periods)
    assert 20 <= m["slack_events"] <= 80  # measured 40 (77 over 10 periods)


def test_medium_lines_in_wind_keep_the_plans_promise():
    """ring5-medium-wind (20 N/m, 6 N s/m lines on a light wide load, 4 m/s wind) on JSBSim
    carriers at the automatic load step: the flight keeps what the plan promised. At one load
    substep the same flight chattered: tension 0.00-19.80 N, bank 43.8 deg, promise broken."""
    from nonstop_mav.flight.promise import plan_check
    m = ideal_mission(ROOT / "missions" / "set" / "ring5-medium-wind.yaml")
    plan, log, _ = fly_mission(m, "jsbsim", 2, substeps=None)
    check = plan_check(plan, log)
    assert check["kept"], check["broken"]
    ex = plan.report.extremes
    T = log.tension_n[log.time_s > plan.orbit.period_s]
    # the budget's predicted range is 4.78-7.59 N; measured 5.28-7.08 N
    assert ex["budget_tension_min_n"].min() < T.min() and T.max() < ex["budget_tension_max_n"].max()
    assert check["tracking"]["bank_deg"] < 3.5  # the budget; measured 2.73 deg


def test_fixed_wing_load_step_converges(n10_ideal_plan):
    """Halving the step (carriers and load) changes the flown load pose by nothing that matters:
    the load (n10 on kinematic carriers in the breeze, its drag included: 11 mm of excursion) moves
    the same to 1e-7 m."""
    plan = n10_ideal_plan
    m = plan.mission
    res = []
    for dt in (1 / 120, 1 / 240):
        fleet = LocalFleet(make_carriers("kinematic", m.n, model=m.aircraft.model, origin=m.origin, dt_s=dt), plan.orbit)
        res.append(simulate_orbit(plan.orbit, LoadParams.of(m.load), fleet, 8.0, substeps=2))
    a, b = res
    ta = a.time_s[::1]
    pb = np.array([np.interp(ta, b.time_s, b.load_pos_ned_m[:, j]) for j in range(3)]).T
    assert np.abs(a.load_pos_ned_m - pb).max() < 7.5e-8  # measured 3.7e-8 m (calm air, no drag: 7.1e-10 m)
    qb = np.array([np.interp(ta, b.time_s, b.load_quat_wxyz[:, j]) for j in range(4)]).T
    ang = [np.degrees(np.arccos(np.clip(abs(qa @ q2) / np.linalg.norm(q2), -1, 1)) * 2) for qa, q2 in zip(a.load_quat_wxyz, qb)]
    assert max(ang) < 4e-6  # measured 1.7e-6 deg


@pytest.fixture(scope="module")
def n5_jsbsim(n5_ideal_plan):
    m = n5_ideal_plan.mission
    plan, log, met = fly_mission(m, "jsbsim", 5, plan=n5_ideal_plan)
    return m, plan, log, met


def test_n5_with_jsbsim_carriers_holds_the_load(n5_jsbsim, tmp_path):
    m, plan, log, met = n5_jsbsim
    pe = np.linalg.norm(log.load_pos_ned_m - plan.orbit.load_pos_ned_m, axis=1)
    print(f"n5 jsbsim: airspeed min {met['airspeed_mps']['min']:.2f} m/s, tension {met['tension_n']['min']:.2f}-{met['tension_n']['max']:.2f} N, "
          f"load {met['load_position_error_m']['max']:.3f} m, {met['load_attitude_error_deg']['max']:.2f} deg; first second "
          f"{pe[log.time_s < 1.0].max():.4f} m, first period {pe[log.time_s < plan.orbit.period_s].max() / met['load_position_error_m']['max']:.3f} of the worst")
    assert met["sim_time_s"] >= 5 * plan.orbit.period_s - 0.01
    assert met["airspeed_mps"]["min"] >= m.aircraft.airspeed_min_mps  # the plan's floor, 14 m/s; measured 17.91 m/s
    assert met["slack_events"] == 0 and met["tension_n"]["min"] > 0  # measured 4.47 N
    assert met["tension_n"]["max"] <= m.aircraft.tension_max_n  # the limit, 14 N; measured 11.52 N
    # the designed guidance (docs/guidance.md): before it, 0.201 m and 8.53 deg (on 5 N/m lines,
    # with it, 0.041 m and 1.01 deg)
    assert met["load_position_error_m"]["max"] < 0.025  # measured 0.012 m
    assert met["load_attitude_error_deg"]["max"] < 0.7  # measured 0.33 deg
    # No start-up jolt: the flight starts in the planned state, so the first second moves the load
    # by under a centimetre, and while the autopilots' integrators settle in the first period
    # the load stays within 20 % of its steady-state worst.
    assert pe[log.time_s < 1.0].max() < 0.016  # measured 0.0081 m (0.023 m on 5 N/m lines)
    assert pe[log.time_s < plan.orbit.period_s].max() <= 1.2 * met["load_position_error_m"]["max"]  # measured 0.968
    write_csv(log, tmp_path / "flight.csv", decimate=12)
    lines = (tmp_path / "flight.csv").read_text().splitlines()
    assert lines[0].startswith("time_s,load_n_m") and "c4_tension_n" in lines[0]
    assert len(lines) == 1 + len(range(0, len(log.time_s), 12))


def test_n5_load_tilt_is_the_plans_stiffness_answering_the_carriers_errors(n5_jsbsim):
    """The static response to the carriers' errors along their cables (the plan's stiffness, fed
    the flown errors) is the load's tilt in the laboratory: on n5's 10 N/m lines the load's own
    answer to the orbit, which the quasi-static plan leaves out, is small beside it. (On 5 N/m
    lines it explained a third: the soft lines' slow modes answered the orbit; before the
    guidance's design, 0.90 of 4.99 deg RMS.)"""
    m, plan, log, met = n5_jsbsim
    pred = quasi_static_offset(plan.orbit, log.time_s, log.hook_pos_ned_m)
    after = log.time_s > plan.orbit.period_s
    tilt_pred = np.degrees(np.linalg.norm(pred[after, 3:], axis=1))
    ratio = np.sqrt(np.mean(tilt_pred**2)) / met["load_attitude_error_deg"]["rms"]
    print(f"n5 jsbsim: quasi-static tilt {np.sqrt(np.mean(tilt_pred**2)):.3f} deg RMS, flown {met['load_attitude_error_deg']['rms']:.3f} deg ({ratio:.2f})")
    assert 0.8 < ratio < 1.25  # measured 1.01
