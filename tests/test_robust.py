"""The tracking budget (planner/robust.py) against the exact nonlinear balance of the load."""

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import root

from nonstop_mav.mission import load_mission
from nonstop_mav.physics.cable import tension_n
from nonstop_mav.physics.rotations import rotvec_to_R
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.planner.robust import budget_response, hook_sensitivity
from nonstop_mav.planner.stiffness import static_wrench

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def n5():
    return make_plan(load_mission(ROOT / "missions" / "n5.yaml"))


def balance(orbit, mass_kg, hooks):
    """The load's exact static pose (shift, rotation vector) with the hooks at `hooks`, and the
    cable tensions there."""
    sol = root(lambda xi: static_wrench(xi, hooks, orbit, mass_kg), np.zeros(6), tol=1e-14)
    xi = sol.x
    assert np.abs(static_wrench(xi, hooks, orbit, mass_kg)).max() < 1e-10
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
        xi, T = balance(o, mass, hooks + u)
        # first order: the residual is second order in |u| (1e-6 of 1e-3)
        np.testing.assert_allclose(xi, np.einsum("mjc,jc->m", X, u), rtol=0, atol=2e-3 * np.abs(xi).max())
        np.testing.assert_allclose(T - T0, np.einsum("ijc,jc->i", dT, u), rtol=0, atol=1e-3 * np.abs(T - T0).max())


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


def test_the_plan_reports_its_budget(n5):
    ex = n5.report.extremes
    b = n5.mission.design.tracking_budget
    k = n5.orbit.cables.stiffness_n_per_m
    print(f"n5 inside the budget: tension change up to {ex['budget_tension_change_max_n']} N (k e = {k * b.along_cable_m:g} N), "
          f"tension {ex['budget_tension_min_n'].min():.2f} to {ex['budget_tension_max_n'].max():.2f} N, "
          f"load tilt {ex['budget_load_tilt_deg'][0]:.2f} deg, shift {ex['budget_load_shift_m'][0]:.3f} m")
    assert n5.feasible
    assert np.all(ex["budget_tension_min_n"] >= n5.mission.aircraft.tension_min_n)
    assert np.all(ex["budget_tension_max_n"] <= n5.mission.aircraft.tension_max_n)
    assert ex["budget_load_tilt_deg"][0] < n5.mission.flight.safety.load_attitude_error_max_deg
