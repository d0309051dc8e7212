"""Campaigns (`nonstop-mav sweep`): the sweep file's checks, the drawn worlds, and small sweeps
on a local Dask cluster through the same `fly` as a single flight: results, resume after an
interruption, a worker killed mid-run, and the replay of one run reproducing its figures."""

from __future__ import annotations

import json
import math
import os
import dataclasses
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from distributed import Client, LocalCluster
from harness import free_ports, ideal_yaml

import nonstop_mav.campaign.sweep as sweep_module

from nonstop_mav.campaign.runs import FIGURES, KILL_ENV
from nonstop_mav.campaign.spec import draw_run, parse_spec
from nonstop_mav.campaign.sweep import _await_workers, _lock
from nonstop_mav.cli import main
from nonstop_mav.errors import InputError
from nonstop_mav.flight.fly import FlyOptions, fly
from nonstop_mav.mission import load_mission
from nonstop_mav.planner.plan_file import save_plan

ROOT = Path(__file__).resolve().parents[1]
N5_FILE = ROOT / "missions" / "n5.yaml"


@pytest.fixture(scope="module")
def N5(tmp_path_factory):
    """missions/n5.yaml in the laboratory world: the campaign machinery's tests fly the runs of
    the figures they were measured in (the realistic world costs ten times the CPU per run)."""
    p = tmp_path_factory.mktemp("missions") / "n5.yaml"
    p.write_text(yaml.safe_dump(ideal_yaml(N5_FILE)))
    return p

@pytest.fixture(scope="module")
def N5_PLAN(tmp_path_factory, n5_ideal_plan):
    """N5's plan file, for the sweeps that test the campaign, not the planning (`sweep --plan`:
    8 s of planning less in each)."""
    p = tmp_path_factory.mktemp("plans") / "n5.json"
    save_plan(n5_ideal_plan, p)
    return p


SHORT = """seed: 3
duration_s: 6
factors:
  wind_speed_mps: {uniform: [0, 3]}
  wind_from_deg: {uniform: [0, 360]}
  load_mass_scale: {uniform: [0.95, 1.05]}
  attachment_error_m: {uniform: [0, 0.02]}
  link_loss: {uniform: [0.02, 0.08]}
"""


@pytest.mark.parametrize("text, says", [
    ("factors: {gusts: 3}", "factors.gusts: unknown factor"),
    ("factors: {turbulence_severity: {uniform: [0, 1]}}", "factors.turbulence_severity: not a factor; use turbulence_wind_at_20ft_mps"),
    ("factors: {sensor_noise_scale: 2}", "factors.sensor_noise_scale: the mission's sensors are perfect"),  # N5 is ideal
    ("factors: {model_error_scale: {uniform: [0, 5]}}", "factors.model_error_scale: 5 outside the factor's range 0 to 4"),
    ("factors: {wind_speed_mps: {uniform: [4, 2]}}", "factors.wind_speed_mps.uniform: lo 4 above hi 2"),
    ("factors: {wind_speed_mps: {gauss: [1, 2]}}", "unknown distribution 'gauss'"),
    ("factors: {link_loss: {uniform: [0, 1.5]}}", "factors.link_loss: 1.5 outside the factor's range"),
    ("periods: 3\nduration_s: 10", "duration_s: give periods or duration_s, not both"),
    ("periods: 0.01", "periods: between 2 and 1000 (each run's load figures leave out its first period"),
    ("periods: 1.5", "periods: between 2 and 1000"),
    ("seed: -1", "seed: a non-negative integer"),
    ("runs: 5", "runs: unknown sweep key"),
    ("factors: {wind_speed_mps: {normal: [1]}}", "two numbers"),
    ("load_control: yes please", "load_control: on, off or mission"),
    ("load_control: [on]", "load_control: on, off or mission"),
    ("seed: 1\nperiods: 2\nseed: 2", "line 3, column 1: the key 'seed' is given twice"),
])
def test_a_bad_sweep_file_is_one_line_and_exit_2(tmp_path, capsys, text, says, N5):
    spec = tmp_path / "s.yaml"
    spec.write_text(text)
    assert main(["sweep", str(N5), "--spec", str(spec), "--runs", "2", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0], err
    assert not (tmp_path / "o" / "runs").exists()  # nothing half-made


def test_a_sweep_file_turns_the_load_controller_on_or_off_for_every_run():
    assert parse_spec({"load_control": True}).load_control == "on"  # YAML 1.1's bare on
    assert parse_spec({"load_control": "off"}).load_control == "off"
    assert parse_spec({}).load_control == "mission"
    # a campaign without the key keeps the fingerprint its store was made with
    assert "load_control" not in parse_spec({}).as_dict() and parse_spec({"load_control": "on"}).as_dict()["load_control"] == "on"


def test_a_normal_tail_outside_a_factors_range_is_refused_before_anything_flies(N5):
    m = load_mission(N5)
    spec = parse_spec({"factors": {"load_mass_scale": {"normal": [1.0, 5.0]}}})
    with pytest.raises(InputError, match="drew"):
        for k in range(50):
            draw_run(spec, m, np.zeros((5, 3)), k)


def test_each_run_draws_its_own_world_and_the_same_one_every_time(N5):
    m = load_mission(N5)
    b = np.array(m.load.attachments_frd_m, float)
    spec = parse_spec({"seed": 7, "factors": {"wind_speed_mps": 4.0, "wind_from_deg": {"uniform": [0, 360]},
                                               "attachment_error_m": 0.02, "stiffness_scale": {"choice": [0.5, 2.0]}}})
    a, a2, c = draw_run(spec, m, b, 3), draw_run(spec, m, b, 3), draw_run(spec, m, b, 4)
    assert a == a2 and a.values != c.values
    # the wind blows FROM wind_from_deg: its NED vector points the other way, at the drawn speed
    w = np.array(a.world.wind_ned_mps)
    frm = math.radians(a.values["wind_from_deg"])
    np.testing.assert_allclose(w, [-4.0 * math.cos(frm), -4.0 * math.sin(frm), 0.0], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(np.array(a.world.attachments_frd_m) - b, axis=1), 0.02, rtol=1e-12)
    assert a.world.stiffness_n_per_m in (0.5 * m.cables.stiffness_n_per_m, 2.0 * m.cables.stiffness_n_per_m)
    assert a.world.load_mass_kg is None  # not a factor: the truth is the mission's


def test_a_run_draws_its_sensors_model_error_and_turbulence_and_flies_them(n5_realistic_plan):
    """The realistic world's factors: every sensor error figure and model-error sigma scaled, the
    rest of the suite as it was; the turbulence at the drawn intensity in the mission's model.
    Flown for 8 s with the same seed: moderate turbulence shakes the carriers off their paths
    and calm air does not."""
    m = load_mission(N5_FILE)
    b = np.array(m.load.attachments_frd_m, float)
    spec = parse_spec({"factors": {"sensor_noise_scale": 2.0, "model_error_scale": 0.5,
                                   "turbulence_wind_at_20ft_mps": {"choice": [0.0, 15.43]}}})
    draws = {d.values["turbulence_wind_at_20ft_mps"]: d for d in (draw_run(spec, m, b, k) for k in range(8))}
    calm, moderate = draws[0.0], draws[15.43]
    s, s0 = calm.world.sensors, m.sensors
    assert s.gnss.horizontal_sigma_m == 2 * s0.gnss.horizontal_sigma_m and s.gnss.rate_hz == s0.gnss.rate_hz
    assert s.imu.gyro_noise_density_rps_per_rthz == 2 * s0.imu.gyro_noise_density_rps_per_rthz
    assert s.imu.bias_correlation_time_s == s0.imu.bias_correlation_time_s and s.load_cell.bandwidth_hz == s0.load_cell.bandwidth_hz
    assert s.baro.drift_m_per_rts == 2 * s0.baro.drift_m_per_rts and s.mag.field_ned_ut == s0.mag.field_ned_ut
    assert calm.world.model_error.drag_sigma_frac == 0.5 * m.model_error.drag_sigma_frac
    assert calm.world.air.turbulence is None
    t = moderate.world.air.turbulence
    assert (t.model, t.severity, t.wind_at_20ft_mps) == ("dryden", "moderate", 15.43)
    plan = n5_realistic_plan  # make_plan(m), planned once for the session
    out = {}
    for name, d in (("calm", calm), ("moderate", moderate)):
        world = dataclasses.replace(d.world, seed=m.seed)  # the same noise and model error draws in both
        r = fly(plan, FlyOptions(duration_s=8.0, lockstep=True, gcs=None, out=Path(tempfile.mkdtemp()), progress=False,
                                 free_ports=True, products=False, streamer_log=False, world=world), log=lambda x: None)
        out[name] = r
    print({k: (v["carrier_tracking_error_m"], v["simulated_world"]["turbulence"]) for k, v in out.items()})
    assert out["calm"]["simulated_world"]["turbulence"] is None
    assert out["moderate"]["simulated_world"]["turbulence"] == "dryden, wind at 20 ft 15.43 m/s"
    # measured 0.148 m against 0.057 m RMS (2.6x)
    assert out["moderate"]["carrier_tracking_error_m"]["rms"] > 2 * out["calm"]["carrier_tracking_error_m"]["rms"]


def _sweep(args, env=None, **kw):
    return subprocess.run([sys.executable, "-m", "nonstop_mav", "sweep", *map(str, args)], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, timeout=600, **kw)


def _rows(out: Path) -> dict[int, dict]:
    return {int(p.stem): json.loads(p.read_text()) for p in (out / "runs").glob("*.json")}


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory, N5):
    """Four 6 s runs of n5 on a local cluster of two workers; the worker flying run 1 is killed
    1 s into its flight, so run 1 is flown twice."""
    tmp = tmp_path_factory.mktemp("sweep")
    spec = tmp / "short.yaml"
    spec.write_text(SHORT)
    out = tmp / "store"
    r = _sweep([N5, "--spec", spec, "--runs", 4, "--out", out, "--workers", 2, "--json", "--quiet"], env={KILL_ENV: "1"})
    return spec, out, r


def test_a_small_sweep_on_a_local_dask_cluster(small_sweep):
    spec, out, r = small_sweep
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads(r.stdout)
    assert s["status"] == "done" and s["stored"] == 4 and s["counts"]["ok"] == 4, s
    assert not [x for x in r.stderr.splitlines() if x.startswith("sweep")], r.stderr  # --quiet: no header, cluster or progress lines
    rows = _rows(out)
    assert sorted(rows) == [0, 1, 2, 3]
    assert len({r["worker"] for r in rows.values()}) >= 2  # more than one worker process flew
    for k, row in rows.items():
        assert row["status"] == "ok" and row["sim_time_s"] == pytest.approx(6.0, abs=0.01)
        assert 0.0 <= row["factor_wind_speed_mps"] <= 3.0 and row["slack_events"] == 0
    # different worlds, different flights: the load errors are not one number four times
    assert len({rows[k]["load_attitude_error_max_deg"] for k in rows}) == 4
    table = (out / "results.csv").read_text().splitlines()
    assert len(table) == 5 and table[0].startswith("run,attempt,factor_")
    assert (out / "sweep.png").stat().st_size > 10_000
    assert not (out / "runs" / "000000").exists()  # flight files kept only on request


CLUSTER_PROBE = """
import json
from nonstop_mav.campaign.sweep import SweepOptions, _close, _cluster


def probe(dask_worker):
    pcs = dask_worker.periodic_callbacks
    return {"monitor_ms": pcs["monitor"].callback_time, "memory_ms": pcs["memory_monitor"].callback_time,
            "profiler": "profile" in pcs or "profile-cycle" in pcs}


if __name__ == "__main__":
    client, cluster = _cluster(SweepOptions(workers=1))
    try:
        (w,) = client.run(probe).values()
        w["nanny_memory_ms"] = [n.periodic_callbacks["memory_monitor"].callback_time for n in cluster.workers.values()]
        print(json.dumps(w))
    finally:
        _close((client, cluster))
"""


def test_the_local_clusters_workers_keep_their_housekeeping_off_the_flights_cpu(tmp_path):
    """The live worker and nanny of a local cluster (not only the config the client set): no
    profiler, the system monitor every 10 s and the memory monitors every 2 s (Dask's 0.5 s and
    0.1 s took 2.2 % of two cores from the flights here)."""
    r = subprocess.run([sys.executable, "-c", CLUSTER_PROBE], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    w = json.loads(r.stdout.strip().splitlines()[-1])
    assert w == {"monitor_ms": 10000, "memory_ms": 2000, "profiler": False, "nanny_memory_ms": [2000]}, w


def test_a_worker_killed_mid_run_is_retried_once_and_reported(small_sweep):
    spec, out, r = small_sweep
    s = json.loads(r.stdout)
    rows = _rows(out)
    assert rows[1]["attempt"] == 2 and all(rows[k]["attempt"] == 1 for k in (0, 2, 3))
    assert s["retried"] == [1] and s["failed"] == []


def test_the_replay_of_one_run_reproduces_its_figures_exactly(small_sweep, N5):
    spec, out, _ = small_sweep
    r = _sweep([N5, "--spec", spec, "--out", out, "--replay", 2, "--json"])
    assert r.returncode == 0, r.stderr[-2000:]
    rep = json.loads(r.stdout)
    assert rep["identical"] is True, rep["differences"]
    stored = _rows(out)[2]
    for f in FIGURES:
        assert rep["row"][f] == stored[f]
    assert (Path(rep["files"]) / "flight.tlog").stat().st_size > 0


def test_a_store_of_another_campaign_is_refused(small_sweep, tmp_path, N5):
    spec, out, _ = small_sweep
    other = tmp_path / "other.yaml"
    other.write_text(SHORT.replace("seed: 3", "seed: 4"))
    r = _sweep([N5, "--spec", other, "--runs", 4, "--out", out])
    assert r.returncode == 2 and "holds another campaign" in r.stderr and "Traceback" not in r.stderr


def test_a_store_is_flown_by_one_sweep_at_a_time(small_sweep, N5):
    """Two sweeps on one store would each fly every missing run (and count each other's
    attempts as retries): the second is refused before it plans, naming the first."""
    spec, out, _ = small_sweep
    with _lock(out):
        r = _sweep([N5, "--spec", spec, "--runs", 6, "--out", out])
    assert r.returncode == 2 and f"another sweep (pid {os.getpid()}) is flying this store" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and sorted(_rows(out)) == [0, 1, 2, 3]


def test_a_plan_file_other_than_the_one_a_store_flies_is_refused(small_sweep, N5, N5_PLAN, tmp_path):
    """`--plan` on a store: its own plan agrees; another plan of the same mission (one line half a
    metre longer) is refused before anything flies, and a plan file that is not there is one line."""
    spec, out, _ = small_sweep
    d = json.loads((out / "plan.json").read_text())
    d["orbit"]["length_m"][0] += 0.5
    (tmp_path / "other.json").write_text(json.dumps(d))
    rows = _rows(out)
    r = _sweep([N5, "--spec", spec, "--runs", 4, "--out", out, "--plan", tmp_path / "other.json"])
    assert r.returncode == 2 and "the store's runs fly another plan (its plan.json)" in r.stderr, r.stderr
    r = _sweep([N5, "--spec", spec, "--runs", 4, "--out", out, "--plan", ROOT / "tests" / "data" / "nope.json"])
    assert r.returncode == 2 and "no such plan file" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert _rows(out) == rows


def test_a_replay_beyond_the_stored_runs_is_refused(small_sweep, N5, capsys):
    spec, out, _ = small_sweep
    assert main(["sweep", str(N5), "--spec", str(spec), "--out", str(out), "--replay", "9"]) == 2
    assert "--replay 9: the store holds runs 0-3" in capsys.readouterr().err
    assert not (out / "replay-000009").exists()


def test_a_directory_that_is_not_a_store_is_left_alone(tmp_path, N5, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "results.csv").write_text("my own results\n")
    spec = tmp_path / "short.yaml"
    spec.write_text(SHORT)
    assert main(["sweep", str(N5), "--spec", str(spec), "--runs", "2", "--out", str(mine)]) == 2
    assert "holds no campaign and is not empty" in capsys.readouterr().err
    assert sorted(p.name for p in mine.iterdir()) == ["results.csv"] and (mine / "results.csv").read_text() == "my own results\n"


def _listen(answer: bytes | None) -> socket.socket:
    """A TCP listener on 127.0.0.1 that is no Dask scheduler: it answers every connection with
    `answer`, or (None) accepts and stays silent."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    held = []

    def serve():
        while True:
            try:
                c, _ = srv.accept()
            except OSError:
                return
            held.append(c)
            if answer is not None:
                c.sendall(answer)
    threading.Thread(target=serve, daemon=True).start()
    return srv


@pytest.mark.parametrize("answer, says", [
    (b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n" * 4, "speaks another protocol"),
    (None, "nothing answered as one in 2 s"),
])
def test_a_scheduler_address_where_no_dask_scheduler_answers_is_one_line(tmp_path, N5, capsys, monkeypatch, answer, says):
    """A web server's answer, read as a Dask frame, asked for exabytes (a traceback, exit 1), and
    a listener that never speaks held the sweep until killed: Dask's 10 s covers the connection."""
    monkeypatch.setattr(sweep_module, "CONNECT_S", 2.0)
    srv = _listen(answer)
    spec = tmp_path / "short.yaml"
    spec.write_text(SHORT)
    t0 = time.perf_counter()
    try:
        rc = main(["sweep", str(N5), "--spec", str(spec), "--runs", "2", "--out", str(tmp_path / "o"),
                   "--scheduler", f"tcp://127.0.0.1:{srv.getsockname()[1]}"])
    finally:
        srv.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "no Dask scheduler answers" in err[0] and says in err[0], err
    assert time.perf_counter() - t0 < 4.5  # measured 0.03 s and 2.0 s (CONNECT_S 2 s): refused before planning
    assert not (tmp_path / "o").exists()


def test_a_scheduler_without_workers_is_waited_for_aloud():
    """A scheduler whose workers have not joined (a batch system's jobs still queued): the sweep
    says so every so often instead of waiting in silence, and goes on once one joins."""
    said: list[str] = []
    # dashboards on 127.0.0.1 and any free port: dashboard_address=None is Dask's default, 0.0.0.0:8787, which
    # another sweep on this host may hold (and the worker's on 0.0.0.0)
    with LocalCluster(n_workers=0, processes=False, dashboard_address="127.0.0.1:0", worker_dashboard_address="127.0.0.1:0") as cluster, \
            Client(cluster) as client:
        t = threading.Thread(target=_await_workers, args=(client, cluster.scheduler_address, said.append, 0.3), daemon=True)
        t.start()
        time.sleep(1.0)
        assert t.is_alive() and len(said) >= 2 and "no worker has joined" in said[0], said
        cluster.scale(1)
        t.join(timeout=30)
        assert not t.is_alive()


def test_an_interrupted_sweep_resumes_from_what_is_stored(tmp_path, N5, N5_PLAN):
    spec = tmp_path / "short.yaml"
    spec.write_text(SHORT)
    out = tmp_path / "store"
    args = [sys.executable, "-m", "nonstop_mav", "sweep", N5, "--spec", spec, "--runs", 4, "--out", out, "--workers", 1, "--json",
            "--plan", N5_PLAN]
    p = subprocess.Popen(list(map(str, args)), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while time.time() < deadline and len(list(out.glob("runs/*.json"))) < 2:
        time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == 130, stderr[-2000:]
    first = _rows(out)
    assert 2 <= len(first) < 4  # interrupted as the second run is stored: the third is in flight
    s1 = json.loads(stdout)
    assert s1["status"] == "interrupted" and s1["stored"] == len(first)
    r = _sweep([N5, "--spec", spec, "--runs", 4, "--out", out, "--workers", 1, "--json", "--quiet"])
    assert r.returncode == 0, r.stderr[-2000:]
    s2 = json.loads(r.stdout)
    assert s2["stored"] == 4 and s2["flown_now"] == 4 - len(first)
    again = _rows(out)
    for k, row in first.items():  # what was stored stays, untouched
        assert again[k] == row


@pytest.mark.xdist_group("wallclock")  # two local workers, and its stop is timed (conftest.py)
def test_a_campaign_of_a_hundred_thousand_runs_starts_and_stops_at_once(tmp_path, N5, N5_PLAN):
    """Its runs are handed to Dask a few at a time: submitting all 10^5 took tens of seconds
    before the first run finished, and cancelling them 49 s after Ctrl-C, flying meanwhile."""
    spec = tmp_path / "short.yaml"
    spec.write_text(SHORT)
    out = tmp_path / "store"
    args = [sys.executable, "-m", "nonstop_mav", "sweep", N5, "--spec", spec, "--runs", 100_000, "--out", out, "--workers", 2,
            "--plan", N5_PLAN]
    p = subprocess.Popen(list(map(str, args)), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while time.time() < deadline and "sweep: 2/100000 runs" not in (line := p.stderr.readline()):
        assert line or p.poll() is None, "the sweep ended before its second run"
    p.send_signal(signal.SIGINT)
    t0 = time.perf_counter()
    _, stderr = p.communicate(timeout=120)
    took = time.perf_counter() - t0
    assert p.returncode == 130, stderr[-2000:]
    assert took < 8.0, took  # measured 1.4-3.7 s as this machine ran fast or slow (49 s with every run submitted at once)
    assert 2 <= len(_rows(out)) <= 6  # the runs in flight at the Ctrl-C at most


def test_the_shipped_sweep_file_draws_what_it_says(N5):
    from nonstop_mav.campaign.spec import load_spec
    spec = load_spec(ROOT / "missions" / "sweeps" / "n5-wind.yaml")
    assert spec.periods == 3.0 and sorted(spec.factors) == sorted(
        ["wind_speed_mps", "wind_from_deg", "stiffness_scale", "load_mass_scale", "attachment_error_m", "link_loss"])
    m = load_mission(N5)
    speeds = [np.hypot(*draw_run(spec, m, np.array(m.load.attachments_frd_m, float), k).world.wind_ned_mps[:2]) for k in range(200)]
    assert 0.0 <= min(speeds) < 0.3 and 4.7 < max(speeds) <= 5.0  # uniform on [0, 5] m/s


def test_a_sweep_on_a_running_scheduler_as_the_readme_starts_one(tmp_path, N5, N5_PLAN):
    """`dask scheduler` and `dask worker` started as README's Campaigns section says (on
    127.0.0.1), then `sweep --scheduler`: the runs are flown by that cluster's workers."""
    dask_cli = Path(sys.executable).with_name("dask")
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False", "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1"}
    (port,) = free_ports(1)  # not a port of its own pid's: two pytest workers' pids could share one
    procs = [subprocess.Popen([str(dask_cli), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path)]
    try:
        procs.append(subprocess.Popen([str(dask_cli), "worker", f"tcp://127.0.0.1:{port}", "--nworkers", "1", "--nthreads", "1",
                                       "--host", "127.0.0.1", "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL, cwd=tmp_path))
        spec = tmp_path / "short.yaml"
        spec.write_text(SHORT)
        out = tmp_path / "store"
        time.sleep(3.0)  # the worker joins the scheduler
        r = _sweep([N5, "--spec", spec, "--runs", 2, "--out", out, "--scheduler", f"tcp://127.0.0.1:{port}", "--json", "--quiet",
                    "--plan", N5_PLAN])
        assert r.returncode == 0, r.stderr[-2000:]
        s = json.loads(r.stdout)
        assert s["counts"]["ok"] == 2
        workers = {row["worker"].split(":")[1] for row in _rows(out).values()}
        assert str(os.getpid()) not in workers and len(workers) == 1  # flown by the one external worker
    finally:
        for p in procs[::-1]:
            p.terminate()
            p.wait(timeout=30)


def test_a_world_without_a_trim_for_the_plans_start_is_unflyable_not_failed(tmp_path, N5, N5_PLAN):
    """20 m/s of unplanned wind: a carrier's planned ground track asks for an airspeed the X8
    cannot trim at. The run is a result (unflyable, with the reason, not retried), exit 1."""
    spec = tmp_path / "gale.yaml"
    spec.write_text("duration_s: 3\nfactors: {wind_speed_mps: 20, wind_from_deg: 0}\n")
    out = tmp_path / "store"
    r = _sweep([N5, "--spec", spec, "--runs", 1, "--out", out, "--workers", 1, "--json", "--quiet", "--plan", N5_PLAN])
    assert r.returncode == 1, r.stderr[-2000:]
    row = _rows(out)[0]
    assert row["status"] == "unflyable" and "cannot trim" in row["reasons"] and row["attempt"] == 1
    assert json.loads(r.stdout)["counts"]["unflyable"] == 1
