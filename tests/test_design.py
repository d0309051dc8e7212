"""The designer: structured Jacobian, the even-ring closed form, determinism, shipped missions."""

import copy
import dataclasses
import hashlib
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harness import ideal_mission, ideal_yaml

from nonstop_mav.errors import InputError
from nonstop_mav.mission import parse_mission
from nonstop_mav.paper.geometry import gravity_wrench, make_grasp
from nonstop_mav.paper.linear import ring_attachments
from nonstop_mav.paper.periodic import TrigSeries
from nonstop_mav.paper.verify import verify_forces
from nonstop_mav.planner.constraints import check_orbit
from nonstop_mav.planner.designer import _rest_lengths, _seeds, _setup, design_fixed_wing, design_paper, make_orbit
from nonstop_mav.planner import designer
from nonstop_mav.planner.kinematics import TimeLaw
from nonstop_mav.planner.lines import with_line_shape
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.planner.plan_file import load_plan, save_plan
from nonstop_mav.planner.problem import DesignProblem
from nonstop_mav.planner.report import summary

ROOT = Path(__file__).resolve().parents[1]
N10 = ideal_yaml(ROOT / "missions" / "n10.yaml")


def ring_mission(n, mass, **design):
    """A ring of n attachments under a load of `mass` in calm air (the closed forms are of still air)."""
    d = copy.deepcopy(N10)
    d["load"]["attachments_frd_m"] = ring_attachments(n).tolist()
    d["load"]["mass_kg"] = mass
    d["wind"] = {"ned_mps": [0, 0, 0]}
    d["design"].update(design)
    return parse_mission(d)


@pytest.mark.parametrize("with_ratio, with_lines", [(False, False), (True, False), (True, True)])
def test_structured_jacobian_matches_finite_differences(with_ratio, with_lines):
    m = ideal_mission(ROOT / "missions" / "n5.yaml")
    grasp, w = _setup(m)
    p = DesignProblem(m, grasp, w, 2, 2, 16)
    p.ratio_max = 1.2 if with_ratio else None
    if with_lines:  # the designer's rounds with lines: frozen hook offsets (m) and line pull (N), smooth in phase
        c, sn = np.cos(p.s)[:, None, None], np.sin(p.s)[:, None, None]
        amp = np.random.default_rng(1).normal(size=(2, m.n, 3))
        p.line_correction = (5.0 * (amp[0] * c + amp[1] * sn), 5.0 * (amp[1] * c - amp[0] * sn),
                             -5.0 * (amp[0] * c + amp[1] * sn), 0.5 * (amp[0] * sn - amp[1] * c))
    name, lam, tau0 = _seeds(p, _rest_lengths(m))[0]
    x = p.pack(lam, _rest_lengths(m), tau0, np.array([0.05, -0.03, 0.02, 0.01]))
    x = x + 1e-3 * np.random.default_rng(0).normal(size=x.shape)
    val, J = p.aggregated_and_jacobian(x)
    h = 1e-7
    g = p.aggregated(np.vstack([x, x + h * np.eye(p.dim)]))
    np.testing.assert_array_equal(val, g[0])
    Jfd = ((g[1:] - g[0]) / h).T
    # measured 1.6e-5 at most (with the ratio): the structured Jacobian's own forward steps (1e-6 W
    # on the forces, 1e-4 m on the lengths) and this check's; central differences leave 1.8e-5
    assert np.abs(J - Jfd).max() <= 3e-5 * np.abs(Jfd).max()


def counter_rotating_ring(m, h, vA, vB, LA, V):
    """The exact family on an even ring (docs/design.md): two interleaved groups turning in
    opposite directions on cones of different height, equal horizontal tension, each carrier
    on a horizontal circle at constant speed. Cable lengths make both groups equally fast."""
    n, b = m.n, m.load.attachments_frd_m
    th = np.arctan2(b[:, 1], b[:, 0])
    A = np.arange(n) % 2 == 0
    sig = np.where(A, 1.0, -1.0)
    coef = np.zeros((3, n, 3))
    coef[0, :, 2] = -np.where(A, vA, vB)
    coef[1, :, 0], coef[1, :, 1] = h * np.cos(th), h * np.sin(th)
    coef[2, :, 0], coef[2, :, 1] = -sig * h * np.sin(th), sig * h * np.cos(th)
    k = m.cables.stiffness_n_per_m
    TA, TB = np.hypot(h, vA), np.hypot(h, vB)
    ellA = LA + TA / k
    LB = ellA * TB / TA - TB / k  # same stretched length per unit tension: same speed
    omega = V / (ellA * h / TA)
    return make_orbit(m, TrigSeries(coef), np.where(A, LA, LB), TimeLaw.uniform(2 * np.pi / omega), stretch_planned=True)


def test_even_ring_closed_form_and_the_designer_is_at_least_as_good():
    m = ring_mission(10, 4.0, tilt_sensitivity_max_deg_per_m=60.0)
    W = m.load.mass_kg * 9.80665 / (m.n / 2)
    cf = counter_rotating_ring(m, h=8.0, vA=0.4 * W, vB=0.6 * W, LA=80.0, V=18.0)
    # The closed form: wrench exact, constant speed and bank, level circles, two heights.
    grasp = make_grasp(m.load.attachments_frd_m)
    p1 = verify_forces(grasp, gravity_wrench(m.load.mass_kg), cf.force)
    assert p1.wrench_residual_bound < 1e-12 and p1.tension_min_lower_n > 0 and p1.bearing_rate_min_lower > 0
    kin = cf.at_phase(np.linspace(0, 2 * np.pi, 181))
    assert np.ptp(kin.airspeed_mps) < 1e-9 and abs(kin.airspeed_mps[0, 0] - 18.0) < 1e-9
    assert np.ptp(kin.bank_rad, axis=0).max() < 1e-9
    assert np.abs(kin.flight_path_rad).max() < 1e-9
    heights = -kin.pos_ned_m[0, :, 2]
    assert heights[1] - heights[0] > 10.0  # the upper group flies clear of the lower one
    cf_report = check_orbit(cf, m.aircraft, m.load, 60.0)
    # Twice per orbit (s = 0, pi) every cable points radially: the load has no yaw stiffness
    # from cable stretch there, so the family is a poor plan for the load at any stiffness.
    assert cf_report.margin["load_tilt_sensitivity"].min() < 0

    d = design_fixed_wing(m)
    ex = d.report.extremes
    assert d.report.feasible
    assert ex["airspeed_max_mps"].max() / ex["airspeed_min_mps"].min() <= 1.01  # constant speed found
    aircraft = ["airspeed_min", "airspeed_max", "bank", "flight_path_angle", "tension_min", "tension_max"]
    # the designer's margins are inside the mission's tracking budget: compare like with like
    cf_budget = check_orbit(cf, m.aircraft, m.load, 60.0, m.design.tracking_budget, m.flight.safety)
    worst_cf = min(cf_budget.normalized[c].min() for c in aircraft)
    worst_d = min(d.report.normalized[c].min() for c in aircraft)
    assert worst_d >= worst_cf - 1e-3


@pytest.fixture(scope="module")
def n5_plan(n5_ideal_plan):
    return n5_ideal_plan


def test_n5_is_flyable_and_the_paper_method_is_not(n5_plan):
    sm = summary(n5_plan)
    assert sm["feasible"] and sm["violations"] == []
    assert all(v > 0 for c in sm["carriers"] for v in c["margins"].values())
    assert sm["speed_ratio"] <= 1.2  # the designer's target (SPEED_RATIO_TARGET); measured 1.039
    assert sm["wrench_residual"] < 1e-12
    m = ideal_mission(ROOT / "missions" / "n5.yaml")
    paper = design_paper(m)
    assert not paper.report.feasible
    lines = paper.report.violations()
    assert lines and all(" on carrier " in ln and "violated by" in ln for ln in lines)


def test_plan_is_deterministic_and_round_trips_bit_for_bit(n5_plan, tmp_path):
    again = make_plan(n5_plan.mission)
    assert np.array_equal(again.orbit.force.coef, n5_plan.orbit.force.coef)
    assert np.array_equal(again.orbit.length_m, n5_plan.orbit.length_m)
    assert np.array_equal(again.orbit.time_law.tau.coef, n5_plan.orbit.time_law.tau.coef)
    save_plan(n5_plan, tmp_path / "plan.json")
    back = load_plan(tmp_path / "plan.json")
    t = np.linspace(0, 3 * n5_plan.orbit.period_s, 50)
    a, b = n5_plan.orbit.at_time(t), back.orbit.at_time(t)
    assert np.array_equal(a.pos_ned_m, b.pos_ned_m) and np.array_equal(a.acc_ned_mps2, b.acc_ned_mps2)
    assert back.feasible == n5_plan.feasible
    assert back.plan_time_s is None  # a file keeps no wall time: read back, none is claimed
    # the designer's rounds with the lines in the loop survive the file (they read 0 before)
    rounds = [{"trust_radius": 0.05, "margin": -0.0123, "kept": True}, {"trust_radius": 0.075, "margin": -0.02, "kept": False}]
    save_plan(dataclasses.replace(n5_plan, info={**(n5_plan.info or {}), "line_rounds": rounds}), tmp_path / "rounds.json")
    assert load_plan(tmp_path / "rounds.json").info["line_rounds"] == rounds


def test_infeasible_mission_names_the_binding_constraint():
    m = ring_mission(4, 4.0)
    d = copy.deepcopy(m.source)
    d["aircraft"]["tension_max_n"] = 8.0  # four carriers cannot lift 39 N with 8 N cables
    d["aircraft"]["tension_min_n"] = 1.0
    plan = make_plan(parse_mission(d))
    assert not plan.feasible
    sm = summary(plan)
    b = sm["binding"]
    assert b["margin"] < 0 and 0 <= b["carrier"] < 4 and b["unit"]
    # Each carrier must pull at least m g / 4 = 9.8 N vertically: tension_max is violated
    # whatever the orbit, and the report says by how much.
    tv = [v for v in sm["violations"] if v.startswith("tension_max on carrier")]
    assert tv and all("violated by" in v and v.split("violated by ")[1].split()[1] == "N" for v in tv)
    worst_T = max(c["tension_n"]["max"] for c in sm["carriers"])
    assert worst_T > 9.8


PLAN_HASH = """
import hashlib, json, sys
from threadpoolctl import threadpool_info
from nonstop_mav.mission import load_mission
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.planner.plan_file import save_plan
pools = sorted({{i["num_threads"] for i in threadpool_info()}})
p = make_plan(load_mission({mission!r}, "ideal")) if sys.argv[1] == "plan" else None
if p is not None:
    save_plan(p, sys.argv[2])
print(json.dumps({{"pools": pools, "hash": p and hashlib.sha256(p.orbit.force.coef.tobytes() + p.orbit.time_law.tau.coef.tobytes()
                                                        + p.orbit.length_m.tobytes()).hexdigest()}}))
"""


def plan_hash(p) -> str:
    return hashlib.sha256(p.orbit.force.coef.tobytes() + p.orbit.time_law.tau.coef.tobytes() + p.orbit.length_m.tobytes()).hexdigest()


def test_plans_are_bit_identical_whatever_the_blas_thread_settings(n5_ideal_plan, tmp_path):
    """The package pins the BLAS/OpenMP pools to one thread on import. Unpinned, the n5 plan's
    speed ratio differs in the 4th digit between one and two OpenBLAS threads (measured 1.039467
    against 1.039583); pinned, every environment setting leaves every pool at one thread, and a
    plan made with two threads asked for has the bits of this process's plan, and its plan file
    the bytes of this one's (the file keeps no wall time)."""
    code = PLAN_HASH.format(mission=str(ROOT / "missions" / "n5.yaml"))
    save_plan(n5_ideal_plan, tmp_path / "here.json")
    for threads in (None, "1", "2"):
        env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
        if threads is not None:
            env.update(OPENBLAS_NUM_THREADS=threads, OMP_NUM_THREADS=threads, MKL_NUM_THREADS=threads)
        r = subprocess.run([sys.executable, "-c", code, "plan" if threads == "2" else "pools", str(tmp_path / "there.json")],
                           capture_output=True, text=True, timeout=300, env=env)
        assert r.returncode == 0, r.stderr
        out = json.loads(r.stdout)
        assert out["pools"] == [1], (threads, out)
        if threads == "2":
            assert out["hash"] == plan_hash(n5_ideal_plan)
            assert (tmp_path / "there.json").read_bytes() == (tmp_path / "here.json").read_bytes()


KERNELS = """
import warnings, sys
warnings.simplefilter("always")
with warnings.catch_warnings(record=True) as said:
    if sys.argv[1] == "numpy-first":
        import numpy
    import nonstop_mav
print(int(nonstop_mav.avx512_kernels_in_use()), sum("imported before nonstop_mav" in str(w.message) for w in said))
"""


def test_the_cpu_kernels_are_pinned_or_their_loss_is_said():
    """Imported first, the package turns numpy's AVX-512 kernels off, and says nothing; after
    numpy, it cannot, and warns exactly when they are in use (this machine has AVX-512: both)."""
    env = {k: v for k, v in os.environ.items() if k not in ("NPY_DISABLE_CPU_FEATURES", "OPENBLAS_CORETYPE")}
    seen = {}
    for order in ("package-first", "numpy-first"):
        r = subprocess.run([sys.executable, "-c", KERNELS, order], capture_output=True, text=True, timeout=120, env=env)
        assert r.returncode == 0, r.stderr
        seen[order] = tuple(int(x) for x in r.stdout.split())
    assert seen["package-first"] == (0, 0)
    in_use, warned = seen["numpy-first"]
    assert warned == in_use  # warned iff the kernels are the AVX-512 ones
    cpuinfo = Path("/proc/cpuinfo")
    if platform.machine().lower() in ("x86_64", "amd64") and cpuinfo.is_file() and "avx512f" in cpuinfo.read_text():
        assert in_use == 1


def test_a_plan_file_keeps_its_lines_shape_and_refuses_one_that_does_not_fit(tmp_path, monkeypatch, n5_realistic_plan):
    """A realistic plan's lines are solved once, by the designer: the file keeps the hook offsets'
    series, and loading it solves the lines once to check it (n5: 0.4 s instead of 4.0 s, the
    streamer and every campaign run load one) and gives the same orbit bit for bit. Offsets that
    do not fit the embedded mission's lines are refused with one line; a file without them (as
    written before) is solved again, to the same orbit."""
    plan = n5_realistic_plan
    assert plan.orbit.line is not None
    save_plan(plan, tmp_path / "plan.json")
    data = json.loads((tmp_path / "plan.json").read_text())
    assert np.array_equal(np.array(data["orbit"]["line_offset_coef_m"]), plan.orbit.line.offset.coef)
    t = np.linspace(0, plan.orbit.period_s, 41)

    def same(back):
        a, b = plan.orbit.at_time(t), back.orbit.at_time(t)
        s = plan.orbit.time_law.phase_of_time(t)
        return (np.array_equal(a.pos_ned_m, b.pos_ned_m) and np.array_equal(a.acc_ned_mps2, b.acc_ned_mps2)
                and np.array_equal(plan.orbit.line.hook_force(s), back.orbit.line.hook_force(s))
                and back.orbit.line.residual_m == plan.orbit.line.residual_m)

    solved = []
    monkeypatch.setattr(designer, "with_line_shape", lambda *a, **k: solved.append(1) or with_line_shape(*a, **k))
    assert same(load_plan(tmp_path / "plan.json")) and solved == []  # the stored shape, checked, not solved again
    bad = json.loads(json.dumps(data))
    bad["orbit"]["line_offset_coef_m"][1][2][0] += 0.5  # half a metre on one harmonic of carrier 2
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(InputError) as e:
        load_plan(tmp_path / "bad.json")
    assert len(e.value.lines) == 1 and "orbit.line_offset_coef_m does not fit" in e.value.lines[0]
    old = json.loads(json.dumps(data))
    del old["orbit"]["line_offset_coef_m"], old["orbit"]["line_residual_m"]
    (tmp_path / "old.json").write_text(json.dumps(old))
    assert same(load_plan(tmp_path / "old.json")) and solved == [1]
