"""Methods "paper" and "fixed-wing" side by side on the same missions, in one run.

For the shipped missions and six geometries of our own (odd and even n from 3 to 12, random
and symmetric attachments, with and without wind) this prints, per method: flyable or not,
speed_ratio (fastest over slowest airspeed anywhere on the orbit), the worst normalised
margin and the binding constraint, the load's tilt sensitivity, and the plan time.

    python benchmarks/plan_methods.py [--only NAME ...]
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

import numpy as np
import yaml

from nonstop_mav.mission import load_mission, parse_mission
from nonstop_mav.paper.linear import ring_attachments
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.planner.report import summary

ROOT = Path(__file__).resolve().parents[1]


def variant(n: int, mass: float, b: np.ndarray, wind=(0.0, 0.0, 0.0), name: str = "variant") -> dict:
    d = yaml.safe_load((ROOT / "missions" / "n10.yaml").read_text())
    d["name"] = name.split()[0] + "-" + "-".join(name.split()[1:]).replace(",", "") if " " in name else name
    d["load"]["mass_kg"] = mass
    d["load"]["attachments_frd_m"] = np.asarray(b).tolist()
    d["wind"] = {"ned_mps": list(wind)}
    d["design"] = {"method": "fixed-wing"}
    return d


def random_attachments(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = rng.uniform(0.8, 1.5, n)
    return np.column_stack([r * np.cos(ang), r * np.sin(ang), -rng.uniform(0.0, 0.6, n)])


def missions() -> dict[str, dict]:
    out = {
        "n5 (shipped)": load_mission(ROOT / "missions" / "n5.yaml").source,
        "n10 (shipped)": load_mission(ROOT / "missions" / "n10.yaml").source,
        # Small teams need the attachments above the centre of mass (a load hanging below its
        # frame): with fewer than six cables only that pendulum effect stabilises the load.
        "n3 ring above CoM": variant(3, 1.2, ring_attachments(3, z_m=-0.5)),
        "n4 random": variant(4, 1.6, random_attachments(4, 4)),
        "n6 ring, wind 3 m/s": variant(6, 2.4, ring_attachments(6, z_m=-0.3), (3.0, 0.0, 0.0)),
        "n7 random, wind 4 m/s": variant(7, 2.8, random_attachments(7, 7), (0.0, 4.0, 0.0)),
        "n8 ring": variant(8, 3.2, ring_attachments(8)),
        "n12 random, wind 3 m/s": variant(12, 4.8, random_attachments(12, 12), (-2.0, 2.0, 0.0)),
    }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", help="substrings of mission names to run")
    args = ap.parse_args()
    print(f"{'mission':24} {'method':10} {'flyable':>7} {'speed ratio':>11} {'worst margin':>12} {'binding':>22} {'tilt':>8} {'plan [s]':>8}")
    for name, src in missions().items():
        if args.only and not any(o in name for o in args.only):
            continue
        for method in ("paper", "fixed-wing"):
            d = copy.deepcopy(src)
            d.setdefault("design", {})["method"] = method
            if method == "paper":  # the kindest uniform time law for a fixed-wing (the paper's 2 pi s would crawl)
                d["design"]["period_s"] = "airspeed"
            m = parse_mission(d)
            t0 = time.perf_counter()
            plan = make_plan(m)
            wall = time.perf_counter() - t0
            sm = summary(plan)
            b = sm["binding"]
            tilt = sm["sensitivity"]["tilt_deg_per_m"]
            tilt_s = f"{tilt:8.1f}" if np.isfinite(tilt) else "unstable"
            print(f"{name:24} {method:10} {'yes' if sm['feasible'] else 'NO':>7} {sm['speed_ratio']:11.3f} {b['normalized']:12.3f} "
                  f"{b['constraint']:>22} {tilt_s:>8} {wall:8.2f}", flush=True)


if __name__ == "__main__":
    main()
