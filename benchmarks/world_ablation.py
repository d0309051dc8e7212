"""What each part of the real world does to the load: the ablation table of the "real world in
the simulator" issue.

Flies missions/n5.yaml and missions/n10.yaml open loop (today's control: every carrier tracks
its planned orbit) for `--periods` orbit periods in lockstep, over MAVLink with signing on,
through the same code path as `nonstop-mav fly`, with the same seed in every row:

    ideal        the laboratory world (`--world ideal`)
    sensing      + sensors and the onboard estimator alone (RTK GNSS, IMU, baro, pitot, mag, load cell)
    model error  + the autopilot's airframe model off the plant alone
    turb light   + light Dryden turbulence alone     turb moderate: moderate alone
    wind 5 m/s   + a 5 m/s mean wind from the north alone (the plan is made for it)
    cables       + lines with weight and drag alone (the plan accounts for them)
    cables + wind  the lines in the 5 m/s wind: the plan's own world, with perfect sensing
    all light    everything together as missions/n5.yaml ships it: sensing, model error, light
                 turbulence, cables (the default world)
    all moderate the same in moderate turbulence
    all + wind   the default world in a 5 m/s mean wind

Columns: carrier tracking error along / across / vertical to the planned path (RMS over the
carriers and the flight after its first period, m), load position and attitude error (RMS and
max), tension range at the load end and the hook end (N), slack events, minimum airspeed (m/s),
and the extra thrust (mean propeller thrust over the ideal row's, N per carrier).

    python benchmarks/world_ablation.py [--periods 10] [--missions n5 n10] [--rows ideal all ...]
"""

from __future__ import annotations

import argparse
import copy
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from nonstop_mav.errors import InputError
from nonstop_mav.flight.fly import FlyOptions, fly
from nonstop_mav.mission import load_mission, parse_mission
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.planner.report import summary
from nonstop_mav.sim.log import FlightLog

ROOT = Path(__file__).resolve().parents[1]

OFF = {"sensors": "ideal", "model_error": "none", "air": "none"}
ROWS = {
    "ideal": {"world": "ideal"},
    "sensing": {**OFF, "sensors": "rtk", "line": False},
    "model error": {**OFF, "model_error": {}, "line": False},
    "turb light": {**OFF, "air": {"turbulence": {"severity": "light"}}, "line": False},
    "turb moderate": {**OFF, "air": {"turbulence": {"severity": "moderate"}}, "line": False},
    "wind 5 m/s": {**OFF, "wind": [-5.0, 0.0, 0.0], "line": False},
    "cables": {**OFF},
    "cables + wind": {**OFF, "wind": [-5.0, 0.0, 0.0]},
    "all light": {},
    "all moderate": {"air": {"turbulence": {"severity": "moderate"}}},
    "all + wind": {"wind": [-5.0, 0.0, 0.0]},
}


def variant(source: dict, row: dict) -> dict:
    """The mission's YAML with one row's world."""
    d = copy.deepcopy(source)
    for k, v in row.items():
        if k == "line":
            if not v:
                d["cables"]["line"] = "none"
                d["cables"]["elastic"] = "none"
        elif k == "wind":
            d["wind"] = {"ned_mps": v}
        else:
            d[k] = v
    return d


def path_errors(log: FlightLog, orbit, t_from_s: float) -> tuple[float, float, float]:
    """RMS hook error along, across and vertical to the planned path (m) after t_from_s, over
    every carrier: along the planned ground velocity, vertical the down axis with the along part
    removed, across the third axis."""
    sel = log.time_s >= t_from_s
    kin = orbit.at_time(log.time_s[sel])
    err = log.hook_pos_ned_m[sel] - kin.pos_ned_m
    e_along = kin.vel_ned_mps / np.linalg.norm(kin.vel_ned_mps, axis=-1, keepdims=True)
    down = np.broadcast_to([0.0, 0.0, 1.0], e_along.shape)
    e_vert = down - np.sum(down * e_along, axis=-1, keepdims=True) * e_along
    e_vert /= np.linalg.norm(e_vert, axis=-1, keepdims=True)
    e_cross = np.cross(e_vert, e_along)
    rms = [float(np.sqrt(np.mean(np.sum(err * e, axis=-1) ** 2))) for e in (e_along, e_cross, e_vert)]
    return rms[0], rms[1], rms[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periods", type=float, default=10.0)
    ap.add_argument("--missions", nargs="*", default=["n5", "n10"])
    ap.add_argument("--rows", nargs="*", default=list(ROWS))
    a = ap.parse_args()
    hdr = (f"{'mission':7} {'world':14} {'along':>6} {'across':>6} {'vert':>6} | {'load m rms':>10} {'max':>6} "
           f"{'deg rms':>7} {'max':>6} | {'T load N':>11} {'T hook N':>11} {'slack':>5} {'Vmin':>5} {'+thrust':>7} | status")
    with tempfile.TemporaryDirectory() as tmp:
        for name in a.missions:
            base = load_mission(ROOT / "missions" / f"{name}.yaml")
            print(hdr, flush=True)
            thrust_ideal = None
            for row in a.rows:
                m = parse_mission(variant(base.source, ROWS[row]))
                plan = make_plan(m)
                o = plan.orbit
                if not plan.feasible:
                    b = summary(plan)["binding"]
                    print(f"{name:7} {row:14} plan REFUSED: {b['constraint']} on carrier {b['carrier']}, margin {b['margin']:.3g} "
                          f"{b['unit']}; flown anyway:", flush=True)
                w0 = time.perf_counter()
                logs = []
                try:
                    s = fly(plan, FlyOptions(duration_s=a.periods * o.period_s, lockstep=True, gcs=None, out=Path(tmp) / name / row,
                                             progress=False, free_ports=True, products=False, streamer_log=False, on_log=logs.append),
                            log=lambda x: None)
                except InputError as e:
                    print(f"{name:7} {row:14} cannot start: {e}", flush=True)
                    continue
                wall = time.perf_counter() - w0
                log = logs[0]
                along, across, vert = path_errors(log, o, o.period_s)
                met = {"position_error_m": s["load_position_error_m"], "attitude_error_deg": s["load_attitude_error_deg"]}
                thrust = float(np.nanmean(log.thrust_n[log.time_s >= o.period_s]))
                if row == "ideal":
                    thrust_ideal = thrust  # the extra thrust of every other row is over this one
                extra = thrust - thrust_ideal if thrust_ideal is not None else float("nan")
                print(f"{name:7} {row:14} {along:6.3f} {across:6.3f} {vert:6.3f} | {met['position_error_m']['rms']:10.3f} "
                      f"{met['position_error_m']['max']:6.3f} {met['attitude_error_deg']['rms']:7.2f} {met['attitude_error_deg']['max']:6.2f} | "
                      f"{log.tension_n.min():5.2f}-{log.tension_n.max():5.2f} {log.hook_tension_n.min():5.2f}-{log.hook_tension_n.max():5.2f} "
                      f"{s['slack_events']:5d} {log.airspeed_mps.min():5.1f} {extra:7.2f} | {s['status']} "
                      f"({'feasible' if plan.feasible else 'NOT flyable'} plan, {wall:.0f} s wall)", flush=True)
                if s["status_reasons"]:
                    print(f"{'':23}{'; '.join(s['status_reasons'])}", flush=True)
    sys.exit(0)


if __name__ == "__main__":
    main()
