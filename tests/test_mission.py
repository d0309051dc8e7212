"""Mission files: the shipped missions load, and every kind of bad input is one clear line."""

import copy
import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from nonstop_mav.errors import InputError
from nonstop_mav.mission import TrackingBudget, air_sigma_u_mps, air_sigmas_mps, load_mission, parse_mission, planning_height_m

ROOT = Path(__file__).resolve().parents[1]
BASE = yaml.safe_load((ROOT / "missions" / "n5.yaml").read_text())


def test_shipped_missions_load():
    m5 = load_mission(ROOT / "missions" / "n5.yaml")
    m10 = load_mission(ROOT / "missions" / "n10.yaml")
    assert m5.n == 5 and m10.n == 10
    assert m5.cables.length_range_m == (50.0, 80.0)  # shorter than n10's 60-120 m: missions/n5.yaml says why
    assert m5.aircraft.model == "skywalker_x8"
    # the day: a light breeze from the west and the turbulence it brings, in one field; the load feels the air
    for m, drag in ((m5, 0.05), (m10, 0.08)):
        np.testing.assert_array_equal(m.wind_ned_mps, [0.0, 3.0, 0.0])
        t = m.air.turbulence
        assert (t.model, t.severity, t.field) == ("dryden", "wind", "one")
        assert m.load.drag_area_m2 == drag and m.load_control
        # the budget from that air: sigma_u 0.28 m/s at the planning height (MIL-F-8785C), bank 3 + 7 sigma_u
        assert m.design.tracking_budget_source == "air"
        assert m.design.tracking_budget.bank_deg == pytest.approx(4.9, abs=0.1)
        assert m.design.tracking_budget.gust_mps == pytest.approx(1.1, abs=0.1)
    # The carrier mass comes from the JSBSim model when the mission does not give it.
    assert m5.aircraft.mass_kg == pytest.approx(3.364)  # skywalker_x8.xml's emptywt
    np.testing.assert_allclose(np.linalg.norm(m10.load.attachments_frd_m[:, :2], axis=1), 1.2, atol=1e-6)


def mutate(path: str, value=..., delete=False):
    d = copy.deepcopy(BASE)
    keys = path.split(".")
    node = d
    for k in keys[:-1]:
        node = node[k]
    if delete:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return d


CASES = [
    (mutate("load.mass_kg", delete=True), "load.mass_kg: missing"),
    (mutate("load.colour", "red"), "load.colour: unknown key"),
    (mutate("load.mass_kg", -2.0), "load.mass_kg: must be >= 0.001, got -2.0"),
    (mutate("load.mass_kg", 1e300), "load.mass_kg: must be <= 1000.0, got 1e+300"),
    (mutate("cables.stiffness_n_per_m", 1e300), "cables.stiffness_n_per_m: must be <= 100000000.0, got 1e+300"),
    (mutate("aircraft.airspeed_min_mps", 3), "aircraft.airspeed_min_mps: must be above the model's stall speed, 9.31 m/s"),
    (mutate("name", "../../escaped"), "name: must be a plain name"),
    (mutate("cables.rest_length", "pretensioned"), "cables.rest_length: pretensioned is only for method paper"),
    (mutate("load.position_ned_m", [0, 0, -30000]), "load.position_ned_m: must lie within 100 km of the origin and 10 km above it"),
    (mutate("load.mass_kg", "heavy"), "load.mass_kg: must be a number, got the string 'heavy'"),
    (mutate("load.mass_kg", True), "load.mass_kg: must be a number, got a boolean (True)"),
    (mutate("seed", 1.5), "seed: must be an integer, got 1.5"),
    (mutate("load.attachments_frd_m", [[1, 0, 0], [0, 1, 0]]), "load.attachments_frd_m: at least 3 attachments are needed to hold a rigid load still, got 2"),
    (mutate("load.attachments_frd_m", [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]]), "load.attachments_frd_m: grasp matrix G has rank 5 < 6: all attachment points lie on one line"),
    (mutate("load.attachments_frd_m", [[1, 0, 0], [0, 1], [0, 0, 1]]), "load.attachments_frd_m[1]: must be a list of 3 numbers, got a list of 2"),
    (mutate("load.position_ned_m", [0, 0, 5]), "load.position_ned_m: the load must be held above the ground (NED z < 0), got z = 5"),
    (mutate("load.inertia_kgm2", [0.1, 0.1, -0.1]), "load.inertia_kgm2: must be positive definite"),
    (mutate("load.inertia_kgm2", [0.01, 0.01, 1.0]), "load.inertia_kgm2: violates the triangle inequality"),
    (mutate("cables.length_m", [60, 60, 60]), "cables.length_m: has 3 lengths but the load has 5 attachments"),
    (mutate("cables.length_m", {"min": 90, "max": 60}), "cables.length_m: min (90) must not exceed max (60)"),
    (mutate("cables.length_m", -10), "cables.length_m: must be > 0, got -10"),
    (mutate("cables.stiffness_n_per_m", 0), "cables.stiffness_n_per_m: must be >= 0.001, got 0"),
    (mutate("aircraft.airspeed_min_mps", 30), "aircraft.airspeed_min_mps: must be below airspeed_max_mps (30 >= 25)"),
    (mutate("aircraft.model", "cessna_9000"), "aircraft.model: no aircraft model 'cessna_9000' on the aircraft search path (available: skywalker_x8; searched "),
    (mutate("aircraft.bank_max_deg", 85), "aircraft.bank_max_deg: must be < 80, got 85"),
    (mutate("aircraft.tension_min_n", 20), "aircraft.tension_min_n: must be below tension_max_n (20 >= 14)"),
    (mutate("aircraft.separation_min_m", delete=True), "aircraft.separation_min_m: missing"),
    (mutate("wind.ned_mps", [0, 40, 0]), "wind.ned_mps: a 40.0 m/s wind is beyond any small fixed-wing carrier"),
    (mutate("wind", {"north_mps": 3}), "wind.north_mps: unknown key (expected one of: ned_mps)"),
    (mutate("design.method", "magic"), "design.method: must be one of fixed-wing, paper, got 'magic'"),
    (mutate("design.period_s", 6.28), "design.period_s: only for method paper"),
    (mutate("cables.rest_length", "short"), "cables.rest_length: must be one of given, pretensioned, got 'short'"),
    (mutate("aircraft.propulsion_reserve", 1.0), "aircraft.propulsion_reserve: must be < 1, got 1.0"),
    (mutate("aircraft.braking_max_mps2", {14: 1.0, 25: -2}), "aircraft.braking_max_mps2: every airspeed and every limit must be finite and > 0"),
    (mutate("aircraft.excess_thrust_max_mps2", {"fast": 1.0}), "aircraft.excess_thrust_max_mps2: must map airspeeds (m/s) to limits"),
    (mutate("aircraft.excess_thrust_max_mps2", "lots"), "aircraft.excess_thrust_max_mps2: must be a number, got the string 'lots'"),
    (mutate("flight.setpoint_rate_hz", 0), "flight.setpoint_rate_hz: must be > 0, got 0"),
    (mutate("flight.carriers", ["udp:127.0.0.1:1"]), "flight.carriers: has 1 entries but the load has 5 attachments"),
    (mutate("origin.lat_deg", 123.0), "origin.lat_deg: must be <= 90, got 123.0"),
    (mutate("name", delete=True), "name: missing"),
    (mutate("design.tracking_budget", {"along_cable_m": -0.1}), "design.tracking_budget.along_cable_m: must be >= 0, got -0.1"),
    (mutate("design.tracking_budget", {"along_m": 0.1}), "design.tracking_budget.along_m: unknown key"),
    (mutate("design.tracking_budget", "loose"), "design.tracking_budget: must be a mapping or 'nominal', got the string 'loose'"),
    (mutate("load.drag_area_m2", 100), "load.drag_area_m2: must be <= 2, got 100"),
    (mutate("air", {"turbulence": {"severity": "light", "wind_at_20ft_mps": 2}}),
     "air.turbulence: names its intensity twice: severity 'light' and wind_at_20ft_mps 2 (give one)"),
    (mutate("load.attachments_frd_m", [[2 * np.cos(a), 2 * np.sin(a), 0.0] for a in np.linspace(0, 6.2, 100)]),
     "load.attachments_frd_m: at most 99 carriers: MAVLink system ids 1 to 99 are the carriers', 100 the load's; got 100"),
]


@pytest.mark.parametrize("data,line", CASES, ids=[c[1].split(":")[0] + "-" + str(i) for i, c in enumerate(CASES)])
def test_each_bad_field_gives_its_own_line(data, line):
    with pytest.raises(InputError) as e:
        parse_mission(data)
    assert any(x.startswith(line) for x in e.value.lines), e.value.lines
    assert all("\n" not in x for x in e.value.lines)


def test_all_problems_are_reported_together():
    d = mutate("load.mass_kg", -1)
    d["aircraft"]["bank_max_deg"] = "steep"
    with pytest.raises(InputError) as e:
        parse_mission(d)
    assert len(e.value.lines) == 2


def test_not_a_mapping_and_bad_yaml(tmp_path):
    with pytest.raises(InputError, match="must be a mapping"):
        parse_mission([1, 2, 3])
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: n5\nload: [1, 2\n")
    with pytest.raises(InputError, match=r"bad.yaml: not valid YAML at line \d+"):
        load_mission(bad)
    with pytest.raises(InputError, match="no such mission file"):
        load_mission(tmp_path / "missing.yaml")
    with pytest.raises(InputError, match="is a directory, not a mission file"):
        load_mission(tmp_path)


def test_a_key_given_twice_is_refused_with_its_line(tmp_path):
    """PyYAML keeps the last of two equal keys without a word: a second `mass_kg` would fly."""
    text = (ROOT / "missions" / "n5.yaml").read_text()
    twice = tmp_path / "twice.yaml"
    twice.write_text(text + "\nseed: 99\n")  # n5.yaml gives its seed already
    line = len(text.splitlines()) + 2
    with pytest.raises(InputError, match=rf"twice.yaml: not valid YAML at line {line}, column 1: the key 'seed' is given twice"):
        load_mission(twice)
    merged = tmp_path / "merged.yaml"  # a YAML merge key's values may be overridden: that is no key given twice
    merged.write_text(text.replace("load:", "base: &b {x: 1}\nother: {<<: *b, x: 2}\nload:", 1))
    with pytest.raises(InputError, match="other: unknown") as e:
        load_mission(merged)
    assert "given twice" not in str(e.value)


def test_thrust_limits_come_from_the_model_over_airspeed():
    """Absent from the mission, the along-track limits are the model's figures (figures.yaml:
    excess 4.79 .. 0.88, braking 1.31 .. 3.05 m/s^2 from 14 to 25 m/s) less the 45 % reserve; a
    number is a flat limit, a mapping a curve of one's own."""
    m = load_mission(ROOT / "missions" / "n5.yaml")
    ac = m.aircraft
    assert ac.propulsion_reserve == 0.45
    np.testing.assert_allclose(ac.excess_thrust_max_mps2.at(np.array([14.0, 18.0, 25.0])), 0.55 * np.array([4.79, 3.55, 0.88]), atol=0.004)
    np.testing.assert_allclose(ac.braking_max_mps2.at(np.array([14.0, 18.0, 25.0])), 0.55 * np.array([1.31, 1.75, 3.05]), atol=0.004)
    assert ac.braking_max_mps2.at(40.0) == pytest.approx(ac.braking_max_mps2.at(25.0))  # held beyond the figures
    d = mutate("aircraft.excess_thrust_max_mps2", 2.5)
    d["aircraft"]["braking_max_mps2"] = {14: 1.0, 20: 1.5, 25: 2.0}
    ac = parse_mission(d).aircraft
    assert ac.excess_thrust_max_mps2.at(14.0) == ac.excess_thrust_max_mps2.at(25.0) == 2.5
    assert ac.braking_max_mps2.at(20.0) == pytest.approx(1.5)


def test_a_model_without_a_braking_figure_is_said_once(monkeypatch):
    """A model whose figures.yaml states no braking, with none in the mission: one line naming the
    key (the limit and the whole figure a vertical gust draws on come from one reading)."""
    import nonstop_mav.mission.bodies as bodies
    real = bodies.model_figures
    monkeypatch.setattr(bodies, "model_figures", lambda model: dataclasses.replace(real(model), braking_by_airspeed_mps2=()))
    with pytest.raises(InputError) as e:
        parse_mission(BASE)
    assert e.value.lines == ["aircraft.braking_max_mps2: missing, and the aircraft model states no braking_by_airspeed_mps2 "
                             "in its figures.yaml"]


def test_the_tracking_budget_key():
    # by default the air's (TrackingBudget.of_air at the planning height), the values given over it
    m = parse_mission(BASE)
    air = TrackingBudget.of_air(*air_sigmas_mps(m.air, m.wind_ned_mps, planning_height_m(m.load, m.cables)))
    assert m.design.tracking_budget == air and m.design.tracking_budget_source == "air"
    assert air.bank_deg > TrackingBudget().bank_deg and air.gust_mps > 0.0  # the breeze's gusts cost bank and airspeed room
    m = parse_mission(mutate("design.tracking_budget", {"along_cable_m": 0.1, "bank_deg": 0}))
    assert m.design.tracking_budget == dataclasses.replace(air, along_cable_m=0.1, bank_deg=0.0)
    assert m.design.tracking_budget_source == "mission"
    assert parse_mission(mutate("design.tracking_budget", "nominal")).design.tracking_budget == TrackingBudget.nominal()
    # calm air: no turbulence, the calm budget
    calm = parse_mission(mutate("wind", {"ned_mps": [0, 0, 0]})).design.tracking_budget
    assert calm == TrackingBudget.of_air(0.0) == TrackingBudget()


def test_paper_mission_period_keys():
    d = yaml.safe_load((ROOT / "missions" / "paper-n5.yaml").read_text())
    assert load_mission(ROOT / "missions" / "paper-n5.yaml").design.period_s is None  # the paper's 2 pi s
    for value, expect in ((12.5, 12.5), ("airspeed", "airspeed")):
        d["design"]["period_s"] = value
        assert parse_mission(d).design.period_s == expect
    d["design"]["period_s"] = "slow"
    with pytest.raises(InputError, match="design.period_s: must be a number of seconds or 'airspeed', got the string 'slow'"):
        parse_mission(d)
    d["design"]["period_s"] = -1
    with pytest.raises(InputError, match="design.period_s: must be > 0, got -1"):
        parse_mission(d)


def test_a_binary_mission_file_is_one_line_exit_2(tmp_path):
    f = tmp_path / "m.yaml"
    f.write_bytes(b"name: n5\n\xff\xfe\x00binary\x89PNG")
    r = subprocess.run([sys.executable, "-m", "nonstop_mav", "plan", str(f)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == f"nonstop-mav: error: {f}: not a mission file (byte 9 is not UTF-8)"


def test_reading_a_mission_needs_no_jsbsim_runtime():
    """The mission checks its aircraft model from the model files alone: with the jsbsim module
    made unimportable (any `import jsbsim` raises ImportError), missions still load, the carrier
    mass still comes from the model, and the JSBSim boundary module was never imported."""
    code = ("import sys; sys.modules['jsbsim'] = None\n"
            "from nonstop_mav.mission import load_mission\n"
            f"m = load_mission({str(ROOT / 'missions' / 'n5.yaml')!r})\n"
            "print(m.aircraft.mass_kg, 'nonstop_mav.carriers.jsbsim_aircraft' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["3.364", "False"]


def test_turbulence_model_none_is_calm_air():
    """`air.turbulence.model: none` (a value of the model, not the section switched off) is calm
    air, as `turbulence: none` is: no sigma for the budget, none for the prediction."""
    m = parse_mission(mutate("air", {"turbulence": {"model": "none"}}))
    assert m.air.turbulence.model == "none"
    assert air_sigma_u_mps(m.air, m.wind_ned_mps, 90.0) == 0.0 and m.design.tracking_budget == TrackingBudget.of_air(0.0)


def test_a_bare_off_for_the_ground_station_and_signing_means_off():
    """`flight: {gcs: off, signing: off}`: YAML reads a bare off as false; the user means off (no
    ground-station link, no signing), as the quoted string says."""
    for off in (False, "off"):
        d = mutate("flight", {"duration_s": 20, "gcs": off, "signing": off})
        f = parse_mission(d).flight
        assert f.gcs is None and f.signing == "off"
    with pytest.raises(InputError, match="flight.signing: must be a non-empty string, got a boolean"):
        parse_mission(mutate("flight", {"signing": True}))
