"""A wind that changes in flight (planner/wind.py, control/wind.py): the estimate against its closed
form, the orbit's tolerance, the replanned route against the one it continues, and the whole
chain over MAVLink with the wind rising during a hold."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from harness import free_ports

from nonstop_mav.control.load import LoadController
from nonstop_mav.control.wind import WindWatch, WindWatchConfig, estimate_wind
from nonstop_mav.errors import InputError
from nonstop_mav.flight.fly import FlyOptions, fly, flight_dialect
from nonstop_mav.physics.air import AirConfig, GustConfig, gust_velocity_ned_mps
from nonstop_mav.planner.wind import as_route, replan, tolerance_mps, wind_margin


def test_the_wind_estimate_recovers_the_wind_from_velocities_and_airspeeds():
    """|v - w| = a at headings all round: the least squares gives w back (exactly without noise,
    and within the noise's own scale with it)."""
    rng = np.random.default_rng(3)
    w = np.array([3.2, -1.4, 0.0])
    heading = rng.uniform(0, 2 * np.pi, 200)
    air = 17.0 + rng.uniform(-2, 2, 200)
    v = w + np.stack([air * np.cos(heading), air * np.sin(heading), rng.normal(0, 0.5, 200)], axis=1)
    a = np.linalg.norm(v - w, axis=1)
    est, res = estimate_wind(v, a)
    assert np.abs(est - w).max() < 1e-8 and res < 1e-8
    est, res = estimate_wind(v + rng.normal(0, 0.05, v.shape), a + rng.normal(0, 0.1, 200))
    print(f"with 0.05 m/s velocity and 0.1 m/s airspeed noise: off by {np.linalg.norm(est - w):.4f} m/s, residual {res:.3f} m/s")
    assert np.linalg.norm(est - w) < 0.05 and 0.05 < res < 0.2  # measured 0.0267 m/s off, residual 0.103 m/s


def test_the_orbit_tolerates_about_two_metres_per_second_of_wind_change(n10_ideal_plan):
    """n10's orbit, planned for its 3 m/s breeze from the west, flies a change of the wind up to
    about 2 m/s either way."""
    p = n10_ideal_plan
    o, m = p.orbit, p.mission
    own = wind_margin(o, m, o.wind_ned_mps)[1]
    assert own >= p.report.worst[3] - 1e-9  # the grid's minimum is above the certified bound
    tol = {d: tolerance_mps(o, m, np.array(v, float)) for d, v in (("north", [1, 0, 0]), ("east", [0, 1, 0]))}
    print(f"n10's orbit tolerates {tol} m/s of wind change")
    assert 1.5 < tol["north"] < 2.6 and 1.5 < tol["east"] < 2.6  # measured 1.80 and 1.56 m/s (bisection to 0.05)
    name, margin = wind_margin(o, m, np.array([3.0, 0.0, 0.0]))
    assert margin < 0  # beyond it, a limit breaks (braking)


@pytest.fixture(scope="module")
def replanned(n10_ideal_plan):
    """n10's breeze (the wind it was planned for) gains 2 m/s from the south at t = 60 s."""
    r = as_route(n10_ideal_plan)
    w0 = n10_ideal_plan.orbit.wind_ned_mps
    out, info = replan(r, 60.0, w0, w0 + [2.0, 0.0, 0.0])
    return r, out, info


def test_the_replanned_route_continues_the_old_one_without_a_jump(n10_ideal_plan, replanned):
    r, out, info = replanned
    print(info.summary())
    assert info.certified and info.report.feasible and info.start_s == 60.0
    assert info.plan.feasible and np.array_equal(info.plan.orbit.length_m, n10_ideal_plan.orbit.length_m)  # the lines flown
    t_before = np.linspace(0.0, 59.99, 700)
    for a, b in zip(out.targets(t_before), n10_ideal_plan.orbit.targets(t_before)):
        assert np.array_equal(a, b)  # before the switch: the plan flown, bit for bit
    # velocity and acceleration are the derivatives of the positions across the transition
    t = np.arange(55.0, info.end_s + 10.0, 1.0 / 300.0)
    pos, vel, acc = out.targets(t)
    h = t[1] - t[0]
    fd_v = (pos[2:] - pos[:-2]) / (2 * h)
    fd_a = (vel[2:] - vel[:-2]) / (2 * h)
    print(f"finite differences: {np.abs(fd_v - vel[1:-1]).max():.2g} m/s, {np.abs(fd_a - acc[1:-1]).max():.2g} m/s^2")
    assert np.abs(fd_v - vel[1:-1]).max() < 4e-6 and np.abs(fd_a - acc[1:-1]).max() < 1.2e-6  # measured 1.9e-6, 5.7e-7
    # after the transition: the new plan's orbit (its own phase, the same load goal)
    late = np.array([info.end_s + 5.0])
    assert out.segments[-1].a is info.plan.orbit and np.allclose(info.plan.orbit.wind_ned_mps, n10_ideal_plan.orbit.wind_ned_mps + [2.0, 0.0, 0.0])
    assert np.array_equal(out.load_goal_ned_m(late)[0], n10_ideal_plan.orbit.load_pos_ned_m)


def test_the_load_controller_follows_the_replanned_route(n10_ideal_plan, replanned):
    """The load controller of the hold, told the team now flies the replanned route: its table
    kept, its geometry the old orbit's until the transition and the new hold's after it."""
    _, out, info = replanned
    o = n10_ideal_plan.orbit
    ctl = LoadController(o, limit_m=0.26)
    ctl.z_rep[:] = 0.01
    before = np.linspace(0.0, 59.0, 40)
    moves = ctl.move_along_m(before)
    ctl.follow(out)
    np.testing.assert_allclose(ctl.move_along_m(before), moves, rtol=0, atol=1e-12)  # the same moves before the switch
    new = LoadController(info.plan.orbit, limit_m=0.26)
    late = np.linspace(info.end_s + 1.0, info.end_s + 40.0, 30)
    s_new = info.plan.orbit.time_law.phase_of_time(late - out.segments[-1].t0_s
                                                   + info.plan.orbit.time_law.time_of_phase(np.array(out.segments[-1].s0)))
    for got, want in zip(ctl._geometry(out.phase_of_time(late)), new._geometry(s_new % (2 * np.pi))):
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)  # after it: the new orbit's geometry
    assert ctl.events[-1][1].startswith("a new plan flown from here")


def test_a_transition_the_check_cannot_certify_is_refused_or_flagged(replanned):
    """To 2 m/s, certified against a wind schedule 3 m/s off either way (the calm orbit tolerates
    2): no span is certified; refused, or (uncertified_ok: the wind has outrun the plan already)
    the best of them flagged."""
    r, _, _ = replanned
    w0 = r.segments[0].a.wind_ned_mps
    route, why = replan(r, 60.0, w0, w0 + [2.0, 0.0, 0.0], offset_mps=3.0)
    assert route is None and "no transition" in why
    route, info = replan(r, 60.0, w0, w0 + [2.0, 0.0, 0.0], offset_mps=3.0, uncertified_ok=True)
    assert route is not None and not info.certified and info.worst_offset == max(x["worst"] for x in info.tried)


def test_the_watch_decides_on_a_rising_wind_and_not_on_a_calm_one(n10_ideal_plan):
    """Synthetic telemetry of perfect trackers: the breeze n10 was planned for, no replan; 3 m/s
    more from the south rising over 20 s, a replan decided while it rises, planned for about the
    wind it reaches."""
    for peak, expect in ((0.0, 0), (3.0, 1)):
        g = GustConfig(start_s=15.0, rise_s=20.0, hold_s=1000.0, fall_s=0.0, velocity_ned_mps=(peak, 0.0, 0.0))
        watch = WindWatch(n10_ideal_plan, WindWatchConfig())
        route = watch.route
        for k in range(700):
            t = 0.1 * k
            watch.finish_planning()
            new = watch.poll(t + 0.5)
            route = new or route
            vel = route.targets(np.array([t]))[1][0]
            w = n10_ideal_plan.orbit.wind_ned_mps + gust_velocity_ned_mps(t, g)
            for i in range(vel.shape[0]):
                watch.observe_velocity(i, t, vel[i])
                watch.observe_airspeed(i, t, float(np.linalg.norm(vel[i] - w)))
        print(peak, [(r["decided_s"], r["wind_to_ned_mps"]) for r in watch.replans])
        assert len(watch.replans) == expect and not watch.refusals
        if expect:
            r = watch.replans[0]
            assert 15.0 < r["decided_s"] < 35.0 and 1.9 < r["wind_to_ned_mps"][0] < 2.1  # measured 23 s, 2.0 m/s (a step of step_max_mps)


def test_what_cannot_replan_is_refused_before_anything_is_written(n10_ideal_plan):
    m = n10_ideal_plan.mission
    with pytest.raises(InputError, match="--wind-replan: replans one held orbit flown by the generic vehicle, not the px4 dialect"):
        flight_dialect(m, FlyOptions(dialect="px4", wind_replan=True))


@pytest.mark.xdist_group("wallclock")  # the replan races the lockstep flight in wall time: short of a core it is late (conftest.py)
def test_the_team_moves_to_a_plan_for_the_new_wind_over_mavlink(n10_ideal_plan, tmp_path):
    """n10 (laboratory world) over MAVLink with JSBSim carriers, lockstep, signing on: the wind
    rises from calm to 3 m/s over 20 s during the hold. The watch replans in flight, the team
    transitions, and every carrier keeps the airspeed floor it would break flying on."""
    g = GustConfig(start_s=10.0, rise_s=20.0, hold_s=3600.0, fall_s=0.0, velocity_ned_mps=(3.0, 0.0, 0.0))
    m = dataclasses.replace(n10_ideal_plan.mission, air=AirConfig(None, g))
    plan = dataclasses.replace(n10_ideal_plan, mission=m)
    s = fly(plan, FlyOptions(duration_s=85.0, lockstep=True, gcs=None, out=tmp_path, progress=False, products=False,
                             endpoints=[f"udpout:127.0.0.1:{p}" for p in free_ports(10)], wind_replan=True))
    wr = s["wind_replan"]
    print(s["status"], s["status_reasons"], s["airspeed_mps"], s["load_position_error_m"], s["load_attitude_error_deg"])
    for r in wr["replans"]:
        print({k: r[k] for k in ("decided_s", "start_s", "end_s", "wind_to_ned_mps", "planning_s", "span_periods", "certified")})
    assert s["status"] == "ok" and s["slack_events"] == 0
    assert len(wr["replans"]) >= 1 and not wr["refused"]  # every plan ready by its switch (none dropped)
    # one replan, decided at 18 s, planned in 1.9 s of its 8 s, transition 26.0-58.5 s to the 2 m/s plan
    assert s["airspeed_mps"]["min"] >= m.aircraft.airspeed_min_mps  # measured 14.54 m/s (the calm plan breaks braking in 3 m/s)
    assert s["load_position_error_m"]["rms"] < 0.1  # measured 0.049 m (4.0 deg)
