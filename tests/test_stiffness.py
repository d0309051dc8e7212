"""The held load's stiffness against the exact nonlinear balance: the planned hooks hold the
load in equilibrium, the 6 x 6 stiffness is the derivative of the restoring wrench, and the
tilt sensitivity is the static answer to a carrier error along its cable."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from nonstop_mav.planner.stiffness import error_wrench, load_stiffness, static_wrench, tilt_sensitivity_deg_per_m

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module", params=["n5", "n10"])
def plan(request):
    return request.getfixturevalue(f"{request.param}_ideal_plan")  # planned once for the session


@pytest.mark.parametrize("s", [0.0, 1.3, 4.0])
def test_planned_hooks_balance_the_load_and_K_is_the_wrench_derivative(plan, s):
    o, m = plan.orbit, plan.mission
    kin = o.at_phase(np.array([s]))
    hooks = kin.pos_ned_m[0]
    W0 = static_wrench(np.zeros(6), hooks, o, m.load.mass_kg, m.load.drag_area_m2)
    weight = m.load.mass_kg * 9.80665
    assert np.abs(W0).max() < 3e-14 * weight  # measured 8.2e-15 (rounding: the bound is the floor of double precision): the planned stretch makes each cable carry its planned force
    K = load_stiffness(kin, o.b_frd_m, o.R_ned_from_frd, o.cables.stiffness_n_per_m)[0]
    h = 1e-6
    Kfd = np.column_stack([-(static_wrench(h * e, hooks, o, m.load.mass_kg, m.load.drag_area_m2) - static_wrench(-h * e, hooks, o, m.load.mass_kg, m.load.drag_area_m2)) / (2 * h)
                           for e in np.eye(6)])
    assert np.abs(K - Kfd).max() < 8e-9 * np.abs(K).max()  # measured 4.4e-9 (the central difference's own error)


def test_tilt_sensitivity_is_the_static_answer_to_a_carrier_error(plan):
    """Move one hook 1 cm out along its cable, solve the exact balance for the new pose: the
    tilt per metre matches tilt_sensitivity_deg_per_m to the linearisation error."""
    o, m = plan.orbit, plan.mission
    kin = o.at_phase(np.array([0.7]))
    hooks = kin.pos_ned_m[0]
    K = load_stiffness(kin, o.b_frd_m, o.R_ned_from_frd, o.cables.stiffness_n_per_m)
    tilt = tilt_sensitivity_deg_per_m(K, kin, o.b_frd_m, o.R_ned_from_frd, o.cables.stiffness_n_per_m)[0]
    d = kin.q_frd[0] @ o.R_ned_from_frd.T
    e = 0.01
    for i in range(o.n):
        moved = hooks.copy()
        moved[i] += e * d[i]
        xi = np.zeros(6)
        for _ in range(20):  # Newton on the exact balance, with the linear stiffness as Jacobian
            xi = xi + np.linalg.solve(K[0], static_wrench(xi, moved, o, m.load.mass_kg, m.load.drag_area_m2))
        assert np.abs(static_wrench(xi, moved, o, m.load.mass_kg, m.load.drag_area_m2)).max() < 1e-9
        assert np.degrees(np.linalg.norm(xi[3:])) / e == pytest.approx(tilt[i], rel=0.012)  # measured 0.71 % (n5), 0.48 % (n10)
    # and the linear answer is K^-1 times the error wrench column
    X = np.linalg.solve(K, error_wrench(kin, o.b_frd_m, o.R_ned_from_frd, o.cables.stiffness_n_per_m))
    np.testing.assert_allclose(np.degrees(np.linalg.norm(X[0, 3:], axis=0)), tilt, rtol=1e-12)
