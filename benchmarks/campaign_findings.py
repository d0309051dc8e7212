"""What a campaign's results.csv says, as the tables of docs/campaigns/README.md: the outcome
counts, the load's worst errors (median, 90th percentile, worst over the runs), and per factor
the share of runs ok in each third of its drawn range (per value for a choice) and its rank
correlation (Spearman) with the load's attitude error RMS.

    python benchmarks/campaign_findings.py out/n5-realistic/results.csv [more results.csv ...]
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr


def read_rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def number(v: str) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def findings(rows: list[dict]) -> dict:
    """Counts, error quantiles and the per-factor table of one campaign's rows."""
    status = np.array([r["status"] for r in rows])
    counts = {s: int(np.sum(status == s)) for s in ("ok", "degraded", "lost", "unflyable", "failed")}
    quant = {}
    for key in ("load_position_error_max_m", "load_attitude_error_max_deg"):
        v = np.array([number(r.get(key)) for r in rows])
        v = v[np.isfinite(v)]
        quant[key] = (float(np.median(v)), float(np.quantile(v, 0.9)), float(v.max())) if len(v) else None
    att = np.array([number(r.get("load_attitude_error_rms_deg")) for r in rows])
    ok = status == "ok"
    factors = {}
    for name in sorted(k for k in rows[0] if k.startswith("factor_")):
        x = np.array([number(r[name]) for r in rows])
        if not np.all(np.isfinite(x)) or np.ptp(x) == 0:
            continue
        values = np.unique(x)
        if len(values) <= 4:  # a choice: per value
            bins = [x == v for v in values]
            labels = [f"{v:g}" for v in values]
        else:  # thirds of the drawn range
            lo, hi = x.min(), x.max()
            edges = lo + (hi - lo) * np.array([1 / 3, 2 / 3])
            bins = [x < edges[0], (x >= edges[0]) & (x < edges[1]), x >= edges[1]]
            labels = ["low", "mid", "high"]
        shares = [(lab, float(ok[b].mean()) if b.any() else math.nan, int(b.sum())) for lab, b in zip(labels, bins)]
        good = np.isfinite(att)
        rho = float(spearmanr(x[good], att[good]).statistic) if good.sum() > 2 else math.nan
        factors[name[len("factor_"):]] = (shares, rho)
    return {"runs": len(rows), "counts": counts, "quantiles": quant, "factors": factors}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", nargs="+", type=Path)
    a = ap.parse_args()
    for path in a.results:
        f = findings(read_rows(path))
        c, q = f["counts"], f["quantiles"]
        print(f"{path}: {f['runs']} runs; " + ", ".join(f"{v} {k}" for k, v in c.items()))
        for key, unit in (("load_position_error_max_m", "m"), ("load_attitude_error_max_deg", "deg")):
            if q[key] is not None:
                print(f"  {key}: median {q[key][0]:.3f}, p90 {q[key][1]:.3f}, worst {q[key][2]:.3f} {unit}")
        print("  factor: share ok per bin (runs) | Spearman rho with load attitude RMS")
        for name, (shares, rho) in f["factors"].items():
            cells = " / ".join(f"{lab} {s:.2f} ({k})" for lab, s, k in shares)
            print(f"    {name:32s} {cells} | {rho:+.2f}")


if __name__ == "__main__":
    main()
