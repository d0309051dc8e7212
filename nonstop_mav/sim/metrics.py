"""What a flight did to the load and the carriers, as numbers."""

from __future__ import annotations

import numpy as np

from ..physics.rotations import quat_to_R, rotation_angle_deg
from ..planner.kinematics import Orbit
from .log import FlightLog


def load_errors(log: FlightLog, held_pos_ned_m: np.ndarray, held_R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Load position error (m, 3-D) and attitude error (deg, rotation angle) at every step, from
    the held pose: held_pos_ned_m (3,), or (steps, 3) when the held position moves (a descent)."""
    pos_err = np.linalg.norm(log.load_pos_ned_m - held_pos_ned_m, axis=1)
    att_err = np.array([rotation_angle_deg(quat_to_R(q), held_R) for q in log.load_quat_wxyz])
    return pos_err, att_err


def flight_metrics(log: FlightLog, orbit: Orbit, skip_s: float | None = None, load_ref_ned_m: np.ndarray | None = None) -> dict:
    """The flight's figures; load errors after the first orbit period (or skip_s), from the
    orbit's held position or, given, load_ref_ned_m (steps, 3): where the load is meant to be."""
    skip = orbit.period_s if skip_s is None else skip_s
    after = log.time_s >= skip - 1e-9
    if not np.any(after):
        after = np.ones_like(log.time_s, bool)
    ref = orbit.load_pos_ned_m if load_ref_ned_m is None else load_ref_ned_m
    pe, ae = load_errors(log, ref, orbit.R_ned_from_frd)
    dz = log.load_pos_ned_m[:, 2] - np.broadcast_to(ref, log.load_pos_ned_m.shape)[:, 2]
    track = np.linalg.norm(log.hook_pos_ned_m - log.target_pos_ned_m, axis=-1)

    def mx_rms(x):
        x = x[after]
        return {"max": float(np.max(x)), "rms": float(np.sqrt(np.mean(x**2)))}

    return {
        "sim_time_s": float(log.time_s[-1]),
        "load_position_error_m": mx_rms(pe),
        "load_attitude_error_deg": mx_rms(ae),
        "load_vertical_offset_m": {"mean": float(np.mean(dz[after])), "max_abs": float(np.max(np.abs(dz[after])))},
        "carrier_tracking_error_m": mx_rms(track.max(axis=1)),
        "airspeed_mps": {"min": float(log.airspeed_mps.min()), "max": float(log.airspeed_mps.max())},
        "bank_deg_max": float(np.degrees(np.abs(log.roll_rad)).max()),
        "tension_n": {"min": float(log.tension_n.min()), "max": float(log.tension_n.max())},
        "slack_events": int(log.slack_events),
        "retension_events": int(log.retension_events),
    }


def tracking_figures(log: FlightLog, orbit: Orbit, t_from_s: float, t_to_s: float = np.inf) -> dict:
    """How far the carriers flew from their plan over [t_from_s, t_to_s), worst carrier and
    instant: the hook along its planned cable (|.|, m) and across it (m), the airspeed off the
    planned one (m/s), the bank beyond the planned bank (deg); with RMS of the first two. The
    quantities of the mission's tracking budget (mission.TrackingBudget)."""
    sel = (log.time_s >= t_from_s - 1e-9) & (log.time_s < t_to_s)
    if not np.any(sel):
        sel = np.ones_like(log.time_s, bool)
    t = log.time_s[sel]
    kin = orbit.at_time(t)
    d = kin.q_frd @ orbit.R_ned_from_frd.T  # planned cable directions (load to hook), NED
    err = log.hook_pos_ned_m[sel] - kin.pos_ned_m
    along = np.einsum("tij,tij->ti", err, d)
    across = np.linalg.norm(err - along[..., None] * d, axis=-1)
    dv = np.abs(log.airspeed_mps[sel] - kin.airspeed_mps)
    dbank = np.degrees(np.abs(log.roll_rad[sel]) - np.abs(kin.bank_rad))
    return {"along_cable_m": float(np.abs(along).max()), "across_cable_m": float(across.max()),
            "airspeed_mps": float(dv.max()), "bank_deg": float(max(dbank.max(), 0.0)),
            "along_rms_m": float(np.sqrt(np.mean(along**2))), "across_rms_m": float(np.sqrt(np.mean(across**2)))}
