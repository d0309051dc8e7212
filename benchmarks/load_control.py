"""Closed-loop load holding against open loop: the same flights, the same seeds, side by side.

Flies missions/n5.yaml and missions/n10.yaml for `--periods` orbit periods in lockstep over
MAVLink (signing on, the load's own link to the streamer) with `--load-control off` and `on`, in:

    ideal          the laboratory world
    real calm      sensors, model error, lines, the load's own GNSS/INS (no turbulence, no wind)
    real light     the default world (light turbulence)
    real moderate  moderate turbulence in a 5 m/s wind: the closed-loop issue's acceptance world

Columns: load position (m) and attitude (deg) error, RMS and max, over the flight after its
first period and over its last two periods (what the learning has converged to); the largest
hook move along a cable (m; the plan's tracking budget limits it); status.

    python benchmarks/load_control.py [--periods 10] [--missions n5 n10] [--rows ideal ...]
"""

from __future__ import annotations

import argparse
import copy
import sys
import tempfile
from pathlib import Path

import numpy as np

from _args import mission_name, positive
from nonstop_mav.flight.fly import FlyOptions, fly
from nonstop_mav.mission import load_mission, parse_mission
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.sim.metrics import load_errors

ROOT = Path(__file__).resolve().parents[1]
ROWS = {
    "ideal": {"world": "ideal"},
    "real calm": {"air": "none"},
    "real light": {},
    "real moderate": {"air": {"turbulence": {"severity": "moderate"}}, "wind": {"ned_mps": [-5.0, 0.0, 0.0]}},
}


def errors(log, orbit, t_from_s: float) -> tuple[float, float, float, float]:
    """Load position and attitude error RMS and max (m, deg) from t_from_s on."""
    sel = log.time_s >= t_from_s
    pe, ae = (x[sel] for x in load_errors(log, orbit.load_pos_ned_m, orbit.R_ned_from_frd))
    return float(np.sqrt(np.mean(pe**2))), float(pe.max()), float(np.sqrt(np.mean(ae**2))), float(ae.max())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periods", type=positive, default=10.0, help="at least 3 (the figures skip the first, then take the last 2)")
    ap.add_argument("--missions", nargs="+", default=["n5", "n10"], type=mission_name)
    ap.add_argument("--rows", nargs="+", default=list(ROWS), choices=list(ROWS))
    a = ap.parse_args()
    if a.periods < 3.0:
        ap.error(f"--periods: at least 3, got {a.periods:g}")
    print(f"{'mission':7} {'world':13} {'control':7} | {'after 1st period: m rms':>23} {'max':>6} {'deg rms':>7} {'max':>6} | "
          f"{'last 2: m rms':>13} {'max':>6} {'deg rms':>7} {'max':>6} | {'move m':>6} | status", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for name in a.missions:
            base = load_mission(ROOT / "missions" / f"{name}.yaml")
            for row in a.rows:
                src = copy.deepcopy(base.source)
                src.update(ROWS[row])
                m = parse_mission(src)
                plan = make_plan(m)
                o = plan.orbit
                for control in ("off", "on"):
                    logs = []
                    s = fly(plan, FlyOptions(duration_s=a.periods * o.period_s, lockstep=True, gcs=None, out=Path(tmp) / name / row / control,
                                             progress=False, free_ports=True, products=False, streamer_log=False, on_log=logs.append,
                                             load_control=control), log=lambda x: None)
                    e1 = errors(logs[0], o, o.period_s)
                    e2 = errors(logs[0], o, (a.periods - 2) * o.period_s)
                    lc = s["load_control"] or {}
                    print(f"{name:7} {row:13} {control:7} | {e1[0]:23.3f} {e1[1]:6.3f} {e1[2]:7.2f} {e1[3]:6.2f} | "
                          f"{e2[0]:13.3f} {e2[1]:6.3f} {e2[2]:7.2f} {e2[3]:6.2f} | {lc.get('move_max_m', 0.0):6.3f} | {s['status']}"
                          f"{'' if plan.feasible else ' (plan NOT flyable)'}", flush=True)
    sys.exit(0)


if __name__ == "__main__":
    main()
