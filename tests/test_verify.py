"""Problem 1 verifier, certified periodic minima and the paper's linear solution."""

import numpy as np
import pytest

from nonstop_mav.paper.geometry import gravity_wrench, make_grasp
from nonstop_mav.paper.linear import PAPER_LOAD_MASS_KG, paper_A, paper_n5_attachments, paper_orbit, ring_attachments
from nonstop_mav.paper.periodic import TrigSeries, certified_min
from nonstop_mav.paper.verify import force_series, verify_problem1


def test_trig_series_derivatives_and_bounds():
    ts = TrigSeries(np.random.default_rng(0).normal(size=(7, 4, 3)))
    s = np.linspace(0, 2 * np.pi, 3001)
    eps = 1e-6
    for m in range(3):
        fd = (ts(s + eps, m) - ts(s - eps, m)) / (2 * eps)
        np.testing.assert_allclose(fd, ts(s, m + 1), atol=1e-6 * (1 + np.abs(ts(s, m + 1)).max()))
        assert np.all(np.abs(ts(s, m)).max(axis=0) <= ts.derivative_bound(m) + 1e-12)
        assert np.all(np.linalg.norm(ts(s, m), axis=-1).max(axis=0) <= ts.derivative_bound(m, norm_axes=(1,)) + 1e-12)


@pytest.mark.parametrize("s0", [np.pi / 16, 1.0, 3.3333])
def test_certified_min_catches_a_narrow_dip_between_samples(s0):
    eps, p = 1e-3, 400  # dip of width ~ 0.1 rad, far narrower than 2 pi / 128 * 8

    def fn(s):
        return 1.0 - (1.0 - eps) * ((1.0 + np.cos(s - s0)) / 2.0) ** p

    coarse = fn(2 * np.pi * np.arange(16) / 16).min()
    assert coarse > 0.1  # plain sampling at 16 points misses the dip completely
    r = certified_min(fn)
    assert r.lower_bound[0] <= eps + 1e-15
    assert r.value[0] == pytest.approx(eps, rel=2e-3)  # the gap_rtol the search stops at
    assert r.lower_bound[0] >= eps * (1 - 2e-3)
    assert abs((r.s_at[0] - s0 + np.pi) % (2 * np.pi) - np.pi) < 1e-3


def test_verifier_reports_a_stopping_carrier():
    # lambda(s) = c cos(s) stops every carrier at s = 0 and s = pi.
    rng = np.random.default_rng(1)
    g = make_grasp(ring_attachments(6))
    w = gravity_wrench(PAPER_LOAD_MASS_KG)
    c = rng.normal(size=g.k)
    lam = TrigSeries(np.stack([np.zeros(g.k), c, np.zeros(g.k)]))
    r = verify_problem1(g, w, lam)
    assert r.bearing_rate_min < 1e-8
    assert r.bearing_rate_min_lower <= r.bearing_rate_min
    assert min(abs(r.bearing_rate_min_phase_rad - x) for x in (0.0, np.pi, 2 * np.pi)) < 1e-6
    assert not r.solves()


def test_verifier_reports_a_slack_cable():
    # Drive carrier 0's force through zero: pick lambda(0) with P_0 (G^+ w + N lambda) = 0.
    g = make_grasp(ring_attachments(5))
    w = gravity_wrench(PAPER_LOAD_MASS_KG)
    PN0 = g.PN()[0]
    lam0 = -np.linalg.pinv(PN0) @ (g.G_pinv @ w)[:3]
    A = np.random.default_rng(2).normal(size=(g.k, 2))
    lam = TrigSeries(np.stack([lam0 - A[:, 0], A[:, 0], A[:, 1]]))  # lambda(0) = lam0
    r = verify_problem1(g, w, lam)
    assert r.tension_min_n < 1e-7
    assert r.tension_min_carrier == 0
    assert not r.solves()


def test_force_series_matches_pointwise_forces():
    rng = np.random.default_rng(4)
    g = make_grasp(rng.normal(size=(6, 3)))
    w = gravity_wrench(1.3)
    lam = TrigSeries(rng.normal(size=(5, g.k)))
    s = np.linspace(0, 6, 50)
    np.testing.assert_allclose(force_series(g, w, lam)(s), g.forces(w, lam(s)), atol=1e-12)


def test_paper_A_is_the_best_conditioned_of_its_draws():
    """Against an independent reference: the 1000 candidates drawn one at a time from the same
    seeded stream, each one's condition number from the closed-form singular values of a k x 2
    matrix (the eigenvalues of its 2 x 2 Gram matrix), the smallest kept."""
    k = 9
    A = paper_A(k, np.random.default_rng(0))
    rng = np.random.default_rng(0)
    best, best_cond = None, np.inf
    for _ in range(1000):
        C = rng.random((k, 2))
        a, b, c = C[:, 0] @ C[:, 0], C[:, 0] @ C[:, 1], C[:, 1] @ C[:, 1]
        disc = np.sqrt((a - c) ** 2 + 4 * b * b)
        cond = np.sqrt((a + c + disc) / (a + c - disc))
        if cond < best_cond:
            best, best_cond = C, cond
    assert A.shape == (9, 2) and np.all((A >= 0) & (A <= 1))
    assert np.array_equal(A, best)
    assert np.linalg.cond(A) == pytest.approx(best_cond, rel=1e-9)


@pytest.mark.parametrize("setup, seeds", [("n5", 20), ("n10", 10)])
def test_a_random_A_solves_problem1_almost_surely(setup, seeds):
    """The paper's claim on its two setups, proven by certified bounds for 20 seeds of n5 and 10
    of n10 (each n10 seed's certified bounds cost about 0.8 s)."""
    w = gravity_wrench(PAPER_LOAD_MASS_KG)
    for seed in range(seeds):
        rng = np.random.default_rng(seed)
        b = paper_n5_attachments(rng) if setup == "n5" else ring_attachments(10)
        g = make_grasp(b)
        r = verify_problem1(g, w, paper_orbit(g.k, rng))
        assert r.solves(), (seed, r)
        assert r.wrench_residual <= r.wrench_residual_bound <= 1e-12
        assert 0 < r.tension_min_lower_n <= r.tension_min_n
        assert 0 < r.bearing_rate_min_lower <= r.bearing_rate_min
