"""Shared fixtures, and how the suite runs on several cores.

Two tiers, both run by CI (.ci/run) and named in README.md:

    python -m pytest -q -n 2 -m "not realtime"   # every test but the wallclock group's
    python -m pytest -q -m realtime              # the wallclock group, one test at a time

The wallclock group's tests (marked `realtime` here) hold what happens on the wall clock and
mostly wait for it: alone they take 4 min 19 s to 4 min 42 s and 2.5 CPU minutes; beside the
other tests the whole suite in one run used 1.5 of two cores and took 8 min 38 s to 8 min 46 s,
the 528 others alone 5 min 34 s to 5 min 55 s (2026-12-25, this 2-core machine). `python -m pytest -q
-n 2` still runs everything at once (pytest-xdist, `--dist loadgroup --no-loadscope-reorder` in
pyproject.toml): the worker that takes the wallclock group runs it first at normal priority,
every other test runs at nice 10 (pytest_runtest_setup below). A test marked
`xdist_group(NAME)` runs on the same worker as every other test of that group, one after
another:

- "wallclock": the flights in real time (or 2-3x) and the campaigns flown by two local Dask
  workers. Their assertions hold what happens to the wall clock (a silent streamer seen within
  2 s, a link lost and regained inside its window, a stream paced at 3x, a new streamer taking
  over mid-flight, a 10^5-run campaign stopping within 8 s, a wind replan ready before its
  switch), which holds only while their
  processes find a core free. One after another, each has at most one other test beside it, and
  every other test takes at most about one core.
- the tests sharing an expensive module-scoped fixture (SHARED below): their worker computes it
  once, where two workers would each compute it.

The workers take the groups and tests in the order of `pytest_collection_modifyitems` below
(the longest first, so that no long test is left for the end); a plain `python -m pytest`
keeps the files' order.
"""

import nonstop_mav  # noqa: F401 - first: it pins numpy's and OpenBLAS's CPU kernels before numpy loads

import fcntl
import os
from pathlib import Path

import pytest

from harness import ideal_mission

from nonstop_mav.mission import load_mission
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.planner.plan_file import load_plan, save_plan

N5_FILE = Path(__file__).resolve().parents[1] / "missions" / "n5.yaml"

WALLCLOCK = "wallclock"

SHARED = {  # (test file, module-scoped fixture): its group (seconds of CPU it costs, serial, measured)
    ("test_advice.py", "ring8_stiffness_advice"): "test_advice.py::ring8_stiffness_advice",  # 17 s
    ("test_air.py", "jsbsim_records"): "test_air.py::jsbsim_records",  # 5 s
    ("test_campaign.py", "small_sweep"): WALLCLOCK,  # a sweep on two local workers, 9 s and more
    ("test_estimator.py", "flights"): "test_estimator.py::flights",  # 3 s
    ("test_install.py", "installed"): "test_install.py::installed",  # 10 s
    ("test_links.py", "baseline"): "test_links.py::baseline",  # 10 s
    ("test_route.py", "route_plan"): "test_route.py::route_plan",  # 6 s
    ("test_sim.py", "paper_runs"): "test_sim.py::paper_runs",  # 32 s
    ("test_sim.py", "n5_jsbsim"): "test_sim.py::n5_jsbsim",  # 8 s
    ("test_wind.py", "replanned"): "test_wind.py::replanned",
    ("test_x8_stock_jsbsim.py", "heavy_rotor_dir"): "test_x8_stock_jsbsim.py::heavy_rotor_dir",
}

FIRST = (  # the longest tests (or groups) outside the wallclock group, longest first (CPU s, serial, measured)
    "test_route.py::test_the_route_flies_over_mavlink_with_jsbsim_carriers",  # 34 s and 30 s
    "test_sim.py::test_the_paper_mission_holds_the_load_as_the_paper_says",  # its group 35 s
    "test_load_control.py::test_the_team_holds_the_load_in_closed_loop_over_the_loads_own_link",  # 29 s
    "test_world.py::test_in_wind_the_lines_in_the_loop_make_the_plan_flyable_and_it_holds_the_load",  # 26 s
    "test_links.py::test_baseline_is_a_clean_flight",  # its group 41 s
    "test_route.py::test_the_route_is_planned_flyable_and_its_targets_are_consistent",  # its group 35 s
    "test_install.py::test_the_installed_package_is_the_wheels_and_ships_its_models",  # its group 29 s
    "test_load_control.py::test_the_loop_survives_a_lossy_late_load_link_that_drops_and_comes_back",  # 22 s
    "test_design.py::test_plans_are_bit_identical_whatever_the_blas_thread_settings",  # 20 s
    "test_advice.py::test_the_recorded_advice_makes_the_refused_mission_flyable",  # 35 s in all
    "test_links.py::test_after_the_hold_the_team_lowers_the_load_together",  # 20 s
    "test_advice.py::test_the_search_finds_a_line_that_flies_the_stiff_ring",  # its group 18 s
    "test_plan_tracking.py::",  # 17 s
    "test_route.py::test_speed_max_is_a_route_whose_ramps_the_check_certifies",  # 16 s
    "test_cli_plan.py::test_plan_table_and_paper_method_not_flyable",  # 16 s
    "test_campaign.py::test_an_interrupted_sweep_resumes_from_what_is_stored",  # 15 s
    "test_campaign.py::test_a_sweep_on_a_running_scheduler_as_the_readme_starts_one",  # 13 s
    "test_load_control.py::test_a_heavier_payload_sags_the_load_as_the_plans_stiffness_says_and_the_loop_lifts_it",  # 12 s
    "test_sim.py::test_n5_with_jsbsim_carriers_holds_the_load",  # its group 12 s
    "test_load_control.py::test_the_modelled_delay_margin_separates_converging_from_growing_flights",  # 12 s
    "test_sim.py::test_medium_lines_in_wind_keep_the_plans_promise",  # 12 s
    "test_campaign.py::test_a_run_draws_its_sensors_model_error_and_turbulence_and_flies_them",  # 11 s
    "test_sitl.py::",  # 58 s in all
    "test_verify.py::test_a_random_A_solves_problem1_almost_surely",  # 10 s
    "test_cli_plan.py::test_plan_json_and_out_for_n10",  # 10 s
    "test_design.py::test_even_ring_closed_form_and_the_designer_is_at_least_as_good",  # 9 s
)


def _wallclock(item) -> bool:
    mark = item.get_closest_marker("xdist_group")
    return mark is not None and bool(mark.args) and mark.args[0] == WALLCLOCK


@pytest.hookimpl(tryfirst=True)  # before `-m` selects: the realtime mark is given here
def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            for name in item.fixturenames:
                group = SHARED.get((item.path.name, name))
                if group is not None:
                    item.add_marker(pytest.mark.xdist_group(group))
                    break
        if _wallclock(item):
            item.add_marker(pytest.mark.realtime)  # the second tier: `-m realtime`
    if not hasattr(config, "workerinput"):  # not a pytest-xdist worker: the files' order
        return

    def rank(item):
        mark = item.get_closest_marker("xdist_group")
        if mark is not None and mark.args and mark.args[0] == WALLCLOCK:
            return 0
        nodeid = item.nodeid.split("/")[-1]
        return 1 + next((i for i, prefix in enumerate(FIRST) if nodeid.startswith(prefix)), len(FIRST))

    items.sort(key=rank)  # stable: within a rank, the files' order


_NICED = []  # this worker has lowered its priority (it cannot raise it again)


def pytest_runtest_setup(item):
    """On a pytest-xdist worker, the first test outside the wallclock group lowers the worker's
    CPU priority (nice 10, inherited by its flights' processes) for the rest of the run, so that
    the wallclock tests' real-time flights find a core when they need one. A wallclock test never
    runs on a lowered worker: the group comes first on its worker, and a worker lowers itself
    only on leaving it. (Three workers on two cores, measured: 9 min 41 s against two's 9 min
    14 s: a lockstep flight hands every step between two processes, and a third worker makes
    each hand-over wait for a core.)"""
    if not hasattr(item.config, "workerinput"):
        return
    if _wallclock(item):
        assert not _NICED, f"{item.nodeid}: a wallclock test on a worker that lowered its priority"
    elif not _NICED:
        os.nice(10)
        _NICED.append(True)


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    """A fresh cwd per test; nothing may be written into it (JSBSim output is disabled)."""
    monkeypatch.chdir(tmp_path)
    yield
    assert list(tmp_path.iterdir()) == []


def shared_plan(name: str, make, tmp_path_factory, worker_id: str):
    """make() once for the whole run: the first pytest-xdist worker to ask plans and writes the
    plan file where every worker's temporary directories are, the others read it back (a plan
    file reads back bit for bit; the designer's wall time is the one thing it does not keep)."""
    if worker_id == "master":  # not distributed
        return make()
    root = tmp_path_factory.getbasetemp().parent
    path = root / f"{name}.plan.json"
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if path.exists():
            return load_plan(path)
        plan = make()
        save_plan(plan, path)
        return plan


@pytest.fixture(scope="session")
def n5_ideal_plan(tmp_path_factory, worker_id):
    """missions/n5.yaml planned once in the laboratory world for every module that flies or checks
    it (a plan is immutable and make_plan deterministic: test_design re-plans and compares bits)."""
    return shared_plan("n5-ideal", lambda: make_plan(ideal_mission(N5_FILE)), tmp_path_factory, worker_id)


@pytest.fixture(scope="session")
def n10_ideal_plan(tmp_path_factory, worker_id):
    """missions/n10.yaml planned once in the laboratory world."""
    return shared_plan("n10-ideal", lambda: make_plan(ideal_mission(N5_FILE.with_name("n10.yaml"))), tmp_path_factory, worker_id)


@pytest.fixture(scope="session")
def n5_realistic_plan(tmp_path_factory, worker_id):
    """missions/n5.yaml as shipped (the realistic world, lines solved by the designer), planned
    once for the run."""
    return shared_plan("n5-realistic", lambda: make_plan(load_mission(N5_FILE)), tmp_path_factory, worker_id)
