"""One air for the whole team: a frozen, spatially correlated 3-D turbulence field (random Fourier modes).

Every carrier, every cable segment and the load sample the same field, so two points a few metres
apart meet nearly the same gust and points many scale lengths apart independent ones, as in real
air (physics.air.DrydenPoint gives each carrier its own independent one-point process instead).

Method: random Fourier modes (Kraichnan 1970, Phys. Fluids 13, 22; the synthesis of e.g. Bechara
et al. 1994, AIAA J. 32(3)). An isotropic, divergence-free field of standard deviation sigma per
component and energy spectrum E(k) is the sum

    u(x) = sum_n a_n sigma_hat_n cos(k_n . x + phi_n),   k_n = |k_n| khat_n,  sigma_hat_n . khat_n = 0,

with khat_n uniform on the sphere, sigma_hat_n uniform on the circle perpendicular to it and phi_n
uniform in [0, 2 pi). A mode's mean square is a_n^2 / 2, so <|u|^2> = 3 sigma^2 = 2 int E dk
needs sum_n a_n^2 = 4 int E dk: a shell [k_a, k_b] holding M modes gives each a_n^2 = 4 E_shell / M,
E_shell = int_{k_a}^{k_b} E dk. The expectation of any second-order statistic is then the exact
integral over the resolved band: within its shell each |k_n| is drawn from the density E(k) /
E_shell (stratified: mode m of M from the m-th M-quantile), so E[a_n^2 g(k_n)] = (4/M) int E g dk.
Non-periodic and evaluable at any point.

Three modes a shell, an orthonormal triad of polarisations: sigma_hat_m = R e_m for a random
(Haar) rotation R of the shell, khat_m = R (cos alpha e_{m+1} + sin alpha e_{m+2}) with alpha
uniform. Each mode alone has the distribution above, and sum_m sigma_hat_m sigma_hat_m^T = I, so a
single realisation's one-point covariance (its average over all space) is sigma^2 I times the
resolved fraction of the spectrum, not only in expectation.

Spectra (the isotropic E(k) whose one-dimensional spectra are MIL-F-8785C's, longitudinal with L
and lateral with the same L; integral of E over [0, inf) = 3/2 sigma^2):

    Dryden:      E(k) = (8 / pi) sigma^2 L (L k)^4 / (1 + (L k)^2)^3,   f(r) = exp(-r / L),
                 g(r) = (1 - r / (2 L)) exp(-r / L) (longitudinal, transverse correlations);
    von Karman:  E(k) = C sigma^2 a (a k)^4 / (1 + (a k)^2)^(17/6),  a = 1.339 L,
                 C = 55 Gamma(5/6) / (9 sqrt(pi) Gamma(1/3)).

Band: |k| on n_shells log-spaced shells over [0.1 / L, k_max]. The one-dimensional spectrum a path
sees at wavenumber k1 is built from every mode with |k| >= k1 (Phi_11(k1) = int_{k1} E/k
(1 - k1^2/k^2) dk), so the low end costs little: below 0.1 / L lie 3e-6 of the variance and at most
1.3e-4 of the one-dimensional spectra at any frequency (1e-3 / L would add two decades of shells for
nothing). The high end starves the path spectra a decade below k_max already (longitudinal, the
worse: 56 % of the spectrum at k_max / 2, 88 % at k_max / 4, 98 % at k_max / 10; lateral 81, 96,
99.3 %), so k_max = 16 rad/m (0.39 m waves) keeps them within 2 % down to 4 m wavelengths
(pi / 2 rad/m; 4.5 Hz at 18 m/s, twice the X8's 2.1 m span: shorter gusts average out over the
wing of a carrier that JSBSim flies as one point anyway). The variance above k_max,
(16 / 3 pi) / (L k_max) of it, is left out: 0.04 % of sigma_u^2 and 0.11 % of sigma_w^2 at 100 m,
0.5 % of sigma_w^2 at 20 m (L_w = 20 m). With log shells the decade this adds over pi / 2 rad/m
costs about 30 % more modes at the same shell density, not ten times.

MIL-F-8785C low altitude is not isotropic (sigma_u = sigma_v with L_u = L_v; sigma_w, L_w = h
differ), so it is realised as TWO independent isotropic mode sets: one with (sigma_u, L_u) whose
horizontal components are u and v, one with (sigma_w, L_w) whose vertical component is w. Each
component's one-point spectrum and two-point correlations are then the standard's. Not captured:
the combined field is not divergence-free, and u and v are uncorrelated with w at every separation
(as in the standard, whose components are independent).

Axes and frames: the modes are drawn in the mean wind's axes (u along the horizontal mean wind, v
horizontal to its right, w down; calm air: u north, as DrydenPoint) and turned into local NED, so
with the same seed a change of wind direction turns the same air. Output: the air's velocity over
ground in NED (m/s, toward where the air moves), turbulence only (the mean wind is not added).
Frozen (Taylor): the velocity at x (NED, m) and flight time t (s) is u(x - U t), U the horizontal
mean wind; for calm or near-calm air at least physics.air.MIN_ADVECTION_MPS along the u axis (as
DrydenPoint), so that a still point's air still evolves.

Height: sigma and L are dryden_parameters' at the reference height (the team's mean height above
ground); at each sampled point the amplitude of each component is scaled by sigma(h) / sigma(h_ref)
(u, v: (k(h_ref) / k(h))^0.4 with k(h) = 0.177 + 0.000823 h_ft; w: 1, sigma_w = 0.1 W20 at every
height), with h = -z_ned above the origin's ground (z_ned = 0), clipped at 10 ft as
dryden_parameters clips. The scale lengths stay the reference height's everywhere. (The compiled
loop carries its own copy of k(h), _uv_height_scale, which the tests hold to dryden_parameters; the
numpy reference takes the ratio from dryden_parameters itself.)

Cost, measured on this machine (AMD EPYC, 2 cores shared with other work; numba, no SVML), the
default 128 shells (768 modes): 1.9 ns a mode and point -- 88 us for 60 points (1.5 us a point),
2.0 us for one point through TurbulenceField.at, 3.3 us through velocity_ned_mps (numpy's
overhead), 2.6 ms to build a field; up to 1.5x that while other jobs kept both cores busy. The numpy
reference takes 2.3 ms for 60 points. The cosine is our own (_cos: Cody-Waite reduction and a
Taylor series, within 7e-16 of libm's), because a loop of libm calls does not vectorise:
math.cos costs 12-28 ns here, _cos 1.4 ns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .air import MIN_ADVECTION_MPS, TurbulenceConfig, dryden_parameters

FT_M = 0.3048
SPECTRA = ("dryden", "von_karman")
MODES_PER_SHELL = 3  # an orthonormal triad of polarisations: see the module docstring
K_MIN_TIMES_L = 0.1
"""The band's low end, 0.1 / L (rad/m): below it 3e-6 of the variance and <= 1.3e-4 of the
one-dimensional spectra."""
K_MAX_RPM = 16.0
"""The band's high end (rad/m): the path spectra within 2 % down to 4 m waves."""
N_SHELLS = 128
"""Shells per mode set (three modes each; 768 modes in all). Every count gives the exact
expectations; what grows with it is how close one realisation is to them. Measured over 60 seeds
at 100 m (light), the per-realisation scatter (sd) of the correlation at r = L over all space and of
the power one straight path sees in a band of a factor 5 in k1, against the cost of a point:

    shells  modes  cost/point  corr at r = L  band power
      32     192    0.43 us    0.10-0.14      0.23-0.61
      48     288    0.58 us    0.09-0.12      0.18-0.52
      64     384    0.77 us    0.08-0.10      0.15-0.40
     128     768    1.46 us    0.056-0.062    0.12-0.29
     192    1152    2.21 us    0.038-0.054    0.09-0.22

The scatter falls as 1 / sqrt(modes) and the cost grows as the modes. At 128 the correlation's
0.06 is a quarter of what a flight's own finite record leaves anyway (in a 5 m/s wind 10 minutes
bring 11 L_u of air past the team: two points L_u apart, sampled for those 10 minutes, show
correlations that scatter by 0.24-0.27 from seed to seed). Over 10 minutes of flight the field's
band powers, mode scatter included, scatter like a Gaussian Dryden process's at low frequencies
(0.19-0.47 against 0.14-0.39) and about twice as much in the upper bands (0.13-0.20 against
0.06-0.11): the price of a finite sum, which averages out over seeds. The one-point values'
kurtosis is 2.98 (Gaussian: 3). The flight loop's ~1100 points per simulated second (6 carriers at
60 Hz, 50 line points at 10-20 Hz) cost about 2 ms of CPU per simulated second."""
_VK_A = 1.339  # von Karman: a = 1.339 L (MIL-F-8785C)
_VK_C = 55.0 * math.gamma(5.0 / 6.0) / (9.0 * math.sqrt(math.pi) * math.gamma(1.0 / 3.0))
_SUB = 32  # sub-intervals a shell for its energy and its inverse CDF (trapezoid in ln k: 1e-5)


def _jit(f):
    """numba's njit with its on-disk cache (as sim.kernels: without a writable cache each process
    compiles its own)."""
    try:
        return njit(cache=True)(f)
    except RuntimeError:
        return njit(f)


# --- the specification --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FieldSpec:
    """A turbulence field: sigma_uvw_mps and length_uvw_m (u, v, w; m/s, m) at ref_height_m (m
    above ground), the steady mean wind mean_wind_ned_mps (NED, m/s: its horizontal part sets the
    u axis and the advection), seed (>= 0), n_shells per mode set (three modes a shell),
    spectrum ("dryden" or "von_karman"), k_max_rpm (rad/m) and min_advection_mps (m/s).
    sigma_v must equal sigma_u and L_v = L_u (one isotropic set gives both)."""

    sigma_uvw_mps: tuple[float, float, float]
    length_uvw_m: tuple[float, float, float]
    ref_height_m: float
    mean_wind_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seed: int = 0
    n_shells: int = N_SHELLS
    spectrum: str = "dryden"
    k_max_rpm: float = K_MAX_RPM
    min_advection_mps: float = MIN_ADVECTION_MPS

    def __post_init__(self) -> None:
        for name in ("sigma_uvw_mps", "length_uvw_m", "mean_wind_ned_mps"):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != 3:
                raise ValueError(f"{name} must have 3 components")
            object.__setattr__(self, name, v)
        s, L = self.sigma_uvw_mps, self.length_uvw_m
        if min(s) < 0.0 or min(L) <= 0.0:
            raise ValueError("sigmas must be >= 0 and lengths > 0")
        if not (math.isclose(s[0], s[1], rel_tol=1e-9, abs_tol=1e-12) and math.isclose(L[0], L[1], rel_tol=1e-9)):
            raise ValueError("sigma_v must equal sigma_u and L_v = L_u: one isotropic mode set gives u and v")
        if self.spectrum not in SPECTRA:
            raise ValueError(f"spectrum {self.spectrum!r} not one of {SPECTRA}")
        if int(self.seed) != self.seed or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed}")
        if int(self.n_shells) != self.n_shells or self.n_shells < 1:
            raise ValueError(f"n_shells must be an integer >= 1, got {self.n_shells}")
        if not self.ref_height_m > 0.0:
            raise ValueError(f"ref_height_m must be > 0, got {self.ref_height_m}")
        if not self.k_max_rpm > K_MIN_TIMES_L / min(L):
            raise ValueError(f"k_max_rpm {self.k_max_rpm} must exceed the bands' low end {K_MIN_TIMES_L / min(L)}")
        if not self.min_advection_mps > 0.0:
            raise ValueError("min_advection_mps must be > 0")


# --- the spectra and the mode sets --------------------------------------------------------------------------


def energy_spectrum(k_rpm, sigma_mps: float, length_m: float, spectrum: str = "dryden") -> np.ndarray:
    """The isotropic energy spectrum E(k) ((m/s)^2 per rad/m) at wavenumbers k_rpm (rad/m) whose
    integral over [0, inf) is 3/2 sigma^2 and whose one-dimensional spectra are MIL-F-8785C's
    Dryden (or von Karman) forms with scale length length_m."""
    k = np.asarray(k_rpm, float)
    if spectrum == "dryden":
        x2 = (length_m * k) ** 2
        return (8.0 / math.pi) * sigma_mps**2 * length_m * x2 * x2 / (1.0 + x2) ** 3
    if spectrum == "von_karman":
        a = _VK_A * length_m
        x2 = (a * k) ** 2
        return _VK_C * sigma_mps**2 * a * x2 * x2 / (1.0 + x2) ** (17.0 / 6.0)
    raise ValueError(f"spectrum {spectrum!r} not one of {SPECTRA}")


def shell_edges_rpm(length_m: float, n_shells: int, k_max_rpm: float = K_MAX_RPM) -> np.ndarray:
    """The n_shells + 1 log-spaced shell edges (rad/m) over [0.1 / L, k_max]."""
    return np.geomspace(K_MIN_TIMES_L / length_m, k_max_rpm, n_shells + 1)


def _rotations(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of the quaternions q (n, 4; w x y z, any norm): a Gaussian
    quaternion gives a uniform (Haar) rotation."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=1)


def mode_set(sigma_mps: float, length_m: float, n_shells: int, spectrum: str, k_max_rpm: float,
             rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One isotropic set of 3 n_shells modes in its own axes: (k_rpm (N, 3) wave vectors,
    amp_mps (N, 3) = a_n sigma_hat_n, phase_rad (N,), shell_energy (n_shells,) = int E dk over
    each shell). See the module docstring for the construction."""
    edges = shell_edges_rpm(length_m, n_shells, k_max_rpm)
    # each shell's energy and inverse CDF from a fine trapezoid in ln k (E dk = E k d ln k)
    lnk = np.linspace(np.log(edges[:-1]), np.log(edges[1:]), _SUB + 1, axis=1)  # (n_shells, _SUB + 1)
    ek = energy_spectrum(np.exp(lnk), sigma_mps, length_m, spectrum) * np.exp(lnk)
    steps = 0.5 * (ek[:, 1:] + ek[:, :-1]) * np.diff(lnk, axis=1)
    cdf = np.concatenate([np.zeros((n_shells, 1)), np.cumsum(steps, axis=1)], axis=1)
    energy = cdf[:, -1]
    R = _rotations(rng.standard_normal((n_shells, 4)))
    alpha = 2.0 * math.pi * rng.random((n_shells, MODES_PER_SHELL))
    strata = (np.arange(MODES_PER_SHELL) + rng.random((n_shells, MODES_PER_SHELL))) / MODES_PER_SHELL
    phase = 2.0 * math.pi * rng.random((n_shells, MODES_PER_SHELL))
    kmag = np.empty((n_shells, MODES_PER_SHELL))
    for j in range(n_shells):
        if energy[j] > 0.0:
            kmag[j] = np.exp(np.interp(strata[j] * energy[j], cdf[j], lnk[j]))
        else:  # no energy (sigma 0): any wavenumber of the shell
            kmag[j] = np.exp(lnk[j, 0] + strata[j] * (lnk[j, -1] - lnk[j, 0]))
    amp = np.sqrt(4.0 * energy / MODES_PER_SHELL)  # a_n of every mode of the shell
    k_vec = np.empty((n_shells, MODES_PER_SHELL, 3))
    a_vec = np.empty((n_shells, MODES_PER_SHELL, 3))
    for m in range(MODES_PER_SHELL):
        e1, e2 = R[:, :, (m + 1) % 3], R[:, :, (m + 2) % 3]
        khat = np.cos(alpha[:, m:m + 1]) * e1 + np.sin(alpha[:, m:m + 1]) * e2
        k_vec[:, m] = kmag[:, m:m + 1] * khat
        a_vec[:, m] = amp[:, None] * R[:, :, m]
    return k_vec.reshape(-1, 3), a_vec.reshape(-1, 3), phase.reshape(-1), energy


# --- the compiled evaluation --------------------------------------------------------------------------------


# Cody-Waite 2 pi in three parts of 30 significant bits (n * part exact for |n| < 2^23), 1 / (2 pi)
_TWO_PI_1, _TWO_PI_2, _TWO_PI_3 = 6.283185303211212, 3.9683743166540886e-09, 2.068073192717642e-18
_INV_TWO_PI = 0.15915494309189535
_FAST_COS_LIMIT_RAD = 2.0**22 * 2.0 * math.pi  # 2.6e7 rad: beyond it math.cos
# cos(h) = sum_j (-1)^j h^2j / (2j)! to h^20: 2e-17 for |h| <= pi / 2
_C0, _C2, _C4, _C6, _C8, _C10, _C12, _C14, _C16, _C18, _C20 = ((-1) ** j / math.factorial(2 * j) for j in range(11))


@njit(inline="always")
def _cos(x):
    """cos x within 7e-16 of libm's for |x| < 2.6e7 rad, without a libm call, so that a loop of
    them vectorises (1.4 ns against math.cos's 12-28 ns here): x reduced to r in [-pi, pi] by
    Cody-Waite, cos r = 2 cos^2(r / 2) - 1 with the Taylor series of cos(r / 2)."""
    n = math.floor(x * _INV_TWO_PI + 0.5)
    r = ((x - n * _TWO_PI_1) - n * _TWO_PI_2) - n * _TWO_PI_3
    h2 = 0.25 * r * r
    c = _C20
    c = c * h2 + _C18
    c = c * h2 + _C16
    c = c * h2 + _C14
    c = c * h2 + _C12
    c = c * h2 + _C10
    c = c * h2 + _C8
    c = c * h2 + _C6
    c = c * h2 + _C4
    c = c * h2 + _C2
    c = c * h2 + _C0
    return 2.0 * c * c - 1.0


@_jit
def fast_cos(x, out):
    """_cos of every x (1-D) into out: for the tests."""
    for i in range(x.shape[0]):
        out[i] = _cos(x[i])


@_jit
def _uv_height_scale(z_ned_m, k_ref_pow):
    """sigma_u(h) / sigma_u(h_ref) at h = -z (clipped at 10 ft): k_ref_pow = k(h_ref)^0.4."""
    h_ft = max(-z_ned_m / FT_M, 10.0)
    return k_ref_pow / (0.177 + 0.000823 * h_ft) ** 0.4


@_jit
def _sum_modes(x, y, z, t_s, modes, consts, c):
    """sum_n amp_n cos(k_n . x - omega_n t + phi_n), components (north, east, down). modes (8, N):
    rows kx, ky, kz, omega, phi, amp north, east, down; consts: max |k|, max |omega|, the height
    scale's k(h_ref)^0.4; c: scratch (N,)."""
    N = modes.shape[1]
    kx, ky, kz, om, ph = modes[0], modes[1], modes[2], modes[3], modes[4]
    if consts[0] * (abs(x) + abs(y) + abs(z)) + consts[1] * abs(t_s) + 2.0 * math.pi < _FAST_COS_LIMIT_RAD:
        for n in range(N):  # no reduction in this loop: it vectorises
            c[n] = _cos(kx[n] * x + ky[n] * y + kz[n] * z + (ph[n] - om[n] * t_s))
    else:
        for n in range(N):
            c[n] = math.cos(kx[n] * x + ky[n] * y + kz[n] * z + (ph[n] - om[n] * t_s))
    an, ae, ad = modes[5], modes[6], modes[7]
    su = 0.0
    sv = 0.0
    sw = 0.0
    for n in range(N):
        su += an[n] * c[n]
        sv += ae[n] * c[n]
        sw += ad[n] * c[n]
    s = _uv_height_scale(z, consts[2])
    return s * su, s * sv, sw


@_jit
def _velocity_points(points, t_s, modes, consts, out):
    """The field at points (M, 3) NED at times t_s ((M,), or (1,) for all) into out (M, 3):
    modes x points."""
    c = np.empty(modes.shape[1])
    one_time = t_s.shape[0] == 1
    for p in range(points.shape[0]):
        t = t_s[0] if one_time else t_s[p]
        out[p, 0], out[p, 1], out[p, 2] = _sum_modes(points[p, 0], points[p, 1], points[p, 2], t, modes, consts, c)


@_jit
def _velocity_point(x, y, z, t_s, modes, consts):
    return _sum_modes(x, y, z, t_s, modes, consts, np.empty(modes.shape[1]))


# --- the field -----------------------------------------------------------------------------------------------


class TurbulenceField:
    """The frozen turbulence field of one flight (see the module docstring), built from a FieldSpec.

    velocity_ned_mps(points_ned_m (M, 3), t_s (one or (M,))) -> (M, 3) and at(x, y, z, t_s) -> (3,)
    tuple: the turbulence velocity (NED, m/s) at points in local NED (m; z = 0 the origin's ground,
    h = -z) and flight time t_s (s). The same spec gives the same field bit for bit (the modes are drawn
    from numpy's default_rng(SeedSequence(seed, spawn_key=(set,)))); other seeds give independent
    fields. Positions and times are meant for a flight (the fast cosine covers phases to 2.6e7 rad:
    |x| k_max + |k . U| t, e.g. 1600 km, or 30 h in a 15 m/s wind; beyond, math.cos is used).
    """

    def __init__(self, spec: FieldSpec) -> None:
        self.spec = spec
        wn, we = spec.mean_wind_ned_mps[0], spec.mean_wind_ned_mps[1]
        psi = math.atan2(we, wn) if (wn or we) else 0.0
        c, s = math.cos(psi), math.sin(psi)
        turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # wind axes (u, v, w) -> NED
        speed = max(math.hypot(wn, we), spec.min_advection_mps)
        self.advection_ned_mps = np.array([speed * c, speed * s, 0.0])
        """The velocity (NED, m/s) the frozen field moves with: the horizontal mean wind, at least
        min_advection_mps along the u axis."""
        children = [np.random.SeedSequence(int(spec.seed), spawn_key=(i,)) for i in range(2)]
        sig, L = spec.sigma_uvw_mps, spec.length_uvw_m
        ks, amps, phases, energies = [], [], [], []
        for i, (sigma, length, comps) in enumerate(((sig[0], L[0], (0, 1)), (sig[2], L[2], (2,)))):
            k, a, ph, en = mode_set(sigma, length, spec.n_shells, spec.spectrum, spec.k_max_rpm,
                                    np.random.default_rng(children[i]))
            k = k @ turn.T
            a = a @ turn.T
            keep = np.zeros(3)
            keep[list(comps)] = 1.0  # set 0 gives u and v, set 1 gives w
            ks.append(k)
            amps.append(a * keep)
            phases.append(ph)
            energies.append(en)
        self.shell_energy = tuple(energies)
        """(u set, w set): int E dk over each shell ((m/s)^2); 2/3 of a set's sum is the variance
        per component its realisation resolves."""
        k = np.concatenate(ks)
        amp = np.concatenate(amps)
        self.k_ned_rpm = k
        """Every mode's wave vector (N, 3) in NED (rad/m)."""
        self.amp_ned_mps = amp
        """Every mode's amplitude vector a_n sigma_hat_n (N, 3) in NED (m/s), the components the
        mode feeds (set 0: north, east; set 1: down)."""
        self.phase_rad = np.concatenate(phases)
        self.omega_rps = k @ self.advection_ned_mps
        """k_n . U (rad/s): the phase u(x - U t) loses per second."""
        k_ref_pow = (0.177 + 0.000823 * max(spec.ref_height_m / FT_M, 10.0)) ** 0.4
        # the compiled loops' operands: two arrays, so that a call unboxes little
        self._modes = np.ascontiguousarray(np.vstack([k.T, self.omega_rps, self.phase_rad, amp.T]))
        self._consts = np.array([np.abs(k).max(), np.abs(self.omega_rps).max(), k_ref_pow])

    @classmethod
    def from_config(cls, cfg: TurbulenceConfig, ref_height_m: float, mean_wind_ned_mps=(0.0, 0.0, 0.0), seed: int = 0,
                    **options) -> "TurbulenceField":
        """The field of a TurbulenceConfig at the team's mean height ref_height_m (m above
        ground): MIL-F-8785C's sigmas and scale lengths there (dryden_parameters, W20 from the
        config; model "none": zero field), options as FieldSpec's (n_shells, spectrum, ...)."""
        w20 = cfg.w20_mps if cfg.model != "none" else 0.0
        sig, L = dryden_parameters(ref_height_m, w20)
        return cls(FieldSpec(tuple(sig), tuple(L), float(ref_height_m), tuple(mean_wind_ned_mps), seed, **options))

    @property
    def n_modes(self) -> int:
        """The number of Fourier modes summed at each point (both sets)."""
        return int(self.k_ned_rpm.shape[0])

    def velocity_ned_mps(self, points_ned_m, t_s, compiled: bool = True) -> np.ndarray:
        """The turbulence (M, 3) NED (m/s) at points_ned_m (M, 3; or (3,)) NED (m) at flight time
        t_s (s): one time for all, or one a point ((M,): a moving point's record in one call).
        compiled=False: the numpy reference (the same sum, arrays instead of loops)."""
        p = np.asarray(points_ned_m, dtype=float)
        flat = p.ndim == 1
        p = np.ascontiguousarray(p.reshape(-1, 3))
        t = np.ascontiguousarray(np.asarray(t_s, dtype=float).reshape(-1))
        if t.shape[0] not in (1, p.shape[0]):
            raise ValueError(f"t_s must be one time or one a point: {t.shape[0]} times for {p.shape[0]} points")
        if compiled:
            out = np.empty_like(p)
            _velocity_points(p, t, self._modes, self._consts, out)
        else:
            out = self._velocity_numpy(p, t)
        return out[0] if flat else out

    def at(self, x_m: float, y_m: float, z_m: float, t_s: float) -> tuple[float, float, float]:
        """The turbulence (north, east, down; m/s) at one NED point (m) at t_s (s), as floats: the
        per-aircraft hot path."""
        return _velocity_point(float(x_m), float(y_m), float(z_m), float(t_s), self._modes, self._consts)

    def _velocity_numpy(self, p: np.ndarray, t_s: np.ndarray) -> np.ndarray:
        phase = p @ self.k_ned_rpm.T + (self.phase_rad - self.omega_rps * t_s[:, None])
        out = np.cos(phase) @ self.amp_ned_mps
        # the heights' scale straight from the standard's intensities (W20 cancels in the ratio)
        ref = dryden_parameters(self.spec.ref_height_m, 1.0)[0]
        for z in np.unique(p[:, 2]):
            m = p[:, 2] == z
            out[m] *= dryden_parameters(-z, 1.0)[0] / ref
        return out
