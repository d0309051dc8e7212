"""Fixed-wing constraints on a team orbit, as margins (positive = satisfied).

The minimum-airspeed check replaces the paper's abstract |dq/dt| > 0: a carrier that keeps
above its minimum airspeed never stops. Every constraint of the mission's aircraft block is a
set of smooth periodic channels of the phase; check_orbit takes each channel's minimum over the
whole orbit with certified_min, so no violation can fall between samples.

Each margin has a physical value (m/s, deg, N, m, m/s^2) and a normalised one (divided by the
constraint's scale, see SCALES) that makes different constraints comparable: the designer
maximises the worst normalised margin.
"""

from __future__ import annotations

import dataclasses

import math
from dataclasses import dataclass, replace

import numpy as np

from ..mission import AircraftConfig, AirspeedLimit, LoadConfig, Mission, SafetySpec, TrackingBudget
from ..paper.periodic import certified_min
from ..physics.constants import GRAVITY_MPS2
from .kinematics import Orbit, TeamKinematics, pairwise_distance
from .robust import BudgetResponse, budget_response
from .stiffness import cable_stiffness_terms, load_stiffness, mode_frequencies_sq, tilt_sensitivity_deg_per_m

CONSTRAINTS = (
    "airspeed_min",
    "airspeed_max",
    "bank",
    "flight_path_angle",
    "excess_thrust",
    "braking",
    "tension_min",
    "tension_max",
    "separation",
    "altitude",
    "load_stability",
    "load_tilt_sensitivity",
    "load_tilt",
    "load_shift",
)
UNITS = {
    "airspeed_min": "m/s", "airspeed_max": "m/s", "bank": "deg", "flight_path_angle": "deg",
    "excess_thrust": "m/s^2", "braking": "m/s^2", "tension_min": "N", "tension_max": "N", "separation": "m", "altitude": "m",
    "load_stability": "rad^2/s^2",
    "load_tilt_sensitivity": "deg/m",
    "load_tilt": "deg", "load_shift": "m",
}

STABILITY_FACTOR = 3.0
"""The slowest load mode (hooks held) must be this many times faster than the orbit rate, so
the load follows the slowly turning cable geometry quasi-statically and stays well clear of
parametric resonance with the orbit."""


@dataclass(frozen=True)
class LoadModel:
    """What the load-stability margin needs: the held load's attachments, attitude and mass,
    the cable stiffness (N/m) and the orbit's mean phase rate (rad/s)."""

    b_frd_m: np.ndarray
    R_ned_from_frd: np.ndarray
    stiffness_n_per_m: float
    mass_kg: float
    inertia_ned_kgm2: np.ndarray
    orbit_rate_rad_s: float
    tilt_max_deg_per_m: float
    budget: TrackingBudget = TrackingBudget.nominal()
    envelope: SafetySpec = SafetySpec()

    @property
    def mode_limit_sq(self) -> float:
        return (STABILITY_FACTOR * self.orbit_rate_rad_s) ** 2

    @staticmethod
    def of(orbit: Orbit, load: LoadConfig, tilt_max_deg_per_m: float, budget: TrackingBudget = TrackingBudget.nominal(),
           envelope: SafetySpec = SafetySpec()) -> "LoadModel":
        R = orbit.R_ned_from_frd
        return LoadModel(orbit.b_frd_m, R, orbit.cables.stiffness_n_per_m, load.mass_kg, R @ load.inertia_kgm2 @ R.T,
                         2 * np.pi / orbit.period_s, tilt_max_deg_per_m, budget, envelope)


def budgeted(ac: AircraftConfig, budget: TrackingBudget) -> AircraftConfig:
    """The limits left once the tracking budget's constant shifts are set aside: the airspeed
    band narrowed by its airspeed (and its floor raised, if the air's gust allowance needs it, to
    where a gust of budget.gust_mps still leaves the stall margin), the bank limit lowered by its
    bank, the excess thrust and braking lowered where the power of a vertical gust of
    budget.updraft_mps needs more than the propulsion reserve keeps back (the tension and load
    margins it takes phase by phase: budget_decrements)."""
    floor = max(ac.airspeed_min_mps + budget.airspeed_mps, ac.stall_floor_mps + budget.gust_mps)
    return replace(ac, airspeed_min_mps=floor,
                   airspeed_max_mps=ac.airspeed_max_mps - budget.airspeed_mps,
                   bank_max_deg=ac.bank_max_deg - budget.bank_deg,
                   excess_thrust_max_mps2=_updraft_limit(ac.excess_thrust_max_mps2, ac.excess_thrust_full_mps2, budget.updraft_mps),
                   braking_max_mps2=_updraft_limit(ac.braking_max_mps2, ac.braking_full_mps2, budget.updraft_mps))


UPDRAFT_GRID_MPS = 0.25  # the airspeed step of the lowered limit's table


def _updraft_limit(limit: AirspeedLimit, full: AirspeedLimit | None, updraft_mps: float) -> AirspeedLimit:
    """min(limit(V), full(V) - g w / V): what the plan may ask of the propulsion when a vertical
    gust w (m/s) takes g w / V of the airframe's whole figure `full` (m/s^2). The limit itself where
    the reserve already covers the gust at every airspeed (or the mission gave the limit: full None),
    so that a calm day's plan is the one it was, bit for bit."""
    if full is None or updraft_mps <= 0.0:
        return limit
    lo, hi = min(full.airspeeds_mps), max(full.airspeeds_mps)
    v = np.linspace(lo, hi, int(round((hi - lo) / UPDRAFT_GRID_MPS)) + 1)
    need = full.at(v) - GRAVITY_MPS2 * updraft_mps / v
    if np.all(need >= limit.at(v)):
        return limit
    return AirspeedLimit(tuple(float(x) for x in v), tuple(float(x) for x in np.minimum(limit.at(v), need)))


def scales(ac: AircraftConfig, load: LoadModel | None = None) -> dict[str, float]:
    """The normalising scale of each margin: the size of the limit it protects (airspeed-dependent
    limits at the band's geometric mid-speed)."""
    v_mid = math.sqrt(ac.airspeed_min_mps * ac.airspeed_max_mps)
    return {
        "airspeed_min": ac.airspeed_min_mps,
        "airspeed_max": ac.airspeed_max_mps,
        "bank": ac.bank_max_deg,
        "flight_path_angle": ac.flight_path_angle_max_deg,
        "excess_thrust": float(ac.excess_thrust_max_mps2.at(v_mid)),
        "braking": float(ac.braking_max_mps2.at(v_mid)),
        "tension_min": ac.tension_max_n,
        "tension_max": ac.tension_max_n,
        "separation": ac.separation_min_m,
        "altitude": max(ac.altitude_min_agl_m, 10.0),
        "load_stability": load.mode_limit_sq if load is not None else 1.0,
        "load_tilt_sensitivity": load.tilt_max_deg_per_m if load is not None else 1.0,
        "load_tilt": load.envelope.load_attitude_error_max_deg if load is not None else 1.0,
        "load_shift": load.envelope.load_position_error_max_m if load is not None else 1.0,
    }


CARRIER_CONSTRAINTS = CONSTRAINTS[:8] + ("altitude",)
"""The constraints that depend on one carrier alone (everything but separation and the load)."""


def carrier_margins(kin: TeamKinematics, ac: AircraftConfig, both_ends: bool = True) -> dict[str, np.ndarray]:
    """Physical margins of each carrier on its own: name -> (..., n), two-sided ones (..., 2n).

    Two-sided limits (bank, flight path) give two smooth channels each, [upper
    side for every carrier, lower side for every carrier]: the smaller is the margin of |x|.
    The tension limits hold at both ends of each line, [load end, hook end] (both_ends False:
    the load end alone, for the designer's search on straight lines, where the two are one).
    """
    T = np.concatenate([kin.tension_n, kin.hook_tension_n], axis=-1) if both_ends else kin.tension_n
    bank_deg = np.degrees(kin.bank_rad)
    fpa_deg = np.degrees(kin.flight_path_rad)
    return {
        "airspeed_min": kin.airspeed_mps - ac.airspeed_min_mps,
        "airspeed_max": ac.airspeed_max_mps - kin.airspeed_mps,
        "bank": np.concatenate([ac.bank_max_deg - bank_deg, ac.bank_max_deg + bank_deg], axis=-1),
        "flight_path_angle": np.concatenate([ac.flight_path_angle_max_deg - fpa_deg, ac.flight_path_angle_max_deg + fpa_deg], axis=-1),
        "excess_thrust": ac.excess_thrust_max_mps2.at(kin.airspeed_mps) - kin.thrust_accel_mps2,
        "braking": kin.thrust_accel_mps2 + ac.braking_max_mps2.at(kin.airspeed_mps),
        "tension_min": T - ac.tension_min_n,
        "tension_max": ac.tension_max_n - T,
        "altitude": -kin.pos_ned_m[..., 2] - ac.altitude_min_agl_m,
    }


def margin_channels(kin: TeamKinematics, ac: AircraftConfig, load: LoadModel) -> dict[str, np.ndarray]:
    """Physical margins at each sampled phase, on the orbit itself (the budget's airspeed and
    bank set aside: those are constant shifts): name -> (..., n), (..., 2n) two-sided, (..., P)
    for separation pairs, (..., 1) for the load's stability, tilt and shift (the last two the
    load's envelope, from which budget_decrements takes what the budget can cause). Smooth in
    the phase, so certified_min bounds them."""
    d, _, _ = pairwise_distance(kin.pos_ned_m)
    K = load_stiffness(kin, load.b_frd_m, load.R_ned_from_frd, load.stiffness_n_per_m)
    w2 = mode_frequencies_sq(K, load.mass_kg, load.inertia_ned_kgm2)[..., :1]
    tilt = tilt_sensitivity_deg_per_m(K, kin, load.b_frd_m, load.R_ned_from_frd, load.stiffness_n_per_m)
    env = load.envelope
    one = np.ones(kin.tension_n.shape[:-1] + (1,))
    return {
        **carrier_margins(kin, budgeted(ac, load.budget)),
        "separation": d - ac.separation_min_m,
        "load_stability": w2 - load.mode_limit_sq,
        "load_tilt_sensitivity": load.tilt_max_deg_per_m - tilt,
        "load_tilt": env.load_attitude_error_max_deg * one,
        "load_shift": env.load_position_error_max_m * one,
    }


BUDGETED = ("tension_min", "tension_max", "load_stability", "load_tilt", "load_shift")
"""The margins the tracking budget takes from beyond a constant shift (budget_decrements)."""


def budget_decrements(kin: TeamKinematics, load: LoadModel, nominal: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], BudgetResponse]:
    """What the tracking budget takes from each BUDGETED margin at each phase (same shapes as
    the margin_channels `nominal` of the same phases): the worst tension change at both ends,
    the loss of the slowest load mode with the tensions lowered by it, and the load's tilt and
    shift for carriers erring independently (robust.py). Not smooth (worst cases have kinks):
    evaluated on a dense grid."""
    b, k, R = load.budget, load.stiffness_n_per_m, load.R_ned_from_frd
    resp = budget_response(kin, load.b_frd_m, R, k, b.along_cable_m, b.across_cable_m)
    K_low = cable_stiffness_terms(kin.q_frd @ R.T, resp.tension_low_n, kin.cable_length_m, load.b_frd_m @ R.T, k).sum(-3)
    stability_low = mode_frequencies_sq(K_low, load.mass_kg, load.inertia_ned_kgm2)[..., :1] - load.mode_limit_sq
    return {"tension_min": resp.tension_change_n, "tension_max": resp.tension_change_n,
            "load_stability": np.maximum(nominal["load_stability"] - stability_low, 0.0), "load_tilt": resp.tilt_rss_deg[..., None],
            "load_shift": resp.shift_rss_m[..., None]}, resp


def per_carrier(nominal: np.ndarray, decrement: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """A BUDGETED margin and its budget decrement (budget_decrements), both as (..., n): the
    tension's two ends (2n channels) as the worse of them, the load's one channel for every carrier."""
    if nominal.shape[-1] == 2 * n:
        nominal = np.minimum(nominal[..., :n], nominal[..., n:])
    if nominal.shape[-1] == 1:
        nominal, decrement = np.repeat(nominal, n, axis=-1), np.repeat(decrement, n, axis=-1)
    return nominal, decrement


def budgeted_channels(kin: TeamKinematics, ac: AircraftConfig, load: LoadModel) -> dict[str, np.ndarray]:
    """Every margin channel at sampled points that need not be periodic (a route's transitions):
    name -> (..., channels), the tracking budget's decrement taken off the BUDGETED ones
    (per carrier, see per_carrier)."""
    ch = margin_channels(kin, ac, load)
    dec, _ = budget_decrements(kin, load, ch)
    n = kin.tension_n.shape[-1]
    out = dict(ch)
    for name in BUDGETED:
        nominal, dn = per_carrier(ch[name], dec[name], n)
        out[name] = nominal - dn
    return out


def _owner(name: str, n: int) -> np.ndarray:
    """Which carrier each channel of a constraint belongs to (pairs: both, see per_carrier)."""
    if name in ("bank", "flight_path_angle", "tension_min", "tension_max"):
        return np.concatenate([np.arange(n), np.arange(n)])
    return np.arange(n)


@dataclass(frozen=True)
class ConstraintReport:
    """Certified constraint margins of one orbit.

    margin[name]: (n,) worst physical margin per carrier (separation: over the pairs it is in);
    phase_rad[name]: (n,) where it occurs; normalized[name]: margin / scale. worst: the
    binding constraint as (name, carrier, physical margin, normalised margin, phase).
    neighbour[i]: (closest carrier j, distance m). extremes: per carrier measured ranges.
    """

    margin: dict[str, np.ndarray]
    lower_bound: dict[str, np.ndarray]
    phase_rad: dict[str, np.ndarray]
    normalized: dict[str, np.ndarray]
    neighbour: list[tuple[int, float]]
    extremes: dict[str, np.ndarray]

    @property
    def worst(self) -> tuple[str, int, float, float, float]:
        best = None
        for name, v in self.normalized.items():
            i = int(np.argmin(v))
            if best is None or v[i] < best[3]:
                best = (name, i, float(self.margin[name][i]), float(v[i]), float(self.phase_rad[name][i]))
        return best

    @property
    def feasible(self) -> bool:
        """Every certified lower bound positive: the orbit provably satisfies every limit."""
        return all(np.all(lb > 0) for lb in self.lower_bound.values())

    def violations(self) -> list[str]:
        """One line per violated constraint and carrier, worst first."""
        out = []
        for name in CONSTRAINTS:
            for i in np.argsort(self.margin[name]):
                if self.lower_bound[name][i] <= 0:
                    out.append((self.normalized[name][i], f"{name} on carrier {i}: violated by {-self.margin[name][i]:.3g} {UNITS[name]} at phase {np.degrees(self.phase_rad[name][i]):.0f} deg"))
        return [s for _, s in sorted(out)]


def check_mission_orbit(orbit: Orbit, m: Mission) -> "ConstraintReport":
    """check_orbit with the mission's limits, tracking budget and safety envelope."""
    return check_orbit(orbit, m.aircraft, m.load, m.design.tilt_sensitivity_max_deg_per_m, m.design.tracking_budget, m.flight.safety)


def check_orbit(orbit: Orbit, ac: AircraftConfig, load: LoadConfig, tilt_max_deg_per_m: float,
                budget: TrackingBudget = TrackingBudget.nominal(), envelope: SafetySpec = SafetySpec()) -> ConstraintReport:
    """Every constraint's certified minimum over the whole orbit, per carrier, for carriers
    anywhere inside `budget` of their plan (nominal: exactly on it).

    load_stability, load_tilt and load_shift are one channel each for the whole team; they are
    reported on every carrier.
    """
    n = orbit.n
    lm = LoadModel.of(orbit, load, tilt_max_deg_per_m, budget, envelope)
    layout: list[tuple[str, int]] = []

    def fn(s):
        ch = margin_channels(orbit.at_phase(s), ac, lm)
        layout.clear()
        for name in CONSTRAINTS:
            layout.append((name, ch[name].shape[-1]))
        return np.concatenate([ch[name] for name in CONSTRAINTS], axis=-1).T

    res = certified_min(fn, gap_rtol=1e-3)
    sc = scales(ac, lm)
    _, pi, pj = pairwise_distance(np.zeros((n, 3)))
    margin, lower, phase, norm = {}, {}, {}, {}
    k = 0
    for name, width in layout:
        v, lb, ph = res.value[k : k + width], res.lower_bound[k : k + width], res.s_at[k : k + width]
        k += width
        # Channel c belongs to carrier owner[c] (a pair channel to both of its carriers).
        if name == "separation":
            owners = [(int(a), int(b)) for a, b in zip(pi, pj)]
        elif name in ("load_stability", "load_tilt", "load_shift"):
            owners = [tuple(range(n))]
        else:
            owners = [(int(c),) for c in _owner(name, n)]
        mv, ml, mp = np.full(n, np.inf), np.full(n, np.inf), np.zeros(n)
        for c_idx, cs in enumerate(owners):
            for c in cs:
                if v[c_idx] < mv[c]:
                    mv[c], ml[c], mp[c] = v[c_idx], lb[c_idx], ph[c_idx]
        margin[name], lower[name], phase[name], norm[name] = mv, ml, mp, mv / sc[name]

    # The budget's share, on a dense uniform grid: the margin is the worst of (orbit margin -
    # decrement) there. Its bound takes off what the grid can miss: the orbit margin's own gap
    # between grid and certified minimum, and half the largest step of the decrement between
    # neighbouring grid points (how far it can rise between them, to first order).
    s = np.linspace(0.0, 2 * np.pi, 1024, endpoint=False)
    kin = orbit.at_phase(s)
    ch = margin_channels(kin, ac, lm)
    dec, resp = budget_decrements(kin, lm, ch)
    for name in BUDGETED:
        nominal, dn = per_carrier(ch[name], dec[name], n)
        per = nominal - dn
        j = np.argmin(per, axis=0)
        margin[name] = per[j, np.arange(n)]
        phase[name] = s[j]
        grid_gap = np.maximum(nominal.min(axis=0) - lower[name], 0.0)
        step = 0.5 * np.abs(np.diff(dn, axis=0, append=dn[:1])).max(axis=0)
        lower[name] = margin[name] - grid_gap - step
        norm[name] = margin[name] / sc[name]

    # Closest neighbour and measured ranges on the same grid (for the table only).
    d, _, _ = pairwise_distance(kin.pos_ned_m)
    dmin = d.min(axis=0)
    neighbour = []
    for c in range(n):
        cand = [(float(dmin[p]), int(pj[p] if pi[p] == c else pi[p])) for p in range(len(pi)) if c in (pi[p], pj[p])]
        dist, other = min(cand)
        neighbour.append((other, dist))
    # The planned extremes (on the orbit itself) and what the budget can make of them.
    bank = np.abs(np.degrees(kin.bank_rad))
    extremes = {
        "airspeed_min_mps": kin.airspeed_mps.min(axis=0),
        "airspeed_max_mps": kin.airspeed_mps.max(axis=0),
        "bank_max_deg": bank.max(axis=0),
        "flight_path_angle_max_deg": np.abs(np.degrees(kin.flight_path_rad)).max(axis=0),
        "thrust_accel_max_mps2": kin.thrust_accel_mps2.max(axis=0),
        "thrust_accel_min_mps2": kin.thrust_accel_mps2.min(axis=0),
        "tension_min_n": kin.tension_n.min(axis=0),
        "tension_max_n": kin.tension_n.max(axis=0),
        "hook_tension_min_n": kin.hook_tension_n.min(axis=0),
        "hook_tension_max_n": kin.hook_tension_n.max(axis=0),
        "altitude_agl_min_m": ac.altitude_min_agl_m + margin["altitude"],
        "load_mode_freq_sq_min": lm.mode_limit_sq + margin["load_stability"],
        "cable_length_min_m": kin.cable_length_m.min(axis=0),
        "cable_length_max_m": kin.cable_length_m.max(axis=0),
        # inside the budget (bounds over the budget's worst case)
        "budget_tension_min_n": (kin.tension_n - resp.tension_change_n).min(axis=0),
        "budget_tension_max_n": (kin.tension_n + resp.tension_change_n).max(axis=0),
        "budget_tension_change_max_n": resp.tension_change_n.max(axis=0),
        "budget_load_tilt_deg": np.full(n, resp.tilt_deg.max()),
        "budget_load_shift_m": np.full(n, resp.shift_m.max()),
        "budget_load_tilt_rss_deg": np.full(n, resp.tilt_rss_deg.max()),
        "budget_load_shift_rss_m": np.full(n, resp.shift_rss_m.max()),
    }
    if orbit.line is not None:
        # what the lines' weight and drag cost each carrier: its propeller's extra pull over the
        # same orbit on straight massless lines, at the same phases (N)
        straight = dataclasses.replace(orbit, line=None).at_phase(s)
        extra = ac.mass_kg * (kin.thrust_accel_mps2 - straight.thrust_accel_mps2)
        extremes["line_extra_thrust_mean_n"] = extra.mean(axis=0)
        extremes["line_extra_thrust_max_n"] = extra.max(axis=0)
        extremes["line_hook_offset_max_m"] = np.linalg.norm(kin.pos_ned_m - straight.pos_ned_m, axis=-1).max(axis=0)
    return ConstraintReport(margin=margin, lower_bound=lower, phase_rad=phase, normalized=norm, neighbour=neighbour, extremes=extremes)
