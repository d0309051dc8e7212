"""`nonstop-mav plan` end to end: table, --json, --out, exit codes."""

import json
import subprocess
import sys
from pathlib import Path

import yaml
from harness import plan_file

ROOT = Path(__file__).resolve().parents[1]
KEYS = {"feasible", "method", "n", "period_s", "speed_ratio", "airspeed_mps", "bank_deg_max", "flight_path_angle_deg_max",
        "tension_n", "separation_m_min", "altitude_agl_m_min", "wrench_residual", "bearing_rate_min", "sensitivity",
        "violations", "plan_time_s"}


def run(*args):
    return subprocess.run([sys.executable, "-m", "nonstop_mav", *args], capture_output=True, text=True, timeout=300, cwd=ROOT)


def test_plan_json_and_out_for_n10(tmp_path):
    r = run("plan", "missions/n10.yaml", "--json", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)  # exactly one JSON object, nothing else on stdout
    assert KEYS <= obj.keys()
    assert obj["feasible"] is True and obj["method"] == "fixed-wing" and obj["n"] == 10
    assert obj["speed_ratio"] <= 1.2 and obj["violations"] == []  # the designer's target; measured 1.103
    assert {"min", "max"} <= obj["airspeed_mps"].keys() and {"tilt_deg_per_m", "shift_m_per_m"} <= obj["sensitivity"].keys()
    for f in ("plan.json", "orbits_3d.png", "profiles.png"):
        assert (tmp_path / f).stat().st_size > 1000
    assert (tmp_path / "orbits_3d.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    saved = json.loads((tmp_path / "plan.json").read_text())
    assert saved["format"] == "nonstop-mav-plan" and saved["summary"]["speed_ratio"] == obj["speed_ratio"]


def test_plan_table_and_paper_method_not_flyable(tmp_path):
    d = yaml.safe_load((ROOT / "missions" / "n5.yaml").read_text())
    d["design"]["method"] = "paper"
    f = tmp_path / "paper.yaml"
    f.write_text(yaml.safe_dump(d))
    r = run("plan", str(f))
    assert r.returncode == 1, r.stderr
    assert "NOT FLYABLE:" in r.stdout and "binding constraint:" in r.stdout
    assert " on carrier " in r.stdout.split("NOT FLYABLE:")[1]
    header = r.stdout.splitlines()[1]
    for col in ("airspeed", "bank", "fpa", "tension", "cable", "closest"):
        assert col in header


def test_fly_with_another_missions_plan_is_refused_and_leaves_no_folder(tmp_path, n5_ideal_plan):
    """A plan is flown only with its own mission, in its own world (the realistic world's plan
    shapes the lines, the ideal world's has straight ones): each refusal names what differs."""
    pf = plan_file(tmp_path, n5_ideal_plan)
    out = tmp_path / "fly"
    for args, says in ((["missions/n10.yaml"], "the plan was made for mission 'n5' (another mission), not missions/n10.yaml; "
                                               "plan this one (nonstop-mav plan missions/n10.yaml --out DIR)"),
                       (["missions/n5.yaml"], "the plan was made in the ideal world, this flight is in the realistic world; "
                                              "fly it with --world ideal, or plan it there (nonstop-mav plan missions/n5.yaml "
                                              "--world realistic --out DIR)")):
        r = run("fly", *args, "--plan", str(pf), "--out", str(out))
        assert r.returncode == 2 and says in r.stderr and "Traceback" not in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and not out.exists()


def test_a_bad_ground_station_is_refused_before_planning_and_leaves_no_folder(tmp_path):
    r = run("fly", "missions/n5.yaml", "--gcs", "bogus", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        "nonstop-mav: error: --gcs: 'bogus' is not a udpin:HOST:PORT or udpout:HOST:PORT connection string"], r.stderr
    assert not (tmp_path / "o").exists()


def test_sigterm_while_planning_is_one_line_exit_143_and_no_folder(tmp_path):
    """A batch system's time limit during `plan` (n5 plans for about a minute): one line, exit
    143, and the --out folder it made for the plan taken back."""
    import signal
    import time

    out = tmp_path / "o"
    p = subprocess.Popen([sys.executable, "-m", "nonstop_mav", "plan", str(ROOT / "missions" / "n5.yaml"), "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    t0 = time.time()
    while not out.exists() and time.time() - t0 < 30:  # the folder is made before planning starts
        time.sleep(0.05)
    time.sleep(1.0)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=30)
    lines = [x for x in err.strip().splitlines() if x.startswith("nonstop-mav:")]
    assert p.returncode == 143 and lines == ["nonstop-mav: terminated"] and "Traceback" not in err
    assert not out.exists()
