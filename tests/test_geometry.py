"""The paper's admissible-force geometry: invariants over random attachments and wrenches."""

import warnings

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from nonstop_mav.paper.geometry import GeometryError, Lemma1Warning, grasp_matrix, gravity_wrench, make_grasp
from nonstop_mav.physics.rotations import skew

coord = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False)


@st.composite
def attachments(draw, n_min=3, n_max=12):
    n = draw(st.integers(n_min, n_max))
    pts = draw(st.lists(st.tuples(coord, coord, coord), min_size=n, max_size=n))
    b = np.array(pts, dtype=float)
    # Random draws can be (nearly) collinear; those are the degenerate-input tests' business.
    sv = np.linalg.svd(grasp_matrix(b), compute_uv=False)
    assume(sv[5] > 1e-3 * sv[0])
    return b


def quiet_grasp(b):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", Lemma1Warning)
        return make_grasp(b)


vec6 = st.lists(st.floats(-50, 50, allow_nan=False), min_size=6, max_size=6).map(np.array)


@settings(max_examples=200, deadline=None)
@given(b=attachments(), w=vec6, seed=st.integers(0, 2**32 - 1))
def test_admissible_forces_exert_the_wrench(b, w, seed):
    assume(np.linalg.norm(w) > 1e-3)
    g = quiet_grasp(b)
    lam = np.random.default_rng(seed).normal(scale=10.0, size=g.k)
    f = g.forces(w, lam)
    assert f.shape == (g.n, 3)
    assert np.linalg.norm(g.wrench(f) - w) <= 1e-9 * np.linalg.norm(w) * (1 + np.linalg.norm(lam))
    # The same through the explicit selectors P_i and the stacked matrices.
    f_stacked = g.G_pinv @ w + g.N @ lam
    for i in range(g.n):
        np.testing.assert_allclose(g.selector(i) @ f_stacked, f[i], atol=1e-12 * (1 + np.abs(f_stacked).max()))


@settings(max_examples=200, deadline=None)
@given(b=attachments())
def test_null_basis_is_orthonormal_and_in_the_kernel(b):
    g = quiet_grasp(b)
    assert g.k == 3 * g.n - 6
    np.testing.assert_allclose(g.N.T @ g.N, np.eye(g.k), atol=1e-12)
    assert np.abs(g.G @ g.N).max() <= 1e-12 * np.abs(g.G).max()
    # G^+ is the Moore-Penrose pseudoinverse: G G^+ = I6 for full-rank G.
    np.testing.assert_allclose(g.G @ g.G_pinv, np.eye(6), atol=1e-10)


@settings(max_examples=150, deadline=None)
@given(b=attachments(), w=vec6, seed=st.integers(0, 2**32 - 1))
def test_bearing_jacobian_matches_finite_difference(b, w, seed):
    g = quiet_grasp(b)
    rng = np.random.default_rng(seed)
    lam = rng.normal(scale=5.0, size=g.k)
    T = g.tensions(w, lam)
    assume(T.min() > 1e-2 * (1 + np.abs(w).max() + np.abs(lam).max()))
    D = g.bearing_jacobian(w, lam)
    d = rng.normal(size=g.k)
    d /= np.linalg.norm(d)
    eps = 1e-6 * T.min()
    fd = (g.directions(w, lam + eps * d) - g.directions(w, lam - eps * d)) / (2 * eps)
    scale = np.linalg.norm(D @ d, axis=-1).max() + 1.0 / T.min()
    assert np.abs(D @ d - fd).max() <= 1e-5 * scale
    # Dq_i is tangent to the sphere at q_i: q_i^T Dq_i = 0.
    q = g.directions(w, lam)
    assert np.abs(np.einsum("ni,nik->nk", q, D)).max() <= 1e-9 * scale


def _subsets_noncollinear(b):
    n = len(b)
    for i in range(n):
        rest = np.delete(b, i, axis=0)
        if np.linalg.matrix_rank(rest - rest.mean(axis=0), tol=1e-3) < 2:
            return False
    return True


@settings(max_examples=150, deadline=None)
@given(b=attachments(n_min=4))
def test_lemma1_full_rank_when_no_n_minus_1_collinear(b):
    assume(_subsets_noncollinear(b))
    g = quiet_grasp(b)
    assert g.findings == ()
    for i in range(g.n):
        assert np.linalg.matrix_rank(g.PN()[i], tol=1e-9) == 3


@pytest.mark.parametrize("n", [4, 5, 8])
def test_lemma1_counterexample_is_flagged(n):
    # n - 1 points on the x axis plus one off it: G still has rank 6, but the carrier
    # attached off the line cannot be balanced in every direction by the collinear rest.
    line = np.column_stack([np.linspace(-1.0, 1.0, n - 1), np.zeros(n - 1), np.zeros(n - 1)])
    b = np.vstack([line, [[0.3, 0.9, -0.2]]])
    with pytest.warns(Lemma1Warning, match=r"carrier %d: P_%d N has rank 2 < 3 \(the other %d attachments are collinear\)" % (n - 1, n - 1, n - 1)):
        g = make_grasp(b)
    assert len(g.findings) == 1
    assert np.linalg.matrix_rank(g.PN()[n - 1], tol=1e-9) == 2


def test_three_carriers_always_break_lemma1():
    b = np.array([[1.0, 0, 0], [-0.5, 0.8, 0], [-0.5, -0.8, 0]])
    with pytest.warns(Lemma1Warning, match="n = 3"):
        g = make_grasp(b)
    assert len(g.findings) == 3


def test_fewer_than_three_attachments_is_rejected():
    with pytest.raises(GeometryError, match="at least 3 attachment points .* got 2"):
        make_grasp(np.array([[1.0, 0, 0], [-1.0, 0, 0]]))


def test_collinear_attachments_are_rejected():
    b = np.column_stack([np.linspace(-1, 1, 5), 2 * np.linspace(-1, 1, 5), np.zeros(5)])
    with pytest.raises(GeometryError, match="rank 5 < 6: all attachment points lie on one line"):
        make_grasp(b)


def test_bad_shapes_and_values_are_rejected():
    with pytest.raises(GeometryError, match="n x 3"):
        make_grasp(np.zeros((4, 2)))
    with pytest.raises(GeometryError, match="NaN"):
        make_grasp(np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, np.nan], [1, 1, 1]]))


def test_gravity_wrench_and_skew():
    np.testing.assert_allclose(gravity_wrench(2.0), [0, 0, -2.0 * 9.80665, 0, 0, 0])
    # A load rolled by 90 degrees sees gravity along its own y axis (FRD: right wing down).
    c, s = 0.0, 1.0
    R = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    np.testing.assert_allclose(gravity_wrench(1.0, R)[:3], [0, -9.80665, 0], atol=1e-12)
    u, v = np.array([1.0, 2, 3]), np.array([-2.0, 0.5, 4])
    np.testing.assert_allclose(skew(u) @ v, np.cross(u, v))


def test_null_basis_is_reproducible():
    b = np.random.default_rng(3).normal(size=(7, 3))
    assert np.array_equal(make_grasp(b).N, make_grasp(b.copy()).N)
