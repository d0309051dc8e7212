"""Is the load loop stable, and by how much: its learning map measured and modelled, and margins.

For each mission and world, flies the team in-process with JSBSim carriers (control/stability.py
explains the coordinates): once with no moves, then once per table coefficient (every carrier's
move along its cable at harmonics 0..H, `--amplitude` metres), each for `--periods` periods with
the table fixed (no learning). From the last period of each flight:

    carriers   each carrier's measured move along its cable per commanded move, per harmonic
               (the diagonal's gain and lag; the off-diagonal coupling through the load);
    measured   M = I - A P with P the load's measured answer to each coefficient;
    model      M from the plan's stiffness and the load's frozen-phase dynamics, with perfect
               carriers and with the measured carrier response;
    margins    rho (the share of the learnable error left after a period; < 1 converges), the
               factor on the learning gain at which rho reaches 1, and how much more (later) or
               less (earlier) delay the carriers may add before it does (model, measured carriers).

    python benchmarks/load_loop_stability.py [--missions n5 n10] [--worlds ideal calm]
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from _args import mission_name, positive
from nonstop_mav.control import stability as st
from nonstop_mav.control.load import LoadControlConfig, LoadController
from nonstop_mav.flight.inprocess import fly_in_process
from nonstop_mav.mission import load_mission, parse_mission
from nonstop_mav.paper.periodic import TWO_PI
from nonstop_mav.physics.rotations import R_to_rotvec, quat_to_R
from nonstop_mav.planner.plan import make_plan

ROOT = Path(__file__).resolve().parents[1]
WORLDS = {"ideal": {"world": "ideal"}, "calm": {"air": "none"}}  # calm: the realistic world without turbulence


def fixed_table(ctl: LoadController, c: np.ndarray) -> LoadController:
    """A controller that flies the table of coefficients c and never fades (a TargetSource)."""
    f = copy.deepcopy(ctl)
    f.cfg = dataclasses.replace(f.cfg, stale_s=1e12)
    f.z_rep = st.table_of(ctl, c)
    f._last_meas_t = 0.0
    return f


def flight(m, orbit, ctl: LoadController, c: np.ndarray, periods: float, seed: int):
    return fly_in_process(m, orbit, periods * orbit.period_s, targets=fixed_table(ctl, c), seed=seed)


def sample(log, orbit, ctl: LoadController, times_s: np.ndarray):
    """The load's pose error (T, 6) and every hook's position (T, n, 3) at times_s."""
    idx = np.searchsorted(log.time_s, times_s)
    xi = np.array([np.concatenate([log.load_pos_ned_m[i] - orbit.load_pos_ned_m,
                                   R_to_rotvec(quat_to_R(log.load_quat_wxyz[i]) @ orbit.R_ned_from_frd.T)]) for i in idx])
    return xi, log.hook_pos_ned_m[idx]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", nargs="+", default=["n5"], type=mission_name)
    ap.add_argument("--worlds", nargs="+", default=list(WORLDS), choices=list(WORLDS))
    ap.add_argument("--periods", type=positive, default=2.0, help="per flight; the last one is measured (at least 1.5)")
    ap.add_argument("--amplitude", type=positive, default=0.1)
    ap.add_argument("--cache", type=Path, default=ROOT / "out" / "benchmarks" / "load_loop",
                    help="keeps the flights' responses; a rerun recomputes the figures from them (delete to fly again)")
    a = ap.parse_args()
    if a.periods < 1.5:
        ap.error(f"--periods: at least 1.5, got {a.periods:g}")
    for name in a.missions:
        for world in a.worlds:
            src = load_mission(ROOT / "missions" / f"{name}.yaml").source
            src.update(WORLDS[world])
            m = parse_mission(src)
            plan = make_plan(m)
            o = plan.orbit
            ctl = LoadController(o, LoadControlConfig(), limit_m=None)
            H, n = ctl.cfg.harmonics, o.n
            nc = n * (2 * H + 1)
            times = st.measurement_times(ctl, 10.0, (a.periods - 1.0) * o.period_s)
            s = o.time_law.phase_of_time(times) % TWO_PI
            dirs = ctl._dir[ctl._index(s)]  # (T, n, 3)
            t0 = time.time()
            cache = a.cache / f"{name}-{world}-{a.periods:g}-{a.amplitude:g}.npz" if a.cache else None
            if cache is not None and cache.exists():  # the flights of an earlier run, to recompute the figures
                P, Y = np.load(cache)["P"], np.load(cache)["Y"]
            else:
                xi0, hooks0 = sample(flight(m, o, ctl, np.zeros(nc), a.periods, m.seed), o, ctl, times)
                P = np.zeros((len(times), 6, nc))
                Y = np.zeros((len(times), n, nc))  # each carrier's move along its cable
                for j in range(nc):
                    c = np.zeros(nc)
                    c[j] = a.amplitude
                    xi, hooks = sample(flight(m, o, ctl, c, a.periods, m.seed), o, ctl, times)
                    P[:, :, j] = (xi - xi0) / a.amplitude
                    Y[:, :, j] = np.einsum("tni,tni->tn", hooks - hooks0, dirs) / a.amplitude
                    print(f"  {name} {world}: coefficient {j + 1}/{nc} ({time.time() - t0:.0f} s)", file=sys.stderr, flush=True)
                if cache is not None:
                    cache.parent.mkdir(parents=True, exist_ok=True)
                    np.savez(cache, P=P, Y=Y)
            # the carriers' response per harmonic: G[k][j, i], carrier j's move at harmonic k per
            # commanded move of carrier i (the mean of the cos and sin excitations)
            G = np.zeros((H + 1, n, n), complex)
            for k in range(H + 1):
                e = np.exp(-1j * k * s)
                for i in range(n):
                    base = i * (2 * H + 1)
                    if k == 0:
                        G[0, :, i] = Y[:, :, base].mean(axis=0)
                    else:
                        ac = 2.0 * (Y[:, :, base + 2 * k - 1] * e[:, None]).mean(axis=0)  # cos: commanded amplitude 1
                        asn = 2.0 * (Y[:, :, base + 2 * k] * e[:, None]).mean(axis=0)  # sin: commanded amplitude -j
                        G[k, :, i] = 0.5 * (ac + asn / -1j)
            W = TWO_PI / o.period_s
            print(f"\n{name}, {world} world: period {o.period_s:.2f} s; lines {o.cables.stiffness_n_per_m:g} N/m; "
                  f"{nc} coefficients, {time.time() - t0:.0f} s of flights")
            for k in range(H + 1):
                d = np.diag(G[k])
                lag = -np.angle(d) / (k * W) if k else np.zeros(n)
                off = np.abs(G[k] - np.diag(d)).max()
                print(f"  carriers, harmonic {k} ({k * W / TWO_PI * 1e3:.1f} mHz): gain {np.abs(d).min():.3f}..{np.abs(d).max():.3f}, "
                      f"lag {lag.min():.2f}..{lag.max():.2f} s, largest coupling {off:.3f}")

            def measured(c):
                return P @ np.asarray(c, float)

            mass, J = m.load.mass_kg, m.load.inertia_kgm2
            rows = {
                "model, perfect carriers, quasi-static load": st.model_response(ctl, mass, J, times, quasi_static=True),
                "model, perfect carriers, load dynamics": st.model_response(ctl, mass, J, times),
                "model, measured carriers, load dynamics": st.model_response(ctl, mass, J, times, G),
                "measured": measured,
            }
            for label, resp in rows.items():
                M = st.learning_map(ctl, resp, times)
                Mr, neutral = st.learnable(M)
                eig = np.sort(np.abs(np.linalg.eigvals(Mr)))[::-1]
                line = (f"  {label:42} rho {eig[0]:.3f} (next {eig[1]:.3f}, median {np.median(eig):.3f}; {neutral} neutral); "
                        f"gain margin {st.gain_margin(M):.2f}")
                if label.startswith("model, measured"):
                    late, early = st.delay_margin_s(ctl, mass, J, times, G)
                    line += f"; delay margin +{late:.2f} / -{early:.2f} s"
                print(line, flush=True)


if __name__ == "__main__":
    main()
