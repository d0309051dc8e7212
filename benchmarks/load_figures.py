"""The load-and-cable figures: the paper's own simulation reproduced from its missions (cables
at their literal rest length and pretensioned), the coupled JSBSim flight of missions/n5.yaml,
and the step-size convergence. Writes CSV logs and PNG plots.

    python benchmarks/load_figures.py [--out out/load] [--periods-paper 10] [--periods-n5 5]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import yaml

from nonstop_mav.carriers.factory import make_carriers
from nonstop_mav.mission import load_mission, parse_mission
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.planner.stiffness import quasi_static_offset
from nonstop_mav.plots import plot_flight
from nonstop_mav.sim.fleet import LocalFleet
from nonstop_mav.sim.log import write_csv
from nonstop_mav.sim.loop import simulate_orbit
from nonstop_mav.sim.metrics import flight_metrics
from nonstop_mav.sim.rigid import LoadParams

ROOT = Path(__file__).resolve().parents[1]


def line(name, m, extra=""):
    p, a, dz = m["load_position_error_m"], m["load_attitude_error_deg"], m["load_vertical_offset_m"]
    print(f"{name:40} pos max {1000 * p['max']:8.2f} mm rms {1000 * p['rms']:7.2f} | att max {a['max']:6.3f} rms {a['rms']:6.3f} deg | "
          f"dz mean {1000 * dz['mean']:6.2f} mm | track max {1000 * m['carrier_tracking_error_m']['max']:7.2f} mm | "
          f"T {m['tension_n']['min']:.2f}-{m['tension_n']['max']:.2f} N | slack {m['slack_events']} {extra}", flush=True)


def fly(m, kind, periods, dt_s=None, substeps=2):
    plan = make_plan(m)
    o = plan.orbit
    fleet = LocalFleet(make_carriers(kind, m.n, model=m.aircraft.model, origin=m.origin, wind_ned_mps=m.wind_ned_mps, dt_s=dt_s), o)
    t0 = time.perf_counter()
    log = simulate_orbit(o, LoadParams.of(m.load), fleet, periods * o.period_s, substeps=substeps)
    return plan, log, flight_metrics(log, o), time.perf_counter() - t0


def paper(out: Path, periods: float) -> None:
    print("== the paper's simulation from missions/paper-n5.yaml and paper-n10.yaml: ideal carriers "
          "(M = 0.01 kg, K1 = 500, K2 = 10, K3 = 20), k = 700 N/m, c = 1 N s/m, 0.8 m, period 2 pi s ==")
    for name in ("paper-n5", "paper-n10"):
        for rest in ("given", "pretensioned"):
            d = yaml.safe_load((ROOT / "missions" / f"{name}.yaml").read_text())
            d["cables"]["rest_length"] = rest
            m = parse_mission(d)
            for kind, dt in (("ideal", 4e-3), ("ideal", 2e-3), ("kinematic", 4e-3)):
                plan, log, met, wall = fly(m, kind, periods, dt)
                o = plan.orbit
                pred = quasi_static_offset(o, log.time_s, log.hook_pos_ned_m)
                after = log.time_s > o.period_s
                line(f"{name} rest {rest} {kind} dt {1000 * dt:.0f} ms", met,
                     f"| predicted dz mean {1000 * pred[after, 2].mean():6.2f} mm | {wall:.0f} s")
                if kind == "ideal" and dt == 4e-3:
                    write_csv(log, out / f"{name}_{rest}.csv", decimate=5)
                    plot_flight(log, o, out / f"{name}_{rest}.png", f"the paper's simulation, {name}, rest length {rest}, ideal carriers")


def n5(out: Path, periods: float) -> None:
    print("== missions/n5.yaml, fixed-wing plan, JSBSim Skywalker X8 carriers ==")
    m = load_mission(ROOT / "missions" / "n5.yaml")
    for substeps in (2, 4):
        plan, log, met, wall = fly(m, "jsbsim", periods, substeps=substeps)
        o = plan.orbit
        pred = quasi_static_offset(o, log.time_s, log.hook_pos_ned_m)
        after = log.time_s > o.period_s
        tilt_pred = np.degrees(np.linalg.norm(pred[after, 3:], axis=1))
        line(f"n5 jsbsim, {substeps} load substeps", met,
             f"| V {met['airspeed_mps']['min']:.2f}-{met['airspeed_mps']['max']:.2f} m/s | predicted tilt rms {np.sqrt(np.mean(tilt_pred**2)):.2f} deg | "
             f"{met['sim_time_s'] / wall:.1f}x real time")
        if substeps == 2:
            write_csv(log, out / "n5_jsbsim.csv", decimate=2)
            plot_flight(log, o, out / "n5_jsbsim.png", "missions/n5.yaml with JSBSim carriers",
                        (m.aircraft.airspeed_min_mps, m.aircraft.airspeed_max_mps), (m.aircraft.tension_min_n, m.aircraft.tension_max_n))
    print(f"plan sensitivity: tilt {plan.sensitivity.tilt_max:.1f} deg/m, shift {plan.sensitivity.shift_max:.2f} m/m")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/load")
    ap.add_argument("--periods-paper", type=float, default=10)
    ap.add_argument("--periods-n5", type=float, default=5)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    paper(out, args.periods_paper)
    n5(out, args.periods_n5)
    print(f"wrote CSV logs and PNG plots to {out}")


if __name__ == "__main__":
    main()
