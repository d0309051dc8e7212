"""Building a team of carriers of one kind: the simulation and the flight ask here."""

from __future__ import annotations

import numpy as np

from ..physics.air import AirConfig, turbulence_seed
from ..physics.flight_air import FlightAir
from ..physics.geodesy import GeodeticOrigin
from .base import Carrier
from .ideal import IdealCarrier, KinematicCarrier
from .jsbsim_carrier import JSBSimCarrier
from .model_error import ModelErrorConfig
from .sensing import SensorConfig

CARRIER_KINDS = ("jsbsim", "ideal", "kinematic")

JSBSIM_CONTROL_DT_S = 1.0 / 60.0
"""The JSBSim carriers' control step: autopilot at 60 Hz over JSBSim at 120 Hz. Measured on n5
and n10, tracking and load errors match the 120 Hz autopilot to 0.5 %, at 1.7 to 2.6 times the
speed."""

JSBSIM_RATE_HZ = 120.0
IDEAL_DT_S = 4e-3
KINEMATIC_DT_S = 1.0 / 120.0


def make_carriers(kind: str, n: int, *, model: str, origin: GeodeticOrigin, wind_ned_mps=np.zeros(3),
                  dt_s: float | None = None, sensors: SensorConfig | None = None,
                  model_error: ModelErrorConfig | None = None, seed: int = 0, air: AirConfig | None = None,
                  autopilot: dict | None = None, flight_air: FlightAir | None = None) -> list[Carrier]:
    """n carriers: "jsbsim" (the aircraft model with its autopilot), "ideal" (the paper's point
    mass) or "kinematic" (a perfect tracker). dt_s overrides the kind's control step. For
    "jsbsim": sensors (None: the autopilots fly on the truth) and model_error (None: the
    autopilots' model is the plant's); carrier i draws its noise and model error from the seed
    stream [seed, i] (reproducible, independent per carrier); air: turbulence and a gust over the
    steady wind (None: the steady wind alone): every carrier flies through flight_air's one field
    when it has one, else its own generator (seeded per carrier, physics.air.turbulence_seed);
    autopilot: AutopilotConfig fields of a flight stack's semantics (mavlink.dialects.autopilot_fields;
    only the JSBSim carriers have an autopilot)."""
    if kind == "jsbsim":
        dt = dt_s or JSBSIM_CONTROL_DT_S
        out = [JSBSimCarrier(model, origin, dt_s=dt, fdm_steps=max(1, int(round(dt * JSBSIM_RATE_HZ))), wind_ned_mps=wind_ned_mps,
                             sensors=sensors, model_error=model_error, seed=[int(seed), i], autopilot=autopilot)
               for i in range(n)]
        if air is not None:
            for i, c in enumerate(out):
                c.set_air(air, turbulence_seed(seed, i), flight_air)
        return out
    if autopilot:
        raise ValueError(f"{kind} carriers have no autopilot to fly a flight stack's semantics (only jsbsim)")
    if kind == "ideal":
        return [IdealCarrier(dt_s=dt_s or IDEAL_DT_S) for _ in range(n)]
    if kind == "kinematic":
        return [KinematicCarrier(dt_s=dt_s or KINEMATIC_DT_S) for _ in range(n)]
    raise ValueError(f"unknown carrier kind {kind!r} ({', '.join(CARRIER_KINDS)})")
