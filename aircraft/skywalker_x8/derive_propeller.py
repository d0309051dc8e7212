"""C_THRUST(J) and C_POWER(J) of the X8's 13 x 5.8 in propeller over every advance ratio it meets.

Prints the tables written into Engines/prop_13x5.8_apc_te.xml, their comparison with the APC PER3
data they are calibrated on, and the advance ratios the X8 flies at. Imports numpy and scipy
only (the model files are read with the standard library):

    python aircraft/skywalker_x8/derive_propeller.py          # derivation, checks, comparison
    python aircraft/skywalker_x8/derive_propeller.py --xml    # the two <tableData> blocks only

Why: APC's PER3 data (the 18x8E, same pitch/diameter 0.444, as JSBSim ships it in
engine/APC_18x8E.xml, 10000 rpm) stop at zero thrust, J = 0.587. A fixed-pitch propeller on an
electric motor meets much larger J: at part throttle and high airspeed it windmills, and at zero
throttle (motor voltage 0: the motor brakes the propeller through its coil resistance and its
friction) it turns at a few rpm to a hundred, J 36 to 810. JSBSim holds a table constant beyond
its last row, so the table must reach those J, and a nearly stopped propeller must keep its
drag: T = C_T rho n^2 D^4 stays ~V^2 only if C_T ~ -J^2.

How: blade-element momentum theory (BEMT) of a 2-blade, constant-pitch (helix) blade:
- geometry [PE0]: APC's own geometry file of the 10x5E (same Thin-Electric family: chord
  distribution c/R(r/R), hub transition at r/R = 0.19), scaled to R = 6.5 in; pitch/diameter
  0.444 (the 18x8E's; 13 x 5.8 in is 0.446) constant along the blade, beta = atan(P / (2 pi r));
- momentum [GL]: axial and swirl momentum balance per annulus with Prandtl's tip-loss factor,
  Buhl's empirical thrust in the turbulent-wake state of heavily loaded windmilling annuli [BU],
  solved per station as one equation in the inflow angle alone, as Ning proposes [NI];
- section polar: linear lift about a cambered section's zero-lift angle (APC12 = NACA 4412 [PE0],
  alpha_0 about -4 deg [AvD]), positive stall at C_L,max, negative stall at C_L,min = -0.5
  (assumed: the data do not reach it), parabolic profile drag; past stall, on either side, a
  flat plate: C_N = C_N90 sin(alpha), C_L = C_N cos, C_D = C_N sin (Hoerner [HO]), with C_N90
  for the blade's aspect ratio (Viterna & Corrigan's C_D,max = 1.11 + 0.018 AR [VC], which
  Hoerner's finite plates support: C_D ~ 1.2 to 1.3 for aspect ratios 5 to 10); the infinite
  plate's 2 sin(alpha) and C_L,min -0.3 / -0.8 are printed as sensitivity cases;
- calibration: zero-lift angle, lift slope, profile drag and C_L,max are fitted to all PER3
  rows; as a check of the extrapolation the fit is repeated on J <= 0.40 only and predicts the
  rest.
Where PER3 data exist (J <= 0.587) the table keeps them (every 0.0405 in J, as before); beyond, it
is the calibrated BEMT, with the small mismatch at the joint faded out linearly by J = 1.
In the large-J limit (propeller nearly stopped) the blades are stalled flat plates: the thrust
is a drag ~V^2, so C_T ~ -J^2, and the torque is finite ~V^2, so C_P = 2 pi C_Q ~ -J^2 too
(a C_P ~ J^3 would mean a finite windmilling power, i.e. an infinite torque, at zero rpm).
The steady states at the end use JSBSim 1.3.3's brushless motor as it behaves (measured): motor
torque (I - I0)/Kv at any current, so the no-load current is a friction torque that, at zero
throttle, stops the propeller below about 14 m/s.

Sources:
[PER3] APC Propellers, performance data PER3_18x8E.dat, as engine/APC_18x8E.xml in JSBSim 1.3.3.
[PE0]  APC Propellers, geometry file 10x5E-PERF.PE0 (v2025-1001): chord table, airfoils E63 ->
       APC12 ("equivalent to NACA 4412"), moment of inertia 0.000055 kg m^2, 20.3 g.
[GL]   H. Glauert, The Elements of Aerofoil and Airscrew Theory, 2nd ed., 1947 (blade element
       and momentum theory, tip loss after Prandtl).
[BU]   M. L. Buhl, A new empirical relationship between thrust coefficient and induction factor
       for the turbulent windmill state, NREL/TP-500-36834, 2005.
[NI]   S. A. Ning, A simple solution method for the blade element momentum equations with
       guaranteed convergence, Wind Energy 17 (2014) 1327-1345.
[AvD]  I. H. Abbott, A. E. von Doenhoff, Theory of Wing Sections, 1959 (NACA 4412 data).
[HO]   S. F. Hoerner, Fluid-Dynamic Drag, 1965 (flat plates normal to the flow, 2-D and finite).
[VC]   L. A. Viterna, R. D. Corrigan, Fixed pitch rotor performance of large horizontal axis wind
       turbines, NASA CP-2230, 1982.
"""

from __future__ import annotations

import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from scipy.optimize import brentq, least_squares

HERE = Path(__file__).resolve().parent
B = 2                       # blades
D_IN = 13.0                 # diameter (in)
P_OVER_D = 8.0 / 18.0       # constant geometric pitch/diameter, the 18x8E's (13 x 5.8 in: 0.446)

# [PER3] APC 18x8E at 10000 rpm: J, C_T, C_P (JSBSim 1.3.3 engine/APC_18x8E.xml)
PER3 = np.array([
    [0.0000, 0.0836, 0.0250], [0.0202, 0.0822, 0.0253], [0.0405, 0.0806, 0.0255], [0.0607, 0.0789, 0.0257],
    [0.0809, 0.0771, 0.0258], [0.1012, 0.0753, 0.0259], [0.1214, 0.0732, 0.0259], [0.1416, 0.0711, 0.0259],
    [0.1619, 0.0688, 0.0258], [0.1821, 0.0665, 0.0257], [0.2023, 0.0640, 0.0254], [0.2226, 0.0613, 0.0251],
    [0.2428, 0.0586, 0.0247], [0.2630, 0.0557, 0.0242], [0.2833, 0.0527, 0.0236], [0.3035, 0.0496, 0.0229],
    [0.3237, 0.0464, 0.0222], [0.3440, 0.0430, 0.0213], [0.3642, 0.0397, 0.0203], [0.3844, 0.0362, 0.0192],
    [0.4047, 0.0327, 0.0181], [0.4249, 0.0291, 0.0168], [0.4451, 0.0254, 0.0155], [0.4654, 0.0218, 0.0141],
    [0.4856, 0.0181, 0.0126], [0.5058, 0.0144, 0.0110], [0.5260, 0.0107, 0.0093], [0.5463, 0.0071, 0.0076],
    [0.5665, 0.0035, 0.0058], [0.5867, -0.0001, 0.0040],
])

# [PE0] APC 10x5E: station r (in) and chord (in), R = 5 in; hub transition at 0.95 in
PE0_R_IN = 5.0
PE0_CHORD = np.array([
    [0.9500, 0.7898], [1.0467, 0.8498], [1.1728, 0.9092], [1.3005, 0.9501], [1.4283, 0.9819],
    [1.5560, 1.0065], [1.6838, 1.0241], [1.8116, 1.0352], [1.9393, 1.0402], [2.0671, 1.0394],
    [2.1948, 1.0332], [2.3226, 1.0220], [2.4503, 1.0063], [2.5781, 0.9863], [2.7059, 0.9625],
    [2.8336, 0.9353], [2.9614, 0.9051], [3.0891, 0.8722], [3.2169, 0.8370], [3.3447, 0.8000],
    [3.4724, 0.7615], [3.6002, 0.7219], [3.7279, 0.6817], [3.8557, 0.6411], [3.9834, 0.6005],
    [4.1112, 0.5605], [4.2390, 0.5213], [4.3667, 0.4833], [4.4945, 0.4470], [4.6222, 0.4127],
    [4.7447, 0.3820], [4.8005, 0.3618], [4.8510, 0.3311], [4.9015, 0.2831], [4.9520, 0.1951],
    [4.9773, 0.1031], [5.0000, 0.0163],
])
X_HUB = PE0_CHORD[0, 0] / PE0_R_IN

# Nondimensional stations (cosine spacing, denser at the tip) and the blade's aspect ratio R / mean chord
_t = np.linspace(0.0, math.pi / 2, 41)
X = X_HUB + (1.0 - X_HUB) * np.sin(_t)
C_OVER_R = np.interp(X, PE0_CHORD[:, 0] / PE0_R_IN, PE0_CHORD[:, 1] / PE0_R_IN)
ASPECT = (1.0 - X_HUB) / float(np.trapezoid(C_OVER_R, X) / (1.0 - X_HUB))
CN90_VC = 1.11 + 0.018 * ASPECT          # [VC]; [HO] 2-D plate: 2.0
CL_MIN = -0.5                            # negative stall, alpha about -9 deg: assumed (PER3 does not reach it)


class Polar:
    """Section coefficients over the whole circle of attack angles (rad)."""

    def __init__(self, alpha0=math.radians(-4.0), cla=5.7, cl_max=1.2, cl_min=None, cd0=0.02, kd=0.02,
                 cl_dmin=0.4, cn90=CN90_VC, width=math.radians(2.5)):
        self.alpha0, self.cla, self.cd0, self.kd, self.cl_dmin, self.cn90, self.w = alpha0, cla, cd0, kd, cl_dmin, cn90, width
        self.a_hi = alpha0 + cl_max / cla   # positive stall
        self.a_lo = alpha0 + (CL_MIN if cl_min is None else cl_min) / cla   # negative stall

    def __call__(self, a):
        a = np.asarray(a, float)
        lin = self.cla * (a - self.alpha0)
        cd_att = self.cd0 + self.kd * (lin - self.cl_dmin) ** 2
        # attached weight: 1 between the stall angles, falling smoothly outside either of them
        s = 1.0 / (1.0 + np.exp((a - self.a_hi) / self.w)) / (1.0 + np.exp(-(a - self.a_lo) / self.w))
        cn = self.cn90 * np.sin(a)
        cl = s * lin + (1.0 - s) * cn * np.cos(a)
        cd = s * cd_att + (1.0 - s) * (cn * np.sin(a) + self.cd0 * np.abs(np.cos(a)))
        return cl, cd


def _tiploss(x, phi):
    """Prandtl's tip-loss factor [GL] (arrays of inflow angles)."""
    f = 0.5 * B * (1.0 - x) / np.maximum(x * np.abs(np.sin(phi)), 1e-9)
    return np.maximum(2.0 / math.pi * np.arccos(np.minimum(np.exp(-f), 1.0)), 1e-4)


def _momentum(tau, lam, F):
    """Momentum-side thrust of an annulus per 0.5 rho (Omega r (1 - a'))^2 2 pi r dr: 4 F tau (tau - lam)
    for the propeller and the lightly loaded windmill, Buhl's turbulent-wake relation once the
    axial induction a_t = 1 - tau / lam exceeds 0.4 [BU]."""
    mom = 4.0 * F * tau * (tau - lam)
    if np.all(lam <= 0.0):
        return mom
    at = 1.0 - tau / np.where(lam > 0.0, lam, 1.0)
    buhl = -lam * lam * (8.0 / 9.0 + (4.0 * F - 40.0 / 9.0) * at + (50.0 / 9.0 - 4.0 * F) * at * at)
    return np.where((lam > 0.0) & (at > 0.4), buhl, mom)


def _annulus(phi, J, x, sig, beta, polar):
    """Residual of the blade-element/momentum balance at inflow angles phi, and what it implies:
    (residual, a', C_x, C_y). Stations r = x/2 of a D = 1 propeller at n = 1 rev/s."""
    wr = math.pi * x                                    # Omega r
    F = _tiploss(x, phi)
    cl, cd = polar(beta - phi)
    sp, cp = np.sin(phi), np.cos(phi)
    cx, cy = cl * cp - cd * sp, cl * sp + cd * cp
    kp = sig * cy / (4.0 * F * sp * cp)
    ap = np.clip(kp / (1.0 + np.maximum(kp, -0.5)), -0.5, 0.5)   # swirl: a'/(1 - a') = kp, bounded
    lam = J / (wr * (1.0 - ap))
    return sig * cx / (cp * cp) - _momentum(np.tan(phi), lam, F), ap, cx, cy


_GRID = np.linspace(1e-5, math.pi / 2 - 1e-5, 361)


def bemt(J, polar, chord_scale=1.0, pitch_over_d=P_OVER_D):
    """C_T, C_P of the propeller at advance ratio J (D = 1, n = 1 rev/s, rho = 1)."""
    dT = np.zeros_like(X)
    dQ = np.zeros_like(X)
    for i, (x, c) in enumerate(zip(X, C_OVER_R)):
        if x >= 1.0:
            continue
        r = 0.5 * x
        beta = math.atan(pitch_over_d / (math.pi * x))
        sig = B * chord_scale * c * 0.5 / (2.0 * math.pi * r)   # local solidity B c / (2 pi r)
        vals = _annulus(_GRID, J, x, sig, beta, polar)[0]
        ks = np.nonzero((vals[:-1] * vals[1:] <= 0.0) & np.isfinite(vals[:-1] + vals[1:]))[0]
        if len(ks) == 0:
            raise RuntimeError(f"no BEMT solution at J={J}, x={x:.3f}")
        phi0 = math.atan2(J, math.pi * x)              # inflow angle without induction
        k = ks[np.argmin(np.abs(_GRID[ks] - phi0))]
        f = lambda p: float(_annulus(np.array([p]), J, x, sig, beta, polar)[0][0])
        phi = brentq(f, _GRID[k], _GRID[k + 1], xtol=1e-12)
        _, ap, cx, cy = (float(v[0]) for v in _annulus(np.array([phi]), J, x, sig, beta, polar))
        W2 = (math.pi * x * (1.0 - ap) / math.cos(phi)) ** 2
        chord = chord_scale * c * 0.5
        dT[i] = B * 0.5 * W2 * chord * cx
        dQ[i] = B * 0.5 * W2 * chord * cy * r
    r = 0.5 * X
    return float(np.trapezoid(dT, r)), float(2.0 * math.pi * np.trapezoid(dQ, r))


FIT_NAMES = ("zero-lift angle (deg)", "lift slope (/rad)", "profile drag C_D0", "C_L,max")


def make_polar(p, **kw):
    """The section polar with the calibrated parameters p = (alpha_0 deg, lift slope, C_D0, C_L,max)."""
    return Polar(alpha0=math.radians(p[0]), cla=p[1], cd0=p[2], cl_max=p[3], **kw)


def calibrate(rows):
    """Fit (alpha_0, lift slope, C_D0, C_L,max) to PER3 rows, C_T and C_P in least squares;
    returns (parameters, RMS C_T error, RMS C_P error)."""
    def res(p):
        pol = make_polar(p)
        return np.array([v for J, ct, cp in rows for v in np.subtract(bemt(J, pol), (ct, cp))])

    fit = least_squares(res, x0=[-4.0, 5.7, 0.02, 1.2], bounds=([-10.0, 3.0, 0.005, 0.8], [2.0, 7.5, 0.06, 2.0]))
    r = fit.fun.reshape(-1, 2)
    return fit.x, float(np.sqrt(np.mean(r[:, 0] ** 2))), float(np.sqrt(np.mean(r[:, 1] ** 2)))


# Table rows beyond PER3: every 0.05 up to 1.2, steps of x1.2 up to J = 95 (linear interpolation
# of the ~J^2 tail between rows is then within 1 %), steps of x1.5 up to J = 1.1e4 (within 4 %):
# JSBSim computes J = V / (n D) down to n = 0.01 rev/s and holds the table beyond its last row, so
# the rows must reach V / (0.01 D), 7600 at 25 m/s, for a slowly turning propeller to keep its drag
J_DENSE = np.round(np.arange(0.60, 1.2001, 0.05), 4)
J_SPARSE = np.concatenate([np.round(1.2 * 1.2 ** np.arange(1, 25), 3), np.round(95.396 * 1.5 ** np.arange(1, 13), 1)])
J_FADE = 1.0   # the PER3/BEMT mismatch at J = 0.587 is faded out linearly by this J


def table(polar):
    """The (J, C_T, C_P) rows for JSBSim: PER3 up to 0.587 (every other row, J step 0.0405, as the
    model has always had them), the calibrated BEMT beyond."""
    j_end, ct_end, cp_end = PER3[-1]
    t_end, p_end = bemt(j_end, polar)
    dct, dcp = ct_end - t_end, cp_end - p_end
    rows = [tuple(float(v) for v in r) for r in np.vstack([PER3[:-1:2], PER3[-1:]])]
    for J in np.concatenate([J_DENSE, J_SPARSE]):
        t, p = bemt(J, polar)
        w = max(0.0, (J_FADE - J) / (J_FADE - j_end))
        rows.append((float(J), round(t + w * dct, 5), round(p + w * dcp, 5)))
    return rows, (dct, dcp)


# --- the advance ratios the X8 flies at (motor and propeller in equilibrium) ----------------------------


def motor_constants():
    """(Kv rad/s per V, R ohm, I0 A, maxvolts V) from Engines/axi_2826_12.xml."""
    m = ET.parse(HERE / "Engines" / "axi_2826_12.xml").getroot()
    kv = float(m.find("velocityconstant").text) * 2.0 * math.pi / 60.0
    return kv, float(m.find("coilresistance").text), float(m.find("noloadcurrent").text), float(m.find("maxvolts").text)


def steady(V, throttle, rows, rho=1.1673):
    """Steady (rpm, J, thrust N, current A) at airspeed V (m/s), throttle and density rho, as JSBSim
    1.3.3's brushless motor and propeller give it: I = (U - omega/Kv)/R with U = maxvolts x
    throttle, motor torque (I - I0)/Kv for any I (so I0/Kv is a friction torque, and a negative I
    brakes), propeller torque C_P rho n^2 D^5 / (2 pi) with the tables linear in J. Where the
    windmilling torque cannot overcome the friction even at the lowest speed the propeller stops:
    (0, inf, 0, 0) -- JSBSim's stopped propeller has no thrust at all (T = C_T rho n^2 D^4)."""
    kv, R, I0, vmax = motor_constants()
    Dm = D_IN * 0.0254
    Js, cts, cps = (np.array(c) for c in zip(*rows))
    U = vmax * throttle

    def torque_balance(n):
        i = (U - 2.0 * math.pi * n / kv) / R
        return (i - I0) / kv - np.interp(V / (n * Dm), Js, cps) * rho * n * n * Dm ** 5 / (2.0 * math.pi)

    n_min = 0.0101
    if torque_balance(n_min) < 0.0:
        return 0.0, math.inf, 0.0, 0.0
    n = brentq(torque_balance, n_min, 400.0)
    J = V / (n * Dm)
    return 60.0 * n, J, float(np.interp(J, Js, cts) * rho * n * n * Dm ** 4), (U - 2.0 * math.pi * n / kv) / R


def main() -> None:
    p, rms_t, rms_p = calibrate(PER3)
    polar = make_polar(p)
    rows, (dct, dcp) = table(polar)
    if "--xml" in sys.argv:
        for k, name in ((1, "C_THRUST"), (2, "C_POWER")):
            print(f"  <!-- {name} -->")
            for r in rows:
                print(f"      {r[0]:7.4f}  {r[k]:+10.5f}")
        return
    print(f"geometry: D {D_IN} in, B {B}, P/D {P_OVER_D:.4f}, blade from r/R {X_HUB:.2f}, aspect ratio R/c_mean {ASPECT:.2f}, "
          f"post-stall C_N90 {CN90_VC:.3f} [VC], negative stall at C_L {CL_MIN}")
    print(f"calibrated on all {len(PER3)} PER3 rows: " + ", ".join(f"{n} {v:.4g}" for n, v in zip(FIT_NAMES, p))
          + f"; RMS error C_T {rms_t:.5f}, C_P {rms_p:.5f}")
    p40, _, _ = calibrate(PER3[PER3[:, 0] <= 0.40])
    pol40 = make_polar(p40)
    err = np.array([np.subtract(bemt(J, pol40), (ct, cp)) for J, ct, cp in PER3[PER3[:, 0] > 0.40]])
    print("check, calibrated on the 21 rows J <= 0.40 only (" + ", ".join(f"{v:.4g}" for v in p40) + "): predicts the 9 "
          f"PER3 rows 0.40 < J <= 0.587 within C_T {np.abs(err[:, 0]).max():.4f}, C_P {np.abs(err[:, 1]).max():.4f} (max |error|)")
    print(f"joint at J = {PER3[-1, 0]}: PER3 minus BEMT C_T {dct:+.5f}, C_P {dcp:+.5f} (faded out by J = {J_FADE})")
    print("\n   J      PER3 C_T  BEMT C_T   PER3 C_P  BEMT C_P")
    for J, ct, cp in PER3[::2]:
        t, q = bemt(J, polar)
        print(f"  {J:6.4f}   {ct:+.4f}   {t:+.4f}    {cp:+.4f}   {q:+.4f}")
    cases = {"2-D plate C_N90 2": make_polar(p, cn90=2.0), "C_L,min -0.3": make_polar(p, cl_min=-0.3),
             "C_L,min -0.8": make_polar(p, cl_min=-0.8)}
    print("\ntable beyond PER3                          large-J check         C_T if an untested assumption changes")
    print("   J        C_T        C_P       C_T/J^2   C_P/J^2   " + "".join(f"{k:>19s}" for k in cases))
    for J, ct, cp in rows[[r[0] for r in rows].index(PER3[-1, 0]):]:
        alt = [bemt(J, pol)[0] for pol in cases.values()]
        print(f"  {J:7.3f}  {ct:+9.5f}  {cp:+9.5f}   {ct / J ** 2:+.5f}  {cp / J ** 2:+.5f}   " + "".join(f"{a:+19.5f}" for a in alt))
    j_last, t_last, p_last = rows[-1]
    kt, kp = t_last / j_last ** 2, p_last / j_last ** 2
    kv, _, I0, _ = motor_constants()
    Dm = D_IN * 0.0254
    print(f"\nstopped propeller (J = {j_last:.0f}): C_T/J^2 {kt:+.5f}, C_P/J^2 {kp:+.5f}: drag {-kt:.4f} rho V^2 D^2, "
          f"windmilling torque {-kp / (2 * math.pi):.5f} rho V^2 D^3")
    for rho in (1.225, 1.1673):
        v_stop = math.sqrt(I0 / kv * 2.0 * math.pi / (-kp * rho * Dm ** 3))
        print(f"  rho {rho}: drag at 18 m/s {-kt * rho * 18 ** 2 * Dm ** 2:.3f} N; at zero throttle the motor's friction "
              f"torque I0/Kv = {I0 / kv:.4f} N m stops the propeller below {v_stop:.1f} m/s")
    print("\nsteady states at 500 m (rho 1.1673 kg/m^3), throttle: rpm, J, thrust N, current A")
    jmax, jmax_at = 0.0, None
    for V in (14.0, 18.0, 22.0, 25.0):
        cells = []
        for th in (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0):
            rpm, J, T, amps = steady(V, th, rows)
            if math.isfinite(J) and J > jmax:
                jmax, jmax_at = J, (V, th)
            cells.append(f"{th:.1f}: {rpm:5.0f} {J:5.2f} {T:+6.2f} {amps:+5.1f}")
        print(f"  {V:4.1f} m/s | " + " | ".join(cells[:5]) + "\n           | " + " | ".join(cells[5:]))
    print(f"largest steady J over 14-25 m/s and throttle 0..1: {jmax:.1f} (at {jmax_at[0]} m/s, throttle {jmax_at[1]}); "
          f"the table reaches J = {rows[-1][0]:.0f}")


if __name__ == "__main__":
    main()
