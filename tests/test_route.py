"""Routes: the load carried between holds (planner/route.py).

The physics is checked from outside the construction: the targets' velocity and acceleration
against finite differences of their positions over the whole route (the quadrature of the
transitions and the phase-time map included), the load flown by perfect trackers through the
load simulator against its moving goal, the transition check against a transition that breaks a
limit only in its middle, and the whole chain over MAVLink.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from harness import free_ports

from nonstop_mav.control.load import ROUTE_LEARNING_GAIN, LoadControlConfig, LoadController
from nonstop_mav.errors import InputError
from nonstop_mav.flight.inprocess import fly_in_process
from nonstop_mav.mission import parse_mission
from nonstop_mav.paper.periodic import TWO_PI
from nonstop_mav.physics.rotations import rotvec_to_R
from nonstop_mav.planner.plan_file import load_plan, save_plan
from nonstop_mav.planner.route_planning import plan_mission
from nonstop_mav.planner.stiffness import error_wrench, load_stiffness
from nonstop_mav.planner.transition import Segment, _with_nodes, check_transition, smoothstep
from nonstop_mav.sim.metrics import load_errors

ROOT = Path(__file__).resolve().parents[1]


def calm_team(src: dict) -> dict:
    """n5-route's team on a calm day, on 60-120 m lines, its load without drag: the route's
    mechanics are tested on one fixed team, not on the shipped day's (in its 3 m/s breeze n5's
    50-80 m team carries at 1 m/s; planned: 3 m/s refused by the carrying orbit's bank)."""
    src["wind"] = {"ned_mps": [0, 0, 0]}
    src["cables"]["length_m"] = {"min": 60, "max": 120}
    src["load"]["drag_area_m2"] = 0.0
    return src


def short_route(world="ideal", **route):
    """n5 with a short route: hold one period, carry 300 m north at 3 m/s, hold one period."""
    src = calm_team(yaml.safe_load((ROOT / "missions" / "n5-route.yaml").read_text()))
    src["world"] = world
    src["route"] = {"accel_max_mps2": 0.1, "transition_periods_min": 2,
                    "legs": [{"hold_periods": 1}, {"move_by_ned_m": [300, 0, 0], "speed_mps": 3}, {"hold_periods": 1}], **route}
    return src


@pytest.fixture(scope="module")
def route_plan():
    return plan_mission(parse_mission(short_route()))


def test_the_smoothstep_and_its_derivatives():
    x = np.linspace(0.0, 1.0, 20001)
    s, d1, d2, d3 = smoothstep(x)
    h = x[1] - x[0]
    assert np.abs(np.gradient(s, h)[1:-1] - d1[1:-1]).max() < 1e-6
    assert np.abs(np.gradient(d1, h)[1:-1] - d2[1:-1]).max() < 1e-5
    assert np.abs(np.gradient(d2, h)[1:-1] - d3[1:-1]).max() < 1e-4
    assert s[0] == 0.0 and abs(s[-1] - 1.0) < 1e-14 and np.all(np.diff(s) > -1e-13)  # monotone to round-off
    for d in (d1, d2, d3):  # the carriers' accelerations stay continuous where a transition begins and ends
        assert d[0] == 0.0 and abs(d[-1]) < 1e-12
    assert d1.max() == pytest.approx(35 / 16)


def test_the_route_is_planned_flyable_and_its_targets_are_consistent(route_plan):
    r = route_plan.route
    assert route_plan.feasible and [sg.kind for sg in r.segments] == ["hold", "transition", "cruise", "transition", "hold"]
    # every transition keeps the acceleration limit and every margin over its whole span
    for tr in r.transitions:
        assert tr.feasible and tr.accel_max_mps2 <= 0.1 and tr.span_periods > 2.0 - 1e-12
    # the load ends where the leg takes it, and cruises at the leg's speed
    t = np.arange(0.0, r.duration_s + 5.0, 1.0 / 300.0)  # h = 3.3 ms
    goal = route_plan.load_goal_ned_m(t)
    assert np.abs(goal[-1] - [300.0, 0.0, -40.0]).max() < 1e-6
    cr = r.segments[2]
    tc = np.linspace(cr.t0_s, cr.t1_s, 50)
    dt = 1e-4
    v = (route_plan.load_goal_ned_m(tc + dt) - route_plan.load_goal_ned_m(tc - dt)) / (2 * dt)
    assert np.abs(v - [3.0, 0.0, 0.0]).max() < 1e-6
    # velocity and acceleration are the derivatives of the positions, across every segment boundary
    pos, vel, acc = r.targets(t)
    h = t[1] - t[0]
    fd_v = (pos[2:] - pos[:-2]) / (2 * h)
    fd_a = (vel[2:] - vel[:-2]) / (2 * h)
    print(f"finite differences at h = {h * 1e3:.2f} ms: velocity {np.abs(fd_v - vel[1:-1]).max():.2g} m/s, "
          f"acceleration {np.abs(fd_a - acc[1:-1]).max():.2g} m/s^2")
    assert np.abs(fd_v - vel[1:-1]).max() < 1.2e-5  # measured 4.6e-6 m/s at h = 3.3 ms (second order in h)
    assert np.abs(fd_a - acc[1:-1]).max() < 6e-6  # measured 2.4e-6 m/s^2
    # no jump where one segment hands over to the next
    for sg in r.segments[1:]:
        p2, v2, a2 = r.targets(np.array([sg.t0_s - 1e-7, sg.t0_s + 1e-7]))
        assert np.abs(p2[1] - p2[0]).max() < 1e-4 and np.abs(v2[1] - v2[0]).max() < 1e-4 and np.abs(a2[1] - a2[0]).max() < 1e-4


def test_perfect_trackers_carry_the_load_along_its_moving_goal(route_plan):
    """Kinematic carriers fly the route exactly, and the simulator integrates the load under the
    cables they pull: the load follows its moving goal, and while it cruises it answers the
    carrying orbit as that orbit held still in its own wind (the frame moving with the load is
    as good as the ground's: Galilean invariance, which the planner relies on)."""
    m = route_plan.mission
    r = route_plan.route
    log = fly_in_process(m, route_plan.orbit, r.duration_s, route=r, kind="kinematic")
    goal = route_plan.load_goal_ned_m(log.time_s)
    pe, ae = load_errors(log, goal, route_plan.orbit.R_ned_from_frd)
    cr = r.segments[2]
    during = (log.time_s >= cr.t0_s) & (log.time_s < cr.t1_s)
    rms_moving = float(np.sqrt(np.mean(pe[during] ** 2)))
    leg = r.legs[1]
    still = fly_in_process(leg.mission, leg.orbit, 3 * leg.orbit.period_s, kind="kinematic")
    pe_s, _ = load_errors(still, leg.orbit.load_pos_ned_m, leg.orbit.R_ned_from_frd)
    rms_still = float(np.sqrt(np.mean(pe_s[still.time_s > leg.orbit.period_s] ** 2)))
    end_m = float(np.linalg.norm(log.load_pos_ned_m[-1] - [300.0, 0.0, -40.0]))
    print(f"load {pe.max():.4f} m, {ae.max():.3f} deg at most; cruising {rms_moving:.4f} m RMS, the leg's orbit held still "
          f"{rms_still:.4f} m; {end_m:.4f} m from the route's end")
    assert pe.max() < 0.08 and ae.max() < 2.5  # measured 0.050 m, 1.55 deg (the carrying orbit's own response)
    assert 0.7 < rms_moving / rms_still < 1.4  # measured 0.0291 m against 0.0293 m
    assert end_m < 0.02  # measured 0.0100 m (one period after the ramp down)


def test_a_transition_that_breaks_a_limit_only_midway_is_caught(route_plan):
    """Squeezed into a quarter of a period, the speed-up asks the load for more than the carriers
    can give in its middle; both ends (the planned orbits) stay flyable."""
    r = route_plan.route
    m = route_plan.mission
    up = r.segments[1]
    fast = _with_nodes(Segment("transition", up.s0, up.s0 + 0.5 * np.pi, up.t0_s, up.t0_s, up.x0_ned_m, up.a, up.v_a, up.b, up.v_b))
    rep = check_transition(fast, 0, r.grasp, m)
    assert r.legs[0].feasible and r.legs[1].feasible
    assert not rep.feasible
    bad = [k for k, v in rep.lower_bound.items() if v <= 0]
    assert all(fast.t0_s + 0.5 < rep.at_s[k] < fast.t1_s - 0.5 for k in bad), (bad, rep.at_s, fast.t0_s, fast.t1_s)
    assert any("transition 0" in v for v in rep.violations())
    assert check_transition(up, 0, r.grasp, m).feasible  # the planned one, over two periods, keeps them all


def test_a_route_plan_file_reads_back_bit_for_bit(route_plan, tmp_path):
    save_plan(route_plan, tmp_path / "plan.json")
    back = load_plan(tmp_path / "plan.json")
    t = np.linspace(0.0, route_plan.route.duration_s, 777)
    for a, b in zip(route_plan.route.targets(t), back.route.targets(t)):
        assert np.array_equal(a, b)
    assert back.feasible and json.loads((tmp_path / "plan.json").read_text())["summary"]["route"]["feasible"]


@pytest.mark.parametrize("legs, says", [
    ([{"hold_periods": 1}, {"move_by_ned_m": [100, 0, 0]}], "route.legs[1].speed_mps: missing"),
    ([{"hold_periods": 1}, {"move_by_ned_m": [100, 0, 0], "speed_mps": 3}], "route.legs[1]: a route ends with a hold"),
    ([{"hold_s": 5, "hold_periods": 1}], "route.legs[0]: a hold needs exactly one of hold_s or hold_periods"),
    ([{"hold_periods": 1}, {"move_by_ned_m": [0, 0, 0.1], "speed_mps": 3}, {"hold_s": 3}], "route.legs[1].move_by_ned_m: must move"),
    ([{"hold_periods": 1}, {"move_by_ned_m": [100, 0, 0], "speed_mps": "fast"}, {"hold_s": 3}], "route.legs[1].speed_mps: must be a number"),
    ([{"hold_periods": 1}, {"move_by_ned_m": [100, 0, 45], "speed_mps": 3}, {"hold_s": 3}], "route.legs[1].move_by_ned_m: a leg keeps the load's height"),
])
def test_a_bad_route_is_one_line_naming_the_field(legs, says):
    src = short_route()
    src["route"]["legs"] = legs
    with pytest.raises(InputError) as e:
        parse_mission(src)
    assert any(says in line for line in e.value.lines), e.value.lines


def test_a_leg_too_short_for_its_ramps_is_refused_with_the_distance_they_need():
    src = short_route(accel_max_mps2=0.2, legs=[{"hold_periods": 1}, {"move_by_ned_m": [40, 0, 0], "speed_mps": 3}, {"hold_periods": 1}])
    with pytest.raises(InputError, match=r"route.legs\[1\]: 40 m is too short .*the ramps alone cover 1\d\d m"):
        plan_mission(parse_mission(src))


# the short route closed loop (calm_team, designed guidance): measured 0.0185 m and 0.385 deg RMS
# (open loop 0.0208 m, 0.538 deg; its holds of one period and 50 s cruise leave the loop little time)
LOOP_M, LOOP_DEG = 0.037, 0.77
LOOP_END_M = 0.01  # the closed loop at the route's end: measured 0.0036 m off the goal (the bound was 0.35 m)
OPEN_M, OPEN_END_M = 0.03, 0.09  # the open loop's first 55 s: measured 0.0147 m RMS after its first period, 0.043 m off the goal at its end


def mavlink_route():
    """The route the MAVLink flights carry (160 m, transitions of one period and more)."""
    return short_route(accel_max_mps2=0.3, transition_periods_min=1,
                       legs=[{"hold_periods": 1}, {"move_by_ned_m": [160, 0, 0], "speed_mps": 3}, {"hold_periods": 1}])


@pytest.fixture(scope="module")
def mavlink_route_plan(tmp_path_factory):
    """mavlink_route() planned once, as a plan file for both loops' flights."""
    path = tmp_path_factory.mktemp("route") / "plan.json"
    save_plan(plan_mission(parse_mission(mavlink_route())), path)
    return path


@pytest.mark.parametrize("loop", ["off", "on"])
def test_the_route_flies_over_mavlink_with_jsbsim_carriers(tmp_path, loop, mavlink_route_plan):
    """The whole chain: plan file, streamer process, bridges, JSBSim X8s, the load carried
    (160 m, transitions of one period and more: about the shortest route with every kind of
    segment that the transition check certifies); with the team's load controller fed by the
    load's GNSS/INS over its own link, learning on the route's phase, the whole route; open loop,
    its first 55 s (the hold, the speed-up and the cruise's start: what the open loop adds to
    the chain, at a third of the cost)."""
    src = mavlink_route()
    # free ports, not fixed ones: the two loops' flights may run at once (pytest -n 2)
    src["flight"] = {"setpoint_rate_hz": 50, "carriers": [f"udpout:127.0.0.1:{p}" for p in free_ports(5)], "gcs": None}
    path = tmp_path / "route.yaml"
    path.write_text(yaml.safe_dump(src))
    out = tmp_path / "out"
    whole = loop == "on"
    p = subprocess.run([sys.executable, "-m", "nonstop_mav", "fly", str(path), "--plan", str(mavlink_route_plan), "--lockstep", "--json",
                        "--out", str(out), "--load-control", loop, *([] if whole else ["--duration", "55"])],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    sm = json.loads(p.stdout)
    rt = sm["route"]
    goal = load_plan(mavlink_route_plan).load_goal_ned_m(np.array([sm["sim_time_s"]]))[0]
    off_goal = float(np.linalg.norm(np.array(rt["load_end_ned_m"]) - goal))
    print(loop, sm["status"], sm["load_position_error_m"], sm["load_attitude_error_deg"], rt["carried_m"], off_goal, sm["load_control"])
    assert sm["status"] == "ok", sm["status_reasons"]
    assert off_goal < (LOOP_END_M if whole else OPEN_END_M)  # where the route has the load at the flight's end
    if whole:
        assert rt["flown_to_s"] >= rt["planned_duration_s"]  # the flight ran the route's own length
        assert abs(rt["carried_m"] - 160.0) < LOOP_END_M  # measured 159.9994 m
    else:
        assert sm["load_position_error_m"]["rms"] < OPEN_M  # against the moving goal, after the first period
    if loop == "on":
        lc = sm["load_control"]
        assert lc["measurements"] > 0 and lc["move_max_m"] <= lc["limit_m"] + 1e-12  # every move inside the tracking budget
        assert sm["load_position_error_m"]["rms"] < LOOP_M and sm["load_attitude_error_deg"]["rms"] < LOOP_DEG


@pytest.mark.parametrize("flag, says", [(["--dialect", "px4"], "--dialect px4: a route is flown by the generic vehicle only"),
                                        (["--wind-replan"], "--wind-replan: replans one held orbit flown by the generic vehicle, not a route")])
def test_what_cannot_fly_a_route_is_refused_before_anything_is_written(tmp_path, flag, says):
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "nonstop_mav", "fly", str(ROOT / "missions" / "n5-route.yaml"), *flag, "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and says in p.stderr and "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_a_speed_beyond_the_team_is_one_line_not_a_search_through_every_speed():
    src = short_route(legs=[{"hold_periods": 1}, {"move_by_ned_m": [3000, 0, 0], "speed_mps": 8}, {"hold_periods": 1}])
    with pytest.raises(InputError, match=r"route.legs\[1\].speed_mps: 8 m/s is beyond this team: no carrying orbit flies from [45].00 m/s on"):
        plan_mission(parse_mission(src))


def test_a_route_plan_file_without_its_route_is_refused_in_one_line(route_plan, tmp_path):
    save_plan(route_plan, tmp_path / "plan.json")
    d = json.loads((tmp_path / "plan.json").read_text())
    for edit, says in ((lambda d: d.pop("route"), "the plan has no route section"),
                       (lambda d: d["route"].update(speed_mps=["3"]), "route.speed_mps must be a list of numbers"),
                       (lambda d: d["route"].pop("orbits"), "route.orbits must be a list")):
        bad = json.loads(json.dumps(d))
        edit(bad)
        (tmp_path / "bad.json").write_text(json.dumps(bad))
        with pytest.raises(InputError, match=says):
            load_plan(tmp_path / "bad.json")


def test_advice_is_not_offered_for_a_route_it_would_not_judge(tmp_path):
    """The advice search replans the hold alone: on a route mission its 'flyable' would not be the route's."""
    p = subprocess.run([sys.executable, "-m", "nonstop_mav", "plan", str(ROOT / "missions" / "n5-route.yaml"), "--advise", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "--advise: searches a mission's hold, not its route" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "o").exists()


def test_the_load_controller_learns_a_routes_error_on_its_shared_phase(route_plan):
    """The load controller on a route: in its first hold its geometry is the hold's own, it
    measures the load from the moving goal, and on the plan's own linear model (the pose error a
    periodic disturbance of the shared phase plus X(s) times the moves, X the route's at every
    phase) it learns the error away through the transitions and the cruise, every move inside
    the limit."""
    r = route_plan.route
    ctl = LoadController(r, LoadControlConfig(lag_s=0.0, learning_gain=ROUTE_LEARNING_GAIN), limit_m=0.26)
    hold = LoadController(r.hold, LoadControlConfig(lag_s=0.0), limit_m=0.26)
    s_hold = np.arange(0, 256) * TWO_PI / 256  # the first hold's grid points (its phase starts at 0)
    for got, want in zip(ctl._geometry(s_hold), hold._geometry(s_hold)):
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    rng = np.random.default_rng(0)
    a, b, c = rng.normal(0.0, 0.06, (3, r.n))
    o, k = r.hold, r.hold.cables.stiffness_n_per_m
    t = np.arange(0.0, r.duration_s, 0.2)
    err_deg = np.empty(len(t))
    for k, tk in enumerate(t):
        s = r.phase_of_time(np.array([tk]))
        kin = r.at_phase(s)
        X = np.linalg.solve(load_stiffness(kin, o.b_frd_m, o.R_ned_from_frd, k), error_wrench(kin, o.b_frd_m, o.R_ned_from_frd, k))[0]
        xi = X @ (a + b * np.cos(s[0]) + c * np.sin(s[0]) + ctl.move_along_m(np.array([tk]), s)[0])
        err_deg[k] = np.degrees(np.linalg.norm(xi[3:]))
        ctl.observe(tk, r.load_goal_ned_m(np.array([tk]))[0] + xi[:3], rotvec_to_R(xi[3:]) @ r.R_ned_from_frd)
    per = [float(np.sqrt(np.mean(err_deg[(t >= sg.t0_s) & (t < sg.t1_s)] ** 2))) for sg in r.segments]
    print("attitude error RMS per segment (deg):", per, "largest move", round(ctl.move_max_m, 3))
    assert per[0] > 2.0  # measured 3.26 deg: the disturbance is not small
    # measured: the cruise 0.0118 deg (0.36 % of the first hold's), the last hold 0.0018 deg (0.056 %)
    assert per[2] < 0.008 * per[0] and per[4] < 0.0012 * per[0]
    assert ctl.move_max_m <= 0.26 and ctl.paused_s == 0.0


def test_speed_max_is_a_route_whose_ramps_the_check_certifies():
    """speed_mps: max is the fastest speed the whole leg flies at, ramps included: on n5-route the
    fastest flyable carrying orbit (4.54 m/s, the leg's length for its ramps) had ramps the check
    refused (braking -0.052 m/s^2), so the planner slows down until they pass."""
    src = calm_team(yaml.safe_load((ROOT / "missions" / "n5-route.yaml").read_text()))
    src["world"] = "ideal"
    src["route"]["legs"][1]["speed_mps"] = "max"
    plan = plan_mission(parse_mission(src))
    r = plan.route
    row = r.max_speeds[0]
    print(row, [round(min(t.normalized.values()), 4) for t in r.transitions])
    assert plan.feasible and all(t.feasible for t in r.transitions) and r.leg_speed_mps[0] == row["speed_mps"]
    assert 1.0 <= row["speed_mps"] <= row["ramp_limit_mps"]  # measured 3.48 m/s, limited by the transitions' limits
    if row["limited_by"] == "the transitions' limits":  # and one step (tol 0.1 m/s) faster they break
        faster = dict(src, route=dict(src["route"], legs=[dict(leg) for leg in src["route"]["legs"]]))
        faster["route"]["legs"][1]["speed_mps"] = row["speed_mps"] + 0.1
        assert not plan_mission(parse_mission(faster)).feasible
