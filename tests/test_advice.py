"""The designer's advice (planner/advice.py, `plan --advise`) is honest: the four missions issue
13 names as refused are refused, and the change the search found for each, applied to the
mission file, makes `plan` say flyable."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
import yaml

from nonstop_mav.mission import load_mission, parse_mission
from nonstop_mav.planner.advice import _knobs, search_advice
from nonstop_mav.planner.designer import make_orbit
from nonstop_mav.planner.plan import checked_plan, make_plan
from nonstop_mav.planner.report import LINE_HEAVY_SHARE, advice, format_table, line_weight_n, summary

ROOT = Path(__file__).resolve().parents[1]
RING8 = ROOT / "missions" / "set" / "ring8-stiff.yaml"


def edited(path: Path, keys: tuple[str, ...], value):
    """The mission of `path` with one YAML number changed, as a user would edit the file."""
    d = yaml.safe_load(path.read_text())
    e = copy.deepcopy(d)
    node = e
    for k in keys[:-1]:
        node = node[k]
    node[keys[-1]] = value
    return parse_mission(e)


@pytest.fixture(scope="module")
def ring8_stiffness_advice():
    """The search on the cheapest refused case (ring8-stiff plans in 2 s), stiffness alone."""
    plan = make_plan(load_mission(RING8))
    return plan, search_advice(plan, only=("cables.stiffness_n_per_m",))


def test_the_search_finds_a_line_that_flies_the_stiff_ring(ring8_stiffness_advice):
    plan, adv = ring8_stiffness_advice
    assert not plan.feasible
    (s,) = adv.suggestions
    print(adv.lines())
    assert s.field == "cables.stiffness_n_per_m" and s.from_value == 200.0
    assert 5.0 <= s.to_value <= 20.0  # measured 10 N/m (11.5 refused, 10.5 flyable; rounded out to 10)
    assert 0.0 < s.flyable_margin < 0.1  # measured +0.032 of its limit
    assert adv.plans <= 16  # measured 11 plans: ladder 100 .. 6.25, 3 bisections, the rounding, 2 stiffer
    # honest: the mission file with that one number changed is flyable
    p = make_plan(edited(RING8, ("cables", "stiffness_n_per_m"), s.to_value))
    assert p.feasible and p.report.worst[3] == pytest.approx(s.flyable_margin, abs=1e-12)
    # the stiffer direction (refused at 400 and 800 N/m, then stopped) is dropped once the field has advice
    assert [u.field for u in adv.unreachable] == []


def test_the_advice_reaches_the_table_and_the_json(ring8_stiffness_advice):
    plan, adv = ring8_stiffness_advice
    sm = summary(plan, adv)
    first = sm["advice"][0]
    assert set(first) >= {"field", "from", "to", "relative_change", "flyable_margin", "note"}
    assert first["field"] == "cables.stiffness_n_per_m" and first["from"] == 200.0 and first["to"] == adv.suggestions[0].to_value
    assert first["relative_change"] == pytest.approx(first["to"] / 200.0 - 1.0)
    assert any(a["field"] is None and "elastic element" in a["note"] for a in sm["advice"])  # the hints stay
    table = format_table(plan, adv)
    assert f"advice: cables.stiffness_n_per_m: 200 -> {adv.suggestions[0].to_value:.4g}" in table
    assert "plan then flyable with margin" in table
    assert "--advise" in format_table(plan)  # without the search the table says how to get it


def test_knobs_that_do_not_apply_are_said_so():
    """A rectangle is not a ring: the number of carriers is not searched, and the table says why."""
    _, skipped = _knobs(load_mission(ROOT / "missions" / "advice" / "rect4.yaml"))
    assert [f for f, _ in skipped] == ["number of carriers"]
    knobs, skipped = _knobs(load_mission(RING8))
    assert skipped == [] and {k.ladder for k in knobs if k.path == "number of carriers"} == {(9.0, 10.0, 11.0), (7.0, 6.0)}


# The four refused missions of issue 13, the change the full search (`plan --advise`) found for
# each, and the margin its confirmed plan had (measured, docs/history-planning.md): applied to the file, flyable.
CASES = [
    # ring8-stiff: 200 N/m lines; tension_max binding (-5.28 of its limit): the budget's 0.26 m
    # along a cable is 78 N on such a line. Advice: 200 -> 10 N/m (11.5 refused)
    ("set/ring8-stiff.yaml", ("tension_max", "tension_min"), ("cables", "stiffness_n_per_m"), 10.0, 0.032),
    # ring6 in 4.5 m/s: refused where the advice was searched (the load's slowest mode too slow,
    # -0.20), flown as given on the AVX2 kernels the package pins (+0.058, tension_min binding):
    # the designer's multi-start lands elsewhere (docs/history-planning.md). None: flyable as given. The advice then
    # found, 7 carriers on the same ring, still flies (+0.089 measured here, +0.163 there).
    ("advice/ring6-wind45.yaml", None, ("load", "attachments_frd_m"),
     [[round(1.2 * math.cos(2 * math.pi * i / 7), 6), round(1.2 * math.sin(2 * math.pi * i / 7), 6), 0.0] for i in range(7)], 0.089),
    # rect4: 1.6 m x 0.8 m; separation binding (-0.91) where the advice was searched, tension_max
    # (-0.0044) on the pinned AVX2 kernels. Advice: 5 -> 3.54 N/m (3.5 refused: the designer's
    # verdict is not monotone, docs/history-planning.md): +0.025 measured here (+0.028 there)
    ("advice/rect4.yaml", ("separation", "tension_max"), ("cables", "stiffness_n_per_m"), 3.54, 0.025),
    # rand3: braking binding (-0.53), the airspeed floor short by 7.0 m/s. Only much longer
    # lines reach it (the ideal world's massless lines): 120 -> 800 m (744 refused, -0.018; 783 flyable, +0.005)
    ("advice/rand3.yaml", ("braking",), ("cables", "length_m", "max"), 800.0, 0.016),
]


@pytest.mark.parametrize("path,binding,keys,value,margin", CASES, ids=[c[0] for c in CASES])
def test_the_recorded_advice_makes_the_refused_mission_flyable(path, binding, keys, value, margin):
    m = load_mission(ROOT / "missions" / path)
    refused = make_plan(m)
    if binding is None:
        assert refused.feasible
    else:
        assert not refused.feasible and refused.report.worst[0] in binding
    p = make_plan(edited(ROOT / "missions" / path, keys, value))
    print(path, refused.report.worst, p.report.worst)
    assert p.feasible
    assert 0.5 * margin < p.report.worst[3] < 2.0 * margin


def test_a_line_too_heavy_to_tow_is_named_not_the_load(n5_realistic_plan):
    """n5's flyable orbit checked with 12 g/m line (2 mm braid, 9.2 N on the longest carrier,
    2.4x its carrier's 3.9 N share of the load): refused on tension and thrust, and the advice
    names the line's weight and drag, not "a lighter load", which was all it said."""
    src = copy.deepcopy(n5_realistic_plan.mission.source)
    src["cables"]["line"].update(mass_kg_per_m=0.012, diameter_m=0.002)
    heavy = parse_mission(src)
    o = n5_realistic_plan.orbit
    plan = checked_plan(heavy, "fixed-wing", make_orbit(heavy, o.force, o.length_m, o.time_law, o.stretch_planned))
    assert not plan.feasible
    said = advice(plan)
    weight = line_weight_n(plan)
    assert weight.max() == pytest.approx(9.81 * (0.012 * (80 - 1.826) + 0.007 * 1.826), rel=1e-3)  # 80 m, of it a 1.83 m elastic
    assert any(f"a lighter or thinner line (each weighs up to {weight.max():.1f} N" in a for a in said), said
    assert not any("lighter load" in a for a in said), said
    # the shipped 0.3 mm line is light (0.04 N on 80 m): a refusal of the shipped mission keeps the load's advice
    assert line_weight_n(n5_realistic_plan).max() < LINE_HEAVY_SHARE * n5_realistic_plan.mission.load.mass_kg * 9.81 / 5
