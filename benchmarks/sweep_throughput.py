"""Campaign throughput: the same runs of one campaign flown one after another in this process,
then as a `sweep` on a local Dask cluster (one worker per core); prints runs per hour of each
and their ratio, measured in this one run, and checks that both gave the same figures.

    python benchmarks/sweep_throughput.py [--mission missions/n5.yaml] [--runs 40] [--periods 5]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import yaml

from nonstop_mav.campaign.runs import FIGURES, run_one
from nonstop_mav.campaign.spec import DEFAULT_FACTORS, load_spec
from nonstop_mav.campaign.sweep import SweepOptions, _prepare, stored_rows, sweep

ROOT = Path(__file__).resolve().parents[1]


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
        _prepare(a.mission, spec_path, serial)
        t0 = time.perf_counter()
        for k in range(a.runs):
            run_one(str(serial), spec, k)
            print(f"serial: {k + 1}/{a.runs} runs, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
        t_serial = time.perf_counter() - t0
        par = Path(tmp) / "dask"
        t0 = time.perf_counter()
        s = sweep(a.mission, spec_path, SweepOptions(runs=a.runs, out=par, workers=a.workers))
        t_par = time.perf_counter() - t0  # the whole command: planning and the cluster's start included
        ra, rb = stored_rows(serial), stored_rows(par)
        same = all(ra[k][f] == rb[k][f] for k in range(a.runs) for f in FIGURES)
    print(f"{a.runs} runs of {Path(a.mission).stem}, {a.periods:g} periods each, {os.cpu_count()} cores:")
    print(f"  one after another in one process: {t_serial:7.1f} s  {a.runs / t_serial * 3600:6.0f} runs/h")
    print(f"  sweep on a local Dask cluster ({a.workers} workers): {t_par:7.1f} s  {a.runs / t_par * 3600:6.0f} runs/h")
    print(f"  ratio (sweep / serial runs per hour): {t_serial / t_par:.2f}x; outcomes {s['counts']}")
    print(f"  figures of every run identical in both: {same}")


if __name__ == "__main__":
    main()
