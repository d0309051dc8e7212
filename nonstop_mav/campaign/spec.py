"""What a campaign varies: the sweep file, its distributions, and the world each run draws.

A campaign flies ONE plan (made once from the mission, as the team would before the flight) in
many worlds: the truth that differs from what the planner assumed. A sweep file:

    seed: 1                 # run k draws from numpy's generator seeded with (seed, k)
    periods: 5              # flight length of each run, orbit periods (or duration_s: seconds; a route: its own length)
    load_control: on        # every run with the load controller on or off (default: the mission's)
    factors:                # each a number (fixed) or one distribution:
      wind_speed_mps:     {uniform: [0, 5]}       #   {uniform: [lo, hi]}
      wind_from_deg:      {uniform: [0, 360]}     #   {normal: [mean, sd]}
      stiffness_scale:    {normal: [1.0, 0.1]}    #   {choice: [a, b, ...]}
      load_mass_scale:    {uniform: [0.9, 1.1]}
      attachment_error_m: {uniform: [0, 0.03]}
      link_loss:          {uniform: [0, 0.05]}
      turbulence_wind_at_20ft_mps: {choice: [0, 7.72, 15.43]}   # none, light, moderate
      sensor_noise_scale: {uniform: [0.5, 2]}
      model_error_scale:  {uniform: [0, 2]}

Factors, all SI: the true mean wind (horizontal, speed and the direction it blows FROM, deg
from north) in place of the mission's; the lines' true stiffness and the load's true mass as
multiples of the mission's; each attachment point displaced by this distance in a random
direction (load FRD); the share of each carrier's incoming packets lost; the turbulence's
intensity as MIL-F-8785C's wind at 20 ft (light 7.72, moderate 15.43, severe 23.15 m/s; 0: none),
in the mission's turbulence model (Dryden if it has none); every sensor's error figures (noise,
bias, offset, drift sigmas; not rates or latencies) and every model-error sigma as multiples of
the mission's (each autopilot's filter is tuned to the sensors it has). Every run draws its own
noise, model error and turbulence from its own seed in any case. Without a sweep file the
campaign is DEFAULT_FACTORS.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..files import parse_yaml, read_text
from ..flight.team import GUIDANCES, World
from ..mission import Mission
from ..physics.air import SEVERITY_WIND_AT_20FT_MPS, TURBULENCE_FIELDS, AirConfig, TurbulenceConfig

FACTORS = {
    "wind_speed_mps": (0.0, 30.0),
    "wind_from_deg": (-1e9, 1e9),
    "stiffness_scale": (0.01, 100.0),
    "load_mass_scale": (0.1, 10.0),
    "attachment_error_m": (0.0, 10.0),
    "link_loss": (0.0, 0.95),
    "turbulence_wind_at_20ft_mps": (0.0, 30.0),
    "sensor_noise_scale": (0.0, 10.0),
    "model_error_scale": (0.0, 4.0),  # the shipped 8 % drag sigma stays below a third
}
"""Each factor and the range its draws must stay in (a draw outside is refused, not clipped)."""

NOT_YET = {
    "turbulence": "turbulence_wind_at_20ft_mps (the intensity; light 7.72, moderate 15.43, severe 23.15 m/s)",
    "turbulence_severity": "turbulence_wind_at_20ft_mps (the intensity; light 7.72, moderate 15.43, severe 23.15 m/s)",
    "turbulence_seed": "nothing: every run draws its own turbulence, noise and model error from its own seed",
}
"""Names a user may try for what another factor does: refused, pointing to it."""

DEFAULT_FACTORS = {
    "wind_speed_mps": {"uniform": [0.0, 4.0]},
    "wind_from_deg": {"uniform": [0.0, 360.0]},
    "stiffness_scale": {"uniform": [0.8, 1.2]},
    "load_mass_scale": {"uniform": [0.9, 1.1]},
    "attachment_error_m": {"uniform": [0.0, 0.03]},
}
"""The campaign without a sweep file: calm to a moderate 4 m/s breeze from anywhere, lines
within 20 % of their rated stiffness, the load's mass within 10 %, attachments within 3 cm."""


@dataclass(frozen=True)
class Distribution:
    """One factor's law: kind "fixed" (args: (value,)), "uniform" (lo, hi), "normal" (mean,
    sd) or "choice" (the values)."""

    kind: str
    args: tuple[float, ...]

    def draw(self, rng: np.random.Generator) -> float:
        if self.kind == "fixed":
            return self.args[0]
        if self.kind == "uniform":
            return float(rng.uniform(self.args[0], self.args[1]))
        if self.kind == "normal":
            return float(rng.normal(self.args[0], self.args[1]))
        return float(self.args[int(rng.integers(len(self.args)))])

    @property
    def varies(self) -> bool:
        return self.kind != "fixed" and not (self.kind == "uniform" and self.args[0] == self.args[1])


@dataclass(frozen=True)
class SweepSpec:
    """seed; periods or duration_s (one of them: the flight length of every run); factors;
    load_control: every run with the team's load controller "on", "off", or as the mission says."""

    seed: int = 1
    periods: float | None = 5.0
    duration_s: float | None = None
    factors: dict[str, Distribution] = field(default_factory=dict)
    load_control: str = "mission"
    guidance: str = "designed"  # the carriers' guidance (GUIDANCES: "legacy" for comparison)
    turbulence_field: str = "one"  # "independent": a point generator per carrier (physics.air.TURBULENCE_FIELDS), for comparison

    def flight_s(self, period_s: float) -> float:
        return float(self.duration_s) if self.duration_s is not None else float(self.periods) * period_s

    def as_dict(self) -> dict:
        d = {"seed": self.seed, "periods": self.periods, "duration_s": self.duration_s,
             "factors": {k: {d.kind: list(d.args)} for k, d in sorted(self.factors.items())}}
        if self.load_control != "mission":  # (so the stores of campaigns without it keep their fingerprint)
            d["load_control"] = self.load_control
        if self.guidance != "designed":
            d["guidance"] = self.guidance
        if self.turbulence_field != "one":
            d["turbulence_field"] = self.turbulence_field
        return d


def _number(v: Any, where: str) -> float:
    if isinstance(v, str):  # YAML 1.1 reads 1e9 (no dot) as a string
        try:
            v = float(v)
        except ValueError:
            pass
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise InputError(f"{where}: must be a finite number, got {v!r}")
    return float(v)


def _names(d: dict, where: str) -> None:
    bad = [k for k in d if not isinstance(k, str)]
    if bad:
        raise InputError(f"{where}: {bad[0]!r} is not a name")


def _distribution(name: str, v: Any) -> Distribution:
    where = f"factors.{name}"
    if not isinstance(v, dict):
        return Distribution("fixed", (_number(v, where),))
    _names(v, where)
    if len(v) != 1:
        raise InputError(f"{where}: one of uniform, normal, choice, or a number; got {sorted(v)}")
    kind, args = next(iter(v.items()))
    if kind not in ("uniform", "normal", "choice"):
        raise InputError(f"{where}: unknown distribution {kind!r} (uniform, normal, choice, or a number)")
    if not isinstance(args, list) or not args:
        raise InputError(f"{where}.{kind}: a list of numbers, got {args!r}")
    vals = tuple(_number(a, f"{where}.{kind}") for a in args)
    if kind in ("uniform", "normal") and len(vals) != 2:
        raise InputError(f"{where}.{kind}: two numbers ([lo, hi] or [mean, sd]), got {len(vals)}")
    if kind == "uniform" and vals[0] > vals[1]:
        raise InputError(f"{where}.uniform: lo {vals[0]:g} above hi {vals[1]:g}")
    if kind == "normal" and vals[1] < 0:
        raise InputError(f"{where}.normal: negative standard deviation {vals[1]:g}")
    lo, hi = FACTORS[name]
    if kind == "uniform" or kind == "choice":
        bad = [x for x in vals if not lo <= x <= hi]
        if bad:
            raise InputError(f"{where}: {bad[0]:g} outside the factor's range {lo:g} to {hi:g}")
    return Distribution(kind, vals)


def parse_spec(data: Any) -> SweepSpec:
    """A SweepSpec from a sweep file's data (None: the defaults); InputError names the field."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InputError(f"sweep file: a mapping of seed, periods or duration_s, factors; got {type(data).__name__}")
    _names(data, "sweep file")
    keys = ("seed", "periods", "duration_s", "factors", "load_control", "guidance", "turbulence_field")
    unknown = sorted(set(data) - set(keys))
    if unknown:
        raise InputError(f"{unknown[0]}: unknown sweep key ({', '.join(keys)})")
    guidance = data.get("guidance", "designed")
    if not isinstance(guidance, str) or guidance not in GUIDANCES:
        raise InputError(f"guidance: one of {', '.join(GUIDANCES)}, got {guidance!r}")
    tfield = data.get("turbulence_field", "one")
    if not isinstance(tfield, str) or tfield not in TURBULENCE_FIELDS:
        raise InputError(f"turbulence_field: one of {', '.join(TURBULENCE_FIELDS)}, got {tfield!r}")
    lc = data.get("load_control", "mission")
    if isinstance(lc, bool):  # YAML 1.1 reads a bare on/off as a boolean
        lc = "on" if lc else "off"
    if not isinstance(lc, str) or lc not in ("on", "off", "mission"):
        raise InputError(f"load_control: on, off or mission, got {lc!r}")
    seed = data.get("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"seed: a non-negative integer, got {seed!r}")
    if "periods" in data and "duration_s" in data:
        raise InputError("duration_s: give periods or duration_s, not both")
    periods, duration = None, None
    if "duration_s" in data:
        duration = _number(data["duration_s"], "duration_s")
        if not 0.1 <= duration <= 86400.0:
            raise InputError(f"duration_s: between 0.1 s and a day (86400 s), got {duration:g}")
    else:
        periods = _number(data.get("periods", 5.0), "periods")
        if not 2.0 <= periods <= 1000.0:  # a run's figures leave out its first period: one more at least to judge
            raise InputError(f"periods: between 2 and 1000 (each run's load figures leave out its first period, "
                             f"and judge at least one more), got {periods:g}")
    raw = data.get("factors", DEFAULT_FACTORS)
    if not isinstance(raw, dict):
        raise InputError(f"factors: a mapping of factor names to distributions, got {type(raw).__name__}")
    _names(raw, "factors")
    factors = {}
    for name, v in raw.items():
        if name in NOT_YET:
            raise InputError(f"factors.{name}: not a factor; use {NOT_YET[name]}")
        if name not in FACTORS:
            raise InputError(f"factors.{name}: unknown factor ({', '.join(FACTORS)})")
        factors[name] = _distribution(name, v)
    return SweepSpec(seed, periods, duration, factors, lc, guidance, tfield)


def load_spec(path: str | Path | None) -> SweepSpec:
    """The sweep file at `path` (None: the defaults)."""
    if path is None:
        return parse_spec(None)
    data = parse_yaml(read_text(path, "sweep file"), path)
    if data is None:
        raise InputError(f"{path}: the sweep file is empty (leave out --spec for the built-in campaign)")
    return parse_spec(data)


@dataclass(frozen=True)
class RunDraw:
    """What run k of a campaign flies in: its factors' values and the World they make."""

    run: int
    values: dict[str, float]
    world: World
    link_loss: float


def draw_run(spec: SweepSpec, m: Mission, b_frd_m: np.ndarray, k: int) -> RunDraw:
    """Run k's world: every factor drawn in name order from the generator of (seed, k), then the
    attachment directions. Deterministic: the same spec, mission and k give the same world."""
    rng = np.random.default_rng([spec.seed, k])
    values = {name: spec.factors[name].draw(rng) for name in sorted(spec.factors)}
    for name, v in values.items():
        lo, hi = FACTORS[name]
        if not lo <= v <= hi:  # a normal's tail: refuse the campaign rather than fly nonsense
            raise InputError(f"factors.{name}: run {k} drew {v:g}, outside the factor's range {lo:g} to {hi:g}")
    wind = None
    if "wind_speed_mps" in values or "wind_from_deg" in values:
        base = np.asarray(m.wind_ned_mps, float)
        speed = values.get("wind_speed_mps", float(np.hypot(base[0], base[1])))
        frm = math.radians(values.get("wind_from_deg", math.degrees(math.atan2(-base[1], -base[0]))))
        wind = (-speed * math.cos(frm), -speed * math.sin(frm), float(base[2]))
    stiffness = values["stiffness_scale"] * m.cables.stiffness_n_per_m if "stiffness_scale" in values else None
    mass = values["load_mass_scale"] * m.load.mass_kg if "load_mass_scale" in values else None
    attach = None
    if "attachment_error_m" in values:
        u = rng.normal(size=np.shape(b_frd_m))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        attach = tuple(tuple(float(x) for x in row) for row in np.asarray(b_frd_m, float) + values["attachment_error_m"] * u)
    # every run its own sensor noise, model error and turbulence (the same for the same run)
    seed = int(np.random.SeedSequence([spec.seed, k, 11]).generate_state(1)[0] % 2**31)
    sensors = model_error = air = None
    if "sensor_noise_scale" in values:
        if m.sensors is None:
            raise InputError("factors.sensor_noise_scale: the mission's sensors are perfect (world: ideal or sensors: "
                             "ideal): there is no noise to scale")
        sensors = _scaled(m.sensors, values["sensor_noise_scale"], _SENSOR_ERROR_WORDS)
    if "model_error_scale" in values:
        if m.model_error is None:
            raise InputError("factors.model_error_scale: the mission has no model error (world: ideal or model_error: "
                             "none): there is none to scale")
        model_error = _scaled(m.model_error, values["model_error_scale"], ("sigma",))
    if "turbulence_wind_at_20ft_mps" in values:
        air = AirConfig(_turbulence(m, values["turbulence_wind_at_20ft_mps"]), m.air.gust)
    if spec.turbulence_field != "one":
        base = air if air is not None else m.air
        if base.turbulence is not None:
            air = AirConfig(dataclasses.replace(base.turbulence, field=spec.turbulence_field), base.gust)
    world = World(wind, mass, attach, stiffness, seed, sensors, model_error, air,
                  None if spec.guidance == "designed" else spec.guidance)
    return RunDraw(k, values, world, values.get("link_loss", 0.0))


_SENSOR_ERROR_WORDS = ("sigma", "noise", "instability", "drift")
"""A sensor figure is an error figure when its name says so (the 1-sigma errors, noise densities,
bias instabilities and drift rates); rates, latencies, bandwidths, correlation times and the
magnetic field are not scaled."""


def _scaled(cfg, scale: float, words: tuple[str, ...]):
    """A frozen config dataclass with every float field whose name holds one of `words` times
    scale, nested configs likewise (None stays None)."""
    changes = {}
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        if dataclasses.is_dataclass(v):
            changes[f.name] = _scaled(v, scale, words)
        elif isinstance(v, float) and any(w in f.name for w in words):
            changes[f.name] = v * scale
    return dataclasses.replace(cfg, **changes)


def _turbulence(m: Mission, w20_mps: float) -> TurbulenceConfig | None:
    """The mission's turbulence model at the intensity of a w20_mps wind at 20 ft (0: none)."""
    if w20_mps <= 0.0:
        return None
    t = m.air.turbulence
    model = t.model if t is not None and t.model != "none" else "dryden"
    severity = min(SEVERITY_WIND_AT_20FT_MPS, key=lambda k: abs(SEVERITY_WIND_AT_20FT_MPS[k] - w20_mps))  # its name
    return TurbulenceConfig(model, severity, float(w20_mps))


def fingerprint(mission_source: dict, spec: SweepSpec) -> str:
    """A short hash of the mission and the sweep: a store holds the runs of one campaign only."""
    blob = json.dumps({"mission": mission_source, "spec": spec.as_dict()}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]
