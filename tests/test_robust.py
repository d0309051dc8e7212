"""The tracking budget (planner/robust.py) against the exact nonlinear balance of the load."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import root

from harness import ideal_mission

from nonstop_mav.carriers.factory import make_carriers
from nonstop_mav.cli import _promise_lines
from nonstop_mav.flight.promise import plan_check
from nonstop_mav.mission import TrackingBudget, load_mission
from nonstop_mav.physics.cable import tension_n
from nonstop_mav.physics.rotations import rotvec_to_R
from nonstop_mav.planner.constraints import budgeted, check_orbit
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.planner.report import summary
from nonstop_mav.planner.robust import budget_response, hook_sensitivity
from nonstop_mav.planner.stiffness import static_wrench
from nonstop_mav.sim.fleet import LocalFleet
from nonstop_mav.sim.loop import simulate_orbit
from nonstop_mav.sim.rigid import LoadParams

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def n5(n5_ideal_plan):
    return n5_ideal_plan


def balance(orbit, mass_kg, hooks, drag_area_m2=0.05):
    """The load's exact static pose (shift, rotation vector) with the hooks at `hooks`, and the
    cable tensions there (the load's drag in the orbit's wind: n5's 0.05 m^2)."""
    sol = root(lambda xi: static_wrench(xi, hooks, orbit, mass_kg, drag_area_m2), np.zeros(6), tol=1e-14)
    xi = sol.x
    assert np.abs(static_wrench(xi, hooks, orbit, mass_kg, drag_area_m2)).max() < 1e-10
    r = orbit.b_frd_m @ (rotvec_to_R(xi[3:]) @ orbit.R_ned_from_frd).T
    L = np.linalg.norm(hooks - (orbit.load_pos_ned_m + xi[:3] + r), axis=-1)
    return xi, tension_n(L, np.zeros_like(L), orbit.cables)


def test_hook_sensitivity_is_the_derivative_of_the_exact_balance(n5):
    o, mass = n5.orbit, n5.mission.load.mass_kg
    kin = o.at_phase(np.array([0.7]))
    hooks = kin.pos_ned_m[0]
    xi0, T0 = balance(o, mass, hooks)
    assert np.abs(xi0).max() < 1e-9  # the plan holds the load still where it says
    np.testing.assert_allclose(T0, kin.tension_n[0], rtol=1e-9)
    R = o.R_ned_from_frd
    X, dT = hook_sensitivity(kin.q_frd[0] @ R.T, kin.tension_n[0], kin.cable_length_m[0], o.b_frd_m @ R.T,
                             o.cables.stiffness_n_per_m)
    rng = np.random.default_rng(3)
    for _ in range(3):
        u = rng.normal(size=(o.n, 3)) * 1e-3
        res = []
        for scale in (1.0, 0.1):
            xi, T = balance(o, mass, hooks + scale * u)
            res.append((np.abs(xi - np.einsum("mjc,jc->m", X, scale * u)).max() / np.abs(xi).max(),
                        np.abs(T - T0 - np.einsum("ijc,jc->i", dT, scale * u)).max() / np.abs(T - T0).max()))
        # first order: within 0.5 % at 1 mm, and the residual shrinks like |u|^2 (10x smaller
        # errors leave a 10x smaller relative residual; measured about 1e-3 -> 1e-4)
        (rx1, rt1), (rx2, rt2) = res
        assert rx1 < 5e-3 and rt1 < 5e-3
        assert rx2 < rx1 / 5 + 1e-7 and rt2 < rt1 / 5 + 1e-7


def test_no_error_inside_the_budget_exceeds_its_bound_and_the_worst_one_reaches_it(n5):
    """Random hook errors inside a 5 cm / 10 cm budget, through the exact balance: no tension
    change, tilt or shift beyond the bound; the errors aligned with a cable's worst case reach
    its bound to first order."""
    o, mass = n5.orbit, n5.mission.load.mass_kg
    kin = o.at_phase(np.array([2.1]))
    hooks = kin.pos_ned_m[0]
    R = o.R_ned_from_frd
    d = kin.q_frd[0] @ R.T
    along, across = 0.05, 0.10
    resp = budget_response(kin, o.b_frd_m, R, o.cables.stiffness_n_per_m, along, across)
    _, T0 = balance(o, mass, hooks)
    rng = np.random.default_rng(4)
    worst_dT, worst_tilt = np.zeros(o.n), 0.0
    for _ in range(40):
        a = rng.uniform(-along, along, o.n)
        c = rng.normal(size=(o.n, 3))
        c -= np.sum(c * d, -1, keepdims=True) * d
        c *= (across * rng.uniform(0, 1, o.n) / np.linalg.norm(c, axis=-1))[:, None]
        xi, T = balance(o, mass, hooks + a[:, None] * d + c)
        worst_dT = np.maximum(worst_dT, np.abs(T - T0))
        worst_tilt = max(worst_tilt, np.degrees(np.linalg.norm(xi[3:])))
    print(f"random errors inside the budget reach {worst_dT.max() / resp.tension_change_n[0].max():.2f} of the tension "
          f"bound and {worst_tilt / resp.tilt_deg[0]:.2f} of the tilt bound")
    assert np.all(worst_dT <= resp.tension_change_n[0] * 1.01) and worst_tilt <= resp.tilt_deg[0] * 1.01
    # 40 random draws get to about half of each bound (measured 0.58 of the tension bound, 0.45
    # of the tilt bound): the bound is not loose by more than the worst alignment
    assert worst_dT.max() / resp.tension_change_n[0].max() > 0.3 and worst_tilt / resp.tilt_deg[0] > 0.25
    # The worst case for cable 0, taken along the cables only: every hook moves by +-along
    # in the sign that raises cable 0's tension.
    _, dT = hook_sensitivity(d, kin.tension_n[0], kin.cable_length_m[0], o.b_frd_m @ R.T, o.cables.stiffness_n_per_m)
    s = np.sign(np.einsum("jc,jc->j", dT[0], d))
    _, T = balance(o, mass, hooks + (along * s)[:, None] * d)
    bound_along = budget_response(kin, o.b_frd_m, R, o.cables.stiffness_n_per_m, along, 0.0).tension_change_n[0, 0]
    assert T[0] - T0[0] == pytest.approx(bound_along, rel=0.02)


def test_the_plan_holds_its_limits_inside_the_budget(n5):
    """Flyable means every hard limit holds for the worst carrier errors inside the budget,
    and the load stays inside its envelope for independent ones; the bound is reported."""
    ex = n5.report.extremes
    m = n5.mission
    print(f"n5 inside the budget: tension change up to {ex['budget_tension_change_max_n'].max():.2f} N, tension "
          f"{ex['budget_tension_min_n'].min():.2f} to {ex['budget_tension_max_n'].max():.2f} N, load "
          f"{ex['budget_load_tilt_rss_deg'][0]:.1f} deg / {ex['budget_load_shift_rss_m'][0]:.2f} m independent, at most "
          f"{ex['budget_load_tilt_deg'][0]:.1f} deg / {ex['budget_load_shift_m'][0]:.2f} m")
    assert n5.feasible
    assert np.all(ex["budget_tension_min_n"] >= m.aircraft.tension_min_n)
    assert np.all(ex["budget_tension_max_n"] <= m.aircraft.tension_max_n)
    assert ex["budget_load_tilt_rss_deg"][0] < m.flight.safety.load_attitude_error_max_deg
    assert ex["budget_load_tilt_rss_deg"][0] < ex["budget_load_tilt_deg"][0]


def test_a_nominal_budget_is_the_orbit_itself(n5):
    """With a zero budget the budgeted margins are the orbit's own (the certified ones)."""
    m = n5.mission
    r0 = check_orbit(n5.orbit, m.aircraft, m.load, m.design.tilt_sensitivity_max_deg_per_m, TrackingBudget.nominal(), m.flight.safety)
    rb = n5.report
    ex = r0.extremes
    np.testing.assert_allclose(r0.margin["tension_max"], m.aircraft.tension_max_n - ex["tension_max_n"], rtol=1e-6)
    assert np.all(rb.margin["tension_max"] < r0.margin["tension_max"]) and np.all(rb.margin["airspeed_min"] < r0.margin["airspeed_min"])
    np.testing.assert_allclose(r0.margin["airspeed_min"] - rb.margin["airspeed_min"], m.design.tracking_budget.airspeed_mps, rtol=1e-6)


def test_a_vertical_gust_takes_its_power_from_thrust_and_braking():
    """A carrier holding its path through a vertical gust w must find g w / V (m/s^2) beyond the
    plan's demand in its thrust or braking. budgeted lowers the plan's limit to the airframe's
    whole figure less that where the propulsion reserve does not cover it: the light-turbulence
    day's 3 sigma_w (2.315 m/s) at 18 m/s leaves the X8 1.75 - 9.807 x 2.315 / 18 = 0.489 m/s^2 of
    braking (the reserve's limit 0.9625) and 3.55 - 1.261 = 2.289 of excess thrust (the limit
    1.9525, kept). n5's own day (sigma_w 0.20 m/s) the reserve covers at every airspeed."""
    m = load_mission(ROOT / "missions" / "n5.yaml")
    ac, budget = m.aircraft, m.design.tracking_budget
    print(f"n5's day: updraft budget {budget.updraft_mps} m/s")
    assert 0.4 < budget.updraft_mps < 0.8  # 3 sigma_w, sigma_w = 0.1 W20 of the breeze's W20: 0.585 m/s
    same = budgeted(ac, budget)
    assert same.braking_max_mps2 is ac.braking_max_mps2 and same.excess_thrust_max_mps2 is ac.excess_thrust_max_mps2
    rough = budgeted(ac, dataclasses.replace(budget, updraft_mps=2.315))
    v = np.array([14.0, 18.0, 25.0])
    need = np.array([1.31, 1.75, 3.05]) - 9.80665 * 2.315 / v
    np.testing.assert_allclose(rough.braking_max_mps2.at(v), np.minimum(0.55 * np.array([1.31, 1.75, 3.05]), need), atol=1e-9)
    np.testing.assert_allclose(rough.excess_thrust_max_mps2.at(v), np.minimum(0.55 * np.array([4.79, 3.55, 0.88]),
                                                                              np.array([4.79, 3.55, 0.88]) - 9.80665 * 2.315 / v), atol=1e-9)
    assert rough.braking_max_mps2.at(18.0) == pytest.approx(0.4887, abs=1e-3)
    # a limit the mission gives is its own: no whole figure to draw on
    given = dataclasses.replace(ac, braking_full_mps2=None, excess_thrust_full_mps2=None)
    assert budgeted(given, dataclasses.replace(budget, updraft_mps=2.315)).braking_max_mps2 is ac.braking_max_mps2


def test_the_summary_says_when_the_carriers_left_the_budget_the_promise_covers():
    """A promise is kept when no limit breaks with the carriers inside the budget. Carriers outside
    it (the px4 dialect on n5: 0.72 m along against 0.26) with no limit broken: kept, and the
    summary line says the carriers were outside; inside it, the plain line."""
    budget = {"along_cable_m": 0.26, "across_cable_m": 0.45, "airspeed_mps": 0.13, "bank_deg": 3.0}
    outside = {"kept": True, "broken": [], "carriers_inside_budget": False, "budget": budget,
               "tracking": {"along_cable_m": 0.722, "across_cable_m": 1.446, "airspeed_mps": 1.02, "bank_deg": 8.8}}
    (line,) = _promise_lines(outside)
    assert line.startswith("  plan's promise kept, though the carriers flew outside the budget it covers; tracking 0.722/0.26 m along")
    inside = {**outside, "carriers_inside_budget": True, "tracking": dict(budget, along_cable_m=0.12)}
    assert _promise_lines(inside)[0].startswith("  plan's promise kept; tracking 0.120/0.26 m along")


def test_the_issues_stiff_12_ring_is_refused_with_advice():
    """The 12-carrier ring on 200 N/m lines that used to be planned flyable and then flew to
    190 N and 293 slack events: refused, and told what line would fly."""
    sm = summary(make_plan(ideal_mission(ROOT / "missions" / "set" / "ring12-stiff.yaml")))
    print(sm["violations"][:2], sm["advice"])
    assert not sm["feasible"]
    assert sm["binding"]["constraint"] in ("tension_min", "tension_max")
    # a 0.26 m error along a 200 N/m line is 52 N on its own; with the other carriers' errors
    # through the load, measured 104.07 N
    assert sm["inside_budget"]["tension_change_n_max"] > 80.0
    (adv,) = [a["note"] for a in sm["advice"] if "elastic element" in a["note"]]
    k_max = float(adv.split("at most ")[1].split(" N/m")[0])
    assert 12.0 <= k_max <= 25.0  # measured 17.3 N/m; missions/set/ring12-soft.yaml (5 N/m) is flyable


def test_the_flight_is_held_to_its_plans_promise(n5):
    """plan_check on a flown n5 (in process, 2 periods): every promise kept and the carriers
    inside the budget; the same flight held to a tension limit below what it flew names it."""
    m, o = n5.mission, n5.orbit
    fleet = LocalFleet(make_carriers("jsbsim", m.n, model=m.aircraft.model, origin=m.origin), o)
    log = simulate_orbit(o, LoadParams.of(m.load), fleet, 2 * o.period_s)
    pc = plan_check(n5, log)
    print(pc["flown"], pc["tracking"])
    assert pc["kept"] and pc["carriers_inside_budget"], pc["broken"]
    # the flown load (measured 0.010 m / 0.36 deg) inside the budget's worst case
    assert pc["flown"]["load_tilt_deg_max"] < pc["promised"]["load_tilt_deg_max"]
    strict = dataclasses.replace(n5, mission=dataclasses.replace(m, aircraft=dataclasses.replace(m.aircraft, tension_max_n=9.0)))
    pc2 = plan_check(strict, log)
    assert not pc2["kept"] and any("above the 9 N limit" in b for b in pc2["broken"])
