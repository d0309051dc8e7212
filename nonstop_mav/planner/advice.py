"""The designer's advice for a refused mission: the nearest change of what the user controls
that makes `plan` say flyable, found by search.

Each knob is one number of the mission file (cable stiffness, the cable length range, the
airspeed band, the load's mass, the number of carriers on a regular ring), searched on its own
in each direction that can help: a ladder of steps away from the mission's value up to a fixed
sane range, stopped at the first flyable plan (the bracket), then bisected between it and the
last refused step, and the result rounded outward to a readable number. Every tried value is a
real mission file: the YAML with that one number changed, parsed and validated again
(mission.parse_mission), so derived settings (an elastic cut to the stiffness, a default
tension floor, the lines of the ideal world) follow as they would for the user's own edit, and
a value the file cannot take stops the ladder with the parser's reason.

The search plans with the designer as it is, except that with physical lines it skips the
rounds with the lines in the loop (design_fixed_wing line_rounds=0): a plan flyable so is the
full designer's plan too. Every suggestion is confirmed by the full make_plan of its mission,
and reported with that plan's worst normalised margin. Suggestions are ranked by
|ln(to / from)| (a halving and a doubling are the same size of change). Deterministic: the
same mission gives the same advice.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..mission import Mission, parse_mission
from .designer import design_fixed_wing, design_paper
from .plan import Plan, checked_plan, make_plan


@dataclass(frozen=True)
class Suggestion:
    """One knob's result. to_value None: no value in the tried range was flyable (note says
    the range and the best margin reached). flyable_margin: the confirmed full plan's worst
    normalised margin (fraction of its limit); best_margin: the best worst margin seen on the
    way (for an unreachable knob, how close it came)."""

    field: str
    from_value: float
    to_value: float | None
    relative_change: float | None  # to / from - 1
    flyable_margin: float | None
    binding: str | None  # the confirmed plan's binding constraint
    note: str
    best_margin: float
    plans: int

    @property
    def size(self) -> float:
        return abs(math.log(self.to_value / self.from_value)) if self.to_value is not None else math.inf

    def as_dict(self) -> dict:
        return {"field": self.field, "from": self.from_value, "to": self.to_value, "relative_change": self.relative_change,
                "flyable_margin": self.flyable_margin, "binding": self.binding, "best_margin": self.best_margin,
                "plans": self.plans, "note": self.note}

    def line(self) -> str:
        if self.to_value is None:
            return f"{self.field}: {self.note}"
        return (f"{self.field}: {_fmt(self.from_value)} -> {_fmt(self.to_value)} ({100 * self.relative_change:+.0f} %; "
                f"plan then flyable with margin {self.flyable_margin:+.3f} of its limit, binding {self.binding}){_note(self.note)}")


@dataclass(frozen=True)
class Advice:
    """The search's result: suggestions ranked nearest first, knobs with no flyable value,
    knobs not tried (field, why), and what the search cost."""

    suggestions: list[Suggestion]
    unreachable: list[Suggestion]
    skipped: list[tuple[str, str]]
    plans: int
    time_s: float
    start_margin: float

    def lines(self) -> list[str]:
        out = [s.line() for s in self.suggestions] + [s.line() for s in self.unreachable]
        out += [f"{f}: not tried: {why}" for f, why in self.skipped]
        out.append(f"(the advice search: {self.plans} plans in {self.time_s:.0f} s; each change alone, the others as in the mission)")
        return out

    def as_dicts(self) -> list[dict]:
        return [s.as_dict() for s in self.suggestions + self.unreachable] + [
            {"field": f, "from": None, "to": None, "relative_change": None, "flyable_margin": None, "note": f"not tried: {why}"}
            for f, why in self.skipped]


def _fmt(v: float) -> str:
    return f"{v:.4g}"


def _note(s: str) -> str:
    return f"; {s}" if s else ""


@dataclass(frozen=True)
class _Knob:
    """A number of the mission file: path (for people), its value, a setter on a copy of the
    YAML, the ladder of values to try in one direction (nearest first), how to bisect
    ("log", "linear" or "int") and a note for the user."""

    path: str
    value: float
    direction: str  # "down" or "up"
    ladder: tuple[float, ...]
    set: object  # (source dict, value) -> None, in place
    scale: str
    note: str = ""


def _put(d: dict, path: tuple[str, ...], v) -> None:
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = v


def _geometric(v: float, factor: float, lo: float, hi: float, up: bool) -> tuple[float, ...]:
    """v times factor^j (up) or over it (down), j = 1, 2, ..., inside [lo, hi] (the last step
    clipped to the end of the range)."""
    out, x = [], v
    while True:
        x = x * factor if up else x / factor
        end = hi if up else lo
        if (up and x >= end) or (not up and x <= end):
            if not out or abs(out[-1] - end) > 1e-12 * abs(end):
                out.append(end)
            return tuple(out)
        out.append(x)


def _linear(v: float, step: float, lo: float, hi: float, up: bool) -> tuple[float, ...]:
    out, j = [], 1
    while True:
        x = v + j * step if up else v - j * step
        end = hi if up else lo
        if (up and x >= end) or (not up and x <= end):
            if not out or abs(out[-1] - end) > 1e-12:
                out.append(end)
            return tuple(out)
        out.append(x)
        j += 1


STIFFNESS_RANGE = (1.0 / 64.0, 64.0)
"""Cable stiffness: from 1/64 to 64 times the mission's, by factors of 2 (and within 0.2 N/m
to 1e4 N/m; the parser refuses a stiffness the mission's line and elastic cannot give)."""
LENGTH_RANGE = (1.0 / 3.0, 8.0)
"""The cable length range's ends: the longest line up to 8 times the mission's, the shortest
down to a third, by factors of 1.5 (a three-carrier team can need 7 times n5's 120 m: the
load's slowest mode on long lines is slow, and only a wide orbit is slower)."""
AIRSPEED_RANGE = 0.25
"""The airspeed band's ends: up to 25 % off the mission's in 1 m/s steps (the parser keeps the
floor above the model's stall speed and the top below its top level speed)."""
MASS_RANGE = (0.25, 2.0)
"""The load's mass: a quarter to twice the mission's by factors of 1.5, its inertia scaled with
it (the same shape)."""
CARRIERS_MORE, CARRIERS_FEWER = 3, 2
"""On a regular ring: up to 3 carriers more and 2 fewer (never below 3)."""
BISECTIONS = {"log": 3, "linear": 2, "int": 0}
"""Bisections of the bracket: a factor of 2 to 9 %, a 1 m/s step to 0.25 m/s."""
FALLING_STEPS = 2
"""A direction stops after this many steps in a row whose margin fell, all below the mission's
own: the knob is pushing away from flyable there."""
STALL_STEPS, STALL_SHARE = 2, 0.05
"""A direction stops after STALL_STEPS steps that closed less than STALL_SHARE of the gap
between the mission's worst margin and zero: the knob hardly touches what binds."""


def _ring(b: np.ndarray) -> tuple[float, float, float] | None:
    """(radius m, height m, first angle rad) if the attachments are a regular ring about the
    CoM's vertical (load FRD z): equal radius and height, angles 2 pi / n apart; else None."""
    r = np.hypot(b[:, 0], b[:, 1])
    ang = np.arctan2(b[:, 1], b[:, 0])
    n = len(b)
    if np.ptp(r) > 1e-3 * r.mean() or np.ptp(b[:, 2]) > 1e-3 * max(r.mean(), 1e-9):
        return None
    gaps = np.diff(np.sort(ang), append=np.sort(ang)[0] + 2 * math.pi)
    if np.max(np.abs(gaps - 2 * math.pi / n)) > 1e-3:
        return None
    return float(r.mean()), float(b[:, 2].mean()), float(ang[0])


def _knobs(m: Mission) -> tuple[list[_Knob], list[tuple[str, str]]]:
    """What the search may change in this mission, and what it leaves alone (and why)."""
    src, out, skipped = m.source, [], []
    k = m.cables.stiffness_n_per_m
    set_k = lambda d, v: _put(d, ("cables", "stiffness_n_per_m"), float(v))  # noqa: E731
    lo, hi = max(k * STIFFNESS_RANGE[0], 0.2), min(k * STIFFNESS_RANGE[1], 1e4)
    out += [_Knob("cables.stiffness_n_per_m", k, "down", _geometric(k, 2.0, lo, hi, False), set_k, "log",
                  "softer lines: an in-line elastic cut to that stiffness" if m.cables.elastic is None else "the elastic cut to it"),
            _Knob("cables.stiffness_n_per_m", k, "up", _geometric(k, 2.0, lo, hi, True), set_k, "log")]
    L = src["cables"]["length_m"]
    if isinstance(L, dict):
        lmin, lmax = float(L["min"]), float(L["max"])
        out += [_Knob("cables.length_m.max", lmax, "up", _geometric(lmax, 1.5, lmax, LENGTH_RANGE[1] * lmax, True),
                      lambda d, v: _put(d, ("cables", "length_m", "max"), float(v)), "log", "longer lines allowed" + (
                          "; the ideal world's lines are massless: check it with --world realistic" if m.world == "ideal" else "")),
                _Knob("cables.length_m.min", lmin, "down", _geometric(lmin, 1.5, LENGTH_RANGE[0] * lmin, lmin, False),
                      lambda d, v: _put(d, ("cables", "length_m", "min"), float(v)), "log", "shorter lines allowed")]
    else:
        base = np.atleast_1d(np.asarray(L, float))
        scale = lambda d, f: _put(d, ("cables", "length_m"), (base * f).tolist() if isinstance(L, list) else float(base[0] * f))  # noqa: E731
        out += [_Knob("cables.length_m (every line, scaled)", 1.0, dr, _geometric(1.0, 1.5, LENGTH_RANGE[0], LENGTH_RANGE[1], dr == "up"),
                      scale, "log", "as a factor on the given lengths") for dr in ("up", "down")]
    ac = m.aircraft
    out += [_Knob("aircraft.airspeed_min_mps", ac.airspeed_min_mps, "down",
                  _linear(ac.airspeed_min_mps, 1.0, (1 - AIRSPEED_RANGE) * ac.airspeed_min_mps, ac.airspeed_min_mps, False),
                  lambda d, v: _put(d, ("aircraft", "airspeed_min_mps"), float(v)), "linear", "a slower floor, closer to the stall"),
            _Knob("aircraft.airspeed_max_mps", ac.airspeed_max_mps, "up",
                  _linear(ac.airspeed_max_mps, 1.0, ac.airspeed_max_mps, (1 + AIRSPEED_RANGE) * ac.airspeed_max_mps, True),
                  lambda d, v: _put(d, ("aircraft", "airspeed_max_mps"), float(v)), "linear", "a faster top")]
    mass = m.load.mass_kg
    J = copy.deepcopy(src["load"]["inertia_kgm2"])

    def set_mass(d, v):
        _put(d, ("load", "mass_kg"), float(v))
        f = float(v) / mass
        _put(d, ("load", "inertia_kgm2"), [[x * f for x in row] for row in J] if isinstance(J[0], list) else [x * f for x in J])

    out += [_Knob("load.mass_kg", mass, dr, _geometric(mass, 1.5, MASS_RANGE[0] * mass, MASS_RANGE[1] * mass, dr == "up"),
                  set_mass, "log", "its inertia scaled with it") for dr in ("down", "up")]
    ring = _ring(m.load.attachments_frd_m)
    if ring is None:
        skipped.append(("number of carriers", "the attachments are not a regular ring, so where another carrier would attach "
                                              "is the load's design, not a number to search"))
    elif "carriers" in (src.get("flight") or {}):
        skipped.append(("number of carriers", "flight.carriers names each carrier's link"))
    elif isinstance(src["cables"]["length_m"], list) and np.ptp(m.cables.length_m) > 0:
        skipped.append(("number of carriers", "cables.length_m gives unequal lengths, one per carrier"))
    else:
        radius, z, a0 = ring

        def set_n(d, v, radius=radius, z=z, a0=a0):
            n = int(v)
            a = a0 + 2 * math.pi * np.arange(n) / n
            _put(d, ("load", "attachments_frd_m"), [[round(radius * math.cos(t), 6), round(radius * math.sin(t), 6), z] for t in a])
            if isinstance(d["cables"]["length_m"], list):
                d["cables"]["length_m"] = [float(m.cables.length_m[0])] * n

        n = m.n
        out += [_Knob("number of carriers", n, "up", tuple(float(n + j) for j in range(1, CARRIERS_MORE + 1)), set_n, "int",
                      f"the same {radius:g} m ring, attachments regenerated"),
                _Knob("number of carriers", n, "down", tuple(float(n - j) for j in range(1, CARRIERS_FEWER + 1) if n - j >= 3),
                      set_n, "int", f"the same {radius:g} m ring, attachments regenerated")]
    return [kn for kn in out if kn.ladder], skipped


def _search_plan(m: Mission) -> Plan:
    """The search's plan: the designer without the rounds with the lines in the loop (so a flyable
    one is make_plan's too); for a mission without lines, make_plan's own."""
    if m.design.method == "paper":
        d = design_paper(m)
    elif m.cables.line is None:
        return make_plan(m)
    else:
        d = design_fixed_wing(m, line_rounds=0)
    return checked_plan(m, d.method, d.orbit, d.report, d.plan_time_s, d.info)


def _three(v: float) -> float:
    """v to 3 significant digits."""
    return float(f"{v:.3g}")


def _round_out(v: float, start: float, scale: str) -> float:
    """v as a readable number, rounded away from `start` (further into the flyable side when
    the margin grows with the change): the fewest significant digits within 10 % of v."""
    if scale == "int":
        return v
    up = v > start
    for sig in (1, 2, 3):
        q = 10.0 ** (math.floor(math.log10(abs(v))) - sig + 1)
        r = (math.ceil(v / q - 1e-9) if up else math.floor(v / q + 1e-9)) * q
        r = float(f"{r:.{sig + 2}g}")
        if r > 0 and abs(math.log(r / v)) <= 0.1:
            return r
    return v


def search_advice(plan: Plan, progress=None, only: tuple[str, ...] | None = None) -> Advice:
    """The nearest change per knob that makes the refused `plan`'s mission flyable (see the
    module's docstring). progress(str): one line per plan tried; only: search these fields alone."""
    t0 = time.perf_counter()
    m = plan.mission
    start = float(plan.report.worst[3])
    knobs, skipped = _knobs(m)
    if only is not None:
        knobs, skipped = [k for k in knobs if k.path in only], [s for s in skipped if s[0] in only]
    count = [0]

    def mission_with(kn: _Knob, v: float) -> Mission:
        d = copy.deepcopy(m.source)
        kn.set(d, v)
        return parse_mission(d)

    cache: dict[tuple[str, float], tuple[Plan | None, str]] = {}

    def trial(kn: _Knob, v: float, full: bool = False) -> tuple[Plan | None, str]:
        v = _three(v)  # what is tried is what is shown, and what a user would type
        key = (kn.path + (" full" if full else ""), float(v))
        if key in cache:
            return cache[key]
        try:
            mv = mission_with(kn, v)
        except InputError as e:
            cache[key] = (None, "; ".join(e.lines))
            return cache[key]
        p = make_plan(mv) if full else _search_plan(mv)
        count[0] += 1
        if progress is not None:
            progress(f"advice: {kn.path} = {_fmt(v)}{' (full plan)' if full else ''}: "
                     f"{'flyable' if p.feasible else 'refused'}, worst margin {p.report.worst[3]:+.3f} "
                     f"({count[0]} plans, {time.perf_counter() - t0:.0f} s)")
        cache[key] = (p, "")
        return cache[key]

    def confirmed(kn: _Knob, v: float, p: Plan) -> Plan:
        return p if m.cables.line is None and m.design.method != "paper" else trial(kn, v, full=True)[0]

    found: dict[tuple[str, str], Suggestion] = {}
    unreachable: dict[tuple[str, str], Suggestion] = {}
    for kn in knobs:
        fail, best, best_at, falling, prev = kn.value, start, kn.value, 0, start
        hit, stop, steps, tried = None, "", 0, []
        used0 = count[0]
        for v in map(_three, kn.ladder):
            if v == _three(kn.value):
                continue  # the mission's own value (a range that starts at its end)
            p, err = trial(kn, v)
            if p is None:
                stop = f"the file cannot take {_fmt(v)}: {err}"
                break
            tried.append(v)
            w = float(p.report.worst[3])
            if p.feasible:
                hit = (v, p)
                break
            if w > best:
                best, best_at = w, v
            falling = falling + 1 if (w < prev and w < start) else 0
            prev, fail = w, v
            if falling >= FALLING_STEPS:
                stop = f"the margin fell at {FALLING_STEPS} steps in a row"
                break
            steps += 1
            if steps >= STALL_STEPS and best - start < STALL_SHARE * abs(start):
                stop = f"{steps} steps closed under {100 * STALL_SHARE:g} % of the gap to flyable"
                break
        if hit is None:
            why = f" ({stop})" if stop else ""
            s = Suggestion(kn.path, kn.value, None, None, None, None,
                           f"none of {', '.join(_fmt(v) for v in tried) or 'the values'} ({kn.direction} from {_fmt(kn.value)}) "
                           f"makes it flyable{why}; best worst margin {best:+.3f} (at {_fmt(best_at)}; the mission's own {start:+.3f})",
                           best, count[0] - used0)
            unreachable[(kn.path, kn.direction)] = s
            continue
        ok, ok_plan = hit
        for _ in range(BISECTIONS[kn.scale]):
            mid = _three(math.sqrt(fail * ok) if kn.scale == "log" else 0.5 * (fail + ok))
            if mid in (_three(fail), _three(ok)):
                break
            p, _err = trial(kn, mid)
            if p is not None and p.feasible:
                ok, ok_plan = mid, p
            else:
                fail = mid
        nice = _round_out(ok, kn.value, kn.scale)
        final, final_plan = ok, confirmed(kn, ok, ok_plan)
        if nice != ok:
            p, _err = trial(kn, nice)
            if p is not None and p.feasible:
                final, final_plan = nice, confirmed(kn, nice, p)
        if final_plan is None or not final_plan.feasible:
            # cannot happen for the search's own plan (see _search_plan); kept honest anyway
            unreachable[(kn.path, kn.direction)] = (Suggestion(kn.path, kn.value, None, None, None, None,
                                                       f"the search found {_fmt(final)} flyable but the full plan refused it",
                                                       best, count[0] - used0))
            continue
        s = Suggestion(kn.path, kn.value, final, final / kn.value - 1.0, float(final_plan.report.worst[3]),
                       final_plan.report.worst[0], kn.note, max(best, float(final_plan.report.worst[3])), count[0] - used0)
        found[(kn.path, kn.direction)] = s
    sugg = sorted(found.values(), key=lambda s: (s.size, s.field))
    unr = [s for (f, _), s in unreachable.items() if not any(f == g for g, _ in found)]
    return Advice(sugg, unr, skipped, count[0], time.perf_counter() - t0, start)
