"""The plan's prediction of the load's errors in the air (planner/air_response.py) against flights,
and the fit of its factors (air_response.CALIBRATION).

Plans missions/n5.yaml and n10.yaml as shipped (their light breeze) and flies each plan in process
(fly_in_process: the JSBSim carriers on sensors, the lines, the load controller as the streamer
builds it) at several turbulence intensities, --seeds seeds each. Prints the flown median RMS
beside the model's two parts (the carriers' own errors, the air's), fits the factors, and gives
each point's prediction over its flown median with the fitted factors.

    python benchmarks/air_response.py [--seeds 4] [--periods 6] [--jobs 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

ROOT = Path(__file__).resolve().parents[1]
W20_MPS = (0.0, 1.93, 3.86, 7.72)  # the wind at 20 ft: calm, the breeze's own, twice it, MIL-F-8785C's light


def one_flight(mission: str, plan: str, w20: float, seed: int, periods: float) -> dict:
    """One in-process flight (in its own process: a campaign's runs do not share a numba cache or a
    JSBSim), its load errors after the first period."""
    from nonstop_mav.control.load import LoadControlConfig, LoadController
    from nonstop_mav.flight.inprocess import fly_in_process
    from nonstop_mav.mission import load_mission
    from nonstop_mav.physics.air import TurbulenceConfig
    from nonstop_mav.planner.plan_file import load_plan
    from nonstop_mav.sim.metrics import load_errors

    m = load_mission(mission)
    m = dataclasses.replace(m, air=dataclasses.replace(m.air, turbulence=TurbulenceConfig("dryden", "wind", w20)))
    o = load_plan(plan).orbit
    ac = m.aircraft
    ctl = LoadController(o, LoadControlConfig(), limit_m=m.design.tracking_budget.along_cable_m,
                         tension_range_n=(ac.tension_min_n, ac.tension_max_n))
    log = fly_in_process(m, o, periods * o.period_s, controller=ctl, seed=seed, setpoint_period_s=0.02)
    pe, ae = load_errors(log, o.load_pos_ned_m, o.R_ned_from_frd)
    sel = log.time_s >= o.period_s
    return {"att_rms": float(np.sqrt(np.mean(ae[sel] ** 2))), "att_max": float(ae[sel].max()),
            "pos_rms": float(np.sqrt(np.mean(pe[sel] ** 2))), "pos_max": float(pe[sel].max())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--periods", type=float, default=6.0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="out/air_response")
    ap.add_argument("--one", nargs=4, help=argparse.SUPPRESS)  # mission plan w20 seed: one flight, JSON on stdout
    a = ap.parse_args()
    if a.one:
        print(json.dumps(one_flight(a.one[0], a.one[1], float(a.one[2]), int(a.one[3]), a.periods)))
        return

    from nonstop_mav.mission import load_mission
    from nonstop_mav.physics.air import TurbulenceConfig
    from nonstop_mav.planner import air_response as ar
    from nonstop_mav.planner.plan import make_plan
    from nonstop_mav.planner.plan_file import save_plan

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in ("n5", "n10"):
        mission = str(ROOT / "missions" / f"{name}.yaml")
        m = load_mission(mission)
        plan = make_plan(m)
        pf = out / f"{name}.plan.json"
        save_plan(plan, pf)
        jobs = [(w, s) for w in W20_MPS for s in range(1, a.seeds + 1)]

        def run(job):
            w, s = job
            r = subprocess.run([sys.executable, __file__, "--periods", str(a.periods), "--one", mission, str(pf), str(w), str(s)],
                               capture_output=True, text=True, env=os.environ, check=True)
            return json.loads(r.stdout.strip().splitlines()[-1])

        with ThreadPoolExecutor(a.jobs) as ex:
            flown = list(ex.map(run, jobs))
        for w in W20_MPS:
            fl = [f for (ww, _), f in zip(jobs, flown) if ww == w]
            mm = dataclasses.replace(m, air=dataclasses.replace(m.air, turbulence=TurbulenceConfig("dryden", "wind", w)))
            keep = dict(ar.CALIBRATION)
            ar.CALIBRATION.update(k_track_att=1.0, k_track_pos=1.0, k_air_att=0.0, k_air_pos=0.0)
            t = ar.predict(mm, plan.orbit)
            ar.CALIBRATION.update(k_air_att=1.0, k_air_pos=1.0)
            both = ar.predict(mm, plan.orbit)
            ar.CALIBRATION.update(keep)
            row = (name, w, both.sigma_u_mps, t.attitude_rms_deg, float(np.sqrt(max(both.attitude_rms_deg ** 2 - t.attitude_rms_deg ** 2, 0.0))),
                   t.position_rms_m, float(np.sqrt(max(both.position_rms_m ** 2 - t.position_rms_m ** 2, 0.0))),
                   float(np.median([f["att_rms"] for f in fl])), float(np.median([f["pos_rms"] for f in fl])),
                   float(np.median([f["att_max"] / f["att_rms"] for f in fl])), float(np.median([f["pos_max"] / f["pos_rms"] for f in fl])),
                   max(f["att_max"] for f in fl))
            rows.append(row)
            print(f"{name} W20 {w:g} m/s (sigma_u {row[2]:.2f}): model carriers {row[3]:.2f} deg / {row[5]:.3f} m, air {row[4]:.2f} deg / "
                  f"{row[6]:.3f} m; flown median {row[7]:.2f} deg / {row[8]:.3f} m (worst max {row[11]:.1f} deg), max/RMS {row[9]:.2f} / "
                  f"{row[10]:.2f}", flush=True)
    R = np.array([r[3:9] for r in rows], float)
    fits = {}
    for label, (it, ia, ifl) in (("att", (0, 1, 4)), ("pos", (2, 3, 5))):
        def res(k, it=it, ia=ia, ifl=ifl):
            return np.log(np.sqrt((k[0] * R[:, it]) ** 2 + (k[1] * R[:, ia]) ** 2) / R[:, ifl])
        f = least_squares(res, [1.4, 1.4])
        fits[label] = f.x
        print(f"{label}: k_track {f.x[0]:.2f}, k_air {f.x[1]:.2f}; predicted / flown median per point "
              f"{', '.join(f'{x:.2f}' for x in np.exp(f.fun))}")
    print(f"CALIBRATION = {{'k_track_att': {fits['att'][0]:.2f}, 'k_track_pos': {fits['pos'][0]:.2f}, "
          f"'k_air_att': {fits['att'][1]:.2f}, 'k_air_pos': {fits['pos'][1]:.2f}}} (in use: {ar.CALIBRATION})")


if __name__ == "__main__":
    main()
