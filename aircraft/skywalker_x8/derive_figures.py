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
All at 500 m above sea level in the ISA (rho = 1.1673 kg/m^3), 3.364 kg, no wind.

    python aircraft/skywalker_x8/derive_figures.py
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from nonstop_mav.carriers.models import aero_coefficients, model_figures

HERE = Path(__file__).resolve().parent
RHO = 1.225 * (1.0 - 2.25577e-5 * 500.0) ** 4.2559  # ISA density at 500 m
G = 9.80665


def _table(el):
    rows = [list(map(float, r.split())) for r in el.find("tableData").text.strip().splitlines()]
    return np.array(rows).T


def propulsion():
    motor = ET.parse(HERE / "Engines" / "axi_2826_12.xml").getroot()
    prop = ET.parse(HERE / "Engines" / "prop_13x5.8_apc_te.xml").getroot()
    kv = float(motor.find("velocityconstant").text) * 2 * math.pi / 60  # rad/s per volt
    R, I0, Vb = (float(motor.find(t).text) for t in ("coilresistance", "noloadcurrent", "maxvolts"))
    D = float(prop.find("diameter").text) * 0.0254
    ct = _table(prop.find("table[@name='C_THRUST']"))
    cp = _table(prop.find("table[@name='C_POWER']"))

    def thrust(V, throttle=1.0):
        def torque_balance(n):  # n in rev/s
            J = V / (n * D)
            q_prop = np.interp(J, *cp) * RHO * n * n * D**5 / (2 * math.pi)
            current = (throttle * Vb - 2 * math.pi * n / kv) / R
            return (current - I0) / kv - q_prop
        n = brentq(torque_balance, 1.0, 1.5 * throttle * Vb * kv / (2 * math.pi))  # a windmilling prop can overspeed
        J = V / (n * D)
        return float(np.interp(J, *ct) * RHO * n * n * D**4), 60 * n, (throttle * Vb - 2 * math.pi * n / kv) / R
    return thrust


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

    def level(V):
        """(alpha, elevator, thrust) of steady level flight at V: lift + thrust tilt = W."""
        q = 0.5 * RHO * V * V
        T = 0.0
        for _ in range(20):
            f = lambda a: q * S * (cl(a) + c["cl_de"] * (-cm(a) / c["cm_de"])) + T * math.sin(a) - W
            a = brentq(f, math.radians(-8), math.radians(17))
            de = -cm(a) / c["cm_de"]
            T = q * S * (cd(a) + c["cd_de2"] * de * de) / math.cos(a)
        return a, de, T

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


if __name__ == "__main__":
    main()
