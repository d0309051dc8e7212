"""The air the team flies in: turbulence (Dryden, MIL-F-8785C low altitude) and a discrete gust.

Configuration (AirConfig, TurbulenceConfig, GustConfig), the Dryden parameters and spectra as
pure functions, a seeded point generator of Dryden turbulence (DrydenPoint) and the 1 - cos gust
profile. SI throughout; velocities are the air's velocity over ground in local NED (toward where
the air moves), heights are above ground.

Low-altitude model (MIL-F-8785C, 3.7.2.1 and figs. 10-11; the same formulas JSBSim's
FGWinds::Turbulence uses below 1000 ft, there in ft): with h the height in ft (clipped at 10 ft)
and W20 the wind at 20 ft,

    sigma_w = 0.1 W20,   sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4,
    L_w = h,             L_u = L_v = h / (0.177 + 0.000823 h)^1.2.

Severity -> W20: light 15 kt, moderate 30 kt, severe 45 kt (MIL-F-8785C fig. 11; JSBSim's
FGWinds.h lists 25, 50, 75 ft/s with severity indices 3, 4, 6); "wind" (the default): the W20 the
day's own mean wind implies through the standard's mean-wind profile (w20_from_mean_wind), so a
calm day is calm and a breezy one as turbulent as its breeze. The axes are the mean wind's:
u along the horizontal mean wind, v horizontal to its right, w down. The spectra, one-sided in
the temporal frequency omega (rad/s) seen by a point moving through the frozen field at speed V
(tau = L / V), integrate to sigma^2 over omega in [0, inf):

    Phi_u = sigma^2 (2 tau / pi) / (1 + (tau omega)^2),
    Phi_v,w = sigma^2 (tau / pi) (1 + 3 (tau omega)^2) / (1 + (tau omega)^2)^2.

DrydenPoint realises them exactly at any step (the first-order u filter and the double-pole v, w
filters are sampled from their exact discrete transition and noise covariance), starting from
the stationary distribution, so there is no start-up transient.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .constants import AIR_DENSITY_SEA_LEVEL_KGPM3

_FT_M = 0.3048
_KT_MPS = 1852.0 / 3600.0

SEVERITY_WIND_AT_20FT_MPS = {"light": 15.0 * _KT_MPS, "moderate": 30.0 * _KT_MPS, "severe": 45.0 * _KT_MPS}
"""MIL-F-8785C fig. 11: the wind at 20 ft that defines each low-altitude intensity (m/s)."""

SEVERITIES = ("wind", *SEVERITY_WIND_AT_20FT_MPS)
SEVERITY_POE_INDEX = {"wind": 3, "light": 3, "moderate": 4, "severe": 6}
"""JSBSim's atmosphere/turbulence/milspec/severity (MIL-F-8785C fig. 7 exceedance curves 1e-2,
1e-3, 1e-5); JSBSim uses it only above 1000 ft (a mean wind's own turbulence: light's curve)."""

TURBULENCE_MODELS = ("none", "dryden", "tustin")
TURBULENCE_FIELDS = ("one", "independent")
"""How the team meets the turbulence: "one" frozen field every carrier, line segment and the load
sample (physics.turbulence); "independent": a point generator per carrier and one at the load,
the lines blending the two (the earlier model, kept for comparison)."""
MIN_ADVECTION_MPS = 1.0
"""Advection speed used for a still point in calm mean wind (Taylor's hypothesis needs a speed;
1 m/s makes the field evolve on a time scale L / 1 m/s rather than freeze)."""


@dataclass(frozen=True)
class TurbulenceConfig:
    """model: "none", "dryden" or "tustin"; severity: "wind" (from the mean wind, MIL-F-8785C's
    profile; resolved() gives the W20 for a flight), "light", "moderate" or "severe";
    wind_at_20ft_mps: names the intensity outright (the wind at 20 ft, m/s), over the severity;
    field: "one" (one frozen field for the whole team) or "independent" (a generator per carrier,
    for comparison); z0_m: the ground's roughness length for the "wind" severity."""

    model: str = "dryden"
    severity: str = "wind"
    wind_at_20ft_mps: float | None = None
    field: str = "one"
    z0_m: float = 0.15 * _FT_M

    def __post_init__(self) -> None:
        if self.model not in TURBULENCE_MODELS:
            raise ValueError(f"turbulence model {self.model!r} not one of {TURBULENCE_MODELS}")
        if self.severity not in SEVERITIES:
            raise ValueError(f"turbulence severity {self.severity!r} not one of {SEVERITIES}")
        if self.wind_at_20ft_mps is not None and not self.wind_at_20ft_mps >= 0.0:
            raise ValueError(f"wind_at_20ft_mps must be >= 0, got {self.wind_at_20ft_mps}")
        if self.field not in TURBULENCE_FIELDS:
            raise ValueError(f"turbulence field {self.field!r} not one of {TURBULENCE_FIELDS}")
        if not 0.0 < self.z0_m < 3.0 * _FT_M:
            raise ValueError(f"z0_m must be in (0, 3 ft = 0.914 m), got {self.z0_m}")

    @property
    def w20_mps(self) -> float:
        """The wind at 20 ft (m/s) that sets the intensity; ValueError for the "wind" severity not
        yet resolved() for a flight's mean wind."""
        if self.wind_at_20ft_mps is not None:
            return float(self.wind_at_20ft_mps)
        if self.severity == "wind":
            raise ValueError("turbulence from the mean wind: resolved() it for the flight's wind and height first")
        return SEVERITY_WIND_AT_20FT_MPS[self.severity]

    def resolved(self, mean_wind_ned_mps, height_m: float) -> "TurbulenceConfig":
        """This config with its W20 named: for the "wind" severity, what a horizontal mean wind
        (NED, m/s) at height_m (m above ground, the team's) implies (w20_from_mean_wind); others
        as they are."""
        if self.wind_at_20ft_mps is not None or self.severity != "wind":
            return self
        speed = math.hypot(float(mean_wind_ned_mps[0]), float(mean_wind_ned_mps[1]))
        return dataclasses.replace(self, wind_at_20ft_mps=w20_from_mean_wind(speed, height_m, self.z0_m))


@dataclass(frozen=True)
class GustConfig:
    """A discrete gust on the flight's clock: starting at start_s it rises as 1 - cos over rise_s,
    holds for hold_s and falls as 1 - cos over fall_s; velocity_ned_mps is its peak (NED, m/s,
    added to the wind everywhere at once)."""

    start_s: float
    rise_s: float
    hold_s: float
    fall_s: float
    velocity_ned_mps: tuple[float, float, float]

    def __post_init__(self) -> None:
        if self.rise_s < 0.0 or self.hold_s < 0.0 or self.fall_s < 0.0:
            raise ValueError("gust durations must be >= 0")
        if len(self.velocity_ned_mps) != 3:
            raise ValueError("velocity_ned_mps must have 3 components")


@dataclass(frozen=True)
class AirConfig:
    """The disturbances of a flight on top of its steady wind: turbulence and a discrete gust
    (either may be None)."""

    turbulence: TurbulenceConfig | None = None
    gust: GustConfig | None = None


# --- the mean wind's profile ------------------------------------------------------------------------------

Z0_CATEGORY_C_M = 0.15 * _FT_M
"""MIL-F-8785C's roughness length for Category C (terminal) flight phases, 0.15 ft (m)."""
Z0_OTHER_M = 2.0 * _FT_M
"""MIL-F-8785C's roughness length for all other flight phases, 2.0 ft (m)."""


def drag_ned_n(drag_area_m2: float, air_ned_mps) -> np.ndarray:
    """The drag (N, NED) on a body of C_D A drag_area_m2 (m^2) that meets air at air_ned_mps (m/s:
    the air's velocity less the body's): 1/2 rho C_D A |u| u, at sea-level density."""
    u = np.asarray(air_ned_mps, float)
    return 0.5 * AIR_DENSITY_SEA_LEVEL_KGPM3 * drag_area_m2 * np.linalg.norm(u) * u


def w20_from_mean_wind(speed_mps: float, height_m: float, z0_m: float = Z0_CATEGORY_C_M) -> float:
    """The wind at 20 ft (m/s) that a mean wind of speed_mps at height_m above ground implies.

    MIL-F-8785C 3.7.3.2 (wind shear, in the low-altitude disturbance model 3.7.3): the mean wind
    grows with height as u(h) = W20 ln(h / z0) / ln(20 ft / z0) for 3 ft < h < 1000 ft, z0 = 0.15 ft
    for Category C flight phases (take-off, approach, landing) and 2.0 ft otherwise. (The formula,
    its range and both z0 are as MathWorks' Aerospace Blockset "Wind Shear Model" documents them
    from the standard; the paragraph number as several independent implementations cite it; the
    standard's own text was not at hand.) Returns speed_mps ln(20 ft / z0) / ln(h / z0), the height
    clipped into [3 ft, 1000 ft].

    Default z0 = 0.15 ft (4.6 cm): the carriers are small UAVs flying tens to a few hundred metres
    above open ground at terminal-area heights and speeds; 4.6 cm is the roughness length of open,
    flat, short-grass terrain (an airfield's surroundings), 2 ft (0.6 m) that of rough country or
    suburbs. It is also the cautious choice: for a given wind at flight height the smoother ground
    implies the larger W20 and so the stronger turbulence (1.41x at 100 m).
    """
    h_m = min(max(float(height_m), 3.0 * _FT_M), 1000.0 * _FT_M)
    z0 = float(z0_m)
    if not 0.0 < z0 < 3.0 * _FT_M:
        raise ValueError(f"z0_m must be in (0, 3 ft), got {z0_m}")
    return float(speed_mps) * math.log(20.0 * _FT_M / z0) / math.log(h_m / z0)


# --- Dryden parameters and spectra -----------------------------------------------------------------------


def dryden_parameters(height_m: float, wind_at_20ft_mps: float) -> tuple[np.ndarray, np.ndarray]:
    """MIL-F-8785C low-altitude intensities and scale lengths at height_m above ground.

    Returns (sigma_uvw_mps (3,), length_uvw_m (3,)), the formulas of the module docstring in ft
    (the height clipped at 10 ft, as JSBSim does). Valid below 1000 ft (305 m); above it the
    standard blends into the medium-altitude model, which this project never flies.
    """
    h_ft = max(float(height_m) / _FT_M, 10.0)
    k = 0.177 + 0.000823 * h_ft
    sig_w = 0.1 * float(wind_at_20ft_mps)
    sig_u = sig_w / k**0.4
    l_u = h_ft / k**1.2 * _FT_M
    return np.array([sig_u, sig_u, sig_w]), np.array([l_u, l_u, h_ft * _FT_M])


def dryden_psd(omega_rps, sigma_mps: float, length_m: float, speed_mps: float, component: str) -> np.ndarray:
    """The Dryden spectrum of one component ("u", "v" or "w") as seen at speed_mps through the
    frozen field: one-sided in omega (rad/s), (m/s)^2 per rad/s, integrating to sigma^2 over
    [0, inf). Multiply by 2 pi for a one-sided spectrum per Hz."""
    tau = length_m / speed_mps
    x = tau * np.asarray(omega_rps, float)
    if component == "u":
        return sigma_mps**2 * (2.0 * tau / math.pi) / (1.0 + x * x)
    if component in ("v", "w"):
        return sigma_mps**2 * (tau / math.pi) * (1.0 + 3.0 * x * x) / (1.0 + x * x) ** 2
    raise ValueError(f"component must be 'u', 'v' or 'w', got {component!r}")


# --- the point generator ---------------------------------------------------------------------------------


class DrydenPoint:
    """Seeded Dryden turbulence at one point (NED, m/s), advected through the frozen field.

    cfg: the turbulence; height_m: height above ground; mean_wind_ned_mps: the steady wind,
    whose horizontal direction sets the u axis and whose speed is the advection speed for a still
    point (at least min_advection_mps); seed: the generator's seed. step(dt_s) advances dt_s and
    returns the turbulence (3,) NED; a moving point (a carrier) passes its airspeed as speed_mps
    and its height, which then set tau = L / speed and sigma, L for that step.

    Internally each filter's state is scaled to unit stationary variance, so a change of speed or
    height changes the time scale and the intensity without a transient. u: first order, exact
    z' = exp(-x) z + sqrt(1 - exp(-2x)) n with x = dt / tau. v, w: H(s) = sigma sqrt(tau)
    (1 + sqrt(3) tau s) / (1 + tau s)^2 realised with a double pole; in unit-variance coordinates
    the exact transition is exp(-x) [[1 + x, x], [-x, 1 - x]], the noise covariance
    I - Phi Phi^T and the output sigma (z1 + sqrt(3) z2) / 2.
    """

    _BLOCK = 4096  # normals drawn at a time (the sequence depends only on the seed)

    def __init__(self, cfg: TurbulenceConfig, height_m: float, mean_wind_ned_mps=(0.0, 0.0, 0.0), seed: int = 0,
                 min_advection_mps: float = MIN_ADVECTION_MPS) -> None:
        self.cfg = cfg
        self.height_m = float(height_m)
        self.set_mean_wind_ned_mps(mean_wind_ned_mps, min_advection_mps)
        self._rng = np.random.default_rng(seed)
        self._w20 = cfg.w20_mps if cfg.model != "none" else 0.0
        self._params_h = None
        self._params = (0.0, 0.0, 0.0, 1.0, 1.0)
        z0 = self._rng.standard_normal(5)  # the stationary distribution: no start-up transient
        self._zu = float(z0[0])
        self._zv = [float(z0[1]), float(z0[2])]
        self._zw = [float(z0[3]), float(z0[4])]
        self._buf = self._rng.standard_normal(self._BLOCK)
        self._k = 0

    def _normals(self, n: int) -> np.ndarray:
        if self._k + n > self._BLOCK:
            self._buf = self._rng.standard_normal(self._BLOCK)
            self._k = 0
        out = self._buf[self._k:self._k + n]
        self._k += n
        return out

    def _parameters(self, height_m: float) -> tuple[float, float, float, float, float]:
        if height_m != self._params_h:  # cached: a still point keeps its height
            sig, L = dryden_parameters(height_m, self._w20)
            self._params = (float(sig[0]), float(sig[1]), float(sig[2]), float(L[0]), float(L[2]))
            self._params_h = height_m
        return self._params

    @staticmethod
    def _second_order(z: list[float], x: float, n0: float, n1: float) -> None:
        e = math.exp(-x)
        e2 = e * e
        # I - Phi Phi^T, written with expm1 so that small x keeps its digits
        q11 = -math.expm1(-2.0 * x) - e2 * (2.0 * x + 2.0 * x * x)
        q22 = -math.expm1(-2.0 * x) + e2 * (2.0 * x - 2.0 * x * x)
        q12 = 2.0 * x * x * e2
        l11 = math.sqrt(max(q11, 0.0))
        l21 = q12 / l11 if l11 > 0.0 else 0.0
        l22 = math.sqrt(max(q22 - l21 * l21, 0.0))
        z1, z2 = z
        z[0] = e * ((1.0 + x) * z1 + x * z2) + l11 * n0
        z[1] = e * (-x * z1 + (1.0 - x) * z2) + l21 * n0 + l22 * n1

    def set_mean_wind_ned_mps(self, mean_wind_ned_mps, min_advection_mps: float = MIN_ADVECTION_MPS) -> None:
        """A new steady wind: its horizontal direction is the u axis (north for calm air) and its
        speed the advection speed of a still point (at least min_advection_mps)."""
        wn, we = float(mean_wind_ned_mps[0]), float(mean_wind_ned_mps[1])
        self.advection_mps = max(math.hypot(wn, we), float(min_advection_mps))
        psi = math.atan2(we, wn) if (wn or we) else 0.0
        self._c, self._s = math.cos(psi), math.sin(psi)

    def step(self, dt_s: float, speed_mps: float | None = None, height_m: float | None = None) -> np.ndarray:
        """Advance dt_s (s); returns the turbulence velocity (3,) NED (m/s) at the new time."""
        return np.array(self.step_ned(dt_s, speed_mps, height_m))

    def step_ned(self, dt_s: float, speed_mps: float | None = None, height_m: float | None = None) -> tuple[float, float, float]:
        """As step, as a tuple of floats (for a caller's hot path)."""
        u, v, w = self.step_uvw(dt_s, speed_mps, height_m)
        c, s = self._c, self._s
        return (c * u - s * v, s * u + c * v, w)

    def step_uvw(self, dt_s: float, speed_mps: float | None = None, height_m: float | None = None) -> tuple[float, float, float]:
        """As step, in the mean-wind axes (u along the wind, v to its right, w down), as floats."""
        V = self.advection_mps if speed_mps is None else max(float(speed_mps), MIN_ADVECTION_MPS)
        su, sv, sw, lu, lw = self._parameters(self.height_m if height_m is None else float(height_m))
        n = self._normals(5)
        xu = dt_s * V / lu
        e = math.exp(-xu)
        self._zu = e * self._zu + math.sqrt(-math.expm1(-2.0 * xu)) * float(n[0])
        self._second_order(self._zv, xu, float(n[1]), float(n[2]))
        self._second_order(self._zw, dt_s * V / lw, float(n[3]), float(n[4]))
        r3 = math.sqrt(3.0)
        return (su * self._zu, 0.5 * sv * (self._zv[0] + r3 * self._zv[1]), 0.5 * sw * (self._zw[0] + r3 * self._zw[1]))


# --- the discrete gust -----------------------------------------------------------------------------------


def gust_factor(t_s: float, gust: GustConfig) -> float:
    """The gust's shape in [0, 1] at flight time t_s: 0 before start_s, (1 - cos(pi tau / rise)) / 2
    while rising, 1 while holding, (1 + cos(pi tau / fall)) / 2 while falling, 0 after. Its
    value and slope are continuous (the slope is zero at every joint)."""
    tau = float(t_s) - gust.start_s
    if tau < 0.0:
        return 0.0
    if tau < gust.rise_s:
        return 0.5 * (1.0 - math.cos(math.pi * tau / gust.rise_s))
    tau -= gust.rise_s
    if tau <= gust.hold_s:
        return 1.0
    tau -= gust.hold_s
    if tau < gust.fall_s:
        return 0.5 * (1.0 + math.cos(math.pi * tau / gust.fall_s))
    return 0.0


def gust_velocity_ned_mps(t_s: float, gust: GustConfig | None) -> np.ndarray:
    """The discrete gust's air velocity (3,) NED (m/s) at flight time t_s (zero for no gust)."""
    if gust is None:
        return np.zeros(3)
    return gust_factor(t_s, gust) * np.asarray(gust.velocity_ned_mps, float)


def turbulence_seed(seed: int, who: int) -> int:
    """The turbulence seed of a flight's `who` (carrier i: i, the load: -1): independent streams
    from one mission seed, apart from the sensors' and the model error's streams."""
    return int(np.random.SeedSequence([int(seed), 7, who + 1]).generate_state(1)[0])
