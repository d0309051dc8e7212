"""Closed-loop load holding (control/load.py): the controller's learning against the plan's own
linear model, its limits and its fade without measurements, whole flights over MAVLink with the
load's own sensor node on its own link (including that link dropping and coming back), steps in
the goal and the payload, and the loop's linear model (control/stability.py): its learning map
against the closed form and its delay margin against flights that converge inside it and grow
outside it."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from nonstop_mav.carriers.sensing import LoadSensorConfig
from nonstop_mav.control import stability as st
from nonstop_mav.control.load import LoadControlConfig, LoadController
from nonstop_mav.flight.fly import FlyOptions, fly
from nonstop_mav.flight.inprocess import fly_in_process
from nonstop_mav.mavlink.conventions import new_parser, parse_datagram
from nonstop_mav.mavlink.streamer import Streamer, StreamerConfig
from nonstop_mav.paper.periodic import TWO_PI
from nonstop_mav.physics.geodesy import GeodeticOrigin
from nonstop_mav.physics.rotations import R_to_rotvec, rotvec_to_R
from nonstop_mav.planner.stiffness import error_wrench, load_stiffness
from nonstop_mav.sim.metrics import load_errors

ROOT = Path(__file__).resolve().parents[1]


def test_R_to_rotvec_inverts_rotvec_to_R():
    rng = np.random.default_rng(3)
    for _ in range(200):
        v = rng.normal(size=3)
        v *= rng.uniform(0.0, 3.1) / np.linalg.norm(v)
        np.testing.assert_allclose(R_to_rotvec(rotvec_to_R(v)), v, atol=1e-12)
    half = R_to_rotvec(rotvec_to_R(np.array([0.0, np.pi, 0.0])))
    assert abs(abs(half[1]) - np.pi) < 1e-9 and np.abs(half[[0, 2]]).max() < 1e-9
    np.testing.assert_array_equal(R_to_rotvec(np.eye(3)), np.zeros(3))


@pytest.fixture(scope="module")
def n5(n5_ideal_plan):
    return n5_ideal_plan.mission, n5_ideal_plan


def _plant_X(ctl: LoadController) -> np.ndarray:
    """The plan's load pose per metre along each cable, (phases, 6, n), on the controller's grid."""
    o = ctl.orbit
    kin = o.at_phase(TWO_PI * np.arange(ctl._phases) / ctl._phases)
    k = o.cables.stiffness_n_per_m
    return np.linalg.solve(load_stiffness(kin, o.b_frd_m, o.R_ned_from_frd, k), error_wrench(kin, o.b_frd_m, o.R_ned_from_frd, k))


def _linear_flight(ctl: LoadController, disturbance, periods: int, rate_hz: float = 10.0):
    """The plan's own quasi-static model as the plant: the load's pose error is a periodic
    disturbance plus X(s) times the hook moves along the cables; the attitude error (deg) per period."""
    o = ctl.orbit
    X = _plant_X(ctl)
    out = []
    dt = 1.0 / rate_hz
    for p in range(periods):
        worst = 0.0
        for t in np.arange(p * o.period_s, (p + 1) * o.period_s, dt):
            s = float(o.time_law.phase_of_time(np.array([t]))[0]) % TWO_PI
            xi = disturbance(s) + X[ctl._index(s)] @ ctl.move_along_m(np.array([t]))[0]
            ctl.observe(t, o.load_pos_ned_m + xi[:3], rotvec_to_R(xi[3:]) @ o.R_ned_from_frd)
            worst = max(worst, float(np.degrees(np.linalg.norm(xi[3:]))))
        out.append(worst)
    return out


def test_the_learning_removes_a_periodic_error_the_plan_can_explain(n5):
    """A disturbance the carriers' moves can produce (X times a smooth periodic move of about
    a decimetre) is learnt away period after period on the plan's own linear model."""
    _, plan = n5
    o = plan.orbit
    ctl = LoadController(o, LoadControlConfig(lag_s=0.0), limit_m=0.26)
    rng = np.random.default_rng(0)
    a, b, c = rng.normal(0.0, 0.06, (3, o.n))
    X = _plant_X(ctl)

    def disturbance(s):
        return X[ctl._index(s)] @ (a + b * np.cos(s) + c * np.sin(s))

    worst = _linear_flight(ctl, disturbance, 8)
    print("worst attitude error per period (deg):", np.round(worst, 3))
    assert worst[0] > 2.5  # measured 5.1 deg: the disturbance is not small
    assert worst[-1] < 0.05 * worst[0]  # measured 3.3 % of the first period's after 8 periods (0.61 per period)
    assert all(w2 <= w1 * 1.001 for w1, w2 in zip(worst, worst[1:]))  # it never grows


def test_the_moves_stay_inside_the_limit_and_fade_without_measurements(n5):
    _, plan = n5
    o = plan.orbit
    # a pose error no move inside the limit can remove: the moves saturate at the limit
    ctl = LoadController(o, LoadControlConfig(), limit_m=0.1)
    for t in np.arange(0.0, 3 * o.period_s, 0.1):
        ctl.observe(t, o.load_pos_ned_m + np.array([0.0, 0.0, 0.9]), o.R_ned_from_frd)
    t_last = 3 * o.period_s - 0.1
    assert np.abs(ctl.move_along_m(np.linspace(t_last - o.period_s, t_last, 50))).max() == pytest.approx(0.1)
    # without a limit, the moves after the last measurement: whole for stale_s, then falling
    # linearly to nothing over fade_s
    ctl = LoadController(o, LoadControlConfig())
    for t in np.arange(0.0, 3 * o.period_s, 0.1):
        ctl.observe(t, o.load_pos_ned_m + np.array([0.0, 0.0, 0.2]), o.R_ned_from_frd)
    t_last = ctl._last_meas_t
    stale, fade = ctl.cfg.stale_s, ctl.cfg.fade_s
    late = np.array([0.5 * stale, stale + 0.25 * fade, stale + 0.75 * fade, stale + fade + 1.0])
    ratios = []
    for dt in late:
        faded = ctl.move_along_m(np.array([t_last + dt]))[0]
        ctl._last_meas_t = t_last + dt  # the same moment with a fresh measurement
        fresh = ctl.move_along_m(np.array([t_last + dt]))[0]
        ctl._last_meas_t = t_last
        ratios.append(float(np.abs(faded).max() / np.abs(fresh).max()))
    np.testing.assert_allclose(ratios, [1.0, 0.75, 0.25, 0.0], atol=1e-12)
    assert "fading back to the open-loop plan" in ctl.events[-1][1]
    ctl.observe(t_last + late[-1], o.load_pos_ned_m, o.R_ned_from_frd)
    assert "closing the loop again" in ctl.events[-1][1]


def test_no_move_takes_a_cable_outside_the_carriers_tension_range(n5):
    """With a tension range tighter than the plan's, each move is cut where the planned hook
    tension plus the line's stiffness times the move would leave it, phase by phase."""
    m, plan = n5
    o = plan.orbit
    kin = o.at_phase(TWO_PI * np.arange(256) / 256)
    T = kin.hook_tension_n
    lo, hi = float(T.min()) - 0.2, float(T.max()) + 0.2  # 4 cm of room at the tightest phases
    ctl = LoadController(o, LoadControlConfig(), limit_m=0.26, tension_range_n=(lo, hi))
    for t in np.arange(0.0, 2 * o.period_s, 0.1):  # an error asking for big moves both ways round the orbit
        ctl.observe(t, o.load_pos_ned_m + np.array([0.3 * np.sin(t), 0.0, 0.5]), o.R_ned_from_frd)
    t = np.linspace(2 * o.period_s, 3 * o.period_s, 500)
    z = ctl.move_along_m(t)
    s = o.time_law.phase_of_time(t) % TWO_PI
    Tz = o.at_phase(s).hook_tension_n + o.cables.stiffness_n_per_m * z
    assert Tz.min() >= lo - 0.05 and Tz.max() <= hi + 0.05  # the window is held at the table's phases (256 of them)
    assert ctl.tension_clipped > 0 and np.abs(z).max() <= 0.26 + 1e-12


def test_the_table_is_held_while_the_load_is_far_off_its_pose(n5):
    """A gust's excursion beyond what the plan's linear model describes (learn_within_deg) is
    not learnt: the table stays as it was, the controller says so, and learns again after."""
    _, plan = n5
    o = plan.orbit
    ctl = LoadController(o, LoadControlConfig(learn_within_deg=20.0))
    tilt = lambda deg: rotvec_to_R(np.radians([deg, 0.0, 0.0])) @ o.R_ned_from_frd  # noqa: E731
    for t in np.arange(0.0, 10.0, 0.1):
        ctl.observe(t, o.load_pos_ned_m, tilt(5.0))
    table = ctl.z_rep.copy()
    for t in np.arange(10.0, 15.0, 0.1):
        ctl.observe(t, o.load_pos_ned_m, tilt(25.0))
    np.testing.assert_array_equal(ctl.z_rep, table)
    assert "learning held" in ctl.events[-1][1] and ctl.paused_s == pytest.approx(5.0, abs=0.11)
    ctl.observe(15.0, o.load_pos_ned_m, tilt(5.0))
    assert "learning again" in ctl.events[-1][1] and not np.array_equal(ctl.z_rep, table)
    # a reading that is not finite (a broken sensor, a corrupt packet) is refused, not learnt
    table = ctl.z_rep.copy()
    ctl.observe(15.1, np.full(3, np.nan), tilt(5.0))
    ctl.observe(15.2, o.load_pos_ned_m, np.full((3, 3), np.inf))
    np.testing.assert_array_equal(ctl.z_rep, table)
    assert ctl.summary()["refused"] == 2 and "not finite" in ctl.events[-1][1]
    assert np.all(np.isfinite(ctl.move_along_m(np.array([15.3]))))


def _fly(plan, tmp_path, name, periods, **opts):
    logs = []
    s = fly(plan, FlyOptions(duration_s=periods * plan.orbit.period_s, lockstep=True, gcs=None, out=tmp_path / name, progress=False,
                             free_ports=True, products=False, streamer_log=False, on_log=logs.append, **opts), log=lambda x: None)
    return s, logs[0]


def _attitude_rms_deg(log, orbit, t_from_s):
    ae = load_errors(log, orbit.load_pos_ned_m, orbit.R_ned_from_frd)[1][log.time_s >= t_from_s]
    return float(np.sqrt(np.mean(ae**2)))


def test_the_team_holds_the_load_in_closed_loop_over_the_loads_own_link(n5, tmp_path):
    """Five periods of n5 in the laboratory world over MAVLink: the load's node sends its pose at
    10 Hz on its own signed link, the streamer's controller learns the orbit's periodic error.
    Open loop for comparison, two periods: with the designed guidance, on 10 N/m lines, the
    carriers leave the load 0.16 deg RMS in its second period (0.49 deg on 5 N/m lines); the
    learning takes what repeats of that."""
    m, plan = n5
    o = plan.orbit
    off, log_off = _fly(plan, tmp_path, "off", 2, load_control="off")
    on, log_on = _fly(plan, tmp_path, "on", 5, load_control="on")
    last_off, last_on = _attitude_rms_deg(log_off, o, 1 * o.period_s), _attitude_rms_deg(log_on, o, 4 * o.period_s)
    print(f"last period attitude RMS: off {last_off:.2f} deg, on {last_on:.2f} deg; {on['load_control']}")
    assert off["load_control"] is None and on["status"] == "ok"
    assert on["load_control"]["measurements"] >= 0.95 * 10 * 5 * o.period_s  # measured 980
    assert on["load_control"]["move_max_m"] <= on["load_control"]["limit_m"] + 1e-12
    assert last_off > 0.08  # measured 0.16 deg (its second period)
    assert last_on < 0.1 and last_on < 0.5 * last_off  # measured 0.05 deg


def test_the_loop_survives_a_lossy_late_load_link_that_drops_and_comes_back(n5, tmp_path):
    """The load's telemetry at 10 Hz, 100 ms late, 20 % of it lost, and the link dead for 15 s
    in the third period: the controller fades to the plan and says so, takes the loop back when
    the link returns, and the load ends held."""
    m, plan = n5
    o = plan.orbit
    lossy = dataclasses.replace(plan, mission=dataclasses.replace(
        m, load_sensors=dataclasses.replace(LoadSensorConfig.perfect(), latency_s=0.1, link_loss_frac=0.2)))
    down = (2.2 * o.period_s, 2.2 * o.period_s + 15.0)
    s, log = _fly(lossy, tmp_path, "lossy", 6, load_control="on", load_link_down=down)
    ev = [e["event"] for e in s["load_control"]["events"]]
    last = _attitude_rms_deg(log, o, 5 * o.period_s)
    print(s["load_control"], f"last period {last:.2f} deg")
    assert s["status"] == "ok"
    assert any("fading back" in e for e in ev) and any("closing the loop again" in e for e in ev)
    expected = 0.8 * 10 * (6 * o.period_s - 15.0)  # 20 % lost, and nothing for 15 s
    assert abs(s["load_control"]["measurements"] / expected - 1.0) < 0.05  # measured 803 against 828
    assert last < 0.26  # measured 0.13 deg (0.17 on a perfect link after 5 periods)


def _goal_errors(log, orbit, ctl):
    """Position (m) and attitude (deg) error of the load from the controller's goal, per step."""
    g = np.array([ctl.goal_pose(t) for t in log.time_s])
    return load_errors(log, orbit.load_pos_ned_m + g[:, :3], np.array([rotvec_to_R(v) for v in g[:, 3:]]) @ orbit.R_ned_from_frd)


def test_a_new_goal_moves_the_held_load_a_metre_and_holds_it_there(n5):
    """In-process, laboratory world: after two periods of learning the goal moves 1 m north over
    10 s; the hooks translate with it and the loop keeps the load on the moving goal."""
    m, plan = n5
    o = plan.orbit
    ctl = LoadController(o, LoadControlConfig(), limit_m=m.design.tracking_budget.along_cable_m)
    t_step = 2 * o.period_s

    def on_step(rec, load_sim):
        if ctl._goal is None and rec.time_s >= t_step:
            ctl.set_goal(rec.time_s, (1.0, 0.0, 0.0), ramp_s=10.0)

    log = fly_in_process(m, o, 3.5 * o.period_s, controller=ctl, on_step=on_step)
    pe, ae = _goal_errors(log, o, ctl)
    during, last = log.time_s >= t_step, log.time_s >= 3.0 * o.period_s
    moved = float(np.mean(log.load_pos_ned_m[last, 0]) - o.load_pos_ned_m[0])
    before = (log.time_s >= t_step - 0.5 * o.period_s) & (log.time_s < t_step)
    print(f"moved {moved:.3f} m; from the goal: peak {pe[during].max():.3f} m, last half period max {pe[last].max():.3f} m "
          f"{ae[last].max():.2f} deg, the half period before the step {pe[before].max():.3f} m {ae[before].max():.2f} deg; {ctl.events}")
    assert abs(moved - 1.0) < 0.02  # measured 0.999 m
    assert pe[during].max() < 0.09  # measured 0.046 m
    # a period on, the error is what the learning (2 periods in) had left: the step adds little
    assert pe[last].max() < 1.5 * pe[before].max()  # measured 0.015 against 0.026 m before the step
    assert ae[last].max() < 1.5 * ae[before].max()  # measured 0.41 against 0.39 deg
    assert "new goal" in ctl.events[-1][1]


def test_a_heavier_payload_sags_the_load_as_the_plans_stiffness_says_and_the_loop_lifts_it(n5):
    """The load's mass steps by 20 % in flight. Open loop it sinks by what the plan's stiffness
    gives for the extra weight (K^-1 dW, averaged over the orbit); the loop lifts it back with
    moves inside the tracking budget (on 10 N/m lines 0.16 m of the 0.26 m; on 5 N/m the lift
    took the whole budget)."""
    m, plan = n5
    o = plan.orbit
    t_step = 1.0 * o.period_s
    limit = m.design.tracking_budget.along_cable_m

    def heavier(rec, load_sim):
        if rec.time_s >= t_step and load_sim.load.mass_kg == m.load.mass_kg:
            ld = load_sim.load
            load_sim.set_load(dataclasses.replace(ld, mass_kg=1.2 * ld.mass_kg, inertia_frd_kgm2=1.2 * ld.inertia_frd_kgm2))

    T = 4.0 * o.period_s
    log_off = fly_in_process(m, o, T, on_step=heavier)
    ctl = LoadController(o, LoadControlConfig(), limit_m=limit)
    log_on = fly_in_process(m, o, T, controller=ctl, on_step=heavier)
    last = log_off.time_s >= T - o.period_s
    sag_off = float(np.mean(log_off.load_pos_ned_m[last, 2] - o.load_pos_ned_m[2]))
    sag_on = float(np.mean(log_on.load_pos_ned_m[last, 2] - o.load_pos_ned_m[2]))
    # the plan's prediction: the extra weight through the load's stiffness, hooks held
    kin = o.at_phase(np.linspace(0.0, TWO_PI, 64, endpoint=False))
    K = load_stiffness(kin, o.b_frd_m, o.R_ned_from_frd, o.cables.stiffness_n_per_m)
    dW = np.array([0.0, 0.0, 0.2 * m.load.mass_kg * 9.80665, 0.0, 0.0, 0.0])
    predicted = float(np.mean(np.linalg.solve(K, dW)[:, 2]))
    print(f"sag over the last period: open loop {sag_off:.3f} m (plan: {predicted:.3f} m), closed {sag_on:.3f} m; "
          f"largest move {ctl.move_max_m:.3f} m of {limit} m")
    assert sag_off == pytest.approx(predicted, rel=0.05)  # measured 0.317 against 0.322 m
    assert sag_on < 0.5 * sag_off  # measured 0.086 m, 0.27 of the open loop's
    assert 0.5 * limit < ctl.move_max_m < limit  # measured 0.163 of 0.26 m


# -- the loop's linear model (control/stability.py)


def test_the_learning_map_on_the_controllers_own_model_is_the_closed_form(n5):
    """Perfect carriers, the quasi-static load the controller assumes, no lag: each period takes
    back the learning gain's share of every learnable error, so rho = 1 - L, and the loop holds
    up to L g = 2 (gain margin 2 / L)."""
    m, plan = n5
    ctl = LoadController(plan.orbit, LoadControlConfig(lag_s=0.0))
    t = st.measurement_times(ctl, 10.0, 0.0)
    M = st.learning_map(ctl, st.model_response(ctl, m.load.mass_kg, m.load.inertia_kgm2, t, quasi_static=True), t)
    L = ctl.cfg.learning_gain
    assert st.spectral_radius(M) == pytest.approx(1.0 - L, abs=0.01)  # measured 0.505
    assert st.gain_margin(M) == pytest.approx(2.0 / L, rel=0.01)  # measured 3.98
    # the coefficients round-trip through the table
    c = np.random.default_rng(0).normal(size=len(M))
    np.testing.assert_allclose(st.coefficients_of(ctl, st.table_of(ctl, c)), c, atol=1e-12)


def _delayed_flight(ctl: LoadController, delay_s: float, periods: int) -> list[float]:
    """The controller against the plan's quasi-static load whose carriers answer delay_s late,
    learning a periodic disturbance away: the attitude error RMS (deg) per period."""
    o = ctl.orbit
    X = np.linalg.pinv(ctl._inv)  # the controller's X on its grid (its weighted inverse undone)
    rng = np.random.default_rng(1)
    a, b = rng.normal(0.0, 0.05, (2, o.n))
    out = []
    for p in range(periods):
        sq = []
        for t in np.arange(p * o.period_s, (p + 1) * o.period_s, 0.1):
            s = float(o.time_law.phase_of_time(np.array([t]))[0]) % TWO_PI
            i = ctl._index(s)
            move = ctl.move_along_m(np.array([t - delay_s]))[0]
            xi = X[i] @ (a + b * np.cos(s) + move)
            ctl.observe(t, o.load_pos_ned_m + xi[:3], rotvec_to_R(xi[3:]) @ o.R_ned_from_frd)
            sq.append(np.degrees(np.linalg.norm(xi[3:])) ** 2)
        out.append(float(np.sqrt(np.mean(sq))))
    return out


def test_the_modelled_delay_margin_separates_converging_from_growing_flights(n5):
    m, plan = n5
    cfg = LoadControlConfig(learning_gain=1.0)  # a bolder gain than shipped: its margin is nearer
    ctl = LoadController(plan.orbit, cfg)
    t = st.measurement_times(ctl, 10.0, 0.0)
    late, _ = st.delay_margin_s(ctl, m.load.mass_kg, m.load.inertia_kgm2, t, quasi_static=True, tol_s=0.2)
    print(f"modelled delay margin: {late:.2f} s")
    assert 1.5 < late < 4.5  # measured 2.35 s
    inside = _delayed_flight(LoadController(plan.orbit, cfg), max(late - 1.5, 0.0), 10)
    outside = _delayed_flight(LoadController(plan.orbit, cfg), late + 1.5, 10)
    print("inside:", np.round(inside, 3), "outside:", np.round(outside, 3))
    assert inside[-1] < 0.006 * inside[0]  # measured 0.0027 (1.507 -> 0.004 deg)
    # outside: it first learns the disturbance down, then its own delay makes it grow again
    assert outside[-1] > 1.3 * min(outside)  # measured 1.52 (0.151 -> 0.230 deg, growing)


def test_a_closed_loop_lockstep_flight_is_the_same_flight_bit_for_bit(n5, tmp_path):
    """The load's measurements reach the controller by the vehicles' clock, not by when the
    streamer's process happened to read them: two flights of one plan and seed are identical."""
    m, plan = n5
    lossy = dataclasses.replace(plan, mission=dataclasses.replace(
        m, load_sensors=dataclasses.replace(LoadSensorConfig.perfect(), latency_s=0.1, link_loss_frac=0.2)))
    a = _fly(lossy, tmp_path, "a", 1, load_control="on")[1]
    b = _fly(lossy, tmp_path, "b", 1, load_control="on")[1]
    np.testing.assert_array_equal(a.load_pos_ned_m, b.load_pos_ned_m)
    np.testing.assert_array_equal(a.hook_pos_ned_m, b.hook_pos_ned_m)


def test_every_carrier_gets_the_same_move_for_a_tick_however_far_behind_it_runs():
    """The streamer computes a tick's load move once, when the foremost carrier needs it; a
    carrier a few ticks behind gets that same move, also past the streamer's cache limits (the
    cache was cleared whole at 1025 moves, and a lagging carrier got moves computed again from a
    controller that had learnt more since: a lockstep flight then depended on scheduling)."""

    class Still:
        n = 2

        def targets(self, t):
            z = np.zeros((len(t), 2, 3))
            return z + [0.0, 0.0, -50.0], z + [18.0, 0.0, 0.0], z

    class Learning:  # a controller whose answer changes with everything it was asked before
        asked = 0

        def move_and_rate(self, t):
            self.asked += 1
            return np.full((1, 2, 3), 1e-3 * self.asked), np.zeros((1, 2, 3)), np.zeros((1, 2, 3))

    s = Streamer(Still(), GeodeticOrigin(47.0, 8.0, 400.0), StreamerConfig(["udpout:127.0.0.1:9", "udpout:127.0.0.1:9"]),
                 log=lambda m: None, load_control=Learning())
    sent = ([], [])
    reader = new_parser(200, 1)

    def record(i, frame):
        (msg,) = parse_datagram(reader, frame)
        sent[i].append({k: v for k, v in msg.to_dict().items() if k != "target_system"})
    for i, sock in enumerate(s.socks):  # what each carrier is sent, read back off the wire
        sock.send = lambda frame, i=i: record(i, frame)
    lag = 4
    for j in range(3000 + lag):  # 60 s at 50 Hz, carrier 1 four ticks behind carrier 0
        for i, k in ((0, j), (1, j - lag)):
            if 0 <= k < 3000:
                s._send_tick(i, k)
                s.next_tick[i] = k + 1
    assert len(sent[0]) == len(sent[1]) == 3000 and sent[0] == sent[1]
    assert s.load_control.asked == 3000
    for x in s.socks:
        x.close()
