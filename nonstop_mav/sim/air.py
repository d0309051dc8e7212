"""The air of a flight as the simulation builds it: one frozen field for the whole team (the
default, physics.flight_air), or, for comparison, independent point generators.

flight_air(air, wind, orbit, seed): the flight's FlightAir, the turbulence's intensity taken at
the team's mean hook height (MIL-F-8785C's laws are an aircraft's: the carriers' height is what
the intensity belongs to). The same mission and seed give the same air bit for bit, however many
times it is built.

LoadAir is the independent model's air at the load: a physics.air.DrydenPoint at the load's
height, advected by the mean wind (Taylor's frozen turbulence; a still load in calm air sees it
pass at the generator's minimum advection speed), seeded apart from every carrier's own
generator (carriers.jsbsim_aircraft), the lines blending the two along their length (sim.chain).
Independent realisations at points 30 to 120 m apart, where the scale lengths are about 250 m
(u, v) and 94 m (w), overstate the differential gusts: that is the model the one field replaces.
"""

from __future__ import annotations

import numpy as np

from ..physics.air import AirConfig, DrydenPoint, gust_velocity_ned_mps, turbulence_seed
from ..physics.flight_air import FlightAir
from ..planner.kinematics import Orbit

GRID_S = 0.05
"""The load's turbulence is tabulated at this step and interpolated linearly: its shortest time
scale at a still load, L_w / V = 40 m / 5 m/s, is 8 s, 160 grid steps."""


class LoadAir:
    """air(t) -> the air velocity at the load (3,) NED, m/s, at flight time t (any t in the
    tabulated span [t0, t0 + duration_s]; held beyond): wind + turbulence + gust."""

    def __init__(self, air: AirConfig, wind_ned_mps, height_agl_m: float, seed: int, t0_s: float, duration_s: float):
        self.wind = np.asarray(wind_ned_mps, float)
        self.air = air
        self.t0 = float(t0_s)
        steps = int(np.ceil(max(duration_s, 0.0) / GRID_S)) + 2
        turb = np.zeros((steps, 3))
        if air.turbulence is not None and air.turbulence.model != "none":
            gen = DrydenPoint(air.turbulence, height_agl_m, self.wind, turbulence_seed(seed, -1))
            turb[0] = gen.step(0.0)
            for k in range(1, steps):
                turb[k] = gen.step(GRID_S)
        self.turb = turb

    def __call__(self, t_s: float) -> np.ndarray:
        x = (float(t_s) - self.t0) / GRID_S
        k = int(min(max(np.floor(x), 0), len(self.turb) - 2))
        f = min(max(x - k, 0.0), 1.0)
        v = self.wind + (1.0 - f) * self.turb[k] + f * self.turb[k + 1]
        if self.air.gust is not None:
            v = v + gust_velocity_ned_mps(t_s, self.air.gust)
        return v


def team_height_m(orbit: Orbit, samples: int = 64) -> float:
    """The carriers' mean height above ground over one period of the orbit (m): where the
    turbulence's intensity and scale lengths are taken."""
    t = orbit.period_s * np.arange(samples) / samples
    return float(np.mean(-orbit.targets(t)[0][..., 2]))


def flight_air(air: AirConfig, wind_ned_mps, orbit: Orbit, seed: int) -> FlightAir:
    """The flight's air (see the module docstring): one field, or (turbulence.field:
    independent) none for the carriers and the load to generate their own."""
    return FlightAir.of(air, wind_ned_mps, team_height_m(orbit), seed)
