"""The orbit designer: methods "paper" (the baseline) and "fixed-wing".

Both return an Orbit inside the paper's admissible set: the cable forces are
u(s) = G^+ w + N lambda(s), so the load's wrench balances at every phase by construction and
only the carriers' flight constraints remain to be met.

fixed-wing searches lambda(s) = lambda_0 + sum_h (A_h cos hs + B_h sin hs), the per-carrier
cable lengths (when the mission gives a range) and the shared time law dt/ds = tau(s) for the
plan with the best worst normalised margin (constraints.py): maximise t subject to every
margin channel >= t at S sample phases (SLSQP on the epigraph form). It starts from
projections of cone families onto the admissible set: every carrier on a horizontal cone,
co-rotating with phases psi_i = m theta_i (m coprime to n spreads them evenly and cancels the
net horizontal force and yaw torque on rings), and on even n the two interleaved counter-
rotating groups at different heights (an exact family for even rings, see docs/design.md). The plan is then checked with
certified minima (check_orbit), which is the verdict.

The search flies straight lines; the orbit it finds is then shaped for the mission's real lines
(planner.lines: each hook where its loaded line ends). If that breaks a limit, the search runs
again with the lines' effect at the current orbit frozen into the margins, in a trust region,
round after round (LINE_ROUNDS), each round's orbit shaped and checked anew.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

from ..mission import Mission
from ..paper.geometry import Grasp, Lemma1Warning, gravity_wrench, make_grasp
from ..paper.linear import PAPER_PERIOD_S, paper_A
from ..paper.periodic import TWO_PI, TrigSeries
from ..paper.verify import force_series
from ..physics.air import drag_ned_n
from ..physics.cable import CableSpec
from ..physics.constants import GRAVITY_MPS2, isa_density_kgpm3
from ..physics.line import LineModel, elastic_length_m
from .constraints import ConstraintReport, check_mission_orbit
from .kinematics import Orbit, TimeLaw
from .lines import with_line_offsets, with_line_shape
from .problem import DesignProblem


@dataclass(frozen=True)
class Design:
    """A designed orbit with its certified constraint report."""

    method: str
    orbit: Orbit
    report: ConstraintReport
    plan_time_s: float
    info: dict = field(default_factory=dict)


def held_wrench(m: Mission) -> np.ndarray:
    """The wrench (6,) the cables must exert on the held load, load frame: gravity's, and the
    drag of the mission's wind on a load with a drag area (acting at its centre of mass, as the
    simulator's load has it: C_D A at sea-level density)."""
    w = gravity_wrench(m.load.mass_kg, m.load.R_ned_from_frd)
    w[:3] -= m.load.R_ned_from_frd.T @ drag_ned_n(m.load.drag_area_m2, m.wind_ned_mps)
    return w


def _setup(m: Mission) -> tuple[Grasp, np.ndarray]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", Lemma1Warning)
        grasp = make_grasp(m.load.attachments_frd_m)
    return grasp, held_wrench(m)


def _rest_lengths(m: Mission) -> np.ndarray:
    if m.cables.length_m is not None:
        return np.array(m.cables.length_m, float)
    lo, hi = m.cables.length_range_m
    return np.full(m.n, 0.5 * (lo + hi))


def make_orbit(m: Mission, force: TrigSeries, lengths: np.ndarray, time_law: TimeLaw, stretch_planned: bool,
               line_offset_coef: np.ndarray | None = None) -> Orbit:
    """The Orbit of cable forces `force` on the mission's load, cables and aircraft.

    The lines flown are the mission's: rest length `lengths`, or, with cables.rest_length
    'pretensioned' on a plan that ignores stretch, each shortened by T(0) / k so that the
    planned length carries the planned tension at phase 0. Their shape is solved
    (lines.with_line_shape), or taken from line_offset_coef, the series that solution found
    (a plan file's), which costs one line solve instead of some fifteen.
    """
    lengths = np.asarray(lengths, float)
    k = m.cables.stiffness_n_per_m
    orbit = Orbit(
        b_frd_m=m.load.attachments_frd_m, force=force, length_m=lengths,
        cables=CableSpec(lengths, k, m.cables.damping_ns_per_m), stretch_planned=stretch_planned,
        time_law=time_law, load_pos_ned_m=m.load.position_ned_m, R_ned_from_frd=m.load.R_ned_from_frd,
        wind_ned_mps=m.wind_ned_mps, carrier_mass_kg=m.aircraft.mass_kg,
    )
    if m.cables.rest_length == "pretensioned" and not stretch_planned:
        t0 = np.linalg.norm(force(np.array([0.0]))[0], axis=-1)
        orbit = dataclasses.replace(orbit, cables=dataclasses.replace(orbit.cables, rest_length_m=lengths - t0 / k))
    lines = line_model(m, orbit.cables.rest_length_m)
    if lines is None:
        return orbit
    return with_line_shape(orbit, lines) if line_offset_coef is None else with_line_offsets(orbit, lines, line_offset_coef)


def line_model(m: Mission, rest_length_m: np.ndarray) -> LineModel | None:
    """The mission's physical lines (None: straight and massless): each cable's elastic cut to
    give the mission's stiffness over its rest length, in the air at the load's height."""
    c = m.cables
    if c.line is None or c.elastic is None:
        return None
    rest = np.asarray(rest_length_m, float)
    rho = isa_density_kgpm3(m.origin.alt_m - float(m.load.position_ned_m[2]))
    return LineModel(c.line, c.elastic, rest, elastic_length_m(c.stiffness_n_per_m, rest, c.line, c.elastic), density_kgpm3=rho)


def _centred_time_law(orbit: Orbit, v_target_mps: float) -> TimeLaw:
    """The uniform time law whose geometric-mean ground speed over the orbit is v_target."""
    s = np.linspace(0.0, TWO_PI, 256, endpoint=False)
    probe = dataclasses.replace(orbit, time_law=TimeLaw.uniform(TWO_PI))  # w = 1 rad/s
    speed = np.linalg.norm(probe.at_phase(s).vel_ned_mps, axis=-1)  # m per rad
    gm = math.sqrt(float(speed.max() * speed.min()))
    return TimeLaw.uniform(TWO_PI * gm / v_target_mps)


def design_paper(m: Mission) -> Design:
    """The paper's method: lambda = A (cos s, sin s) with the seed's A, a uniform time law and
    cables planned without stretch, as the paper's own planner does.

    The period is design.period_s: the paper's 2 pi s by default, or 'airspeed' for the kindest
    uniform law a fixed-wing could ask for, whose period puts the geometric mean of all carrier
    speeds at the centre of the airspeed band.
    """
    t0 = time.perf_counter()
    grasp, w = _setup(m)
    A = paper_A(grasp.k, np.random.default_rng(m.seed))
    force = force_series(grasp, w, TrigSeries.from_linear(np.zeros(grasp.k), A))
    lengths = _rest_lengths(m)
    period = m.design.period_s if m.design.period_s is not None else PAPER_PERIOD_S
    orbit = make_orbit(m, force, lengths, TimeLaw.uniform(TWO_PI), stretch_planned=False)
    if period == "airspeed":
        v_mid = math.sqrt(m.aircraft.airspeed_min_mps * m.aircraft.airspeed_max_mps)
        orbit = dataclasses.replace(orbit, time_law=_centred_time_law(orbit, v_mid))
    else:
        orbit = dataclasses.replace(orbit, time_law=TimeLaw.uniform(float(period)))
    report = check_mission_orbit(orbit, m)
    return Design("paper", orbit, report, time.perf_counter() - t0, {"A": A})


# ----------------------------------------------------------------------------- fixed-wing


def _up_basis(m: Mission) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Load-frame unit vectors: up (against gravity) and two horizontal axes."""
    up = -m.load.R_ned_from_frd.T @ np.array([0.0, 0.0, 1.0])
    e1 = np.cross(up, [0.0, 1.0, 0.0])
    if np.linalg.norm(e1) < 0.3:
        e1 = np.cross(up, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    return up, e1, e2


def _cone_seed(p: DesignProblem, sigma: np.ndarray, psi: np.ndarray, vert: np.ndarray, horiz: np.ndarray) -> np.ndarray:
    """lambda coefficients (1+2H, k) of the admissible orbit nearest to the cone family

        f_i(s) = vert_i up + horiz_i (cos(sigma_i s + psi_i) e1 + sin(sigma_i s + psi_i) e2).
    """
    up, e1, e2 = _up_basis(p.m)
    F = np.zeros((1 + 2 * p.H, p.n, 3))
    F[0] = vert[:, None] * up
    c, s_ = np.cos(psi), np.sin(psi)
    F[1] = horiz[:, None] * (c[:, None] * e1 + s_[:, None] * e2)
    F[2] = horiz[:, None] * sigma[:, None] * (-s_[:, None] * e1 + c[:, None] * e2)
    lam = F.reshape(1 + 2 * p.H, -1) @ p.grasp.N  # least-squares projection onto the admissible set
    lam[0] -= p.grasp.N.T @ (p.grasp.G_pinv @ p.w)
    return lam


def _static_vertical(p: DesignProblem) -> np.ndarray:
    """Vertical force shares that balance the weight's moment (minimum-norm, per carrier)."""
    up, e1, e2 = _up_basis(p.m)
    b = p.grasp.b_frd_m
    A = np.vstack([np.ones(p.n), b @ e1, b @ e2])
    wt = p.m.load.mass_kg * GRAVITY_MPS2
    v = np.linalg.lstsq(A, np.array([wt, 0.0, 0.0]), rcond=None)[0]
    return np.maximum(v, 0.2 * wt / p.n)


def _seeds(p: DesignProblem, lengths: np.ndarray) -> list[tuple[str, np.ndarray, float]]:
    """Starting points: cone families with a radius the bank limit allows at mid-band speed."""
    ac, n = p.m.aircraft, p.n
    up, e1, e2 = _up_basis(p.m)
    b = p.grasp.b_frd_m
    theta = np.arctan2(b @ e2, b @ e1)
    vert = _static_vertical(p)
    v_mid = math.sqrt(ac.airspeed_min_mps * ac.airspeed_max_mps)
    out = []
    for bank_frac in (0.55, 0.75):
        radius = v_mid**2 / (GRAVITY_MPS2 * math.tan(math.radians(bank_frac * ac.bank_max_deg)))
        ell = float(np.mean(lengths))
        sin_beta = min(radius / ell, 0.94)
        tan_beta = sin_beta / math.sqrt(1 - sin_beta**2)
        horiz = vert * tan_beta
        tau0 = radius / v_mid
        for mult in range(2, n if n > 3 else 3):
            if math.gcd(mult, n) != 1 and n > 3:
                continue
            psi = (mult * theta) % TWO_PI
            out.append((f"co-rotating m={mult}, bank {bank_frac:.2f}", _cone_seed(p, np.ones(n), psi, vert, horiz), tau0))
        if n % 2 == 0 and n >= 4:
            # Two interleaved counter-rotating groups; the upper cone is steeper.
            sigma = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
            for lift in (0.7, 1.4):
                v2 = vert * np.where(sigma > 0, 1.0, lift) * 2.0 / (1.0 + lift)
                psi = np.where(sigma > 0, theta, -theta)
                out.append((f"counter-rotating groups x{lift}, bank {bank_frac:.2f}", _cone_seed(p, sigma, psi, v2, vert * tan_beta), tau0))
    return out


def warm_start(p: DesignProblem, orbit: Orbit) -> np.ndarray:
    """The parameters x of `orbit` in problem p (its null-space part, lengths and time law; the
    harmonics padded or cut to p's): a start next to a known solution, so that the search stays
    on the family it belongs to (a route's carrying leg from its hold)."""
    N = p.grasp.N
    coef = orbit.force.coef.reshape(orbit.force.coef.shape[0], -1) @ N  # lambda's coefficients
    lam = np.zeros((1 + 2 * p.H, N.shape[1]))
    k = min(lam.shape[0], coef.shape[0])
    lam[:k] = coef[:k]
    tau = orbit.time_law.tau.coef
    tau_h = np.zeros(2 * p.M)
    Mw = min(p.M, (tau.shape[0] - 1) // 2)
    tau_h[:Mw] = tau[1 : 1 + 2 * Mw : 2] / tau[0]
    tau_h[p.M : p.M + Mw] = tau[2 : 2 + 2 * Mw : 2] / tau[0]
    return p.pack(lam, orbit.length_m, float(tau[0]), tau_h)


def design_fixed_wing(m: Mission, *, samples: int = 24, scout_samples: int = 12, scout_iter: int = 20,
                      max_iter: int = 150, scouts: int = 5, finalists: int = 2, line_rounds: int | None = None,
                      progress=None, warm: Orbit | None = None) -> Design:
    """Search the admissible orbits for the plan with the best worst normalised margin.

    Every seed is scored; up to `scouts` of them (the best of each family first, since a start
    margin says little about where a start ends up) get a short SLSQP run on a coarse phase
    grid, and the best `finalists` of those are run to convergence on the full grid. The
    certified check of the result (check_orbit) is the verdict. Deterministic: no clocks, no
    shared state. progress(str), if given, hears of each round with the lines in the loop.
    line_rounds caps those rounds (None: LINE_ROUNDS; 0: the straight-line search shaped and
    checked alone, which the advice search uses: a plan flyable so is the full designer's too,
    since the rounds only run when it is not).
    warm: search from this orbit alone (warm_start) instead of the seed families.
    """
    t0 = time.perf_counter()
    grasp, w = _setup(m)
    H = m.design.harmonics or (2 if np.linalg.norm(m.wind_ned_mps) > 0 else 1)
    M = m.design.time_law_harmonics
    p = DesignProblem(m, grasp, w, H, M, samples)
    scout = DesignProblem(m, grasp, w, H, M, scout_samples)
    lengths = _rest_lengths(m)
    cands = []
    seeds = _seeds(p, lengths) if warm is None else []
    for name, lam, tau0 in seeds:
        x = p.pack(lam, lengths, tau0, np.zeros(2 * M))
        cands.append((float(scout.worst(x)[0]), name, x))
    if warm is not None:
        x = warm_start(p, warm)
        cands.append((float(scout.worst(x)[0]), "warm start", x))
    order = sorted(range(len(cands)), key=lambda i: -cands[i][0])
    picked, families = [], set()
    for i in order:
        fam = cands[i][1].split()[0]
        if fam not in families:
            picked.append(i)
            families.add(fam)
    picked += [i for i in order if i not in picked]

    def run(prob, x0, iters):
        # Stage 1 also asks for the design speed ratio; stage 2 drops it if stage 1 left an
        # aircraft margin negative (a flyable plan beats an even one).
        prob.ratio_max = SPEED_RATIO_TARGET
        x = _solve(prob, x0, iters)
        if float(prob.worst(x)[0]) < 0:
            prob.ratio_max = None
            x = _solve(prob, x, iters)
        return x, float(prob.worst(x)[0]), _speed_ratio(prob, x)

    scouted = []
    for i in picked[:scouts]:
        # a warm start goes straight to the full search: scouting on a coarse grid could wander off
        x, score, ratio = (cands[i][2], cands[i][0], 0.0) if warm is not None else run(scout, cands[i][2], scout_iter)
        scouted.append((_rank(score, ratio), i, x))
    scouted.sort(key=lambda c: -c[0])
    tried = []
    best = None
    for _, i, x in scouted[:finalists]:
        x, score, ratio = run(p, x, max_iter)
        tried.append({"start": cands[i][1], "start_margin": cands[i][0], "margin": score, "speed_ratio": ratio})
        if best is None or _rank(score, ratio) > best[0]:
            best = (_rank(score, ratio), cands[i][1], x)
    def realise(x):
        lam, lens, tau0, tau_h = p.unpack(x)
        orbit = make_orbit(m, force_series(grasp, w, TrigSeries(lam[0])), lens[0], p.time_law(tau0[0], tau_h[0]), stretch_planned=True)
        return orbit, check_mission_orbit(orbit, m)

    x = best[2]
    orbit, report = realise(x)
    rounds = []
    # The search above flies straight lines. Where the real lines' shape and drag make its orbit
    # unflyable (a 5 m/s wind: on n5 the drag of a 120 m line at 23 m/s eats the X8's excess
    # thrust), search again with the lines' effect at the current orbit frozen into the margins,
    # inside a trust region: the hooks' offsets follow the orbit (a small move of the straight
    # orbit changes them by as much), so a frozen effect holds only near where it was taken. Each
    # round's orbit is shaped and checked anew; the region grows after a gain, shrinks after a loss.
    lp = DesignProblem(m, grasp, w, H, M, LINE_SAMPLES)
    radius = LINE_TRUST_RADIUS
    misses = 0  # rounds in a row without a gain: after LINE_MISSES the region is too small to matter
    cap = LINE_ROUNDS if line_rounds is None else line_rounds
    while orbit.line is not None and not report.feasible and len(rounds) < cap and misses < LINE_MISSES:
        lp.line_correction = _line_correction(orbit, lp.s)
        lp.trust = (x, radius)
        x_new, _, _ = run(lp, x, max_iter)
        orbit_new, report_new = realise(x_new)
        gained = report_new.worst[3] > report.worst[3]
        rounds.append({"trust_radius": radius, "margin": report_new.worst[3], "kept": gained})
        if progress is not None:
            progress(f"lines in the loop, round {len(rounds)}: worst margin {report_new.worst[3]:+.3f} of its limit "
                     f"({'kept' if gained else 'not kept'}; best {max(report.worst[3], report_new.worst[3]):+.3f})")
        if gained:
            x, orbit, report = x_new, orbit_new, report_new
        radius *= 1.5 if gained else 0.4
        misses = 0 if gained else misses + 1
    if rounds and not report.feasible and progress is not None:
        why = "no gain in the last rounds" if misses >= LINE_MISSES else f"the cap of {cap} rounds"
        progress(f"lines in the loop: no flyable plan after {len(rounds)} rounds ({why}); best margin {report.worst[3]:+.3f}")
    info = {"harmonics": H, "time_law_harmonics": M, "start": best[1], "starts": tried, "samples": samples,
            "line_rounds": rounds}
    return Design("fixed-wing", orbit, report, time.perf_counter() - t0, info)


LINE_ROUNDS = 24
"""Searches with the lines' effect in the margins after the straight-line one, at most (n5 in
a 5 m/s wind from the west becomes flyable in the 12th, 85 s in all, from the north in the
16th, 2 min, still gaining a few hundredths a round: a slower gain is worth the wait, a hopeless
one stops after LINE_MISSES; calm plans need none)."""
LINE_MISSES = 4
"""Rounds in a row without a gain after which the rounds stop (the region is then 0.4^4 = 2.6 %
of what it was)."""
LINE_TRUST_RADIUS = 0.05
"""The first round's box about the current parameters, as a fraction of each (at least 1 unit of
the normalised parameter): lambda / W, lengths / 100 m, tau_0."""
LINE_SAMPLES = 64
"""Phases the line rounds judge margins at: the lines' effect has harmonics up to 8, which the
search's 24 samples miss (a 0.13 gap to the certified margin)."""


def _line_correction(orbit: Orbit, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """DesignProblem.line_correction from a shaped orbit at phases s: the hook offsets and their
    two phase derivatives, and the line's pull on each carrier beyond minus its load-end force."""
    ln = orbit.line
    beyond = ln.hook_force(s) + orbit.force(s) @ orbit.R_ned_from_frd.T
    return ln.offset(s), ln.offset(s, 1), ln.offset(s, 2), beyond


SPEED_RATIO_TARGET = 1.2
"""Fastest over slowest airspeed the designer aims for (a quality target, not a limit)."""


def _speed_ratio(p: DesignProblem, x: np.ndarray) -> float:
    V = p.evaluate(x)[1]
    return float(V.max() / V.min())


def _rank(score: float, speed_ratio: float) -> float:
    """Flyable plans first; among them an even speed, then margin; otherwise the larger margin."""
    if score > 0:
        return 10.0 + score - 2.0 * max(0.0, speed_ratio - SPEED_RATIO_TARGET)
    return score


def _solve(p: DesignProblem, x0: np.ndarray, max_iter: int) -> np.ndarray:
    """max t s.t. channels(x) >= t, by SLSQP with batched forward-difference Jacobians."""
    dim = p.dim

    def jac_x(x):
        return p.aggregated_and_jacobian(x)  # (C,), (C, dim)

    # SLSQP asks for values at line-search points far more often than for Jacobians: a value
    # costs one evaluation, a Jacobian dim + 1 (batched).
    vals: dict[bytes, np.ndarray] = {}

    def cons(z):
        key = z[:dim].tobytes()
        if key not in vals:
            vals.clear()
            vals[key] = p.aggregated(z[:dim])[0]
        return vals[key] - z[dim]

    def cons_jac(z):
        g, J = jac_x(z[:dim])
        vals.clear()
        vals[z[:dim].tobytes()] = g
        return np.hstack([J, -np.ones((J.shape[0], 1))])

    t_start = float(p.aggregated(x0).min())
    z0 = np.concatenate([x0, [t_start]])
    # SLSQP's iterates need not be feasible in the epigraph; keep the best true margin seen
    # and stop once it stalls (the last digits of a margin are not worth seconds).
    best = [t_start, x0.copy()]
    history: list[float] = []

    def callback(zk):
        xk = zk[:dim]
        t = float(p.aggregated(xk).min())
        if t > best[0]:
            best[0], best[1] = t, xk.copy()
        history.append(best[0])
        # While still infeasible the best true margin can sit still as SLSQP heads for the
        # feasible region, so only a flyable plan (or a long run) is cut short.
        window = STALL_ITERS if best[0] > 0 else 4 * STALL_ITERS
        if len(history) > window and history[-1] - history[-1 - window] < STALL_GAIN:
            raise StopIteration

    scipy.optimize.minimize(
        lambda z: -z[dim], z0, jac=lambda z: np.concatenate([np.zeros(dim), [-1.0]]),
        constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}], callback=callback,
        bounds=p.bounds() + [(None, None)], method="SLSQP", options={"maxiter": max_iter, "ftol": 1e-6},
    )
    return best[1]


STALL_ITERS = 12
STALL_GAIN = 2e-4
"""SLSQP stops when the worst normalised margin gained less than STALL_GAIN in STALL_ITERS iterations."""


def design(m: Mission, progress=None, warm: Orbit | None = None) -> Design:
    """Plan a mission with its design.method (progress, warm: see design_fixed_wing)."""
    if m.design.method == "paper":
        return design_paper(m)
    return design_fixed_wing(m, progress=progress, warm=warm)
