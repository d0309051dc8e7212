"""What bounds the load loop in turbulence: the load's error, its sources and what feedback can take back.

Where the load's error comes from, at what frequencies, and what any feedback through these
carriers could take back.

Flies the mission open loop (lockstep over MAVLink, `fly`'s own path) for `--periods` periods in
the given world and splits the load's attitude error (rotation vector, NED):

    periodic    its mean at each phase of the orbit over the periods: what the learning removes;
    aperiodic   the rest: turbulence's share, which no per-phase table can learn;
    explained   how much of the aperiodic part the carriers' own tracking errors along their
                cables account for through the plan's X (1 - residual variance / variance).

Then the aperiodic part's spectrum and the best a feedback loop through the carriers can do
with it: the carriers answer a move about tau late (benchmarks/load_loop_stability.py measures
their lag at the orbit's harmonics; the load's GNSS/INS adds its latency and the setpoints
their period), so an integral loop with 45 deg of phase margin crosses over at pi / (4 tau) and
its sensitivity |S(f)| = |1 / (1 + L)|, L = w_c / (j w) exp(-j w tau), leaves
sqrt(int |S|^2 Phi df) of the aperiodic error. Printed for several tau.

    python benchmarks/load_turbulence_bound.py [--mission n5] [--periods 6] [--severity light]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.signal import welch

from _args import mission_name, positive
from nonstop_mav.control.load import LoadController
from nonstop_mav.flight.fly import FlyOptions, fly
from nonstop_mav.mission import load_mission, parse_mission
from nonstop_mav.paper.periodic import TWO_PI
from nonstop_mav.physics.rotations import R_to_rotvec, quat_to_R
from nonstop_mav.planner.plan import make_plan

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default="n5", type=mission_name)
    ap.add_argument("--periods", type=positive, default=6.0, help="at least 3 (the first is the start's transient)")
    ap.add_argument("--severity", default="light", choices=["none", "light", "moderate", "severe"])
    ap.add_argument("--taus", type=positive, nargs="+", default=[0.3, 0.6, 0.9, 1.2])
    a = ap.parse_args()
    if a.periods < 3.0:
        ap.error(f"--periods: at least 3, got {a.periods:g}")
    src = load_mission(ROOT / "missions" / f"{a.mission}.yaml").source
    src["air"] = "none" if a.severity == "none" else {"turbulence": {"model": "dryden", "severity": a.severity}}
    m = parse_mission(src)
    plan = make_plan(m)
    o = plan.orbit
    logs = []
    with tempfile.TemporaryDirectory() as tmp:
        s = fly(plan, FlyOptions(duration_s=a.periods * o.period_s, lockstep=True, gcs=None, out=Path(tmp), progress=False,
                                 free_ports=True, products=False, streamer_log=False, on_log=logs.append, load_control="off"),
                log=lambda x: None)
    log = logs[0]
    sel = log.time_s >= o.period_s  # the first period is the start's transient
    t = log.time_s[sel]
    dt = float(np.median(np.diff(t)))
    rot = np.array([R_to_rotvec(quat_to_R(q) @ o.R_ned_from_frd.T) for q in log.load_quat_wxyz[sel]])
    ph = o.time_law.phase_of_time(t) % TWO_PI
    bins = 128
    b = (ph / TWO_PI * bins).astype(int) % bins
    mean = np.zeros((bins, 3))
    for k in range(bins):
        mean[k] = rot[b == k].mean(axis=0)
    periodic, aperiodic = mean[b], rot - mean[b]
    # the carriers' errors along their cables, through the plan's X
    ctl = LoadController(o)
    X = np.linalg.pinv(ctl._inv)  # (S, 6, n)
    idx = ctl._index(ph)
    e = np.einsum("tni,tni->tn", log.hook_pos_ned_m[sel] - log.target_pos_ned_m[sel], ctl._dir[idx])
    pred = np.einsum("tjn,tn->tj", X[idx][:, 3:, :], e)
    pred_ap = pred - np.array([pred[b == k].mean(axis=0) if np.any(b == k) else np.zeros(3) for k in range(bins)])[b]
    deg = np.degrees

    def rms(x):
        return float(np.sqrt(np.mean(np.sum(x**2, axis=1))))

    explained = 1.0 - rms(aperiodic - pred_ap) ** 2 / rms(aperiodic) ** 2
    print(f"{a.mission}, {a.severity} turbulence, open loop, {a.periods:g} periods ({s['status']}): attitude error RMS "
          f"{deg(rms(rot)):.2f} deg = periodic {deg(rms(periodic)):.2f} (+) aperiodic {deg(rms(aperiodic)):.2f}")
    print(f"  carriers' errors along their cables: RMS {np.sqrt(np.mean(e**2)):.3f} m (the plan's budget "
          f"{m.design.tracking_budget.along_cable_m:.2f} m); through X they explain {100 * explained:.0f} % of the aperiodic variance")
    f, Pxx = welch(aperiodic, fs=1.0 / dt, nperseg=min(len(t), int(round(o.period_s / dt))), axis=0)
    Phi = deg(deg(Pxx.sum(axis=1)))  # deg^2 / Hz, the three axes together
    df = f[1] - f[0]
    cum = np.cumsum(Phi) * df
    tot = cum[-1]
    for fc in (0.02, 0.05, 0.1, 0.2, 0.5):
        print(f"  aperiodic variance below {fc:4.2f} Hz: {100 * np.interp(fc, f, cum) / tot:5.1f} %")
    for tau in a.taus:
        wc = np.pi / (4.0 * tau)
        w = TWO_PI * np.maximum(f, 1e-9)
        L = wc / (1j * w) * np.exp(-1j * w * tau)
        S2 = np.abs(1.0 / (1.0 + L)) ** 2
        best = np.sqrt(np.sum(S2 * Phi) * df)
        print(f"  feedback through carriers {tau:.1f} s late (crossover {wc / TWO_PI:.3f} Hz): aperiodic {np.sqrt(tot):.2f} -> "
              f"{best:.2f} deg RMS ({np.sqrt(tot) / best:.2f}x)", flush=True)
    sys.exit(0)


if __name__ == "__main__":
    main()
