"""The paper's "linear" method on its own two setups: the baseline every later method must beat.

For 20 seeds each (the n = 5 randomised attachments and the n = 10 ring, 0.5 kg load) this
prints, per seed, the minimum cable tension and the spread max/min of the carrier bearing rate
|dq_i/ds| over all carriers and the whole orbit (with equal cables and a uniform time law this
is the carriers' speed ratio), then median, best and worst. Every figure comes from
verify_problem1, with certified lower bounds on the minima.

    python benchmarks/paper_baseline.py [--seeds 20]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from nonstop_mav.paper.geometry import gravity_wrench, make_grasp
from nonstop_mav.paper.linear import PAPER_LOAD_MASS_KG, paper_n5_attachments, paper_orbit, ring_attachments
from nonstop_mav.paper.verify import verify_problem1


def run(setup: str, seeds: int) -> np.ndarray:
    w = gravity_wrench(PAPER_LOAD_MASS_KG)
    rows = []
    for seed in range(seeds):
        rng = np.random.default_rng(seed)
        b = paper_n5_attachments(rng) if setup == "n5" else ring_attachments(10)
        g = make_grasp(b)
        r = verify_problem1(g, w, paper_orbit(g.k, rng))
        rows.append((seed, r.tension_min_n, r.tension_min_lower_n, r.bearing_rate_min, r.bearing_rate_max,
                     r.bearing_rate_max / r.bearing_rate_min, float(r.solves())))
    return np.array(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args()
    for setup in ("n5", "n10"):
        t0 = time.perf_counter()
        rows = run(setup, args.seeds)
        dt = time.perf_counter() - t0
        print(f"\n== {setup}: paper method, {args.seeds} seeds ({dt:.1f} s) ==")
        print(f"{'seed':>4} {'T_min [N]':>10} {'(bound)':>10} {'rate_min':>10} {'rate_max':>10} {'spread':>10} solves")
        for seed, t, tl, rmin, rmax, spread, ok in rows:
            print(f"{int(seed):4d} {t:10.4f} {tl:10.4f} {rmin:10.5f} {rmax:10.4f} {spread:10.1f} {'yes' if ok else 'NO'}")
        for name, col in (("T_min [N]", 1), ("spread", 5)):
            v = rows[:, col]
            best, worst = (v.max(), v.min()) if col == 1 else (v.min(), v.max())
            print(f"{name:>10}: median {np.median(v):.4g}  best {best:.4g}  worst {worst:.4g}")


if __name__ == "__main__":
    main()
