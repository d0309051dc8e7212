"""Shared fixtures."""

import nonstop_mav  # noqa: F401 - first: it pins numpy's and OpenBLAS's CPU kernels before numpy loads

from pathlib import Path

import pytest

from harness import ideal_mission

from nonstop_mav.mission import load_mission
from nonstop_mav.planner.plan import make_plan

N5_FILE = Path(__file__).resolve().parents[1] / "missions" / "n5.yaml"


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    """A fresh cwd per test; nothing may be written into it (JSBSim output is disabled)."""
    monkeypatch.chdir(tmp_path)
    yield
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="session")
def n5_ideal_plan():
    """missions/n5.yaml planned once in the laboratory world for every module that flies or checks
    it (a plan is immutable and make_plan deterministic: test_design re-plans and compares bits)."""
    return make_plan(ideal_mission(N5_FILE))


@pytest.fixture(scope="session")
def n10_ideal_plan():
    """missions/n10.yaml planned once in the laboratory world."""
    return make_plan(ideal_mission(N5_FILE.with_name("n10.yaml")))


@pytest.fixture(scope="session")
def n5_realistic_plan():
    """missions/n5.yaml as shipped (the realistic world, lines solved by the designer), planned
    once for the whole session."""
    return make_plan(load_mission(N5_FILE))
