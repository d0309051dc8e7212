"""A non-editable install finds its aircraft models: the project built as a wheel, installed
with `pip install` into a fresh virtual environment, then `nonstop-mav plan` and `fly` run from
another directory. The fresh environment borrows the test environment's dependencies (numpy,
JSBSim, ...) through a .pth file, so only nonstop_mav itself comes from the wheel."""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import venv
from pathlib import Path

import pytest
import yaml
from harness import free_ports

ROOT = Path(__file__).resolve().parents[1]
# The fresh environment's processes without a PYTHONPATH: one pointing at a source tree (a worktree
# run as PYTHONPATH=. python -m pytest) would import nonstop_mav from there, not from the wheel.
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}




@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("install")
    src = tmp / "src"  # a copy, so the build leaves nothing in the repository
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".git", "out", "build", "*.egg-info", "__pycache__", ".pytest_cache",
                                                             ".hypothesis"))
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp / "wheel"), str(src)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    (whl,) = (tmp / "wheel").glob("nonstop_mav-*.whl")
    env = tmp / "venv"
    venv.EnvBuilder(with_pip=True).create(env)
    py = env / "bin" / "python"
    r = subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(whl)], capture_output=True, text=True, timeout=600,
                       env=ENV)
    assert r.returncode == 0, r.stderr
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             capture_output=True, text=True, check=True, env=ENV).stdout.strip()
    # Appended after the venv's own site-packages: the dependencies, never a second nonstop_mav.
    (Path(purelib) / "zz_test_dependencies.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    return env


def test_the_installed_package_is_the_wheels_and_ships_its_models(installed):
    py = installed / "bin" / "python"
    r = subprocess.run([str(py), "-c", "import nonstop_mav; from nonstop_mav.carriers.models import available_models, "
                        "shipped_models_dir; print(nonstop_mav.__file__); print(shipped_models_dir()); print(available_models())"],
                       capture_output=True, text=True, timeout=120, cwd=installed, env=ENV)
    assert r.returncode == 0, r.stderr
    pkg, models, names = r.stdout.splitlines()
    assert pkg.startswith(str(installed)) and models.startswith(str(installed))
    assert (Path(models) / "skywalker_x8" / "Engines").is_dir() and names == "['skywalker_x8']"


def test_plan_and_fly_from_another_directory(installed, tmp_path):
    d = yaml.safe_load((ROOT / "missions" / "n5.yaml").read_text())
    d["flight"]["carriers"] = [f"udpout:127.0.0.1:{p}" for p in free_ports(5)]
    (tmp_path / "m.yaml").write_text(yaml.safe_dump(d))
    exe = str(installed / "bin" / "nonstop-mav")
    # the laboratory world: what is installed is the question here, not the realistic world's planning (8 s against 25 s)
    r = subprocess.run([exe, "plan", "m.yaml", "--world", "ideal", "--json", "--out", "planned"], capture_output=True, text=True,
                       timeout=300, cwd=tmp_path, env=ENV)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["feasible"] is True
    # the plan just made, from its file
    r = subprocess.run([exe, "fly", "m.yaml", "--world", "ideal", "--plan", "planned/plan.json", "--lockstep", "--duration", "3", "--gcs",
                        "off", "--quiet", "--json"], capture_output=True, text=True, timeout=300, cwd=tmp_path, env=ENV)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["status"] == "ok" and s["carrier_model"] == "jsbsim" and s["sim_time_s"] >= 3.0 - 0.02
    assert (tmp_path / "out" / "n5" / "flight.tlog").stat().st_size > 0
