"""The load loop's step responses: a new goal pose (1 m shift, 5 deg tilt) and the payload's mass
stepping by 20 % in flight, with the loop closed and open.

In-process flights with JSBSim carriers and the load controller in the loop (control/load.py),
fed by the load's own GNSS/INS (the mission's load_sensors: rate, latency, noise) and setting
the carriers' setpoints every 0.1 s. The loop learns for `--settle` periods, then at that time:

    shift   the goal moves 1 m north (ramped over 10 s; the hooks translate with it)
    tilt    the goal rolls 5 deg (ramped over 10 s; the moves X^+ gives, then learnt)
    mass    the load becomes 20 % heavier (its inertia with it), the goal unchanged

Per case: the largest error from the goal after the step, the time after the step from which
the error stays inside the band (shift 0.1 m, tilt 0.5 deg, mass 0.05 m), and the errors over
the last period; a plot of the errors against time (--out, PNG).

    python benchmarks/load_steps.py [--missions n5] [--worlds ideal calm] [--settle 3] [--after 4]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from _args import mission_name, positive
from nonstop_mav.control.load import LoadControlConfig, LoadController
from nonstop_mav.flight.inprocess import fly_in_process
from nonstop_mav.mission import load_mission, parse_mission
from nonstop_mav.physics.rotations import rotvec_to_R
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.sim.metrics import load_errors

ROOT = Path(__file__).resolve().parents[1]
WORLDS = {"ideal": {"world": "ideal"}, "calm": {"air": "none"}}
CASES = {"shift": (np.array([1.0, 0.0, 0.0]), np.zeros(3), 1.0, 0.1),
         "tilt": (np.zeros(3), np.radians([5.0, 0.0, 0.0]), 1.0, 0.5),
         "mass": (np.zeros(3), np.zeros(3), 1.2, 0.05)}
"""case: (goal shift m, goal rotation vector rad, mass factor, band: m for shift and mass, deg for tilt)."""


def fly_step(m, orbit, case: str, control: bool, t_step_s: float, duration_s: float):
    """The flight's log and its controller (None open loop)."""
    shift, rot, mass_factor, _ = CASES[case]
    ctl = LoadController(orbit, LoadControlConfig(), limit_m=m.design.tracking_budget.along_cable_m) if control else None
    stepped = [False]

    def on_step(rec, load_sim):
        if stepped[0] or rec.time_s < t_step_s:
            return
        stepped[0] = True
        if mass_factor != 1.0:
            ld = load_sim.load
            load_sim.set_load(dataclasses.replace(ld, mass_kg=mass_factor * ld.mass_kg, inertia_frd_kgm2=mass_factor * ld.inertia_frd_kgm2))
        if ctl is not None and (np.any(shift) or np.any(rot)):
            ctl.set_goal(rec.time_s, shift, rot, ramp_s=10.0)

    return fly_in_process(m, orbit, duration_s, controller=ctl, on_step=on_step), ctl


def goal_errors(log, orbit, ctl, case: str, t_step_s: float):
    """Position (m) and attitude (deg) error from the goal at every logged step (open loop: the
    goal the loop would have been given, ramped as set_goal ramps it)."""
    shift, rot, _, _ = CASES[case]
    if ctl is None or ctl._goal is None:
        ctl = LoadController(orbit)
        if np.any(shift) or np.any(rot):
            ctl.set_goal(t_step_s, shift, rot, ramp_s=10.0)
    g = np.array([ctl.goal_pose(t) for t in log.time_s])
    return load_errors(log, orbit.load_pos_ned_m + g[:, :3], np.array([rotvec_to_R(v) for v in g[:, 3:]]) @ orbit.R_ned_from_frd)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", nargs="+", default=["n5"], type=mission_name)
    ap.add_argument("--worlds", nargs="+", default=list(WORLDS), choices=list(WORLDS))
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--settle", type=positive, default=3.0, help="periods of learning before the step")
    ap.add_argument("--after", type=positive, default=4.0, help="periods flown after the step")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "benchmarks" / "load_steps.png")
    a = ap.parse_args()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    panels = [(mi, w, c) for mi in a.missions for w in a.worlds for c in a.cases]
    fig, axes = plt.subplots(len(panels), 2, figsize=(11, 2.6 * len(panels)), squeeze=False)
    print(f"{'mission':7} {'world':6} {'case':6} {'loop':6} | {'peak m':>7} {'peak deg':>8} | {'in band after s':>15} | "
          f"{'last period m rms':>17} {'max':>6} {'deg rms':>7} {'max':>6} | {'move m':>6}", flush=True)
    for row, (name, world, case) in enumerate(panels):
        src = load_mission(ROOT / "missions" / f"{name}.yaml").source
        src.update(WORLDS[world])
        m = parse_mission(src)
        o = make_plan(m).orbit
        t_step, dur = a.settle * o.period_s, (a.settle + a.after) * o.period_s
        band = CASES[case][3]
        for control in (False, True):
            log, ctl = fly_step(m, o, case, control, t_step, dur)
            pe, ae = goal_errors(log, o, ctl, case, t_step)
            after = log.time_s >= t_step
            err = ae if case == "tilt" else pe
            out = np.nonzero(after & (err > band))[0]
            settle = "never" if len(out) and out[-1] == len(err) - 1 else (
                f"{log.time_s[out[-1]] - t_step:.1f}" if len(out) else "0.0")
            last = log.time_s >= dur - o.period_s
            label = "closed" if control else "open"
            print(f"{name:7} {world:6} {case:6} {label:6} | {pe[after].max():7.3f} {ae[after].max():8.2f} | {settle:>15} | "
                  f"{np.sqrt(np.mean(pe[last] ** 2)):17.3f} {pe[last].max():6.3f} {np.sqrt(np.mean(ae[last] ** 2)):7.2f} {ae[last].max():6.2f} | "
                  f"{ctl.move_max_m if ctl else 0.0:6.3f}", flush=True)
            for j, e in enumerate((pe, ae)):
                axes[row, j].plot(log.time_s - t_step, e, label=label)
        for j, unit in enumerate(("position error from goal (m)", "attitude error from goal (deg)")):
            ax = axes[row, j]
            ax.axvline(0.0, color="k", lw=0.5)
            ax.set_title(f"{name} {world}: {case}", fontsize=9)
            ax.set_ylabel(unit, fontsize=8)
            ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time from the step (s)")
    fig.tight_layout()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=90)
    print(f"plot: {a.out}")


if __name__ == "__main__":
    main()
