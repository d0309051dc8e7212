"""One run of a campaign: the stored plan flown by `fly` (lockstep, over MAVLink, on its own
free ports) in the world the run drew, and the row of figures that comes out of it.

A run's row is written to the store by the run itself (atomically), so a campaign interrupted
at any moment keeps every run that finished. Each attempt is counted in a file beside the row
before the flight starts: a retried run (its worker died) says so in its row.

Fault injection for tests: NONSTOP_MAV_SWEEP_KILL_RUNS="3,7" makes the worker process flying the
first attempt of runs 3 and 7 die abruptly 1 s into the flight, as a killed machine would.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import socket
import threading
import time
from pathlib import Path

from ..carriers.jsbsim_carrier import airframe_model
from ..carriers.models import TrimError
from ..files import atomic_writer
from ..flight.fly import FlyOptions, LinkSpec, fly, start_fork_server
from ..mission import load_mission
from ..planner.plan import Plan
from ..planner.plan_file import load_plan
from .spec import SweepSpec, draw_run

KILL_ENV = "NONSTOP_MAV_SWEEP_KILL_RUNS"

FIGURES = ("status", "promise_kept", "load_position_error_max_m", "load_position_error_rms_m",
           "load_attitude_error_max_deg", "load_attitude_error_rms_deg", "tension_min_n", "tension_max_n",
           "slack_events", "airspeed_min_mps", "airspeed_max_mps", "bank_max_deg", "tracking_along_m",
           "tracking_across_m", "link_losses", "sim_time_s")
"""A row's flight figures (after the first orbit period, as fly reports them): what a replay of
the run must reproduce exactly."""


_plans: dict[str, tuple[str, Plan]] = {}


def campaign_plan(store: Path) -> Plan:
    """The plan every run of the campaign in `store` flies (its plan.json), read once per
    process and kept while the file's bytes stay the same: reading a plan back solves its lines
    and checks its orbit, 0.2 s of each n5 run when every run read it."""
    path = Path(store) / "plan.json"
    try:
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return load_plan(path)  # which says what is wrong with it
    key = str(path.resolve())
    kept = _plans.get(key)
    if kept is None or kept[0] != digest:
        _plans.clear()  # one campaign at a time per process: no growth over a worker's life
        kept = _plans[key] = (digest, load_plan(path))
    return kept[1]


def row_path(store: Path, k: int) -> Path:
    return store / "runs" / f"{k:06d}.json"


def write_row(store: Path, row: dict) -> None:
    """Store a run's row (atomically: a reader sees the old row or the new one)."""
    with atomic_writer(row_path(store, row["run"])) as f:
        json.dump(row, f)


def warm_worker(mission_path: str) -> None:
    """Before a worker's first run: start the worker's own streamer fork server (it imports the
    package, 0.86 s here; a worker forked from the client's server cannot use that one) and
    measure the mission's airframe model (0.14 s), which a worker's first flight otherwise
    spends while it flies (that run took 1.35 s longer than the next; warmed, 0.28 s). A local
    sweep runs this on every worker while the client plans; a warm-up that fails is let be (the
    runs then find out for themselves). Also quiets the worker's Dask loggers: forked from a
    server that imported Dask at its default (info), a worker stopped with its sweep (a batch
    system's SIGTERM to the group) printed a closed connection's traceback."""
    logging.getLogger("distributed").setLevel(logging.ERROR)
    try:
        start_fork_server()
        airframe_model(load_mission(mission_path).aircraft.model)
    except Exception:  # noqa: BLE001 - a warm-up that fails costs its runs time, not their result
        pass


def _attempt(store: Path, k: int) -> int:
    """Count this attempt of run k (1 for the first) in the store."""
    path = store / "runs" / f"{k:06d}.attempts"
    n = int(path.read_text()) + 1 if path.exists() else 1
    with atomic_writer(path) as f:
        f.write(str(n))
    return n


KILL_AFTER_TLOG_BYTES = 4096
"""Fault injection (tests): a run named in KILL_ENV kills its worker on its first attempt once
its flight's .tlog has this many bytes (the carriers are flying), so the kill lands mid-flight
however fast the worker starts the run."""


def _maybe_die(k: int, attempt: int, fdir: Path) -> None:
    kill = {int(x) for x in os.environ.get(KILL_ENV, "").split(",") if x.strip()}
    if attempt != 1 or k not in kill:
        return

    def watch() -> None:
        part = fdir / ".flight.tlog.part"
        for _ in range(12000):  # a minute
            if part.exists() and part.stat().st_size >= KILL_AFTER_TLOG_BYTES:
                os._exit(137)
            time.sleep(0.005)
    threading.Thread(target=watch, daemon=True).start()


def row_of(k: int, attempt: int, values: dict, s: dict, cpu_s: float | None = None) -> dict:
    """The campaign's row for run k from fly's summary s; cpu_s: the CPU seconds it cost."""
    pc = s.get("plan_check") or {}
    tr = pc.get("tracking") or {}
    pe, ae = s.get("load_position_error_m") or {}, s.get("load_attitude_error_deg") or {}
    row = {"run": k, "attempt": attempt, **{f"factor_{n}": v for n, v in sorted(values.items())},
           "status": s["status"], "promise_kept": pc.get("kept"),
           "load_position_error_max_m": pe.get("max"), "load_position_error_rms_m": pe.get("rms"),
           "load_attitude_error_max_deg": ae.get("max"), "load_attitude_error_rms_deg": ae.get("rms"),
           "tension_min_n": (s.get("tension_n") or {}).get("min"), "tension_max_n": (s.get("tension_n") or {}).get("max"),
           "slack_events": s.get("slack_events"),
           "airspeed_min_mps": (s.get("airspeed_mps") or {}).get("min"), "airspeed_max_mps": (s.get("airspeed_mps") or {}).get("max"),
           "bank_max_deg": s.get("bank_deg_max"),
           "tracking_along_m": tr.get("along_cable_m"), "tracking_across_m": tr.get("across_cable_m"),
           "link_losses": len(s.get("link_losses") or []), "sim_time_s": s.get("sim_time_s"),
           "wall_time_s": s.get("wall_time_s"), "cpu_s": cpu_s, "reasons": "; ".join(s.get("status_reasons") or []),
           "worker": f"{socket.gethostname()}:{os.getpid()}"}
    return row


def run_one(store: str, spec: SweepSpec, k: int, keep_files: bool = False, out: str | None = None) -> dict:
    """Fly run k of the campaign stored at `store` (its plan.json); write and return its row.
    out: where the flight's files go (default store/runs/K/, removed afterwards unless
    keep_files: a replay makes them again, bit for bit)."""
    store_p = Path(store)
    plan = campaign_plan(store_p)
    draw = draw_run(spec, plan.mission, plan.orbit.b_frd_m, k)
    attempt = _attempt(store_p, k) if out is None else 0
    fdir = Path(out) if out is not None else store_p / "runs" / f"{k:06d}"
    _maybe_die(k, attempt, fdir)
    # a route's run flies the whole route (its own length) unless the sweep gives duration_s
    flight_s = None if plan.route is not None and spec.duration_s is None else spec.flight_s(plan.orbit.period_s)
    opts = FlyOptions(duration_s=flight_s, lockstep=True, gcs=None, out=fdir,
                      progress=False, world=draw.world, free_ports=True, streamer_log=False,
                      products=keep_files or out is not None,
                      link=LinkSpec(loss=draw.link_loss, seed=k), load_control=spec.load_control)
    cpu0 = time.thread_time()  # this thread's CPU: a Dask worker runs the task in a thread of its own
    try:
        s = fly(plan, opts, log=lambda line: None)
    except TrimError as e:  # this world puts the plan's start beyond the airframe: a result, not a fault
        s = {"status": "unflyable", "status_reasons": [str(e)]}
    cpu = time.thread_time() - cpu0 + ((s.get("streamer") or {}).get("cpu_s") or 0.0)
    row = row_of(k, attempt, draw.values, s, round(cpu, 3))
    if out is None:
        write_row(store_p, row)
        if not keep_files:
            shutil.rmtree(fdir, ignore_errors=True)
    return row
