"""The load-and-cable figures: the paper's own simulation reproduced, the coupled JSBSim flight
of missions/n5.yaml, and the step-size convergence. Writes CSV logs and PNG plots.

    python benchmarks/load_figures.py [--out out/load] [--periods-paper 10] [--periods-n5 5]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from nonstop_mav.carriers.ideal import IdealCarrier, KinematicCarrier
from nonstop_mav.mission import load_mission
from nonstop_mav.paper import PAPER_CABLE_DAMPING_NS_PER_M, PAPER_CABLE_STIFFNESS_N_PER_M, PAPER_LOAD_INERTIA_KGM2, PAPER_LOAD_MASS_KG, paper_setup_orbit
from nonstop_mav.plan import make_plan
from nonstop_mav.plots import plot_flight
from nonstop_mav.sim.flight import cables_for, flight_metrics, load_params, make_carriers, quasi_static_offset, simulate_orbit, write_csv
from nonstop_mav.sim.rigid import LoadParams

ROOT = Path(__file__).resolve().parents[1]


def line(name, m, extra=""):
    p, a, dz = m["load_position_error_m"], m["load_attitude_error_deg"], m["load_vertical_offset_m"]
    print(f"{name:34} pos max {1000 * p['max']:8.2f} mm rms {1000 * p['rms']:7.2f} | att max {a['max']:6.3f} rms {a['rms']:6.3f} deg | "
          f"dz mean {1000 * dz['mean']:6.2f} mm | track max {1000 * m['carrier_tracking_error_m']['max']:7.2f} mm | "
          f"T {m['tension_n']['min']:.2f}-{m['tension_n']['max']:.2f} N | slack {m['slack_events']} {extra}", flush=True)


def paper(out: Path, periods: float) -> None:
    print("== the paper's simulation: ideal carriers (M = 0.01 kg, K1 = 500, K2 = 10, K3 = 20), k = 700 N/m, c = 1 N s/m ==")
    load = LoadParams(PAPER_LOAD_MASS_KG, PAPER_LOAD_INERTIA_KGM2 * np.eye(3))
    for setup, seed in (("n5", 0), ("n10", 10)):
        orbit = paper_setup_orbit(setup, seed)
        cables = cables_for(orbit, PAPER_CABLE_STIFFNESS_N_PER_M, PAPER_CABLE_DAMPING_NS_PER_M)
        for kind, dt in (("ideal", 4e-3), ("ideal", 2e-3), ("kinematic", 4e-3)):
            carriers = [IdealCarrier(dt_s=dt) if kind == "ideal" else KinematicCarrier(dt_s=dt) for _ in range(orbit.n)]
            t0 = time.perf_counter()
            log = simulate_orbit(orbit, load, cables, carriers, periods * orbit.period_s, substeps=2)
            m = flight_metrics(log, orbit)
            pred = quasi_static_offset(log, orbit, cables.stiffness_n_per_m, cables.rest_length_m)
            after = log.time_s > orbit.period_s
            extra = f"| predicted dz mean {1000 * pred[after, 2].mean():6.2f} mm | {time.perf_counter() - t0:.0f} s"
            line(f"{setup} seed {seed} {kind} dt {1000 * dt:.0f} ms", m, extra)
            if kind == "ideal" and dt == 4e-3:
                write_csv(log, out / f"paper_{setup}.csv", decimate=5)
                plot_flight(log, orbit, out / f"paper_{setup}.png", f"paper's simulation, {setup} (seed {seed}), ideal carriers")


def n5(out: Path, periods: float) -> None:
    print("== missions/n5.yaml, fixed-wing plan, JSBSim Skywalker X8 carriers ==")
    m = load_mission(ROOT / "missions" / "n5.yaml")
    plan = make_plan(m)
    orbit = plan.orbit
    cables = cables_for(orbit, m.cables.stiffness_n_per_m, m.cables.damping_ns_per_m)
    for substeps in (2, 4):
        t0 = time.perf_counter()
        log = simulate_orbit(orbit, load_params(m), cables, make_carriers("jsbsim", m), periods * orbit.period_s, substeps=substeps)
        wall = time.perf_counter() - t0
        met = flight_metrics(log, orbit)
        pred = quasi_static_offset(log, orbit, cables.stiffness_n_per_m, cables.rest_length_m)
        after = log.time_s > orbit.period_s
        tilt_pred = np.degrees(np.linalg.norm(pred[after, 3:], axis=1))
        line(f"n5 jsbsim, {substeps} load substeps", met,
             f"| V {met['airspeed_mps']['min']:.2f}-{met['airspeed_mps']['max']:.2f} m/s | predicted tilt rms {np.sqrt(np.mean(tilt_pred**2)):.2f} deg | "
             f"{met['sim_time_s'] / wall:.1f}x real time")
        if substeps == 2:
            write_csv(log, out / "n5_jsbsim.csv", decimate=2)
            plot_flight(log, orbit, out / "n5_jsbsim.png", "missions/n5.yaml with JSBSim carriers",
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
