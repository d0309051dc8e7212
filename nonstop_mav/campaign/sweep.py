"""`nonstop-mav sweep`: a campaign of lockstep flights on Dask, stored so that it can resume.

The store (--out DIR) holds campaign.json (the mission, the sweep and their fingerprint),
plan.json (the one plan every run flies), runs/K.json (one row per finished run) and, at the
end, results.csv (one row per run: its factors and figures) and sweep.png. A campaign
restarted on the same store runs only what is missing; a store of another campaign, a
directory that holds other things, and a store another sweep is flying (its `lock`) are refused.

Runs execute on a Dask cluster: a local one by default (one single-threaded worker process per
core, bound to 127.0.0.1), or any running scheduler (--scheduler ADDRESS). A run whose worker
dies is retried once (the scheduler's allowed-failures is 1 for the local cluster; set it on a
scheduler of your own); a run that raises is retried once; a run that fails twice is reported
and its row says why. Workers must be allowed to start processes (each flight runs its
streamer in one): the local cluster's are; a cluster of your own needs
DASK_DISTRIBUTED__WORKER__DAEMON=False in the workers' environment.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import itertools
import json
import math
import os
import shlex
import sys
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import dask
import numpy as np
from distributed import Client, LocalCluster, as_completed

from ..errors import InputError
from ..files import atomic_writer
from ..flight.fly import start_fork_server
from ..mission import load_mission
from ..planner.plan_file import plan_for, same_orbits, save_plan
from ..planner.route_planning import plan_mission
from ..plots import plot_sweep
from .runs import FIGURES, campaign_plan, run_one, warm_worker, write_row
from .spec import FACTORS, SweepSpec, draw_run, fingerprint, load_spec


class NotFlyable(Exception):
    """The mission's plan is not flyable: there is no campaign to run (exit 1, not bad input)."""


@dataclass
class SweepOptions:
    runs: int = 40
    out: Path = Path("out/sweep")
    scheduler: str | None = None  # a running Dask scheduler's address; None: a local cluster
    workers: int | None = None  # local cluster: worker processes (default: one per core)
    keep_files: bool = False  # keep every run's CSV, .tlog and plot (a replay makes them again)
    progress: bool = True
    plan: Path | None = None  # the mission's plan file (`--plan`), flown instead of planning it again


MAX_RUNS = 100_000
MAX_WORKERS = 512
WORKER_QUIET = {"distributed.worker.profile.enabled": False, "distributed.admin.system-monitor.gil.enabled": False,
                "distributed.admin.tick.interval": "1s", "distributed.admin.system-monitor.interval": "10s",
                "distributed.admin.system-monitor.disk": False, "distributed.worker.memory.monitor-interval": "2s"}
"""Dask's housekeeping, off or slowed: the statistical profiler (a stack sample of every thread
each 10 ms), the GIL monitor and the 20 ms event-loop tick take the worker's GIL from the flight
that runs in it, and a campaign reads none of what they record; the system monitor (every 0.5 s,
disks included) and the memory monitors of workers and nannies (every 0.1 s) run on CPU the
flights need. With the last three slowed, a worker's own threads used 0.07-0.09 s of CPU in 20 s
of a sweep instead of 0.20-0.27 s, and the client (scheduler and nannies) 0.15-0.17 s instead of
0.38 s: 2.2 % of two cores down to 0.8 %. A flight's memory (about 0.3 GB) needs no checks each 0.1 s."""


def _prepare(mission_path: str | Path, spec_path: str | Path | None, out: Path, runs: int = 1,
             checked: Callable[[], None] | None = None, plan_path: str | Path | None = None):
    """Check everything, then plan and open the store; (mission, spec, plan, fingerprint).
    Nothing is written until the mission, the sweep file, every run's draw and the store have
    been found good. checked(): called once the mission, the sweep file and the store are, just
    before planning (the sweep starts its cluster then). The plan: the store's own when it has
    one (what its runs flew), else the plan file plan_path (`--plan`), else made now."""
    m = load_mission(mission_path)
    spec = load_spec(spec_path)
    fp = fingerprint(m.source, spec)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a directory")
    meta_path = out / "campaign.json"
    fresh = not meta_path.exists()
    if fresh and out.is_dir() and any(out.iterdir()):
        raise InputError(f"--out {out}: a directory that holds no campaign and is not empty; choose another --out")
    if not fresh:
        try:
            old = json.loads(meta_path.read_text())
        except (OSError, ValueError):
            old = None
        if not isinstance(old, dict) or "fingerprint" not in old:
            raise InputError(f"--out {out}: campaign.json is unreadable; choose another --out") from None
        if old["fingerprint"] != fp:
            raise InputError(f"--out {out}: holds another campaign (its mission or sweep file differ); choose another --out")
    stored = campaign_plan(out) if not fresh and (out / "plan.json").exists() else None  # a damaged one is said now
    given = None if plan_path is None else plan_for(plan_path, m, str(mission_path))
    if stored is not None and given is not None and not same_orbits(given, stored):
        raise InputError(f"--plan {plan_path}: the store's runs fly another plan (its plan.json); leave --plan out to resume it")
    for k in range(runs):  # every draw checked before planning, writing or flying (the orbit's attachments are the mission's)
        draw_run(spec, m, np.asarray(m.load.attachments_frd_m, float), k)
    if checked is not None:
        checked()
    plan = stored if stored is not None else given if given is not None else plan_mission(m)
    if not plan.feasible:
        raise NotFlyable(f"{mission_path}: the plan is not flyable (nonstop-mav plan says why): nothing to sweep")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"--out {out}: cannot create the store ({e.strerror})") from None
    if fresh:  # first: the file that makes the directory a store (a store without it is refused)
        with atomic_writer(meta_path) as f:
            json.dump({"fingerprint": fp, "mission": str(mission_path), "spec_file": None if spec_path is None else str(spec_path),
                       "spec": spec.as_dict()}, f, indent=1)
    (out / "runs").mkdir(exist_ok=True)
    if fresh or not (out / "plan.json").exists():
        save_plan(plan, out / "plan.json")
    return m, spec, plan, fp


def _lock(out: Path):
    """Hold the store for this sweep (an open file under an exclusive lock, released when the
    process ends): two sweeps on one store would fly every run twice and count the attempts of
    both. InputError if another sweep holds it."""
    try:
        f = open(Path(out) / "lock", "a+")
    except OSError as e:
        raise InputError(f"--out {out}: cannot open the store's lock ({e.strerror})") from None
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.seek(0)
        holder = f.read().strip() or "another process"
        f.close()
        raise InputError(f"--out {out}: another sweep ({holder}) is flying this store; wait for it or choose another --out") from None
    f.seek(0)
    f.truncate()
    f.write(f"pid {os.getpid()}")
    f.flush()
    return f


def stored_rows(out: Path) -> dict[int, dict]:
    """The rows in the store by run; a file that is not a row (damaged by hand) is left out, so
    its run is flown again."""
    rows = {}
    for p in sorted((Path(out) / "runs").glob("*.json")):
        try:
            r = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(r, dict) and isinstance(r.get("run"), int) and isinstance(r.get("status"), str) \
                and p.stem == f"{r['run']:06d}" and all(_number_or_none(r.get(f)) for f in FIGURES[2:]):
            rows[r["run"]] = r
    return rows


def _flown(out: Path, runs: int) -> dict[int, dict]:
    """The stored rows of runs 0..runs-1 that need no flight again (a failed run is flown again)."""
    return {k: r for k, r in stored_rows(out).items() if k < runs and r["status"] != "failed"}


def _number_or_none(v) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))


def replay_command(mission_path, spec_path, out, k: int) -> str:
    spec = f" --spec {shlex.quote(str(spec_path))}" if spec_path is not None else ""
    return f"nonstop-mav sweep {shlex.quote(str(mission_path))}{spec} --out {shlex.quote(str(out))} --replay {k}"


CONNECT_S = 20.0
"""How long --scheduler's address may take to answer as a Dask scheduler (Dask's own 10 s
timeout covers the connection, not a listener that accepts and never speaks)."""


def _connect(address: str) -> Client:
    """A client of the Dask scheduler at address, or InputError in one line: nobody there, a
    service that is not Dask's (a web server's answer decoded as a frame asked for exabytes),
    or silence past CONNECT_S."""
    box: dict = {}

    def attempt():
        try:
            box["client"] = Client(address, timeout="10s")
        except BaseException as e:  # noqa: BLE001 - whatever it was, it is said in one line below
            box["error"] = e
    t = threading.Thread(target=attempt, name="nonstop-mav-connect", daemon=True)
    t.start()
    t.join(CONNECT_S)
    if "client" in box:
        return box["client"]
    e = box.get("error")
    if e is None:
        why = f"nothing answered as one in {CONNECT_S:g} s"
    elif isinstance(e, (OSError, TimeoutError, ValueError)):
        why = str(e).splitlines()[0] if str(e) else type(e).__name__
    else:
        why = f"the service there speaks another protocol: {type(e).__name__}"
    raise InputError(f"--scheduler {address!r}: no Dask scheduler answers ({why})")


def _await_workers(client: Client, address: str, say, every_s: float = 60.0) -> None:
    """Return once the scheduler has a worker, saying every every_s that it has none yet (a
    batch system's workers may queue for a while; Ctrl-C stops, the store keeps what is flown)."""
    while not client.scheduler_info()["workers"]:
        say(f"sweep: no worker has joined {address} yet; waiting (start them with `dask worker {address}`; Ctrl-C stops)")
        try:
            client.wait_for_workers(1, timeout=every_s)
        except TimeoutError:
            pass


def _cluster(opts: SweepOptions, mission_path: str | Path | None = None):
    """(client, cluster): the given scheduler's (cluster None), or a local cluster's, whose
    workers are warmed for mission_path's flights (runs.warm_worker) before it is handed back."""
    if opts.scheduler is not None:
        return _connect(opts.scheduler), None
    # Workers forked from the streamer's fork server (started here, in the client) rather than
    # spawned: each starts with the package imported. Each still starts a fork server of its
    # own for its streamers (warm_worker, while the client plans).
    method = "forkserver" if start_fork_server() else "spawn"
    dask.config.set({"distributed.worker.daemon": False, "distributed.scheduler.allowed-failures": 1,
                     "distributed.logging.distributed": "error", "distributed.worker.multiprocessing-method": method,
                     **WORKER_QUIET})
    workers = opts.workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None, silence_logs=50)
    client = Client(cluster)
    if mission_path is not None:
        client.run(warm_worker, str(Path(mission_path).resolve()))
    return client, cluster


def _cluster_while_planning(opts: SweepOptions, out: Path, runs: int, mission_path: str | Path):
    """(checked, cluster): checked() for _prepare, which starts a local cluster in the background
    (its workers' start-up overlaps the planning) unless the store holds every run
    already, or connects to the given scheduler at once (an address nobody answers is bad input,
    said before anything is planned); cluster() waits for it: (client, cluster) or None."""
    started: list[Future] = []

    def checked() -> None:
        if len(_flown(out, runs)) >= runs:
            return
        if opts.scheduler is not None:
            done: Future = Future()
            done.set_result(_cluster(opts))
            started.append(done)
            return
        pool = ThreadPoolExecutor(1, thread_name_prefix="nonstop-mav-cluster")
        started.append(pool.submit(_cluster, opts, mission_path))
        pool.shutdown(wait=False)

    def cluster():
        return started[0].result() if started else None
    return checked, cluster


def _close(client_cluster) -> None:
    if client_cluster is not None:
        client, cluster = client_cluster
        client.close()
        if cluster is not None:
            cluster.close()


def sweep(mission_path: str | Path, spec_path: str | Path | None, opts: SweepOptions, say=None) -> dict:
    """Run (or resume) a campaign; its summary. Rows and files are in opts.out."""
    loud = say or (lambda s: print(s, file=sys.stderr, flush=True))
    say = loud if opts.progress else (lambda s: None)  # --quiet: no header, cluster or progress lines
    out = Path(opts.out)
    if not 1 <= opts.runs <= MAX_RUNS:
        raise InputError(f"--runs: 1 to {MAX_RUNS}, got {opts.runs}")
    if opts.workers is not None and opts.scheduler is not None:
        raise InputError("--workers: for the local cluster; a scheduler's workers are started with it")
    if opts.workers is not None and not 1 <= opts.workers <= MAX_WORKERS:
        raise InputError(f"--workers: 1 to {MAX_WORKERS}, got {opts.workers}")
    with contextlib.ExitStack() as held:  # the store's lock, from before planning (a store that exists) to the table
        fresh = not (out / "campaign.json").is_file()
        if not fresh:
            held.enter_context(_lock(out))
        return _fly_campaign(mission_path, spec_path, opts, out, say, loud, held if fresh else None)


def _fly_campaign(mission_path, spec_path, opts: SweepOptions, out: Path, say, loud, lock_when_made: contextlib.ExitStack | None) -> dict:
    """sweep's work once its options are checked: plan, fly what is missing, write the products.
    A new store is locked (into lock_when_made) as soon as it is made. say: the progress lines;
    loud: what is said even under --quiet (a scheduler that has no worker to fly on)."""
    checked, background = _cluster_while_planning(opts, out, opts.runs, mission_path)
    try:
        m, spec, plan, fp = _prepare(mission_path, spec_path, out, opts.runs, checked, opts.plan)
        if lock_when_made is not None:
            lock_when_made.enter_context(_lock(out))
    except BaseException:
        _close(background())
        raise
    done = _flown(out, opts.runs)
    todo = [k for k in range(opts.runs) if k not in done]
    say(f"sweep {m.name}: {opts.runs} runs of {spec.flight_s(plan.orbit.period_s):.0f} s; "
        f"{len(done)} stored, {len(todo)} to fly")
    t0 = time.perf_counter()
    interrupted = False
    failed: list[int] = []
    started = background()
    if not todo:
        _close(started)
    else:
        client, cluster = started or _cluster(opts, mission_path)
        try:
            nw = len(client.scheduler_info()["workers"])
            say(f"sweep: Dask {'scheduler ' + opts.scheduler if opts.scheduler else 'local cluster'}, {nw} worker{'' if nw == 1 else 's'}")
            if opts.scheduler is not None:
                _await_workers(client, opts.scheduler, loud)
            waiting, store = iter(todo), str(out.resolve())
            futs: dict = {}
            running = as_completed()

            def submit_more():
                """Keep two runs per worker thread at the scheduler, not the whole campaign: a
                campaign of 10^5 runs starts at once and stops at once (its futures took tens of
                seconds to submit and to cancel), and workers that join later are counted."""
                room = max(4, 2 * sum(client.nthreads().values())) - running.count()
                for k in itertools.islice(waiting, max(room, 0)):
                    f = client.submit(run_one, store, spec, k, opts.keep_files, key=f"run-{fp}-{k}", retries=1, pure=False)
                    futs[f] = k
                    running.add(f)
            submit_more()
            n_done = 0
            for fut in running:
                k = futs.pop(fut)
                submit_more()
                try:
                    row = fut.result()
                except Exception as e:  # raised twice, or its worker died twice: the run is failed
                    failed.append(k)
                    row = {"run": k, "status": "failed", "reasons": f"{type(e).__name__}: {e}"}
                    write_row(out, row)
                done[k] = row
                n_done += 1
                if opts.progress:
                    el = time.perf_counter() - t0
                    counts = _counts(done.values())
                    eta = el / n_done * (len(todo) - n_done)
                    say(f"sweep: {len(done)}/{opts.runs} runs ({', '.join(f'{v} {s}' for s, v in counts.items() if v)}); "
                        f"{n_done / el * 3600:.0f} runs/h, {eta / 60:.1f} min to go")
        except KeyboardInterrupt:
            interrupted = True
        finally:
            _close((client, cluster))
    wall = time.perf_counter() - t0
    rows, plot = write_products(out, spec, opts.runs, m.name)
    worst = worst_runs(rows)
    counts = _counts(rows)
    summary = {
        "status": "interrupted" if interrupted else "done", "mission": m.name, "runs": opts.runs, "stored": len(rows),
        "counts": counts, "flown_now": len(todo) if not interrupted else None, "wall_time_s": wall,
        "runs_per_hour": (len(todo) / wall * 3600) if todo and not interrupted and wall > 0 else None,
        "retried": [r["run"] for r in rows if r.get("attempt", 1) > 1], "failed": sorted(failed),
        "worst": [{"run": r["run"], "status": r["status"], "load_position_error_max_m": r.get("load_position_error_max_m"),
                   "load_attitude_error_max_deg": r.get("load_attitude_error_max_deg"),
                   "replay": replay_command(mission_path, spec_path, out, r["run"])} for r in worst],
        "files": {"table": str(out / "results.csv"), "plot": None if plot is None else str(plot), "store": str(out)},
    }
    return summary


def write_products(out: Path, spec: SweepSpec, runs: int, name: str) -> tuple[list[dict], Path | None]:
    """results.csv and sweep.png of the stored runs 0..runs-1; (their rows in run order, the
    plot's path or None when no run is stored)."""
    rows = [r for k, r in sorted(stored_rows(out).items()) if k < runs]
    write_table(rows, out / "results.csv")
    if not rows:
        return rows, None
    plot_sweep(rows, varied_factors(spec), out / "sweep.png", f"{name}: {len(rows)} runs")
    return rows, out / "sweep.png"


def _counts(rows) -> dict[str, int]:
    c = {"ok": 0, "degraded": 0, "lost": 0, "unflyable": 0, "failed": 0, "other": 0}
    for r in rows:
        c[r["status"] if r["status"] in c else "other"] += 1
    return c


def varied_factors(spec: SweepSpec) -> list[str]:
    return [n for n in FACTORS if n in spec.factors and spec.factors[n].varies]


def worst_runs(rows: list[dict], n: int = 5) -> list[dict]:
    """The runs to look at first: lost, unflyable (no trim at the plan's start in that world),
    failed, then by the load's worst attitude error."""
    rank = {"lost": 0, "unflyable": 1, "failed": 2}

    def key(r):
        a = r.get("load_attitude_error_max_deg")
        return (rank.get(r["status"], 3), -(a if a is not None and math.isfinite(a) else 0.0))
    return sorted(rows, key=key)[:n]


def write_table(rows: list[dict], path: Path) -> None:
    """results.csv: one row per run, the factors first, then the figures."""
    cols = ["run", "attempt"]
    for r in rows:
        cols += [c for c in r if c not in cols]
    with atomic_writer(path, newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({c: _cell(r.get(c)) for c in cols})


def _cell(v):
    if isinstance(v, float):
        return repr(v)  # every digit: a replay is compared exactly
    return "" if v is None else v


def replay(mission_path: str | Path, spec_path: str | Path | None, out: Path, k: int) -> dict:
    """Fly run k of a stored campaign again, alone, with its files in out/replay-K; the row and
    how it compares with the stored one (figures equal to the last digit, or what differs)."""
    if k < 0:
        raise InputError(f"--replay: a run number (0 or more), got {k}")
    if not (Path(out) / "campaign.json").exists():
        raise InputError(f"--out {out}: no campaign is stored there to replay")
    rows = stored_rows(Path(out))
    if k > max(rows, default=-1):  # a run inside the range but not flown yet is flown
        held = f"runs 0-{max(rows)}" if rows else "no run yet"
        raise InputError(f"--replay {k}: the store holds {held}; a run beyond them is flown by the sweep (--runs {k + 1})")
    _, spec, _, _ = _prepare(mission_path, spec_path, Path(out))
    fdir = Path(out) / f"replay-{k:06d}"
    row = run_one(str(out), spec, k, out=str(fdir))
    stored = rows.get(k)  # a replay writes no row
    diffs = None
    if stored is not None and stored["status"] != "failed":
        diffs = {f: [stored.get(f), row.get(f)] for f in FIGURES if _differs(stored.get(f), row.get(f))}
    return {"run": k, "row": row, "stored": stored is not None, "identical": diffs == {} if diffs is not None else None,
            "differences": diffs, "files": str(fdir)}


def _differs(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return not (a == b or (np.isnan(a) and np.isnan(b)))
    return a != b
