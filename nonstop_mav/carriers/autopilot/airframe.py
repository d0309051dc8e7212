"""What an autopilot knows of its airframe, and the point-mass inversion it flies by.

AirframeModel holds the published coefficients, the surface travel and a measured thrust map;
solve_demand turns a specific-force demand into the wind-axis bank, angle of attack and thrust
that produce it (used by the fixed-wing autopilot every step and by the JSBSim carrier's trim as
its first guess). Pure Python on floats, SI, NED, body FRD.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass
from typing import NamedTuple

from ...physics.rotations import R_to_euler
from .vec import add, clip, cross3, dot, norm, scale, unit


@dataclass(frozen=True)
class Table1D:
    """Piecewise-linear y(x), clamped at the ends (as JSBSim tables)."""

    x: tuple[float, ...]
    y: tuple[float, ...]

    def __call__(self, v: float) -> float:
        x, y = self.x, self.y
        if v <= x[0]:
            return y[0]
        if v >= x[-1]:
            return y[-1]
        i = bisect_right(x, v) - 1
        t = (v - x[i]) / (x[i + 1] - x[i])
        return y[i] + t * (y[i + 1] - y[i])

    def inverse(self, target: float, lo: float, hi: float) -> float:
        """x in [lo, hi] with y(x) = target, for y rising on [lo, hi]; clamped to the ends."""
        ya, yhi = self(lo), self(hi)
        if not math.isfinite(target):  # NaN passes no comparison: the walk below would never end
            raise ValueError(f"inverse of a non-finite target {target!r}")
        if target <= ya:
            return lo
        if target >= yhi:
            return hi
        x, y = self.x, self.y
        i = bisect_right(x, lo)
        xa = lo
        while True:  # walk the segments up from lo until y passes the target
            xb, yb = (x[i], y[i]) if i < len(x) and x[i] < hi else (hi, yhi)
            if yb >= target:
                return xa + (target - ya) * (xb - xa) / (yb - ya)
            xa, ya, i = xb, yb, i + 1


@dataclass(frozen=True)
class ThrustMap:
    """Steady propeller thrust (N) over airspeed (m/s) x throttle (0..1); rising in throttle
    above the throttle of strongest windmill braking."""

    airspeeds_mps: tuple[float, ...]
    throttles: tuple[float, ...]
    thrust_n: tuple[tuple[float, ...], ...]  # [airspeed][throttle]

    def thrust(self, airspeed: float, throttle: float) -> float:
        v = self.airspeeds_mps
        i = clip(bisect_right(v, airspeed) - 1, 0, len(v) - 2)
        t = clip((airspeed - v[i]) / (v[i + 1] - v[i]), 0.0, 1.0)
        row = [a + t * (b - a) for a, b in zip(self.thrust_n[i], self.thrust_n[i + 1])]
        return Table1D(self.throttles, tuple(row))(throttle)

    def throttle_for(self, airspeed: float, thrust_n: float) -> float:
        v = self.airspeeds_mps
        i = clip(bisect_right(v, airspeed) - 1, 0, len(v) - 2)
        t = clip((airspeed - v[i]) / (v[i + 1] - v[i]), 0.0, 1.0)
        row = [a + t * (b - a) for a, b in zip(self.thrust_n[i], self.thrust_n[i + 1])]
        th = self.throttles
        # a windmilling propeller brakes hardest at some part throttle (at zero the ESC stops
        # it): below that throttle thrust is not rising, so the search starts there
        k0 = min(range(len(row)), key=row.__getitem__)
        if thrust_n <= row[k0]:
            return th[k0]
        for k in range(k0, len(th) - 1):
            if thrust_n <= row[k + 1]:
                return th[k] + (thrust_n - row[k]) / (row[k + 1] - row[k]) * (th[k + 1] - th[k])
        return th[-1]


@dataclass(frozen=True)
class AirframeModel:
    """What the controller knows about its airframe (SI; coefficients as the aircraft model's).

    Coefficient names follow the usual convention: rates are non-dimensional (p b / 2V, q c / 2V,
    r b / 2V); de, da are the virtual elevator and aileron (rad, elevator trailing edge down and
    aileron roll-right positive); cd_de2 multiplies de^2. inertia_kgm2 = (Ixx, Iyy, Izz, Ixz) with
    Ixz the product of inertia (the tensor holds -Ixz). hook_frd_m: tow hook relative to the CG.
    """

    mass_kg: float
    wing_area_m2: float
    span_m: float
    chord_m: float
    inertia_kgm2: tuple[float, float, float, float]
    cl_alpha: Table1D
    cl_de: float
    cd_alpha: Table1D
    cd_de2: float
    cm_alpha: Table1D
    cm_q: float
    cm_de: float
    croll_beta: float
    croll_p: float
    croll_r: float
    croll_da: float
    cy_beta: float
    cy_p: float
    cy_r: float
    surface_max_rad: float
    alpha_stall_rad: float
    thrust_map: ThrustMap
    alpha_min_rad: float = math.radians(-10.0)  # the lift curve is used from here up to the stall
    hook_frd_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


class DemandLimits(NamedTuple):
    """What a specific-force demand may ask of the airframe: wind-axis bank (rad), angle of
    attack range (rad) and the lowest lift coefficient."""

    bank_max_rad: float
    alpha_min_rad: float
    alpha_max_rad: float
    cl_min: float

    @staticmethod
    def of_airframe(model: "AirframeModel") -> "DemandLimits":
        """No flight-envelope limits, only the airframe's: any bank, alpha up to the stall."""
        return DemandLimits(math.pi, model.alpha_min_rad, model.alpha_stall_rad, -math.inf)


class Demand(NamedTuple):
    """The flight state that realises a specific-force demand (used by the controller and by a
    carrier's reset): wind-axis bank, angle of attack, thrust, and the feed-forward body rates."""

    bank_rad: float
    alpha_rad: float
    thrust_n: float
    elevator_rad: float
    lift_n: float
    x_wind: tuple[float, float, float]
    y_wind0: tuple[float, float, float]
    z_wind0: tuple[float, float, float]
    omega_ned_rps: tuple[float, float, float]


def wind_axes(v_air_ned):
    """x along the air velocity; y0, z0 the wings-level right and down axes (no bank)."""
    x = unit(v_air_ned)
    down = (0.0, 0.0, 1.0)
    z0 = unit(add(down, x, -dot(down, x)), (0.0, 0.0, 1.0))
    return x, cross3(z0, x), z0


def body_axes(d: Demand):
    """Body x, y, z (NED) of zero sideslip at the demand's bank and angle of attack."""
    mu, a = d.bank_rad, d.alpha_rad
    cm, sm = math.cos(mu), math.sin(mu)
    yw = add(scale(d.y_wind0, cm), d.z_wind0, sm)
    zw = add(scale(d.y_wind0, -sm), d.z_wind0, cm)
    ca, sa = math.cos(a), math.sin(a)
    return add(scale(d.x_wind, ca), zw, -sa), yw, add(scale(d.x_wind, sa), zw, ca)


def euler_from_axes(xb, yb, zb):
    """3-2-1 Euler angles of the body whose axes (in NED) are xb, yb, zb."""
    return R_to_euler(((xb[0], yb[0], zb[0]), (xb[1], yb[1], zb[1]), (xb[2], yb[2], zb[2])))


def solve_demand(model: AirframeModel, limits: DemandLimits, f_req_ned, a_ned, v_air_ned, qbar_pa: float,
                 thrust_guess_n: float = 0.0, elevator_guess_rad: float = 0.0, passes: int = 2) -> Demand:
    """Bank, angle of attack and thrust that produce the specific force f_req_ned (m/s^2, NED).

    a_ned is the commanded acceleration (for the flight-path rotation rate); v_air_ned the air
    velocity; qbar_pa the dynamic pressure. Bank, angle of attack and lift coefficient are held
inside `limits` (DemandLimits.of_airframe: only what the airframe can physically do).
    Thrust tilts with alpha and the elevator adds lift, so the split is iterated `passes` times
    from the guesses (the last step's, in flight; one pass leaves the crosswind circle's
    vertical error 30 % larger).
    """
    m, S = model.mass_kg, model.wing_area_m2
    V = max(norm(v_air_ned), 1.0)
    xw, yw0, zw0 = wind_axes(v_air_ned)
    f_along = dot(f_req_ned, xw)
    f_perp = add(f_req_ned, xw, -f_along)
    fy, fz = dot(f_perp, yw0), -dot(f_perp, zw0)  # lateral and "upward" parts
    mu = math.atan2(fy, fz) if (fy * fy + fz * fz) > 1e-6 else 0.0
    mu = clip(mu, -limits.bank_max_rad, limits.bank_max_rad)
    lift = m * (fy * math.sin(mu) + fz * math.cos(mu))
    q = max(qbar_pa, 1.0)
    alpha = 0.0
    thrust = thrust_guess_n
    de = elevator_guess_rad
    for _ in range(passes):
        cl = (lift - thrust * math.sin(alpha)) / (q * S) - model.cl_de * de
        cl = max(cl, limits.cl_min)
        alpha = model.cl_alpha.inverse(cl, limits.alpha_min_rad, limits.alpha_max_rad)
        drag = q * S * (model.cd_alpha(alpha) + model.cd_de2 * de * de)
        thrust = (m * f_along + drag) / math.cos(alpha)
        de = -(model.cm_alpha(alpha)) / model.cm_de
    a_perp = add(a_ned, xw, -dot(a_ned, xw))
    omega = cross3(xw, scale(a_perp, 1.0 / V))  # rotation rate of the flight path
    return Demand(mu, alpha, thrust, de, lift, xw, yw0, zw0, omega)


def path_axes(vel_ned, fallback):
    """Along-track, cross-track (right), vertical (down-ish) unit vectors of a target velocity."""
    t = unit(vel_ned, unit(fallback))
    down = (0.0, 0.0, 1.0)
    v = unit(add(down, t, -dot(down, t)), (0.0, 0.0, 1.0))
    return t, cross3(v, t), v
