"""Turbulence and gusts: the MIL-F-8785C Dryden laws, our seeded point generator, JSBSim's own
turbulence as it really comes out of FGWinds, and the wind a carrier reports.

JSBSim's records are taken on an aircraft whose integrators are switched off
(simulation/integrator/*: 0), so it stays at its initial airspeed and height while every model,
FGWinds included, runs on JSBSim's clock as in flight. FGWinds' translational turbulence depends
only on the airspeed, the altitude, the span, dt and the wind azimuth (FGWinds::Turbulence), so
this is the filter a carrier flying straight and level at that airspeed gets; the airspeed still
moves with the turbulence itself (17.2-18.6 m/s around 18), as in flight.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import welch

from nonstop_mav.carriers.jsbsim_aircraft import JSBSimAircraft
from nonstop_mav.physics.air import (
    DrydenPoint, GustConfig, TurbulenceConfig, dryden_parameters, dryden_psd, gust_factor, gust_velocity_ned_mps,
)
from nonstop_mav.physics.geodesy import GeodeticOrigin

FT = 0.3048
FS_HZ = 120.0
BANDS_HZ = ((0.03, 0.3), (0.3, 3.0), (3.0, 10.0))  # above 10 Hz the 120 Hz sampling aliases
SEA_LEVEL = GeodeticOrigin(47.3977, 8.5456, 0.0)
ELEVATED = GeodeticOrigin(47.3977, 8.5456, 488.0)  # the shipped missions' origin
H_M, V_MPS = 60.0, 18.0
W20_MODERATE = 30 * 1852 / 3600


def band_ratios(x: np.ndarray, sigma, length, speed) -> np.ndarray:
    """Welch PSD of x (n, 3: u, v, w) over dryden_psd, averaged per band: (3 components, bands)."""
    f, p = welch(x, fs=FS_HZ, nperseg=2**13, detrend=False, axis=0)
    out = np.empty((3, len(BANDS_HZ)))
    for i, c in enumerate("uvw"):
        g = 2 * math.pi * dryden_psd(2 * math.pi * f, sigma[i], length[i], speed, c)  # per Hz
        for j, (a, b) in enumerate(BANDS_HZ):
            m = (f >= a) & (f < b)
            out[i, j] = p[m, i].mean() / g[m].mean()
    return out


# --- the laws ----------------------------------------------------------------------------------------


def test_dryden_parameters_are_mil_f_8785c_low_altitude():
    sig, L = dryden_parameters(20 * FT, W20_MODERATE)
    assert sig[2] == pytest.approx(0.1 * W20_MODERATE)  # sigma_w = 0.1 W20 at every height
    assert L[2] == pytest.approx(20 * FT)  # L_w = h
    assert L[0] == pytest.approx(20 / (0.177 + 0.000823 * 20) ** 1.2 * FT)
    # at 1000 ft the low-altitude laws meet the isotropic medium-altitude model (L = 1000 ft,
    # sigma_u = sigma_w), which is why 0.177 + 0.000823 h is 1 there
    sig, L = dryden_parameters(1000 * FT, W20_MODERATE)
    assert sig[0] == pytest.approx(sig[2]) and L == pytest.approx([1000 * FT] * 3)
    # the height is clipped at 10 ft, as in JSBSim
    assert np.array_equal(dryden_parameters(0.0, 10.0)[1], dryden_parameters(10 * FT, 10.0)[1])
    assert TurbulenceConfig(severity="light").w20_mps == pytest.approx(25.3 * FT, rel=1e-3)  # JSBSim's "25 fps"


@pytest.mark.parametrize("c", "uvw")
def test_dryden_spectra_carry_the_variance(c):
    # one-sided in omega: the integral over [0, inf) is sigma^2 (substitute omega = tan(t) / tau)
    tau = 3.0
    t = np.linspace(0.0, math.pi / 2, 200001)[:-1]
    om = np.tan(t) / tau
    integrand = dryden_psd(om, 1.7, tau * 18.0, 18.0, c) / (tau * np.cos(t) ** 2)
    assert np.trapezoid(integrand, t) == pytest.approx(1.7**2, rel=1e-4)


def test_gust_profile_peak_timing_and_smoothness():
    g = GustConfig(start_s=10.0, rise_s=2.0, hold_s=3.0, fall_s=4.0, velocity_ned_mps=(0.0, 3.0, -1.5))
    assert gust_factor(9.999, g) == 0.0 and gust_factor(19.001, g) == 0.0
    assert gust_factor(11.0, g) == pytest.approx(0.5) and gust_factor(17.0, g) == pytest.approx(0.5)
    assert np.array_equal(gust_velocity_ned_mps(13.5, g), [0.0, 3.0, -1.5])  # held at the peak
    assert np.array_equal(gust_velocity_ned_mps(13.5, None), np.zeros(3))
    t = np.linspace(8.0, 21.0, 130001)
    f = np.array([gust_factor(x, g) for x in t])
    assert f.max() == 1.0 and f.min() == 0.0
    df = np.diff(f) / np.diff(t)
    assert np.abs(df).max() == pytest.approx(math.pi / 2 / 2.0, rel=1e-3)  # steepest on the rise: pi / (2 rise)
    # continuous slope: no jump at the joints (a kink would jump by the peak slope, 0.79 / s)
    assert np.abs(np.diff(df)).max() < 3e-4  # measured 1.2e-4 (the curvature at this grid)


# --- our point generator -----------------------------------------------------------------------------


def test_dryden_point_has_the_dryden_spectrum_and_variance():
    cfg = TurbulenceConfig("dryden", "moderate")
    d = DrydenPoint(cfg, H_M, (V_MPS, 0.0, 0.0), seed=3)
    x = np.array([d.step_uvw(1 / FS_HZ) for _ in range(int(1500 * FS_HZ))])
    sig, L = dryden_parameters(H_M, cfg.w20_mps)
    var_ratio = x.var(0) / sig**2
    # a 1500 s record holds 120 tau_u: the u variance scatters by 0.13 (seeds 0-4: 0.67-1.00)
    assert np.all(np.abs(var_ratio - 1) < 0.25), var_ratio  # measured 0.92 0.98 0.96
    r = band_ratios(x, sig, L, V_MPS)
    assert np.all(np.abs(r - 1) < 0.25), r  # measured 0.87-1.15 (u low band 0.87, v low band 1.15)


def test_dryden_point_starts_stationary_and_axes_follow_the_wind():
    cfg = TurbulenceConfig("dryden", "severe")
    sig, _ = dryden_parameters(40.0, cfg.w20_mps)
    first = np.array([DrydenPoint(cfg, 40.0, (0.0, 5.0, 0.0), seed=s).step_uvw(1 / FS_HZ) for s in range(3000)])
    # no transient from rest: the first sample already has the stationary spread
    assert np.all(np.abs(first.std(0) / sig - 1) < 0.03)  # measured 0.991 0.990 0.989
    d = DrydenPoint(cfg, 40.0, (0.0, 5.0, 0.0), seed=1)
    e = DrydenPoint(cfg, 40.0, (0.0, 5.0, 0.0), seed=1)
    u, v, w = d.step_uvw(0.01)
    assert np.allclose(e.step(0.01), [-v, u, w], rtol=0, atol=1e-12)  # wind toward east: u east, v south


def test_dryden_point_is_reproducible_by_seed():
    cfg = TurbulenceConfig(severity="moderate")
    run = lambda s: np.array([DrydenPoint(cfg, 30.0, (4.0, 0.0, 0.0), seed=s).step(0.01) for _ in range(2)] +
                             [DrydenPoint(cfg, 30.0, (4.0, 0.0, 0.0), seed=s).step(0.02)])
    assert np.array_equal(run(7), run(7))
    assert not np.array_equal(run(7), run(8))


# --- JSBSim's own turbulence ---------------------------------------------------------------------------


def frozen(origin, model, generator, seed=11, wind=(0.0, 0.0, 0.0)) -> JSBSimAircraft:
    ac = JSBSimAircraft("skywalker_x8", origin)
    ac.set_controls(0.0, 0.0, 0.0, 0.5)
    ac.set_wind_ned_mps(wind)
    ac.set_state((0.0, 0.0, -H_M), (V_MPS + wind[0], wind[1], 0.0), (0.0, 0.05, 0.0), (0.0, 0.0, 0.0))
    ac.set_turbulence(model, "moderate", seed, generator=generator)
    for p in ("rate/rotational", "rate/translational", "position/rotational", "position/translational"):
        ac.fdm["simulation/integrator/" + p] = 0  # hold the airframe; every model still runs
    return ac


def turbulence_record(ac: JSBSimAircraft, seconds: float) -> np.ndarray:
    """(n, 3) turbulence in NED: the reported total wind less the mean wind (JSBSim's). The mean
    airspeed is left in ac.mean_airspeed_mps."""
    mean = np.array([ac.get(f"atmosphere/wind-{d}-fps") for d in ("north", "east", "down")]) * FT
    out = np.empty((int(seconds * FS_HZ), 3))
    vt = 0.0
    for k in range(len(out)):
        ac.step()
        st = ac.read()
        out[k] = st.wind_ned_mps
        vt += st.airspeed_mps
    ac.mean_airspeed_mps = vt / len(out)
    return out - mean


@pytest.fixture(scope="module")
def jsbsim_records():
    recs = {}
    for model in ("dryden", "tustin"):
        ac = frozen(SEA_LEVEL, model, "jsbsim")
        x = turbulence_record(ac, 1500.0)
        recs[model] = (x, ac)
    return recs


def test_jsbsim_total_wind_is_mean_plus_its_turbulence(jsbsim_records):
    for model, (_, ac) in jsbsim_records.items():
        s = ac.read()
        parts = np.array([[ac.get(f"atmosphere/{p}-{d}-fps") for d in ("north", "east", "down")]
                          for p in ("wind", "turb", "gust")]) * FT
        assert np.allclose(s.wind_ned_mps, parts.sum(0), rtol=0, atol=1e-12)
        assert np.linalg.norm(parts[1]) > 0.1  # the turbulence is there (NED, not body axes)


def test_jsbsim_tustin_is_dryden_and_milspec_v_w_are_first_order(jsbsim_records):
    """At a sea-level origin (so JSBSim's height is the height above ground) both models give the
    8785C intensities; Tustin realises the Dryden forms, Milspec's v and w are first-order
    filters with time constant tau / 2 (MIL-STD-1797A's simplified forms, FGWinds eqs. 31-32),
    whose high-frequency level is 8 sigma^2 / (tau omega^2) against Dryden's 6: 4/3."""
    sig, L = dryden_parameters(H_M, W20_MODERATE)
    for model, (x, _) in jsbsim_records.items():
        x = x[int(60 * FS_HZ):]  # JSBSim's filters start at rest: drop a minute (5 tau_u)
        # mean wind calm: psiw = 0, so north = u, east = v
        var_ratio = x.var(0) / sig**2
        assert np.all(np.abs(var_ratio - 1) < 0.25), (model, var_ratio)  # measured 0.86 0.95 0.98-1.00
        r = band_ratios(x, sig, L, V_MPS)
        if model == "tustin":
            assert np.all(np.abs(r - 1) < 0.3), r  # measured u 0.89 1.01 1.01, v 1.18 1.05 0.97, w 0.97 1.02 0.98
        else:
            assert np.all(np.abs(r[0] - 1) < 0.25), r  # u: measured 0.89 1.01 1.03, as Tustin's
            assert np.all(np.abs(r[1:, 1:] - 4 / 3) < 0.12), r  # measured v 1.40 1.32, w 1.34 1.34


def test_jsbsim_turbulence_uses_height_above_sea_level():
    """FGWinds::Turbulence is called with the altitude above sea level: 60 m over a 488 m origin
    is 1798 ft, inside JSBSim's 1000-2000 ft blend towards the moderate exceedance curve
    (POE_Table row 4: 9.6 ft/s at 1750 ft, 10.6 at 3750), not the low-altitude 0.1 W20."""
    ac = frozen(ELEVATED, "dryden", "jsbsim")
    x = turbulence_record(ac, 600.0)[int(30 * FS_HZ):]
    h = ac.get("position/h-sl-ft")
    poe = 9.6 + (h - 1750) / 2000 * 1.0
    w20 = W20_MODERATE / FT
    sig_jsb = (0.1 * w20 + (h - 1000) / 1000 * (poe - 0.1 * w20)) * FT  # 2.65 m/s
    sig_agl = dryden_parameters(H_M, W20_MODERATE)[0][2]  # 1.54 m/s
    assert x[:, 2].std() == pytest.approx(sig_jsb, rel=0.15)  # measured 2.79
    assert x[:, 2].std() > 1.4 * sig_agl


def test_own_turbulence_on_a_carrier_is_dryden_at_height_above_ground():
    """Our generator, written into JSBSim's wind: at the elevated origin it has the low-altitude
    intensities and the Dryden spectrum at the carrier's airspeed, with the mean wind's axes."""
    wind = (0.0, 4.0, 0.0)  # toward east: u east, v south
    ac = frozen(ELEVATED, "dryden", "own", wind=wind)
    x = turbulence_record(ac, 900.0)
    uvw = np.column_stack([x[:, 1], -x[:, 0], x[:, 2]])
    sig, L = dryden_parameters(H_M, W20_MODERATE)
    var_ratio = uvw.var(0) / sig**2
    assert np.all(np.abs(var_ratio - 1) < 0.3), var_ratio  # measured 0.96 1.16 1.06
    r = band_ratios(uvw, sig, L, ac.mean_airspeed_mps)  # airspeed 17.9 m/s
    assert np.all(np.abs(r - 1) < 0.2), r  # measured 0.94-1.09


@pytest.mark.parametrize("generator,model", [("own", "dryden"), ("jsbsim", "dryden"), ("jsbsim", "tustin")])
def test_carrier_turbulence_is_reproducible_and_survives_the_reset_path(generator, model):
    def fly(seed):
        ac = JSBSimAircraft("skywalker_x8", ELEVATED)
        ac.set_controls(0.0, 0.0, 0.0, 0.5)
        ac.set_wind_ned_mps((3.0, -2.0, 0.0))
        ac.set_turbulence(model, "moderate", seed, generator=generator)
        ac.set_state((0.0, 0.0, -60.0), (18.0, 0.0, 0.0), (0.0, 0.05, 0.0), (0.0, 0.0, 0.0), time_s=0.0)
        ac.spin_up()  # run_ic again and again: Tustin would turn NaN here without rerun_ic's guard
        out = []
        for _ in range(240):
            ac.step()
            out.append(ac.read().wind_ned_mps)
        before = np.array(ac.read().wind_ned_mps)
        ac.rerun_ic()
        ac.step()
        return np.array(out), before, np.array(ac.read().wind_ned_mps), ac
    a, before, after, ac = fly(1)
    b = fly(1)[0]
    c = fly(2)[0]
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(after))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    want_type = {"dryden": 3, "tustin": 4}[model] if generator == "jsbsim" else 0  # ours rides in the gust
    assert ac.get("atmosphere/turb-type") == want_type
    # the filter's state survives run_ic: one step on, the turbulence has moved little
    step_change = np.abs(np.diff(a, axis=0)).max()
    assert np.abs(after - before).max() < 3 * step_change + 1e-9


def test_gust_is_on_the_flights_clock():
    ac = JSBSimAircraft("skywalker_x8", ELEVATED)
    ac.set_controls(0.0, 0.0, 0.0, 0.5)
    ac.set_wind_ned_mps((2.0, 0.0, 0.0))
    g = GustConfig(100.25, 0.5, 0.25, 0.5, (0.0, 2.0, -1.0))
    ac.set_gust(g.start_s, g.rise_s, g.hold_s, g.fall_s, g.velocity_ned_mps)
    ac.set_state((0.0, 0.0, -60.0), (18.0, 0.0, 0.0), (0.0, 0.05, 0.0), (0.0, 0.0, 0.0), time_s=100.0)
    ac.spin_up()
    worst = 0.0
    for _ in range(180):
        ac.step()
        s = ac.read()
        want = np.array([2.0, 0.0, 0.0]) + gust_velocity_ned_mps(s.time_s, g)
        worst = max(worst, float(np.abs(np.array(s.wind_ned_mps) - want).max()))
    assert worst < 1e-9


@pytest.mark.parametrize("generator", ["own", "jsbsim"])
def test_the_initial_state_is_the_same_at_every_reset(generator):
    """The trim evaluates JSBSim's forces at the initial state again and again: with turbulence on
    they must not change from one evaluation to the next (JSBSim's own filter would move in
    spin_up's steps), and they are those of the steady wind alone."""
    def forces(ac):
        ac.set_state((0.0, 0.0, -60.0), (18.0, 0.0, 0.0), (0.0, 0.05, 0.0), (0.0, 0.0, 0.0))
        ac.spin_up()
        s = ac.read()
        return s.specific_force_frd_mps2 + s.pqr_dot_rps2 + s.wind_ned_mps
    ac = JSBSimAircraft("skywalker_x8", ELEVATED)
    ac.set_controls(0.0, 0.0, 0.0, 0.5)
    calm = forces(ac)
    ac.set_turbulence("tustin", "severe", 5, generator=generator)
    first = forces(ac)
    # only the propeller's start differs between evaluations (spin_up settles to 0.05 rpm); a
    # turbulence sample of the severe intensity would move them by ~1 m/s^2
    assert np.abs(np.subtract(forces(ac), first)).max() < 1e-5  # measured 3.4e-7
    for _ in range(30):
        ac.step()
    assert np.abs(np.subtract(forces(ac), first)).max() < 1e-3  # measured 1.6e-4
    # the steady wind's state: its wind exactly, its forces up to the propeller's start
    assert np.abs(np.subtract(first[6:], calm[6:])).max() < 1e-12  # measured 1.2e-16
    assert np.abs(np.subtract(first[:6], calm[:6])).max() < 1e-3  # measured 2.2e-4
