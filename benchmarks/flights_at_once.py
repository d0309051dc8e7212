"""How much flights slow each other down: the same campaign runs flown by one process alone,
then by as many processes at once as there are cores (no Dask: each process flies its own runs
one after another with `campaign.runs.run_one`, as a sweep's worker does). Prints the wall time
and CPU of a run both ways, each process's first run left out (its imports, models and the
streamer's fork server), measured in this one run. The ratio is what a sweep on this machine
can gain at most before planning, start-up and the last run's tail.

    python benchmarks/flights_at_once.py [--mission n5] [--runs 6] [--periods 3]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
import tempfile
import time
from pathlib import Path

import yaml
from _args import MISSIONS, mission_name

from nonstop_mav.campaign.runs import run_one
from nonstop_mav.campaign.spec import DEFAULT_FACTORS, load_spec
from nonstop_mav.campaign.sweep import _prepare


def _fly(store: str, spec_path: str, runs: int, out) -> None:
    """Runs 0 .. runs - 1 of the campaign in `store`; puts (wall s, CPU s) of each but the first."""
    spec = load_spec(spec_path)
    got = []
    for k in range(runs):
        t0 = time.perf_counter()
        row = run_one(store, spec, k)
        got.append((time.perf_counter() - t0, row["cpu_s"]))
    out.put(got[1:])


def _at_once(stores: list[str], spec_path: str, runs: int) -> list[tuple[float, float]]:
    """Each store's runs flown by a process of its own, all at once."""
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    ps = [ctx.Process(target=_fly, args=(s, spec_path, runs, q)) for s in stores]
    for p in ps:
        p.start()
    got = [x for _ in ps for x in q.get()]
    for p in ps:
        p.join()
    return got


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", type=mission_name, default="n5")
    ap.add_argument("--runs", type=int, default=6, help="runs per process (the first is left out)")
    ap.add_argument("--periods", type=float, default=3.0)
    a = ap.parse_args()
    cores = os.cpu_count()
    with tempfile.TemporaryDirectory() as tmp:
        spec_path = Path(tmp) / "spec.yaml"
        spec_path.write_text(yaml.safe_dump({"seed": 1, "periods": a.periods, "factors": DEFAULT_FACTORS}))
        alone, together = [], []
        for r in range(2):  # interleaved: this machine's speed drifts over a minute
            stores = [str(Path(tmp) / f"store{r}-{p}") for p in range(cores + 1)]  # the same runs each
            for s in stores:
                _prepare(str(MISSIONS / f"{a.mission}.yaml"), spec_path, Path(s), runs=a.runs)
            alone += _at_once(stores[:1], str(spec_path), a.runs)
            together += _at_once(stores[1:], str(spec_path), a.runs)
    w1, c1 = (statistics.mean(x[i] for x in alone) for i in (0, 1))
    wn, cn = (statistics.mean(x[i] for x in together) for i in (0, 1))
    print(f"{a.mission}, {a.periods:g} periods a run, {a.runs - 1} runs a process counted, twice:")
    print(f"  alone:            {w1:.2f} s wall, {c1:.2f} s CPU a run (flight and its streamer)")
    print(f"  {cores} at once:        {wn:.2f} s wall, {cn:.2f} s CPU a run ({cn / c1:.2f}x the CPU alone)")
    print(f"  runs per hour, {cores} at once over one alone: {cores * w1 / wn:.2f}x")


if __name__ == "__main__":
    main()
