"""What the mission's air does to the held load: the plan's predicted error statistics.

A linear model from the air through the lines and the carriers to the load, its two free factors
calibrated on flights (CALIBRATION):

- turbulence on the lines. A gust of w (m/s) across a line changes the drag on it in proportion
  to the line's own speed through the air, which grows from nothing at the still load to the
  carrier's airspeed V at the hook: q(x) = rho d C_n (V x / L) w per metre at x from the load.
  For a line of length L under tension the pull at the load turns by the integral of q (L - x)
  / L: a force rho d C_n V L / 6 per m/s across the line at its attachment (0.12 N at 100 m and
  18 m/s for the 0.3 mm braid). Gusts across each line (two components, sigma_u each, lines
  apart taken independent) give a wrench covariance on the load, and its quasi-static pose
  K^-1 W K^-T at each phase (planner.stiffness).
- the carriers' own errors along their cables, independent and white (sensors, estimator):
  sigma_e each, through xi = X e (X the plan's sensitivity).

Both pose covariances are averaged over the orbit's phases; their attitude parts (deg RMS) and
position parts (m RMS) add in quadrature, each with its factor:

    att_rms^2 = (k_track att_track)^2 + (k_air att_air sigma_u)^2   (and the same for position)

k_air carries what the quasi-static model leaves out: the load's lightly damped modes amplify
the broad-band drag (n5's fast rotational modes at 1.2-2.6 Hz carry two thirds of its error), the
gusts' correlation along and between lines, the load's own drag. The largest error of a flight
is predicted as PEAK_FACTOR times its RMS (a chi-like norm over some hundreds of independent
samples). SI; attitude in degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..mission import Mission, SafetySpec, air_sigma_u_mps
from ..physics.constants import AIR_DENSITY_SEA_LEVEL_KGPM3
from ..paper.periodic import TWO_PI
from .kinematics import Orbit
from .stiffness import error_wrench, load_stiffness

TRACKING_SIGMA_M = 0.010
"""The carriers' own error along their cables in calm air (m RMS): measured with the designed
guidance on sensors (RTK GNSS, EKF), the light breeze's day, 0.009-0.012 m (tests/test_guidance.py's
carrier, benchmarks/tracking_budget.py's teams)."""

CALIBRATION = {"k_track_att": 1.39, "k_track_pos": 1.77, "k_air_att": 1.29, "k_air_pos": 2.52}
"""The model's factors, fitted to flights (benchmarks/air_response.py: missions/n5.yaml and
n10.yaml on the light breeze's plans, load control on, in process, 4 seeds a point, the wind at 20
ft 0, 1.93, 3.86 and 7.72 m/s: sigma_u 0 to 1.1 m/s; 2026-12-25). The fit's flown medians over the
predicted: attitude 0.88-1.10, position 0.87-1.19."""

PEAK_FACTOR = 3.0
"""A flight's largest error over its RMS, for the flight of a typical seed: measured 2.0-3.6 for
the attitude (median 2.7) and 1.4-3.1 for the position (median 2.3) over 5-6 periods (the same
flights as CALIBRATION); 10 periods reach a little further."""


@dataclass(frozen=True)
class AirPrediction:
    """The load's predicted errors in the mission's air: sigma_u_mps (the air's, at the team's
    height); attitude_rms_deg, position_rms_m and the largest over a flight; the share of each
    from the air (the rest is the carriers' own errors); within: the predicted largest errors
    inside flight.safety with a margin of at least MARGIN; margin: the envelope over the larger
    predicted share of it (attitude or position)."""

    sigma_u_mps: float
    attitude_rms_deg: float
    attitude_max_deg: float
    position_rms_m: float
    position_max_m: float
    air_share: float
    margin: float
    within: bool

    def as_dict(self) -> dict:
        return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


MARGIN = 2.0
"""The predicted largest errors must stay within half the safety envelope: a flight's peak is a
tail statistic and the model's factors are fitted, not exact."""


def _line_drag_n_per_mps(orbit: Orbit, airspeed_mps: np.ndarray) -> np.ndarray:
    """(S, n): the force across each line at its attachment per m/s of gust across it (N s/m):
    rho d C_n V L / 6 (the module docstring); the line's unstretched length, its own diameter and
    drag coefficient (the elastic's short piece at the load, moving slowest, left out)."""
    lines = None if orbit.line is None else orbit.line.lines
    if lines is None:
        return np.zeros_like(airspeed_mps)
    ln = lines.line
    return lines.density_kgpm3 * ln.diameter_m * ln.cd_normal * airspeed_mps * lines.rest_length_m / 6.0


def predict(m: Mission, orbit: Orbit, samples: int = 32, wind_ned_mps=None) -> AirPrediction:
    """The load's error statistics for `orbit` flown in m's air (see the module docstring), the
    turbulence's intensity of the steady wind wind_ned_mps (None: the orbit's)."""
    R = orbit.R_ned_from_frd
    kin = orbit.at_phase(TWO_PI * np.arange(samples) / samples)
    k = orbit.cables.stiffness_n_per_m
    K = load_stiffness(kin, orbit.b_frd_m, R, k)  # (S, 6, 6)
    E = error_wrench(kin, orbit.b_frd_m, R, k)  # (S, 6, n): wrench per metre along each cable
    X = np.linalg.solve(K, E)  # (S, 6, n)
    track = TRACKING_SIGMA_M**2 * np.einsum("sin,sjn->sij", X, X)  # pose covariance from independent errors
    # turbulence across each line: two unit directions perpendicular to it, at its attachment
    d = kin.q_frd @ R.T  # (S, n, 3) attachment to hook
    r = orbit.b_frd_m @ R.T  # (n, 3)
    g = _line_drag_n_per_mps(orbit, kin.airspeed_mps)  # (S, n)
    ref = np.where(np.abs(d[..., 2:3]) < 0.9, np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    e1 = np.cross(d, ref)
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    e2 = np.cross(d, e1)
    W = np.zeros((samples, 6, 6))
    for e in (e1, e2):
        f = g[..., None] * e  # (S, n, 3) force per m/s
        w = np.concatenate([f, np.cross(r, f)], axis=-1)  # (S, n, 6)
        W += np.einsum("sni,snj->sij", w, w)
    # the load's own drag: linearised about the mean wind U, a gust along U changes it by rho C_D A U
    # per m/s, one across by half that (U at least a sigma: calm air's drag is of the gust itself)
    wind = orbit.wind_ned_mps if wind_ned_mps is None else np.asarray(wind_ned_mps, float)
    U = float(np.linalg.norm(wind))
    sigma = air_sigma_u_mps(m.air, wind, float(np.mean(-kin.pos_ned_m[..., 2])))
    cda = float(m.load.drag_area_m2) * AIR_DENSITY_SEA_LEVEL_KGPM3 * max(U, sigma)
    u_hat = wind / U if U > 0.0 else np.array([1.0, 0.0, 0.0])
    F = cda**2 * (np.outer(u_hat, u_hat) + 0.25 * (np.eye(3) - np.outer(u_hat, u_hat)))  # force covariance per (m/s)^2
    W[:, :3, :3] += F
    Ki = np.linalg.inv(K)
    air = Ki @ W @ np.swapaxes(Ki, -1, -2)  # pose covariance per (m/s)^2 of gust
    c = CALIBRATION

    def parts(cov, block):
        return float(np.sqrt(np.mean(np.trace(cov[:, block, block], axis1=1, axis2=2))))

    att_t, pos_t = math.degrees(parts(track, slice(3, 6))), parts(track, slice(0, 3))
    att_a, pos_a = math.degrees(parts(air, slice(3, 6))) * sigma, parts(air, slice(0, 3)) * sigma
    att_t, pos_t, att_a, pos_a = c["k_track_att"] * att_t, c["k_track_pos"] * pos_t, c["k_air_att"] * att_a, c["k_air_pos"] * pos_a
    att, pos = math.hypot(att_t, att_a), math.hypot(pos_t, pos_a)
    safe: SafetySpec = m.flight.safety
    att_max, pos_max = PEAK_FACTOR * att, PEAK_FACTOR * pos
    margin = min(safe.load_attitude_error_max_deg / max(att_max, 1e-9), safe.load_position_error_max_m / max(pos_max, 1e-9))
    return AirPrediction(sigma_u_mps=sigma, attitude_rms_deg=att, attitude_max_deg=att_max, position_rms_m=pos,
                         position_max_m=pos_max, air_share=float(att_a**2 / max(att**2, 1e-12)), margin=float(margin),
                         within=bool(margin >= MARGIN))
