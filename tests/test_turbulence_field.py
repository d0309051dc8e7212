"""The team's one air (physics.turbulence): a frozen random-Fourier-mode field against MIL-F-8785C's
low-altitude Dryden model -- its sigmas, its one-dimensional spectra along a path, its two-point
correlations, its Taylor advection, its height scaling -- the compiled evaluator against the numpy
reference, determinism by seed, and the mean wind's log profile.

Light turbulence (W20 = 15 kt) at a 100 m reference height throughout; the expected figures are
written out as numbers from the standard's formulas, so that a change of dryden_parameters shows.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.signal import welch

from nonstop_mav.physics.air import MIN_ADVECTION_MPS, TurbulenceConfig, dryden_parameters, dryden_psd, w20_from_mean_wind
from nonstop_mav.physics.turbulence import (
    FT_M, N_SHELLS, FieldSpec, TurbulenceField, _uv_height_scale, energy_spectrum, fast_cos,
)

H_REF = 100.0
LIGHT = TurbulenceConfig("dryden", "light")
# MIL-F-8785C at h = 328.08 ft, W20 = 15 kt = 7.7167 m/s: sigma_w = 0.1 W20, k = 0.177 + 0.000823 h
# = 0.44701, sigma_u = sigma_w / k^0.4, L_u = h / k^1.2, L_w = h
SIGMA_U, SIGMA_W = 1.06488, 0.77167
L_U, L_W = 262.794, 100.0


def field(seed=0, wind=(0.0, 0.0, 0.0), **kw) -> TurbulenceField:
    return TurbulenceField.from_config(LIGHT, H_REF, wind, seed, **kw)


def plane_points(n, seed, half_m=5e4, z=-H_REF):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-half_m, half_m, n), rng.uniform(-half_m, half_m, n), np.full(n, z)])


def test_the_standards_numbers_at_the_reference_height():
    sig, L = dryden_parameters(H_REF, LIGHT.w20_mps)
    assert sig == pytest.approx([SIGMA_U, SIGMA_U, SIGMA_W], rel=1e-5)
    assert L == pytest.approx([L_U, L_U, L_W], rel=1e-5)


# --- 1. one-point sigmas ----------------------------------------------------------------------------------


def test_one_point_sigmas_are_the_standards():
    f = field(seed=0)
    assert f.n_modes == 2 * 3 * N_SHELLS
    # the triad: a realisation's variance over all space is the resolved spectrum's, exactly
    var = (f.amp_ned_mps**2).sum(0) / 2
    resolved = [2 / 3 * e.sum() / s**2 for e, s in zip(f.shell_energy, (SIGMA_U, SIGMA_W))]
    want = np.array([SIGMA_U**2, SIGMA_U**2, SIGMA_W**2]) * np.repeat(resolved, [2, 1])
    assert var == pytest.approx(want, rel=1e-12)
    # what k_max = 16 rad/m leaves out: (16 / 3 pi) / (L k_max) of the variance
    assert resolved == pytest.approx([1 - 16 / (3 * math.pi) / (L_U * 16), 1 - 16 / (3 * math.pi) / (L_W * 16)], abs=2e-5)
    # many points on the reference plane, three seeds
    for seed in range(3):
        v = field(seed=seed).velocity_ned_mps(plane_points(20000, 100 + seed), 0.0)
        ratio = v.std(0) / [SIGMA_U, SIGMA_U, SIGMA_W]
        assert np.all(np.abs(ratio - 1) < 0.025), ratio  # measured 0.992-1.004
    # a 300 km straight traverse (1140 L_u): what one carrier would see in 4.6 h at 18 m/s
    s = np.arange(0.0, 3e5, 2.0)
    v = f.velocity_ned_mps(np.column_stack([s, np.zeros_like(s), np.full_like(s, -H_REF)]), 0.0)
    ratio = v.std(0) / [SIGMA_U, SIGMA_U, SIGMA_W]
    assert np.all(np.abs(ratio - 1) < 0.05), ratio  # measured 0.976 1.016 1.009
    assert np.abs(v.mean(0)).max() < 0.05  # measured 0.011 m/s


# --- 2. one-point spectra along a path ---------------------------------------------------------------------

V_MPS = 18.0
FS_HZ = 18.0  # one sample a metre
BANDS_TAU_OMEGA = ((3.0, 10.0), (10.0, 30.0), (30.0, 100.0))  # tau omega = L k1; below 3 needs records of hours


def von_karman_psd(om, sigma, L, c):
    """MIL-F-8785C's von Karman forms (one-sided in omega, at V_MPS), to show the test tells them apart."""
    x = 1.339 * L * om / V_MPS
    if c == "u":
        return sigma**2 * (2 * L / (math.pi * V_MPS)) / (1 + x * x) ** (5 / 6)
    return sigma**2 * (L / (math.pi * V_MPS)) * (1 + 8 / 3 * x * x) / (1 + x * x) ** (11 / 6)


def first_order_psd(om, sigma, L, c):
    """A first-order lateral spectrum with tau / 2 (the simplified form JSBSim's Milspec uses)."""
    tau = L / V_MPS / 2
    return sigma**2 * (2 * tau / math.pi) / (1 + (tau * om) ** 2)


def test_spectra_along_a_path_are_drydens():
    """A carrier flying straight at 18 m/s airspeed in a 5 m/s wind (toward north-east) through
    the frozen field, in four headings through 24 realisations, 455 s each: Welch PSD (227 s
    segments) averaged in bands of tau omega against dryden_psd -- u longitudinal (the component
    along its track through the air), v and w lateral."""
    sig = (SIGMA_U, SIGMA_U, SIGMA_W)
    L = (L_U, L_U, L_W)
    wind = np.array([3.0, 4.0, 0.0])
    t = np.arange(8192) / FS_HZ
    psd = []
    for seed in range(24):
        f = field(seed=seed, wind=tuple(wind))
        for d in range(4):
            th = math.pi * d / 4
            e, q = np.array([math.cos(th), math.sin(th), 0.0]), np.array([-math.sin(th), math.cos(th), 0.0])
            pts = np.outer(t, V_MPS * e + wind) + [0.0, 0.0, -H_REF]  # over ground, one time a point
            v = f.velocity_ned_mps(pts, t)
            fr, p = welch(np.column_stack([v @ e, v @ q, v[:, 2]]), fs=FS_HZ, nperseg=4096, axis=0)
            psd.append(p)
    psd = np.mean(psd, axis=0)
    om = 2 * math.pi * fr

    def ratios(model, i, c):
        g = 2 * math.pi * model(om, sig[i], L[i], c)  # per Hz
        tau_om = om * L[i] / V_MPS
        bands = [(tau_om >= a) & (tau_om < b) for a, b in BANDS_TAU_OMEGA]
        return np.array([psd[m, i].mean() / g[m].mean() for m in bands])

    dryden = lambda om, s, L, c: dryden_psd(om, s, L, V_MPS, c)  # noqa: E731
    bound = 0.11
    for i, c in enumerate("uvw"):
        r = ratios(dryden, i, c)
        # measured u 0.991 0.998 1.013, v 1.034 0.997 1.018, w 1.016 0.983 1.006 (standard errors 0.019-0.026)
        assert np.all(np.abs(r - 1) < bound), (c, r)
        # the wrong spectra miss by more than twice the bound in some band: von Karman (measured
        # 0.64-0.72 and 0.45-0.51 in the two upper bands), a first-order v or w (0.74-0.76), u
        # against the lateral form (0.68 0.67 0.68)
        assert np.abs(ratios(von_karman_psd, i, c) - 1).max() > 2 * bound
        if c != "u":
            assert np.abs(ratios(first_order_psd, i, c) - 1).max() > 2 * bound
    assert np.abs(ratios(lambda om, s, L, c: dryden_psd(om, s, L, V_MPS, "v"), 0, "u") - 1).max() > 2 * bound


@pytest.mark.parametrize("spectrum", ["dryden", "von_karman"])
def test_the_energy_spectra_carry_the_variance_and_project_to_the_standards_forms(spectrum):
    s, L = 1.3, 40.0
    total = quad(lambda k: energy_spectrum(k, s, L, spectrum), 0, np.inf, limit=400)[0]
    assert total == pytest.approx(1.5 * s**2, rel=1e-9)
    for k1 in (0.1 / L, 1 / L, 10 / L):
        # one-sided one-dimensional spectra in k1 (rad/m) of an isotropic field from E(k)
        E = lambda k: energy_spectrum(k, s, L, spectrum)  # noqa: E731
        phi_11 = quad(lambda k: E(k) / k * (1 - k1**2 / k**2), k1, np.inf, limit=400)[0]
        phi_22 = quad(lambda k: E(k) / (2 * k) * (1 + k1**2 / k**2), k1, np.inf, limit=400)[0]
        om = k1 * V_MPS  # per rad/s at V = per rad/m / V
        if spectrum == "dryden":
            want = [V_MPS * dryden_psd(om, s, L, V_MPS, c) for c in "uv"]
        else:
            want = [V_MPS * von_karman_psd(om, s, L, c) for c in "uv"]
        # von Karman: 1.339 is a = L Gamma(1/3) / (sqrt(pi) Gamma(5/6)) = 1.33955 L rounded: 1.1e-5
        assert [phi_11, phi_22] == pytest.approx(want, rel=1e-9 if spectrum == "dryden" else 2e-5)


def test_von_karman_fields_are_built_the_same_way():
    f = field(seed=3, spectrum="von_karman")
    v = f.velocity_ned_mps(plane_points(20000, 9), 0.0)
    assert v.std(0) / [SIGMA_U, SIGMA_U, SIGMA_W] == pytest.approx([1, 1, 1], abs=0.025)  # measured 1.003 0.988 0.998
    assert not np.array_equal(f.k_ned_rpm, field(seed=3).k_ned_rpm)


# --- 3. two-point correlations ------------------------------------------------------------------------------


def test_two_point_correlations_are_the_dryden_fields():
    """Over 24 realisations and 2000 point pairs each (the correlation normalised by the sampled
    variances): longitudinal f(r) = exp(-r/L) and transverse g(r) = (1 - r/2L) exp(-r/L), for u
    (L_u, horizontal separations) and w (L_w: longitudinal vertical, transverse horizontal).
    von Karman would give f, g = 0.699, 0.605 at L/4 and 0.347, 0.197 at L."""
    cases = {  # name: (component, separation direction, L)
        "u long": (0, (1.0, 0.0, 0.0), L_U), "u trans": (0, (0.0, 1.0, 0.0), L_U),
        "w long": (2, (0.0, 0.0, -1.0), L_W), "w trans": (2, (1.0, 0.0, 0.0), L_W),
    }
    seeds, n = 24, 2000
    got = {(name, r): 0.0 for name in cases for r in (0.25, 1.0)}
    for seed in range(seeds):
        f = field(seed=seed)
        x = plane_points(n, 1000 + seed)
        a = f.velocity_ned_mps(x, 0.0)
        for name, (i, d, L) in cases.items():
            for r in (0.25, 1.0):
                b = f.velocity_ned_mps(x + r * L * np.array(d), 0.0)
                rho = (a[:, i] * b[:, i]).mean() / math.sqrt((a[:, i] ** 2).mean() * (b[:, i] ** 2).mean())
                got[name, r] += rho / seeds
    for (name, r), rho in got.items():
        want = math.exp(-r) * (1.0 if "long" in name else 1 - r / 2)
        # measured at L/4: u 0.778 0.685, w 0.781 0.689 (want 0.779 0.681; standard errors 0.005);
        # at L: u 0.347 0.186, w 0.375 0.198 (want 0.368 0.184; standard errors 0.010-0.014)
        assert rho == pytest.approx(want, abs=0.025 if r < 1 else 0.05), (name, r, rho, want)


# --- 4. frozen and advected ---------------------------------------------------------------------------------


def test_the_air_is_frozen_and_moves_with_the_mean_wind():
    wind = (3.0, 4.0, 0.0)
    f = field(seed=5, wind=wind)
    assert f.advection_ned_mps == pytest.approx(wind, abs=1e-15)
    x0 = np.array([120.0, -40.0, -H_REF])
    t = np.linspace(0.0, 300.0, 61)
    drifting = np.array([f.at(*(x0 + np.array(wind) * tk), tk) for tk in t])
    assert np.abs(drifting - drifting[0]).max() < 1e-12  # carried by the wind: the same air
    still = np.array([f.at(*x0, tk) for tk in t])
    assert still.std(0).min() > 0.2  # a still point sees the air pass: measured 1.13 0.98 0.67 m/s

    # a carrier flying a circle in the air (377 m round, 18 m/s airspeed, a 20.9 s lap) comes back
    # to the same air after a lap, 105 m downwind over ground, and meets the same gust
    circ, airspeed = 377.0, 18.0
    radius, lap_s = circ / (2 * math.pi), circ / airspeed
    om = airspeed / radius

    def in_air(tk):
        return x0 + radius * np.array([math.cos(om * tk), math.sin(om * tk), 0.0]) + np.array(wind) * tk

    assert np.allclose(f.at(*in_air(lap_s), lap_s), f.at(*in_air(0.0), 0.0), rtol=0, atol=1e-12)
    # one that closes its circle over ground is back at x0 after the lap and meets the gust that was
    # U T upwind of it: the field at x0 - U T a lap earlier
    want = f.at(*(x0 - np.array(wind) * lap_s), 0.0)
    assert np.allclose(f.at(*x0, lap_s), want, rtol=0, atol=1e-12)
    assert np.abs(np.subtract(f.at(*x0, lap_s), f.at(*x0, 0.0))).max() > 0.05  # not the gust it left: 2.5 m/s


def test_calm_air_still_evolves_and_the_axes_follow_the_wind():
    calm = field(seed=2)
    assert np.array_equal(calm.advection_ned_mps, [MIN_ADVECTION_MPS, 0.0, 0.0])  # u north
    x0 = np.array([0.0, 0.0, -H_REF])
    t = 250.0  # L_w / 1 m/s = 100 s: decorrelated
    assert np.allclose(calm.at(*x0, t), calm.at(*(x0 - [MIN_ADVECTION_MPS * t, 0.0, 0.0]), 0.0), rtol=0, atol=1e-12)
    near_calm = field(seed=2, wind=(0.3, 0.4, 0.0))
    assert near_calm.advection_ned_mps == pytest.approx([0.6, 0.8, 0.0])
    # the same seed in a wind toward east: the same air turned with it (u east, v south)
    north, east = field(seed=4, wind=(5.0, 0.0, 0.0)), field(seed=4, wind=(0.0, 5.0, 0.0))
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # north -> east, east -> south
    p = plane_points(50, 7, half_m=2000.0)
    for tk in (0.0, 37.0):
        assert np.allclose(east.velocity_ned_mps(p @ turn.T, tk), north.velocity_ned_mps(p, tk) @ turn.T, rtol=0, atol=1e-11)


# --- 5. height -----------------------------------------------------------------------------------------------


def test_the_intensity_scales_with_height_as_the_standards():
    ref = dryden_parameters(H_REF, 1.0)[0]
    k_ref_pow = (0.177 + 0.000823 * H_REF / FT_M) ** 0.4
    for h in (-5.0, 0.0, 1.0, 10 * FT_M, 5.0, 20.0, 50.0, 150.0, 305.0, 400.0):  # below 10 ft: clipped
        want = dryden_parameters(h, 1.0)[0][0] / ref[0]
        assert _uv_height_scale(-h, k_ref_pow) == pytest.approx(want, rel=1e-13)
    f = field(seed=1)
    x = plane_points(20000, 11)
    ref_sig = f.velocity_ned_mps(x, 0.0).std(0)
    for h, want_uv in ((50.0, 1.15468), (200.0, 0.82778)):  # (k(100 m) / k(h))^0.4
        assert dryden_parameters(h, 1.0)[0][0] / ref[0] == pytest.approx(want_uv, rel=1e-5)
        got = f.velocity_ned_mps(x + [0.0, 0.0, H_REF - h], 0.0).std(0) / ref_sig
        # measured 50 m: 1.159 1.153 1.005; 200 m: 0.823 0.835 0.995 (w: 0.1 W20 at every height)
        assert got == pytest.approx([want_uv, want_uv, 1.0], abs=0.02), (h, got)


# --- 6. the compiled evaluator, determinism, the wind profile ------------------------------------------------


def test_the_compiled_evaluator_is_the_numpy_reference():
    f = field(seed=8, wind=(-4.0, 2.5, 0.0))
    rng = np.random.default_rng(3)
    p = np.column_stack([rng.uniform(-3e3, 3e3, 300), rng.uniform(-3e3, 3e3, 300), rng.uniform(-400.0, 5.0, 300)])
    for t in (0.0, 12.3, 3600.0):
        a, b = f.velocity_ned_mps(p, t), f.velocity_ned_mps(p, t, compiled=False)
        assert np.abs(a - b).max() < 1e-11  # measured 4.2e-13 m/s (t = 3600 s: phases to 1e5 rad)
    assert np.array_equal(f.at(*p[17], 12.3), f.velocity_ned_mps(p[17], 12.3))
    times = rng.uniform(0.0, 600.0, len(p))  # one time a point
    a, b = f.velocity_ned_mps(p, times), f.velocity_ned_mps(p, times, compiled=False)
    assert np.abs(a - b).max() < 1e-11
    assert np.array_equal(a[40], f.at(*p[40], times[40]))
    # far away the phases pass the fast cosine's range and math.cos takes over: still the reference
    far = p + [3e6, 0.0, 0.0]
    far_diff = np.abs(f.velocity_ned_mps(far, 5.0) - f.velocity_ned_mps(far, 5.0, compiled=False)).max()
    assert far_diff < 1e-9  # measured 1.4e-11
    x = np.concatenate([np.linspace(-7.0, 7.0, 10001), rng.uniform(-2.6e7, 2.6e7, 100000)])
    out = np.empty_like(x)
    fast_cos(x, out)
    assert np.abs(out - np.cos(x)).max() < 2e-15  # measured 6.7e-16


def test_the_field_is_fixed_by_its_spec_and_seed():
    sig, L = dryden_parameters(H_REF, LIGHT.w20_mps)
    spec = FieldSpec(tuple(sig), tuple(L), H_REF, (2.0, -1.0, 0.0), seed=12)
    a, b = TurbulenceField(spec), TurbulenceField.from_config(LIGHT, H_REF, (2.0, -1.0, 0.0), 12)
    assert b.spec == spec
    p = plane_points(2000, 5, half_m=3000.0)
    assert np.array_equal(a.velocity_ned_mps(p, 4.0), b.velocity_ned_mps(p, 4.0))
    for name in ("k_ned_rpm", "amp_ned_mps", "phase_rad", "omega_rps"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    # other seeds: other, independent air
    c = TurbulenceField.from_config(LIGHT, H_REF, (2.0, -1.0, 0.0), 13)
    x = plane_points(20000, 6)
    va, vc = a.velocity_ned_mps(x, 0.0), c.velocity_ned_mps(x, 0.0)
    rho = (va * vc).mean(0) / (va.std(0) * vc.std(0))
    assert np.abs(rho).max() < 0.04, rho  # measured 0.002 -0.009 0.007
    # each mode set feeds its own components only
    assert np.all(a.amp_ned_mps[: 3 * N_SHELLS, 2] == 0) and np.all(a.amp_ned_mps[3 * N_SHELLS:, :2] == 0)
    quiet = TurbulenceField.from_config(TurbulenceConfig("none"), H_REF, (2.0, -1.0, 0.0), 12)
    assert np.array_equal(quiet.velocity_ned_mps(p, 4.0), np.zeros_like(p))


def test_w20_from_the_mean_wind_is_the_log_profile():
    # by hand: 5 m/s at 100 m = 328.084 ft; ln(20 / 0.15) = 4.892852, ln(328.084 / 0.15) = 7.690390
    assert w20_from_mean_wind(5.0, 100.0) == pytest.approx(3.181147, rel=1e-6)
    # z0 = 2 ft: ln(10) = 2.302585, ln(164.042) = 5.100121
    assert w20_from_mean_wind(5.0, 100.0, z0_m=2.0 * FT_M) == pytest.approx(2.257382, rel=1e-6)
    assert w20_from_mean_wind(7.0, 20 * FT_M) == pytest.approx(7.0, rel=1e-12)  # at 20 ft it is W20
    assert w20_from_mean_wind(5.0, 1000.0) == w20_from_mean_wind(5.0, 1000 * FT_M)  # held above 1000 ft
    with pytest.raises(ValueError):
        w20_from_mean_wind(5.0, 100.0, z0_m=0.0)
