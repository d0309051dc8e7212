"""The skywalker_x8 model as a plain JSBSim user gets it: jsbsim alone, no nonstop_mav.

Each test runs in a fresh, empty working directory (the sandbox fixture) and checks that JSBSim
wrote nothing there. The model is loaded the way JSBSim documents it: FGFDMExec(root) with the
folder that holds aircraft/, set_aircraft_path, load_model. 500 m above sea level, ISA, no wind.
Measured values are printed (pytest -s) and written beside each bound.

What is checked, and why (see the header of aircraft/skywalker_x8/skywalker_x8.xml):
- do_trim(0): JSBSim's steady-state search of the propeller (a 0.5 s Euler march) cannot
  converge on the physical rotor inertia, so do_trim(0) fails on the model as shipped; with a
  heavier rotor in a copy of the model it converges at 14, 18 and 24 m/s, and its trim, applied
  to the shipped model with the propeller spun up, holds;
- do_trim(1) cannot converge for a tailless aircraft without rudder: the yaw axis;
- do_trim(2) converges and the aircraft then stands still, held by friction; dropped banked it
  settles; every contact mode is resolved by the 120 Hz step;
- the propeller data: thrust depends on airspeed at part throttle, and a braked propeller keeps
  the windmilling drag derive_propeller.py predicts;
- figures.yaml's along-track limits (excess thrust, braking) are what JSBSim's thrust gives.
"""

from __future__ import annotations

import math
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import jsbsim
import numpy as np
import pytest
import yaml

AIRCRAFT = Path(__file__).resolve().parents[1] / "aircraft"
MODEL = "skywalker_x8"
FT = 0.3048
LBF = 4.4482216152605
ALT_M = 500.0
DT = 1.0 / 120.0
R_EARTH = 6.371e6  # for small displacements from latitude/longitude

pytestmark = pytest.mark.usefixtures("sandbox")


def make_fdm(aircraft_dir: Path = AIRCRAFT, dt: float = DT) -> jsbsim.FGFDMExec:
    """A quiet JSBSim instance with the model loaded from aircraft_dir (a folder holding MODEL/)."""
    jsbsim.FGJSBBase().debug_lvl = 0
    fdm = jsbsim.FGFDMExec(str(aircraft_dir.parent))
    fdm.disable_output()
    fdm.set_aircraft_path(str(aircraft_dir))
    assert fdm.load_model(MODEL)
    fdm.set_dt(dt)
    return fdm


@pytest.fixture(scope="module")
def heavy_rotor_dir(tmp_path_factory) -> Path:
    """A copy of the model whose propeller inertia (1.2e-3 kg m^2, six times the physical one) lets
    JSBSim's 0.5 s steady-state march converge; steady states do not depend on the inertia."""
    d = tmp_path_factory.mktemp("x8_heavy_rotor") / "aircraft"
    shutil.copytree(AIRCRAFT / MODEL, d / MODEL)
    prop = d / MODEL / "Engines" / "prop_13x5.8_apc_te.xml"
    text, n = re.subn(r"<ixx unit=\"KG\*M2\">[^<]*</ixx>", "<ixx unit=\"KG*M2\"> 1.2e-03 </ixx>", prop.read_text())
    assert n == 1
    prop.write_text(text)
    return d


def level_ic(fdm, V: float) -> None:
    fdm["ic/lat-geod-deg"] = 47.0
    fdm["ic/long-gc-deg"] = 8.0
    fdm["ic/psi-true-deg"] = 0.0
    fdm["ic/h-sl-ft"] = ALT_M / FT
    fdm["ic/vt-fps"] = V / FT
    fdm["ic/gamma-deg"] = 0.0


def spin_up_pinned(fdm, steps: int = 600) -> float:
    """Step the propeller at the model's own rate while the airframe is put back to its initial
    condition before every step; returns the final rpm."""
    for _ in range(steps):
        fdm.set_trim_status(True)
        fdm.run_ic()
        fdm.set_trim_status(False)
        fdm.run()
    return fdm["propulsion/engine/propeller-rpm"]


def steady_thrust(fdm, V: float, throttle: float) -> tuple[float, float]:
    """Steady thrust (N) and rpm at airspeed V and throttle, reached from a full-throttle state."""
    level_ic(fdm, V)
    fdm["ic/alpha-deg"] = 0.0
    fdm["fcs/throttle-cmd-norm"] = 1.0
    spin_up_pinned(fdm, 240)
    fdm["fcs/throttle-cmd-norm"] = throttle
    spin_up_pinned(fdm, 1200)
    return fdm["propulsion/engine/thrust-lbs"] * LBF, fdm["propulsion/engine/propeller-rpm"]


# --- do_trim(0) -----------------------------------------------------------------------------------------


def test_jsbsim_steady_state_search_cannot_converge_on_the_physical_rotor(heavy_rotor_dir):
    """FGPropulsion::GetSteadyState marches the rotor with a fixed 0.5 s Euler step: stable only for
    a rotor time constant above 0.25 s, this one's is 0.05 s. So do_trim(0) fails on the shipped
    model -- and passes on the heavier copy. (If this starts failing, JSBSim's search or the
    model's inertia has changed: update skywalker_x8.xml.)"""
    results = {}
    for name, d in (("shipped", AIRCRAFT), ("heavy rotor", heavy_rotor_dir)):
        fdm = make_fdm(d)
        level_ic(fdm, 18.0)
        fdm["ic/alpha-deg"] = 2.7
        fdm.run_ic()
        fdm["fcs/throttle-cmd-norm"] = 0.67
        rpm_marched = spin_up_pinned(fdm)
        fdm.set_trim_status(True)
        fdm.get_propulsion().get_steady_state()
        fdm.set_trim_status(False)
        results[name] = (rpm_marched, fdm["propulsion/engine/propeller-rpm"])
    print(f"steady rpm at 18 m/s, throttle 0.67, marched at 120 Hz / by GetSteadyState: shipped {results['shipped']}, "
          f"heavy rotor {results['heavy rotor']}")
    marched, searched = results["shipped"]
    assert 6000.0 < marched < 8000.0               # measured 6877 rpm
    assert searched < 100.0                          # measured 0 rpm: the march diverged
    marched, searched = results["heavy rotor"]
    assert searched == pytest.approx(marched, abs=1.0)  # measured: equal to 0.01 rpm
    fdm = make_fdm()
    level_ic(fdm, 18.0)
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    with pytest.raises(jsbsim.TrimFailureError):
        fdm.do_trim(0)


@pytest.mark.parametrize("V, alpha_deg, throttle, pitch_trim", [
    (14.0, 5.04, 0.550, -0.180),   # measured 5.040 deg, 0.5501, -0.1797
    (18.0, 2.68, 0.671, +0.011),   # measured 2.677 deg, 0.6714, +0.0112
    (24.0, 1.12, 0.883, +0.137),   # measured 1.117 deg, 0.8833, +0.1372
])
def test_longitudinal_trim_converges_and_the_trim_holds_the_shipped_model(heavy_rotor_dir, V, alpha_deg, throttle, pitch_trim):
    fdm = make_fdm(heavy_rotor_dir)
    level_ic(fdm, V)
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm.do_trim(0)  # raises TrimFailureError if it does not converge
    got = (fdm["aero/alpha-deg"], fdm["fcs/throttle-cmd-norm"], fdm["fcs/pitch-trim-cmd-norm"])
    res = (fdm["accelerations/udot-ft_sec2"] * FT, fdm["accelerations/wdot-ft_sec2"] * FT, fdm["accelerations/qdot-rad_sec2"])
    print(f"do_trim(0) at {V} m/s: alpha {got[0]:.3f} deg, throttle {got[1]:.4f}, pitch trim {got[2]:+.4f} "
          f"(elevons {math.degrees(fdm['fcs/x8/elevator-rad']):+.2f} deg); udot {res[0]:+.1e} wdot {res[1]:+.1e} m/s^2 qdot {res[2]:+.1e} rad/s^2")
    assert got[0] == pytest.approx(alpha_deg, abs=0.05)
    assert got[1] == pytest.approx(throttle, abs=0.005)
    assert got[2] == pytest.approx(pitch_trim, abs=0.005)
    assert abs(res[0]) < 6e-5      # measured up to 3.1e-5 m/s^2
    assert abs(res[1]) < 3e-4      # measured up to 1.5e-4 m/s^2 (FGTrim's tolerance: 3e-4 m/s^2)
    assert abs(res[2]) < 1e-13     # measured below 1e-15 rad/s^2 (the pitch-trim axis solves qdot to rounding)
    elevator_rad = fdm["fcs/x8/elevator-rad"]

    # the same trim on the shipped model: propeller spun up with the airframe held, then released
    ship = make_fdm()
    level_ic(ship, V)
    ship["ic/alpha-deg"] = got[0]
    ship["ic/theta-deg"] = got[0]
    ship.run_ic()
    ship["fcs/throttle-cmd-norm"] = got[1]
    ship["fcs/pitch-trim-cmd-norm"] = got[2]
    spin_up_pinned(ship)
    assert ship["fcs/x8/elevator-rad"] == pytest.approx(elevator_rad, abs=1e-9)
    v0, h0, th0 = ship["velocities/vt-fps"] * FT, ship["position/h-sl-ft"] * FT, ship["attitude/theta-deg"]
    for _ in range(int(2.0 / DT)):
        ship.run()
    dv, dh = ship["velocities/vt-fps"] * FT - v0, ship["position/h-sl-ft"] * FT - h0
    dth = ship["attitude/theta-deg"] - th0
    print(f"  held on the shipped model for 2 s: dV {dv:+.4f} m/s, dh {dh:+.4f} m, dtheta {dth:+.3f} deg, "
          f"roll {ship['attitude/phi-deg']:+.3f} deg (do_trim(0) leaves the propeller torque's roll)")
    assert abs(dv) < 0.009                         # measured +0.0034 to +0.0043 m/s
    assert abs(dh) < 0.02                          # measured -0.007 to -0.010 m
    assert abs(dth) < 0.1                          # measured -0.043 to -0.052 deg
    assert abs(ship["attitude/phi-deg"]) < 4.5     # measured -1.6 to -2.2 deg: the roll is not trimmed


# --- do_trim(1) -----------------------------------------------------------------------------------------


def test_full_trim_cannot_converge_without_a_rudder(heavy_rotor_dir):
    """do_trim(1) ties the yaw acceleration to the rudder. The X8 has none, and the aileron that
    cancels the propeller's reaction torque yaws it: rdot stays far beyond FGTrim's 1e-4 rad/s^2."""
    fdm = make_fdm(heavy_rotor_dir)
    level_ic(fdm, 18.0)
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    with pytest.raises(jsbsim.TrimFailureError):
        fdm.do_trim(1)
    fdm.do_trim(0)  # longitudinal trim; then look at the lateral axes by hand
    fdm["ic/alpha-rad"] = fdm["aero/alpha-rad"]

    def accel(aileron, rudder=0.0):
        fdm["fcs/aileron-cmd-norm"] = aileron
        fdm["fcs/rudder-cmd-norm"] = rudder
        fdm.set_trim_status(True)
        fdm.run_ic()
        fdm.run()
        fdm.set_trim_status(False)
        return fdm["accelerations/pdot-rad_sec2"], fdm["accelerations/rdot-rad_sec2"]

    assert accel(0.0, 1.0)[1] - accel(0.0, -1.0)[1] == pytest.approx(0.0, abs=1e-9)  # measured 2e-12: no rudder
    lo, hi = -0.1, 0.1  # the aileron that nulls the roll acceleration (bisection)
    assert accel(lo)[0] * accel(hi)[0] < 0.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if accel(mid)[0] * accel(lo)[0] > 0.0:
            lo = mid
        else:
            hi = mid
    pdot, rdot = accel(0.5 * (lo + hi))
    print(f"18 m/s: aileron {0.5 * (lo + hi):+.5f} nulls pdot ({pdot:+.1e}); rdot left {rdot:+.5f} rad/s^2")
    assert 0.004 < 0.5 * (lo + hi) < 0.017      # measured +0.0083
    assert -0.018 < rdot < -0.004               # measured -0.0088 rad/s^2, 88 times FGTrim's tolerance


# --- do_trim(2) and standing on the ground ------------------------------------------------------------------


def ground_fdm(psi_deg: float = 30.0):
    fdm = make_fdm()
    fdm["ic/terrain-elevation-ft"] = 0.0
    fdm["ic/lat-geod-deg"] = 47.0
    fdm["ic/long-gc-deg"] = 8.0
    fdm["ic/psi-true-deg"] = psi_deg
    fdm["ic/h-agl-ft"] = 0.05 / FT
    fdm["ic/vt-fps"] = 0.0
    fdm.run_ic()
    fdm.do_trim(2)
    return fdm


def ground_position(fdm) -> np.ndarray:
    return np.array([fdm["position/lat-geod-rad"] * R_EARTH, fdm["position/long-gc-rad"] * R_EARTH * math.cos(math.radians(47.0)),
                     fdm["position/h-agl-ft"] * FT])


def test_ground_trim_converges_and_the_aircraft_stands_still():
    fdm = ground_fdm()
    wow = [int(fdm[f"contact/unit[{i}]/WOW"]) for i in range(5)]
    att0 = np.array([fdm["attitude/phi-deg"], fdm["attitude/theta-deg"], fdm["attitude/psi-deg"]])
    h_cm = fdm["position/h-agl-ft"] * FT * 100
    print(f"do_trim(2): CG {h_cm:.2f} cm above ground, phi {att0[0]:+.3f} theta {att0[1]:+.3f} deg, contacts on ground {wow}")
    assert wow == [1, 1, 1, 0, 0]                   # on the three belly skids, wing tips clear
    assert 5.5 < h_cm < 7.5                         # measured 6.33 cm (CG 8 cm above the skids, 1.7 cm of spring)
    assert abs(att0[0]) < 0.01 and 0.0 < att0[1] < 0.6  # measured phi 0.000, theta 0.293 deg
    p0 = ground_position(fdm)
    for _ in range(int(10.0 / DT)):
        fdm.run()
    moved = ground_position(fdm) - p0
    att = np.array([fdm["attitude/phi-deg"], fdm["attitude/theta-deg"], fdm["attitude/psi-deg"]])
    print(f"after 10 s: moved {np.linalg.norm(moved) * 1e3:.4f} mm, attitude change {np.abs(att - att0).max():.2e} deg, "
          f"speed {fdm['velocities/vg-fps'] * FT * 1e3:.4f} mm/s")
    assert np.linalg.norm(moved) < 1e-6             # measured 5e-7 m (the old contacts: 0.39 m, tumbled)
    assert np.abs(att - att0).max() < 2e-5          # measured 9e-6 deg
    assert fdm["velocities/vg-fps"] * FT < 1e-6     # measured 0


@pytest.mark.parametrize("phi_deg, theta_deg, h_m", [(8.0, 5.0, 0.2), (12.0, 0.0, 0.3)])
def test_dropped_tilted_it_settles_without_tumbling(phi_deg, theta_deg, h_m):
    """Released above the ground (every contact clear of it), banked: it lands on a wing tip and the
    belly and comes to rest as trimmed. With the old contacts, or the old 90 N s/m at the tips, it
    turned over (phi 180 deg) in both cases."""
    fdm = make_fdm()
    fdm["ic/terrain-elevation-ft"] = 0.0
    fdm["ic/lat-geod-deg"] = 47.0
    fdm["ic/long-gc-deg"] = 8.0
    fdm["ic/h-agl-ft"] = h_m / FT
    fdm["ic/vt-fps"] = 0.0
    fdm["ic/phi-deg"] = phi_deg
    fdm["ic/theta-deg"] = theta_deg
    fdm.run_ic()
    phi_max = 0.0
    for _ in range(int(20.0 / DT)):
        fdm.run()
        phi_max = max(phi_max, abs(fdm["attitude/phi-deg"]))
    rates = max(abs(fdm[f"velocities/{a}-rad_sec"]) for a in "pqr")
    print(f"dropped from {h_m} m at phi {phi_deg}, theta {theta_deg} deg: after 20 s phi {fdm['attitude/phi-deg']:+.4f} theta "
          f"{fdm['attitude/theta-deg']:+.4f} deg, body rates {rates:.1e} rad/s, max |phi| {phi_max:.2f} deg")
    assert phi_max < phi_deg + 0.5                         # measured: the start value
    assert abs(fdm["attitude/phi-deg"]) < 1e-3             # measured below 1e-4 deg
    assert abs(fdm["attitude/theta-deg"] - 0.2935) < 0.005  # measured 0.2935 deg, as trimmed
    assert rates < 3e-6                                    # measured 1.3e-6 / 1.4e-6 rad/s


def test_contact_modes_are_resolved_by_the_integration_step():
    """The sizing rule of the contacts (skywalker_x8.xml): at 120 Hz every contact mode has
    omega dt < 0.5 and (c/m or c r^2/I) dt < 0.5 -- JSBSim integrates the rates with explicit
    Euler / Adams-Bashforth 2. The old wing tips (90 N s/m on a 1.05 m arm) had 2.4."""
    root = ET.parse(AIRCRAFT / MODEL / f"{MODEL}.xml").getroot()
    mb = root.find("mass_balance")
    m = float(mb.find("emptywt").text)
    ixx, iyy = (float(mb.find(a).text) for a in ("ixx", "iyy"))
    assert mb.find("emptywt").get("unit") == "KG" and mb.find("ixx").get("unit") == "KG*M2"
    contacts = []
    for c in root.findall("ground_reactions/contact"):
        loc = c.find("location")
        assert loc.get("unit") == "M" and c.find("spring_coeff").get("unit") == "N/M"
        x, y, z = (float(loc.find(a).text) for a in "xyz")
        contacts.append((c.get("name"), x, y, z, float(c.find("spring_coeff").text), float(c.find("damping_coeff").text)))
    belly = [c for c in contacts if c[0].startswith("BELLY")]
    assert len(belly) == 3 and len(contacts) == 5
    worst = {}
    for name, x, y, z, k, c in contacts:  # roll and pitch on one contact
        worst[name] = max(math.sqrt(k * y * y / ixx) * DT, c * y * y / ixx * DT, math.sqrt(k * x * x / iyy) * DT, c * x * x / iyy * DT)
    worst["heave"] = max(math.sqrt(sum(c[4] for c in belly) / m) * DT, sum(c[5] for c in belly) / m * DT)
    worst["pitch"] = max(math.sqrt(sum(c[4] * c[1] ** 2 for c in belly) / iyy) * DT, sum(c[5] * c[1] ** 2 for c in belly) / iyy * DT)
    print("largest omega dt or c dt / inertia per contact mode: " + ", ".join(f"{k} {v:.2f}" for k, v in worst.items()))
    assert max(worst.values()) < 0.5   # measured 0.30 (a wing tip's roll frequency), 0.22 at most elsewhere


@pytest.mark.parametrize("direction, force_n, bound_m", [
    ((0.0, 1.0), 13.0, 2.2e-3),   # measured 1.1 mm
    ((1.0, 0.0), 8.0, 1.2e-4),    # measured 0.06 mm
])
def test_friction_holds_it_against_a_push(direction, force_n, bound_m):
    """A pull at the tow hook after the ground trim, heading north: sideways (east; measured to hold
    up to 26 N) and along the body (measured to hold up to 17 N); half of that is held still."""
    fdm = ground_fdm(psi_deg=0.0)
    fdm["external_reactions/hook/x"], fdm["external_reactions/hook/y"] = direction
    fdm["external_reactions/hook/z"] = 0.0
    fdm["external_reactions/hook/magnitude"] = force_n / LBF
    p0 = ground_position(fdm)
    for _ in range(int(2.0 / DT)):
        fdm.run()
    moved = np.hypot(*(ground_position(fdm) - p0)[:2])
    print(f"pull of {force_n} N towards {direction}: moved {moved * 1e3:.3f} mm in 2 s")
    assert moved < bound_m   # the springs lean; at twice the force it slides away


# --- propeller ------------------------------------------------------------------------------------------


def test_thrust_depends_on_airspeed_at_part_throttle():
    """The old table stopped at J 0.70 and JSBSim held its last row: at throttle 0.1-0.3 the
    thrust was -0.09 / -0.36 / -0.84 N at 14, 18 and 26 m/s alike."""
    fdm = make_fdm()
    fdm.run_ic()
    table = {th: [steady_thrust(fdm, V, th)[0] for V in (14.0, 18.0, 26.0)] for th in (0.1, 0.2, 0.3, 0.4)}
    for th, (t14, t18, t26) in table.items():
        print(f"throttle {th}: thrust {t14:+.2f} / {t18:+.2f} / {t26:+.2f} N at 14 / 18 / 26 m/s")
    # measured: 0.1: -0.83 -1.33 -2.72 | 0.2: -1.05 -1.50 -2.91 | 0.3: -1.26 -2.07 -3.24 | 0.4: -0.10 -1.93 -4.12
    # measured differences 14-18 / 18-26 m/s: 0.50 / 1.39, 0.45 / 1.41, 0.81 / 1.17, 1.83 / 2.19 N
    measured = {0.1: (0.50, 1.39), 0.2: (0.45, 1.41), 0.3: (0.81, 1.17), 0.4: (1.83, 2.19)}
    for th, (t14, t18, t26) in table.items():
        assert 0.5 * measured[th][0] < t14 - t18 < 2.0 * measured[th][0]
        assert 0.5 * measured[th][1] < t18 - t26 < 2.0 * measured[th][1]
        assert -8.0 < t26 < -2.0              # measured -2.72 to -4.12 N: windmilling drag


@pytest.mark.parametrize("V, expected_n, rpm_range", [
    (18.0, -1.307, (20.0, 80.0)),    # measured -1.307 N at 39 rpm
    (25.0, -2.52, (60.0, 260.0)),    # measured -2.505 N at 127 rpm
])
def test_zero_throttle_keeps_the_windmilling_drag_the_derivation_predicts(V, expected_n, rpm_range):
    """Throttle 0 (motor at 0 V: regenerative braking plus the motor's friction): the propeller
    turns at a few dozen rpm, J ~ 40 to 80, and its drag is the stopped blades' -0.0317 rho V^2 D^2
    (derive_propeller.py: -1.307 N at 18 m/s, -2.52 N at 25 m/s, 500 m). The old table gave 0 N:
    its last row held C_T at J 0.7, so T = C_T rho n^2 D^4 vanished as the propeller stopped."""
    fdm = make_fdm()
    fdm.run_ic()
    thrust, rpm = steady_thrust(fdm, V, 0.0)
    print(f"{V} m/s, throttle 0: thrust {thrust:+.3f} N at {rpm:.0f} rpm; derivation {expected_n} N")
    assert thrust == pytest.approx(expected_n, abs=0.05)   # measured within 0.015 N of the derivation
    assert rpm_range[0] < rpm < rpm_range[1]


def test_propeller_table_reaches_the_slowly_turning_propeller():
    """JSBSim computes J = V / (n D) down to n = 0.01 rev/s and holds a table beyond its last row: the
    rows must reach V / (0.01 D) at 25 m/s, with C_T and C_P ~ J^2 (finite drag and torque at rest)."""
    root = ET.parse(AIRCRAFT / MODEL / "Engines" / "prop_13x5.8_apc_te.xml").getroot()
    D = float(root.find("diameter").text) * 0.0254
    rows = {}
    for name in ("C_THRUST", "C_POWER"):
        data = np.array([[float(v) for v in line.split()] for line in root.find(f"table[@name='{name}']/tableData").text.strip().splitlines()])
        assert np.all(np.diff(data[:, 0]) > 0.0)
        rows[name] = data
    J, ct = rows["C_THRUST"].T
    _, cp = rows["C_POWER"].T
    assert J[-1] > 25.0 / (0.01 * D)               # measured 12377 > 7570
    tail = J > 10.0
    kt, kp = ct[tail] / J[tail] ** 2, cp[tail] / J[tail] ** 2
    print(f"C_T/J^2 {kt.min():+.5f}..{kt.max():+.5f}, C_P/J^2 {kp.min():+.5f}..{kp.max():+.5f} for J > 10")
    assert np.all((-0.035 < kt) & (kt < -0.028))   # measured -0.0317 to -0.0309
    assert np.all((-0.016 < kp) & (kp < -0.012))   # measured -0.0140 to -0.0136
    per3 = J <= 0.5867
    assert ct[per3][0] == 0.0836 and cp[per3][0] == 0.025 and ct[per3][-1] == -0.0001  # the PER3 rows are kept


def test_along_track_limits_in_figures_yaml_are_what_jsbsim_flies(heavy_rotor_dir):
    """figures.yaml's excess thrust and braking (derive_figures.py, point performance) against JSBSim:
    drag from do_trim(0) (T cos alpha in level flight), full-throttle and lowest steady thrust."""
    figures = yaml.safe_load((AIRCRAFT / MODEL / "figures.yaml").read_text())
    excess_fig = figures["excess_thrust_by_airspeed_mps2"]["value"]
    braking_fig = figures["braking_by_airspeed_mps2"]["value"]
    assert figures["excess_thrust_cruise_mps2"]["value"] == excess_fig[18]
    assert figures["braking_cruise_mps2"]["value"] == braking_fig[18]
    m = 3.364  # emptywt in skywalker_x8.xml
    ship = make_fdm()
    ship.run_ic()
    for V in (14, 18, 22, 25):
        fdm = make_fdm(heavy_rotor_dir)
        level_ic(fdm, float(V))
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        fdm.do_trim(0)
        drag = fdm["propulsion/engine/thrust-lbs"] * LBF * math.cos(fdm["aero/alpha-rad"])
        t_max = steady_thrust(ship, float(V), 1.0)[0]
        t_min = min(steady_thrust(ship, float(V), th)[0] for th in np.arange(0.20, 0.56, 0.02))
        excess, braking = (t_max - drag) / m, (drag - t_min) / m
        print(f"{V} m/s: JSBSim drag {drag:.2f} N, full thrust {t_max:.2f} N, lowest {t_min:+.2f} N: excess {excess:.2f} "
              f"(figures.yaml {excess_fig[V]}), braking {braking:.2f} (figures.yaml {braking_fig[V]}) m/s^2")
        assert excess == pytest.approx(excess_fig[V], abs=0.02)     # measured within 0.01 m/s^2
        assert braking == pytest.approx(braking_fig[V], abs=0.02)   # measured within 0.01 m/s^2
