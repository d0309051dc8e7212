"""The load loop's linear model (control/stability.py): its learning map against the closed form
on the controller's own model, and its delay margin against flights of the linear plant that
converge inside the margin and grow outside it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from harness import ideal_mission

from nonstop_mav.control import stability as st
from nonstop_mav.control.load import LoadControlConfig, LoadController
from nonstop_mav.paper.periodic import TWO_PI
from nonstop_mav.physics.rotations import rotvec_to_R
from nonstop_mav.planner.plan import make_plan

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def n5():
    m = ideal_mission(ROOT / "missions" / "n5.yaml")
    return m, make_plan(m)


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
    assert 1.5 < late < 4.5  # measured 2.27 s
    inside = _delayed_flight(LoadController(plan.orbit, cfg), max(late - 1.5, 0.0), 10)
    outside = _delayed_flight(LoadController(plan.orbit, cfg), late + 1.5, 10)
    print("inside:", np.round(inside, 3), "outside:", np.round(outside, 3))
    assert inside[-1] < 0.1 * inside[0]
    assert outside[-1] > outside[3]
