"""Campaign throughput: the same runs of one campaign flown one after another in this process
(half before, half after the sweep: this machine drifts), and as a `sweep` on a local Dask
cluster (one worker per core); prints runs per hour of each (from the mission file to the
table and plot: planning and products count both ways) and their ratio, measured in this one
run, and checks that both gave the same figures (naming the runs that differ). Also the CPU a
run costs (its flight and its streamer process, from the rows) and how many cores each
way keeps busy: a flight one after another already keeps its streamer on a second core, so no
sweep can beat it by more than cores x (serial wall per run) / (CPU per run); that bound is
printed, and how fast processes run when every core is busy, relative to one alone (bare JSBSim,
and pure Python: on a shared virtual machine the second was 1.17x-1.6x slower each, the first 2 %).

    python benchmarks/sweep_throughput.py [--mission missions/n5.yaml] [--runs 40] [--periods 5]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import sys
import tempfile
import time
from pathlib import Path

import nonstop_mav  # noqa: F401 - first: the package pins numpy's CPU kernels only if numpy is not imported yet, and the
# sweep's workers (forked from a server that imports the package first) are pinned: unpinned, the serial side's
# figures differed from the sweep's in the last digits (every run)
import yaml  # noqa: E402
from fly_speed import bare_jsbsim_rtf  # noqa: E402 - benchmarks/ is on the path of a script run from it

from nonstop_mav.campaign.runs import FIGURES, run_one
from nonstop_mav.campaign.spec import DEFAULT_FACTORS, load_spec
from nonstop_mav.campaign.sweep import SweepOptions, _prepare, stored_rows, sweep, write_products

ROOT = Path(__file__).resolve().parents[1]


def _bare(seconds: float, out) -> None:
    out.put(bare_jsbsim_rtf(seconds))


def _interpreter(seconds: float, out) -> None:
    """Pure-Python work (dict and float churn, as a flight's Python side does) for about
    `seconds` on the CPU; puts its rate (rounds a CPU second)."""
    table, rounds, c0 = {}, 0, time.process_time()
    while time.process_time() - c0 < seconds:
        for i in range(20000):
            table[i % 5000] = (i * 3.1, str(i))
        rounds += 1
    out.put(rounds / (time.process_time() - c0))


def machine_scaling(cores: int, seconds: float = 10.0, work=_bare) -> float:
    """How much of `cores` this machine gives CPU-bound work: its rate (bare JSBSim's real-time
    factor, or _interpreter's rounds) summed over `cores` processes at once, over `cores` times
    one process alone (1.0: every core as fast as one alone)."""
    ctx = mp.get_context("spawn")
    q = ctx.Queue()

    def run(k):
        ps = [ctx.Process(target=work, args=(seconds, q)) for _ in range(k)]
        for p in ps:
            p.start()
        for p in ps:
            p.join()
        return [q.get() for _ in ps]
    run(1)  # warm-up: the first process after a quiet spell runs slow here
    alone, together = [], []
    for _ in range(2):  # interleaved: this machine's speed drifts over a minute
        alone += run(1)
        together.append(sum(run(cores)))
    return sum(together) / len(together) / (cores * sum(alone) / len(alone))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default=str(ROOT / "missions" / "n5.yaml"))
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--periods", type=float, default=5.0)
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        spec_path = Path(tmp) / "spec.yaml"
        spec_path.write_text(yaml.safe_dump({"seed": 1, "periods": a.periods, "factors": DEFAULT_FACTORS}))
        spec = load_spec(spec_path)
        serial = Path(tmp) / "serial"
        half = a.runs // 2  # the serial runs in two halves, before and after the sweep: this machine drifts
        t0 = time.perf_counter()
        _prepare(a.mission, spec_path, serial)  # planning counts on both sides: the sweep plans too

        def serial_runs(ks, t_before):
            t1 = time.perf_counter()
            for k in ks:
                run_one(str(serial), spec, k)
                print(f"serial: {k + 1}/{a.runs} runs, {t_before + time.perf_counter() - t1:.0f} s", file=sys.stderr, flush=True)
            return time.perf_counter() - t1
        t_serial = time.perf_counter() - t0 + serial_runs(range(half), time.perf_counter() - t0)
        par = Path(tmp) / "dask"
        t0 = time.perf_counter()
        s = sweep(a.mission, spec_path, SweepOptions(runs=a.runs, out=par, workers=a.workers))
        t_par = time.perf_counter() - t0  # the whole command: planning and the cluster's start included
        t_serial += serial_runs(range(half, a.runs), t_serial)
        t0 = time.perf_counter()
        write_products(serial, spec, a.runs, Path(a.mission).stem)  # the sweep's table and plot too
        t_serial += time.perf_counter() - t0
        ra, rb = stored_rows(serial), stored_rows(par)
        differ = {k: [f for f in FIGURES if ra[k][f] != rb[k][f]] for k in range(a.runs)}
        differ = {k: v for k, v in differ.items() if v}
        for k, fs in differ.items():
            print(f"run {k} differs in {', '.join(fs)}: one after another {ra[k]['reasons']!r}, in the sweep {rb[k]['reasons']!r}",
                  file=sys.stderr)
        same = not differ
        cpu_a, cpu_b = (sum(r[k]["cpu_s"] for k in range(a.runs)) for r in (ra, rb))
    cores = os.cpu_count()
    scaling, python = machine_scaling(cores), machine_scaling(cores, work=_interpreter)
    print(f"{a.runs} runs of {Path(a.mission).stem}, {a.periods:g} periods each, {cores} cores:")
    print(f"  one after another in one process: {t_serial:7.1f} s  {a.runs / t_serial * 3600:6.0f} runs/h; "
          f"CPU {cpu_a / a.runs:.2f} s a run (flight and its streamer), {cpu_a / t_serial:.2f} of the {cores} cores busy")
    print(f"  sweep on a local Dask cluster ({a.workers} workers): {t_par:7.1f} s  {a.runs / t_par * 3600:6.0f} runs/h; "
          f"CPU {cpu_b / a.runs:.2f} s a run, {cpu_b / t_par:.2f} of the {cores} cores busy")
    print(f"  ratio (sweep / serial runs per hour): {t_serial / t_par:.2f}x; the most {cores} cores allow at the serial "
          f"CPU per run: {cores * t_serial / cpu_a:.2f}x; outcomes {s['counts']}")
    print(f"  figures of every run identical in both: {same}{'' if same else ' (runs ' + ', '.join(map(str, differ)) + ')'}")
    print(f"  this machine: {cores} bare JSBSim processes at once run at {scaling:.2f} of one alone each, {cores} pure-Python "
          f"ones at {python:.2f}; a run's CPU in the sweep is {cpu_b / cpu_a:.2f}x its CPU one after another")


if __name__ == "__main__":
    main()
