"""A mission as the program holds it: the frozen dataclasses a mission file parses into (the
load in its FRD frame, positions NED in m, angles in deg, SI units otherwise), the defaults of
what a file may leave out (the line, the elastic, the air, the load's drag) and the tracking
budget of the mission's air."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PchipInterpolator

from ..carriers.model_error import ModelErrorConfig
from ..carriers.sensing import LoadSensorConfig, SensorConfig
from ..mavlink.conventions import GCS_DEFAULT, LOAD_SYSID, SETPOINT_RATE_HZ_DEFAULT
from ..physics.air import AirConfig, TurbulenceConfig, dryden_parameters
from ..physics.geodesy import GeodeticOrigin
from ..physics.line import ElasticSpec, LineSpec
from ..physics.rotations import euler_to_R

METHODS = ("fixed-wing", "paper")
REST_LENGTHS = ("given", "pretensioned")
WORLDS = ("realistic", "ideal")
"""The simulated world: "realistic" (the default: sensors and an onboard estimator, model error,
turbulence, lines with weight and drag) or "ideal" (the laboratory world, for comparison:
perfect sensing, the plant's own model, the steady wind only, straight massless lines)."""
SENSOR_PRESETS = {"rtk": SensorConfig.rtk, "gnss": SensorConfig.gnss}

DEFAULT_LINE = LineSpec(diameter_m=0.0003, mass_kg_per_m=5.5e-5, axial_stiffness_n=2900.0, axial_damping_ns=1.8,
                        cd_normal=1.1, cd_tangential=0.01)
"""The line of a mission that names none: 0.3 mm UHMWPE (Dyneema) braid. Why this one: drag
and weight grow with the diameter and both are first-order here (100 m swept at 18 m/s drags
about 15 N at 2 mm, 3.6 N at 0.5 mm, 2.2 N at 0.3 mm), and the line's bow under its drag is
what turbulence works on: a gust that changes the drag changes the bow, the bow the chord, and
the chord the elastic's stretch. Measured on n5 in light turbulence (benchmarks/world_ablation.py
rows, 1.5 periods): on 0.5 mm line the elastic dropped to 0.15 N and the load was lost (0.48 m,
13 deg RMS); on 0.3 mm it held (0.36 m, 8.9 deg, tensions 4.9-11 N). Figures: fibre density
0.97 g/cm^3 with a braid filling ~80 % of its circle -> 0.055 g/m; EA ~ 2.9 kN, half of what
the fibres' 109-132 GPa would give (DSM Dyneema SK75 fact sheet), since a braid stretches more
than its fibres; breaking load (fibre tenacity ~3.5 N/tex at ~55 tex, braid efficiency ~65 %)
~ 125 N, 9 times the largest planned tension; axial damping 1.8 N s per unit strain rate, a
light structural damping that keeps the lumped chain's axial modes from ringing; Cn 1.1
(kite-power tether models use 1.0-1.2), skin friction 0.01."""

DEFAULT_ELASTIC = ElasticSpec(stiffness_length_n=25.0, damping_length_ns=7.0, mass_kg_per_m=0.007, diameter_m=0.003)
"""The in-line elastic of a mission that names none: 3 mm shock cord at the load end, cut to the
length that gives the mission's cables.stiffness_n_per_m (about 4.2 m for 5 N/m on 100 m of the
default line, stretched 2.3 m at 14 N: 56 % strain, inside a shock cord's working range). Why:
the soft line is what keeps a carrier's metre of tracking error from yanking the load (today's
missions plan with 5 N/m), and no line is that soft by itself (100 m of the braid is 29 N/m).
Figures: EA 25 N (a 3 mm cord doubles its length at about 25 N), 7 g/m, and damping 7 N s per
unit strain rate (1.7 N s/m on a 4.2 m piece, about the 1.5 N s/m the missions' cables were flown with)."""


MAX_TEAM = LOAD_SYSID - 1
"""The largest team: carrier i is MAVLink system i + 1, below the load node's system id (the
streamer is 245 and ground stations 255, so ids, not ports, set the limit)."""


@dataclass(frozen=True)
class LoadConfig:
    """The rigid load. inertia_kgm2 is the 3x3 tensor about the CoM in the load FRD frame."""

    mass_kg: float
    inertia_kgm2: np.ndarray
    position_ned_m: np.ndarray
    attitude_rpy_deg: np.ndarray
    attachments_frd_m: np.ndarray
    drag_area_m2: float = 0.0  # C_D * A for the load's own drag (0: none)

    @property
    def n(self) -> int:
        return self.attachments_frd_m.shape[0]

    @property
    def R_ned_from_frd(self) -> np.ndarray:
        return euler_to_R(*np.radians(self.attitude_rpy_deg))


@dataclass(frozen=True)
class CableConfig:
    """Cables: unstretched length per carrier, or a range the designer may choose from.

    rest_length: "given" flies length_m as the rest length literally; "pretensioned" (only
    meaningful for a plan that ignores stretch, method paper) shortens each line by its
    planned phase-0 tension over k, so the planned length carries the planned tension at the
    start and the stretch offset the paper discusses is hidden.
    """

    length_m: np.ndarray | None  # (n,) fixed rest lengths, or None with a range
    length_range_m: tuple[float, float] | None
    stiffness_n_per_m: float
    damping_ns_per_m: float
    rest_length: str = "given"
    line: LineSpec | None = None  # the line's material (None: straight and massless, the ideal world)
    elastic: ElasticSpec | None = None  # the in-line elastic at the load end, cut to give stiffness_n_per_m


@dataclass(frozen=True)
class AirspeedLimit:
    """A limit that depends on airspeed, given at airspeeds_mps (one point: a flat limit).

    In between it is the monotone cubic through the points (PCHIP: it never overshoots, so a
    positive table stays positive), held at the end values beyond them: smooth enough that the
    margins built on it stay smooth functions of the orbit phase, as the certified minima need.
    """

    airspeeds_mps: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self):
        v, x = np.asarray(self.airspeeds_mps, float), np.asarray(self.values, float)
        fit = PchipInterpolator(v, x, extrapolate=False) if len(v) > 1 else None
        object.__setattr__(self, "_fit", fit)
        object.__setattr__(self, "_range", (float(v.min()), float(v.max())))

    def at(self, airspeed_mps):
        if self._fit is None:
            return np.full_like(np.asarray(airspeed_mps, float), self.values[0])
        return self._fit(np.clip(airspeed_mps, *self._range))


@dataclass(frozen=True)
class AircraftConfig:
    """Operating limits of one carrier type; airspeed_min_mps already includes the stall margin.

    excess_thrust_max_mps2 and braking_max_mps2 bound the along-track specific force the
    propulsion must supply ((thrust - drag) / m): at most the excess thrust, at least minus the
    braking, each as a function of airspeed. By default they are the model's own figures less
    propulsion_reserve, the share kept back for the autopilot's corrections: 45 % by default,
    which at the X8's cruise speed leaves the braking (1.75 m/s^2 available) at the 1.0 m/s^2
    the shipped missions were planned and flown with before the model's propeller covered
    windmilling.
    """

    model: str
    airspeed_min_mps: float
    airspeed_max_mps: float
    bank_max_deg: float
    flight_path_angle_max_deg: float
    tension_max_n: float
    separation_min_m: float
    altitude_min_agl_m: float
    tension_min_n: float
    mass_kg: float
    excess_thrust_max_mps2: AirspeedLimit  # (max thrust - drag) / m: climbing and speeding up
    braking_max_mps2: AirspeedLimit  # (drag - lowest thrust) / m: how fast it can shed energy
    propulsion_reserve: float = 0.45
    # the airframe's whole excess thrust and braking (the model's figures, no reserve kept back),
    # which a vertical gust draws on (TrackingBudget.updraft_mps); None where the mission gave the limit
    excess_thrust_full_mps2: AirspeedLimit | None = None
    braking_full_mps2: AirspeedLimit | None = None
    stall_floor_mps: float = 0.0  # the autopilot's stall margin, 1.15 x the model's stall speed (0: unknown)


@dataclass(frozen=True)
class TrackingBudget:
    """How far from its plan each carrier may fly while every limit must still hold: its hook
    along_cable_m along its cable and across_cable_m across it (m), its airspeed against the mean
    wind airspeed_mps off the planned one (m/s), its bank bank_deg beyond the planned one (deg).

    The defaults are of_air: what the X8 carriers with the designed guidance (docs/guidance.md)
    measurably fly in the mission's air, with headroom. along_cable_m 0.26 holds the load
    controller's moves (their limit) and the carriers' own error (0.03-0.05 m at worst in the
    light breeze, benchmarks/tracking_budget.py); across_cable_m 0.45 (0.04-0.09 m measured up
    to sigma_u 0.6 m/s); airspeed_mps 0.13 against the mean wind (0.05-0.06 m/s: gusts are the
    air's, not the tracking's, judged against the stall margin instead, GUST_SIGMAS); bank_deg the
    bank the guidance spends beyond the plan on gusts, 3 + 7 sigma_u deg (measured 3.2 deg in calm
    air, 5.0 at sigma_u 0.29, 6.4 at 0.56, 11.6 at 1.1 m/s); updraft_mps the vertical gust, up or
    down, whose power g w / V (m/s^2 at airspeed V) the airframe's excess thrust and braking must
    hold beside the plan's own demand (UPDRAFT_SIGMAS sigma_w; planner.constraints.budgeted).
    "nominal" (all zero) is the orbit itself, for comparison. check_orbit holds the plan to it;
    the designer plans for it (a plan it cannot keep is refused, with advice)."""

    along_cable_m: float = 0.26
    across_cable_m: float = 0.45
    airspeed_mps: float = 0.13
    bank_deg: float = 3.0
    gust_mps: float = 0.0  # the gust (m/s) below the planned airspeed the stall margin must still cover
    updraft_mps: float = 0.0  # the vertical gust (m/s) whose power the propulsion must still hold

    @staticmethod
    def nominal() -> "TrackingBudget":
        return TrackingBudget(0.0, 0.0, 0.0, 0.0)

    @staticmethod
    def of_air(sigma_u_mps: float, sigma_w_mps: float = 0.0) -> "TrackingBudget":
        """The budget in air of horizontal turbulence sigma_u_mps and vertical sigma_w_mps (m/s, at
        the team's height)."""
        s = float(sigma_u_mps)
        return TrackingBudget(bank_deg=round(3.0 + BANK_DEG_PER_SIGMA * s, 2), gust_mps=round(GUST_SIGMAS * s, 3),
                              updraft_mps=round(UPDRAFT_SIGMAS * float(sigma_w_mps), 3))


BANK_DEG_PER_SIGMA = 7.0
"""The bank (deg) the designed guidance spends beyond the plan per m/s of the air's sigma_u, at
worst over a flight (TrackingBudget.of_air)."""
STALL_MARGIN = 1.15
"""The autopilot's airspeed floor over the model's stall speed (carriers.jsbsim_carrier's default
autopilot limits)."""
GUST_SIGMAS = 4.0
"""A gust the plan allows for: this many sigma_u below the planned airspeed, the instantaneous
airspeed must keep the autopilot's stall margin (1.15 times the stall speed)."""
UPDRAFT_SIGMAS = 3.0
"""A vertical gust the plan allows for, this many sigma_w: to hold its path through an updraft w a
carrier must shed g w / V (m/s^2) more than the plan asks, through a downdraft find it in thrust.
n10 on the light-turbulence day lost its load when a 2.9 m/s updraft (3.7 sigma_w) met the orbit's
steepest descent: idle thrust and windmilling could not brake 2.5 m/s^2 and the carrier ran 4 m
ahead (docs/air.md)."""


def air_sigma_u_mps(air: AirConfig, wind_ned_mps, height_m: float) -> float:
    """The air's horizontal turbulence sigma (m/s) at height_m (m above ground): MIL-F-8785C's
    sigma_u of its resolved intensity (0 without turbulence)."""
    return air_sigmas_mps(air, wind_ned_mps, height_m)[0]


def air_sigmas_mps(air: AirConfig, wind_ned_mps, height_m: float) -> tuple[float, float]:
    """(sigma_u, sigma_w) of the air (m/s) at height_m (m above ground): MIL-F-8785C's of its
    resolved intensity ((0, 0) without turbulence)."""
    t = air.turbulence
    if t is None or t.model == "none":
        return 0.0, 0.0
    sig, _ = dryden_parameters(height_m, t.resolved(wind_ned_mps, height_m).w20_mps)
    return float(sig[0]), float(sig[2])


def planning_height_m(load: "LoadConfig", cables: "CableConfig") -> float:
    """Where the plan takes the air's intensity before it knows the orbit (m above ground): the
    load's height plus 0.7 of the mean cable length (lines about 45 deg up)."""
    L = cables.length_m if cables.length_m is not None else np.asarray(cables.length_range_m, float)
    return float(-load.position_ned_m[2] + 0.7 * float(np.mean(L)))


@dataclass(frozen=True)
class DesignConfig:
    """method: "fixed-wing" (the designer) or "paper" (the paper's linear solution);
    period_s (method paper only): the orbit period in s, or "airspeed" for the uniform time
    law whose geometric-mean carrier speed is mid-band; None: the paper's 2 pi s."""

    method: str = "fixed-wing"
    harmonics: int | None = None  # lambda(s) harmonics; None: chosen by the designer
    time_law_harmonics: int = 2
    tilt_sensitivity_max_deg_per_m: float = 60.0  # load tilt per metre of carrier error along a cable
    period_s: float | str | None = None
    tracking_budget: TrackingBudget = TrackingBudget()
    tracking_budget_source: str = "air"  # "air": TrackingBudget.of_air for the mission's air; "mission": as written; "nominal"


@dataclass(frozen=True)
class FailsafeSpec:
    """The companions' cooperative failsafe (carriers/companion.py): takeover_s of ground-link
    silence before a companion flies the plan itself, hold_s of that before the team's safe
    action, which lowers the formation by descent_m ("floor": as far as the carriers' altitude
    floor allows, less 2 m) at descent_mps."""

    takeover_s: float = 0.25
    hold_s: float = 60.0
    descent_m: float | str = "floor"
    descent_mps: float = 0.5


@dataclass(frozen=True)
class SafetySpec:
    """The load's safety envelope: beyond either error (anywhere in the flight) the load is lost."""

    load_position_error_max_m: float = 2.0
    load_attitude_error_max_deg: float = 30.0


@dataclass(frozen=True)
class FlightConfig:
    """duration_s, setpoint_rate_hz; carriers, gcs: MAVLink connection strings; signing: the
    team's key file, "auto" (the file given by `fly --signing`, else a new key for the flight) or
    "off"; failsafe and safety: see FailsafeSpec and SafetySpec; dialect: the flight stack the
    carriers speak and fly, "generic", "px4" or "ardupilot" (mavlink/dialects.py)."""

    duration_s: float = 120.0
    setpoint_rate_hz: float = SETPOINT_RATE_HZ_DEFAULT
    carriers: tuple[str, ...] | None = None  # MAVLink connection strings, one per carrier
    gcs: str | None = GCS_DEFAULT
    signing: str = "auto"
    failsafe: FailsafeSpec = FailsafeSpec()
    safety: SafetySpec = SafetySpec()
    dialect: str = "generic"


@dataclass(frozen=True)
class RouteLeg:
    """One leg of a route. kind "hold": the load held still for duration_s (or periods of the
    hold's orbit); kind "move": the load carried by by_ned_m (NED, m) at speed_mps over ground
    ("max": the fastest the plan can carry it), starting and ending at rest."""

    kind: str
    duration_s: float | None = None
    periods: float | None = None
    by_ned_m: np.ndarray | None = None
    speed_mps: float | str | None = None


@dataclass(frozen=True)
class RouteConfig:
    """The load's route (planner.route): legs in order, the load's largest acceleration over
    ground while the team speeds up or slows down (m/s^2), and the fewest orbit periods a
    transition between two legs' orbits takes."""

    legs: tuple[RouteLeg, ...]
    accel_max_mps2: float = 0.1
    transition_periods_min: float = 2.0


@dataclass(frozen=True)
class Mission:
    name: str
    seed: int
    origin: GeodeticOrigin
    load: LoadConfig
    cables: CableConfig
    aircraft: AircraftConfig
    wind_ned_mps: np.ndarray
    design: DesignConfig
    flight: FlightConfig
    source: dict = field(default_factory=dict, repr=False, compare=False)  # the parsed YAML
    world: str = "realistic"
    sensors: SensorConfig | None = None  # None: perfect sensing
    model_error: ModelErrorConfig | None = None  # None: the autopilot's model is the plant
    air: AirConfig = AirConfig(None, None)  # turbulence and gusts over the steady wind
    load_sensors: LoadSensorConfig = LoadSensorConfig.perfect()  # the load's own pose sensing
    load_control: bool = False  # the team corrects its orbits from the load's measured pose (control.load)
    route: RouteConfig | None = None  # None: one hold at load.position_ned_m

    @property
    def n(self) -> int:
        return self.load.n


DEFAULT_TURBULENCE = TurbulenceConfig(model="dryden", severity="wind")
"""The air of a mission that names none: Dryden turbulence of the intensity the mission's own
mean wind implies (MIL-F-8785C's profile: TurbulenceConfig "wind"), in one frozen field."""


LOAD_DRAG_AREA_2KG_M2 = 0.05
"""C_D A of the shipped 2 kg load (m^2): a 25 x 25 x 15 cm payload broadside (C_D 1.05, about
0.04 m^2; Hoerner's cube) and its thin spreader frame (about 0.01 m^2)."""


def default_drag_area_m2(mass_kg: float) -> float:
    """The load's C_D A when a mission names none (m^2): the shipped 2 kg load's, scaled as a load
    of its density (area as the mass to the 2/3)."""
    return LOAD_DRAG_AREA_2KG_M2 * (mass_kg / 2.0) ** (2.0 / 3.0)
