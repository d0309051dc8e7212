"""The air of one flight: the steady wind, one frozen turbulence field and the discrete gust, the
same for every carrier, every line segment and the load.

FlightAir.of(air, wind, ref_height_m, seed) builds it from a mission's AirConfig: the turbulence's
intensity resolved for the flight (TurbulenceConfig.resolved: from the mean wind unless a
severity or a wind at 20 ft is named) and its field (physics.turbulence) seeded from the flight's
seed, or no field when the config asks for independent point generators (the comparison model,
which the carriers and the load then build themselves). SI, local NED (z = 0 the origin's
ground), velocities of the air over ground.
"""

from __future__ import annotations

import numpy as np

from .air import AirConfig, GustConfig, TurbulenceConfig, gust_factor
from .turbulence import TurbulenceField

FIELD_SEED_STREAM = 11
"""The flight's turbulence field is seeded from [mission seed, this]: apart from the sensors',
the model error's and the point generators' streams."""


class FlightAir:
    """wind_ned_mps (3,): the steady wind; field: the frozen turbulence (None: none, or the
    independent point generators' model); gust: the discrete gust on the flight's clock;
    turbulence: the resolved config (None without turbulence)."""

    def __init__(self, wind_ned_mps, field: TurbulenceField | None = None, gust: GustConfig | None = None,
                 turbulence: TurbulenceConfig | None = None):
        self.wind = np.asarray(wind_ned_mps, float).copy()
        self.field = field
        self.gust = gust
        self.turbulence = turbulence

    @staticmethod
    def of(air: AirConfig, wind_ned_mps, ref_height_m: float, seed: int) -> "FlightAir":
        """The air a flight of `air` flies in its steady wind, with the turbulence's intensity
        taken at ref_height_m (m above ground: the team's mean height)."""
        t = air.turbulence
        if t is not None and t.model != "none":
            t = t.resolved(wind_ned_mps, ref_height_m)
        else:
            t = None
        field = None
        if t is not None and t.field == "one":
            ss = np.random.SeedSequence([int(seed), FIELD_SEED_STREAM])
            field = TurbulenceField.from_config(t, ref_height_m, tuple(float(v) for v in wind_ned_mps),
                                                seed=int(ss.generate_state(1)[0]))
        return FlightAir(wind_ned_mps, field, air.gust, t)

    @property
    def one_field(self) -> bool:
        """Whether every point samples the one field (else: no turbulence, or independent generators)."""
        return self.field is not None

    def turbulence_at(self, x_m: float, y_m: float, z_m: float, t_s: float) -> tuple[float, float, float]:
        """The field's turbulence (NED, m/s) at one point (NED, m) and flight time t_s (s);
        zero without a field. The carriers' hot path."""
        if self.field is None:
            return (0.0, 0.0, 0.0)
        return self.field.at(x_m, y_m, z_m, t_s)

    def velocity_ned_mps(self, points_ned_m, t_s: float) -> np.ndarray:
        """The air's velocity over ground (M, 3) NED (m/s) at points (M, 3) NED (m) at t_s (s):
        the steady wind, the field's turbulence and the gust."""
        p = np.asarray(points_ned_m, float).reshape(-1, 3)
        out = np.broadcast_to(self.wind, p.shape).copy()
        if self.field is not None:
            out += self.field.velocity_ned_mps(p, float(t_s))
        if self.gust is not None:
            f = gust_factor(t_s, self.gust)
            if f:
                out += f * np.asarray(self.gust.velocity_ned_mps, float)
        return out
