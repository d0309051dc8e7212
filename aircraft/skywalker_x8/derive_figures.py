"""Point performance of the skywalker_x8 model from its published data alone (no JSBSim run).

Writes nothing; prints the figures that figures.yaml states, so the simulation tests
(tests/test_aircraft_model.py) compare JSBSim's flying against an independent calculation:

- stall speed: lowest steady level-flight speed. The elevons trim the X8 up to alpha = 15 deg at
  full travel (C_m = 0 with C_m0, C_m_alpha, C_m_delta_e of [G18]), below C_L,max at 17 deg, so
  the minimum speed is set by elevon travel; thrust tilted with alpha carries part of the weight.
- top level speed: full-throttle thrust (motor and propeller in equilibrium: Drela's motor
  model with the AXi 2826/12 constants, the propeller's C_T(J), C_P(J)) equals drag.
- climb rate at 16 m/s airspeed, full throttle, with a cable pull of a quarter of the weight
  straight down.
- best lift-to-drag speed (stated as the cruise speed).
- the along-track specific force limits the planner uses, at 14, 18, 22 and 25 m/s: excess
  thrust (full-throttle thrust - level-flight drag) / m, and braking (level-flight drag - the
  lowest steady thrust over throttle 0..1) / m. The lowest thrust is a windmilling propeller at
  part throttle (the motor then brakes it regeneratively), not zero throttle.
All at 500 m above sea level in the ISA (rho = 1.1673 kg/m^3), 3.364 kg, no wind; the speed limits
also at sea level.

    python aircraft/skywalker_x8/derive_figures.py
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from nonstop_mav.carriers.models import aero_coefficients, model_figures

HERE = Path(__file__).resolve().parent


def isa_density(h_m: float) -> float:
    """ISA density (kg/m^3) at h_m metres above sea level (troposphere)."""
    return 1.225 * (1.0 - 2.25577e-5 * h_m) ** 4.2559


RHO = isa_density(500.0)
G = 9.80665


def _table(el):
    rows = [list(map(float, r.split())) for r in el.find("tableData").text.strip().splitlines()]
    return np.array(rows).T


def propulsion(rho: float = RHO, prop_file: Path | None = None):
    """thrust(V, throttle) -> (thrust N, rpm, current A): motor and propeller in equilibrium as
    JSBSim 1.3.3 computes them (Drela's motor: I = (throttle maxvolts - omega/Kv) / R, torque
    (I - I0) / Kv at any current, so at low or zero throttle the motor brakes; the propeller's
    C_T(J), C_P(J) tables, linear in J). A propeller whose windmilling torque cannot overcome the
    motor's friction stops: thrust 0, as in JSBSim."""
    motor = ET.parse(HERE / "Engines" / "axi_2826_12.xml").getroot()
    prop = ET.parse(prop_file or HERE / "Engines" / "prop_13x5.8_apc_te.xml").getroot()
    kv = float(motor.find("velocityconstant").text) * 2 * math.pi / 60  # rad/s per volt
    R, I0, Vb = (float(motor.find(t).text) for t in ("coilresistance", "noloadcurrent", "maxvolts"))
    D = float(prop.find("diameter").text) * 0.0254
    ct = _table(prop.find("table[@name='C_THRUST']"))
    cp = _table(prop.find("table[@name='C_POWER']"))

    def thrust(V, throttle=1.0):
        def torque_balance(n):  # n in rev/s
            J = V / (n * D)
            q_prop = np.interp(J, *cp) * rho * n * n * D**5 / (2 * math.pi)
            current = (throttle * Vb - 2 * math.pi * n / kv) / R
            return (current - I0) / kv - q_prop
        if torque_balance(0.0101) < 0.0:  # JSBSim's propeller at rest (below 0.01 rev/s): no thrust
            return 0.0, 0.0, 0.0
        n = brentq(torque_balance, 0.0101, 400.0)  # motor torque falls and propeller torque rises with n: one root
        J = V / (n * D)
        return float(np.interp(J, *ct) * rho * n * n * D**4), 60 * n, (throttle * Vb - 2 * math.pi * n / kv) / R
    return thrust


def level_flight(rho: float = RHO):
    """level(V) -> (alpha, elevator, thrust, drag) of steady level flight at V: lift + thrust tilt = W."""
    fig = model_figures("skywalker_x8")
    c = aero_coefficients("skywalker_x8")
    S, W = fig.wing_area_m2, fig.mass_kg * G
    cl = lambda a: float(np.interp(a, *c["cl_alpha"]))
    cd = lambda a: float(np.interp(a, *c["cd_alpha"]))
    cm = lambda a: float(np.interp(a, *c["cm_alpha"]))

    def level(V):
        q = 0.5 * rho * V * V
        T = 0.0
        for _ in range(20):
            f = lambda a: q * S * (cl(a) + c["cl_de"] * (-cm(a) / c["cm_de"])) + T * math.sin(a) - W
            a = brentq(f, math.radians(-8), math.radians(17))
            de = -cm(a) / c["cm_de"]
            drag = q * S * (cd(a) + c["cd_de2"] * de * de)
            T = drag / math.cos(a)
        return a, de, T, drag
    return level


def along_track_limits(V: float, rho: float = RHO, prop_file: Path | None = None) -> dict:
    """Excess thrust and braking (m/s^2) at airspeed V in level flight, and what they come from."""
    m = model_figures("skywalker_x8").mass_kg
    thrust = propulsion(rho, prop_file)
    drag = level_flight(rho)(V)[3]
    t_max = thrust(V, 1.0)[0]
    grid = np.linspace(0.0, 1.0, 101)
    ts = [thrust(V, th)[0] for th in grid]
    k = int(np.argmin(ts))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    res = minimize_scalar(lambda th: thrust(V, th)[0], bounds=(lo, hi), method="bounded", options={"xatol": 1e-4})
    th_min, t_min = (float(res.x), float(res.fun)) if res.fun < ts[k] else (float(grid[k]), ts[k])
    return {"excess": (t_max - drag) / m, "braking": (drag - t_min) / m, "drag": drag, "thrust_max": t_max,
            "thrust_min": t_min, "throttle_min": th_min, "thrust_zero_throttle": thrust(V, 0.0)[0]}


def main() -> None:
    fig = model_figures("skywalker_x8")
    c = aero_coefficients("skywalker_x8")
    m, S = fig.mass_kg, fig.wing_area_m2
    W = m * G
    cl = lambda a: float(np.interp(a, *c["cl_alpha"]))
    cd = lambda a: float(np.interp(a, *c["cd_alpha"]))
    cm = lambda a: float(np.interp(a, *c["cm_alpha"]))
    de_max = 0.4363
    thrust = propulsion()
    level = level_flight()

    # stall: full trailing-edge-up elevon trims alpha_s (C_m = 0); the lift there, with the thrust
    # that balances drag tilted up by alpha_s, carries the weight at v_stall
    a_s = brentq(lambda a: cm(a) - c["cm_de"] * de_max, 0.0, math.radians(30))
    cl_s = cl(a_s) - c["cl_de"] * de_max
    v_stall = 10.0
    for _ in range(50):
        q = 0.5 * RHO * v_stall**2
        T = q * S * (cd(a_s) + c["cd_de2"] * de_max**2) / math.cos(a_s)
        v_stall = math.sqrt(2.0 * (W - T * math.sin(a_s)) / (RHO * S * cl_s))
    v_max = brentq(lambda V: thrust(V)[0] - level(V)[2], 15.0, 40.0)

    # climb at 16 m/s with W/4 pulling straight down: thrust = drag + (W + W/4) sin(gamma)
    V = 16.0
    q = 0.5 * RHO * V * V
    T, rpm, amps = thrust(V)
    gam = 0.0
    for _ in range(50):
        W_eff = 1.25 * W
        f = lambda a: q * S * (cl(a) + c["cl_de"] * (-cm(a) / c["cm_de"])) + T * math.sin(a) - W_eff * math.cos(gam)
        a = brentq(f, math.radians(-8), math.radians(17))
        de = -cm(a) / c["cm_de"]
        D = q * S * (cd(a) + c["cd_de2"] * de * de)
        gam = math.asin((T * math.cos(a) - D) / W_eff)
    roc = V * math.sin(gam)

    speeds = np.linspace(10.0, 28.0, 181)
    ld = [W / level(v)[2] for v in speeds]
    v_ld = float(speeds[int(np.argmax(ld))])

    print(f"density at 500 m: {RHO:.4f} kg/m^3, weight {W:.2f} N")
    print(f"stall (min level) speed: {v_stall:.2f} m/s at alpha {math.degrees(a_s):.1f} deg, full elevon travel")
    print(f"top level speed: {v_max:.2f} m/s (full throttle)")
    print(f"climb at 16 m/s, full throttle, W/4 pulling down: {roc:.2f} m/s "
          f"(thrust {T:.1f} N, {rpm:.0f} rpm, {amps:.1f} A)")
    print(f"best L/D speed: {v_ld:.1f} m/s, L/D {max(ld):.1f}")
    print(f"static thrust, full throttle: {thrust(0.01)[0]:.1f} N at {thrust(0.01)[2]:.1f} A")

    print("\nalong-track specific force limits, level flight, 3.364 kg: excess thrust (full-throttle thrust - drag) / m,"
          "\nbraking (drag - lowest steady thrust over throttle 0..1) / m")
    for h in (0.0, 500.0):
        print(f"  {h:3.0f} m (rho {isa_density(h):.4f} kg/m^3)")
        for V in (14.0, 18.0, 22.0, 25.0):
            r = along_track_limits(V, isa_density(h))
            print(f"    {V:4.1f} m/s: excess {r['excess']:5.2f} m/s^2, braking {r['braking']:4.2f} m/s^2 | drag {r['drag']:4.2f} N, "
                  f"full thrust {r['thrust_max']:5.2f} N, lowest thrust {r['thrust_min']:+5.2f} N at throttle {r['throttle_min']:.2f} "
                  f"(throttle 0: {r['thrust_zero_throttle']:+5.2f} N)")


if __name__ == "__main__":
    main()
