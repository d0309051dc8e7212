"""What the carriers measurably achieve: the figures behind design.tracking_budget's defaults.

Plans each mission, flies it in process (JSBSim X8 carriers, the load on its cables) for
`--periods` periods and, after the first, measures for every carrier how far its tow hook is
from the plan along its planned cable and across it (m), how far its airspeed is from the
planned one (m/s) and how far its bank goes beyond the planned bank (deg). Prints the worst
carrier of each mission and the worst over all, beside the defaults.

    python benchmarks/tracking_budget.py [missions/n5.yaml missions/n10.yaml] [--periods 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path


from nonstop_mav.carriers.factory import make_carriers
from nonstop_mav.mission import TrackingBudget, load_mission
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.sim.fleet import LocalFleet
from nonstop_mav.sim.load import LoadParams
from nonstop_mav.sim.loop import simulate_orbit
from nonstop_mav.sim.metrics import tracking_figures

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("missions", nargs="*", default=[str(ROOT / "missions" / "n5.yaml"), str(ROOT / "missions" / "n10.yaml")])
    ap.add_argument("--periods", type=float, default=5.0)
    a = ap.parse_args()
    worst: dict[str, float] = {}
    for path in a.missions:
        m = load_mission(path)
        plan = make_plan(m)
        o = plan.orbit
        fleet = LocalFleet(make_carriers("jsbsim", m.n, model=m.aircraft.model, origin=m.origin, wind_ned_mps=m.wind_ned_mps), o)
        w0 = time.perf_counter()
        log = simulate_orbit(o, LoadParams.of(m.load), fleet, a.periods * o.period_s)
        f = tracking_figures(log, o, o.period_s)
        print(f"{m.name}: {m.n} carriers, {a.periods:g} periods of {o.period_s:.2f} s ({time.perf_counter() - w0:.0f} s wall); "
              f"worst carrier after the first period: along the cable {f['along_cable_m']:.3f} m (RMS {f['along_rms_m']:.3f}), "
              f"across {f['across_cable_m']:.3f} m (RMS {f['across_rms_m']:.3f}), airspeed {f['airspeed_mps']:.2f} m/s, "
              f"bank beyond the plan {f['bank_deg']:.1f} deg", flush=True)
        for k in dataclasses.asdict(TrackingBudget()):
            worst[k] = max(worst.get(k, 0.0), f[k])
    b = dataclasses.asdict(TrackingBudget())
    print("worst over the missions / default budget: " + ", ".join(f"{k} {worst[k]:.3f} / {b[k]:g}" for k in worst))
    sys.exit(0)


if __name__ == "__main__":
    main()
