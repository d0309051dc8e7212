"""What a flight did to the load and the carriers, as numbers."""

from __future__ import annotations

import numpy as np

from ..physics.rotations import quat_to_R
from ..planner.kinematics import Orbit
from .log import FlightLog


def window(log: FlightLog, t_from_s: float, t_to_s: float = np.inf) -> np.ndarray:
    """The logged steps in [t_from_s, t_to_s) as a mask; every step if none is (a flight
    shorter than the window's start)."""
    sel = (log.time_s >= t_from_s - 1e-9) & (log.time_s < t_to_s)
    return sel if np.any(sel) else np.ones_like(log.time_s, bool)


def load_errors(log: FlightLog, held_pos_ned_m: np.ndarray, held_R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Load position error (m, 3-D) and attitude error (deg, rotation angle) at every step, from
    the held pose: held_pos_ned_m (3,), or (steps, 3) when the held position moves (a descent);
    held_R (3, 3), or (steps, 3, 3) when the held attitude turns (a new goal)."""
    pos_err = np.linalg.norm(log.load_pos_ned_m - held_pos_ned_m, axis=1)
    R = np.moveaxis(quat_to_R(log.load_quat_wxyz.T), -1, 0)  # (steps, 3, 3), all at once
    # rotation_angle_deg for every step: trace(R^T held_R) = sum of the elementwise product
    c = (np.einsum("nij,nij->n", R, np.broadcast_to(held_R, R.shape)) - 1.0) / 2.0
    return pos_err, np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def flight_metrics(log: FlightLog, orbit: Orbit, skip_s: float | None = None, load_ref_ned_m: np.ndarray | None = None) -> dict:
    """The flight's figures; load errors after the first orbit period (or skip_s), from the
    orbit's held position or, given, load_ref_ned_m (steps, 3): where the load is meant to be."""
    after = window(log, orbit.period_s if skip_s is None else skip_s)
    ref = orbit.load_pos_ned_m if load_ref_ned_m is None else load_ref_ned_m
    pe, ae = load_errors(log, ref, orbit.R_ned_from_frd)
    dz = log.load_pos_ned_m[:, 2] - np.broadcast_to(ref, log.load_pos_ned_m.shape)[:, 2]
    track = np.linalg.norm(log.hook_pos_ned_m - log.target_pos_ned_m, axis=-1)

    def mx_rms(x):
        x = x[after]
        return {"max": float(np.max(x)), "rms": float(np.sqrt(np.mean(x**2)))}

    return {
        "sim_time_s": float(log.time_s[-1]),
        # where the figures start: the window's first step, or 0 when it took the whole flight (shorter than the window's start)
        "figures_from_s": 0.0 if after.all() else float(log.time_s[after][0]),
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


def tracking_figures(log: FlightLog, orbit: Orbit, t_from_s: float, t_to_s: float = np.inf, wind_ned_mps=None) -> dict:
    """How far the carriers flew from their plan over [t_from_s, t_to_s), worst carrier and
    instant: the hook along its planned cable (|.|, m) and across it (m), the airspeed against
    the mean wind wind_ned_mps (the hook's velocity less it; None: the airspeed flown, gusts and
    all) off the planned one (m/s), the bank beyond the planned bank (deg); with RMS of the
    first two. The quantities of the mission's tracking budget (mission.TrackingBudget)."""
    sel = window(log, t_from_s, t_to_s)
    t = log.time_s[sel]
    kin = orbit.at_time(t)
    d = kin.q_frd @ orbit.R_ned_from_frd.T  # planned cable directions (load to hook), NED
    err = log.hook_pos_ned_m[sel] - kin.pos_ned_m
    along = np.einsum("tij,tij->ti", err, d)
    across = np.linalg.norm(err - along[..., None] * d, axis=-1)
    if wind_ned_mps is None:
        dv = np.abs(log.airspeed_mps[sel] - kin.airspeed_mps)
    else:
        dv = np.abs(np.linalg.norm(log.hook_vel_ned_mps[sel] - np.asarray(wind_ned_mps, float), axis=-1) - kin.airspeed_mps)
    dbank = np.degrees(np.abs(log.roll_rad[sel]) - np.abs(kin.bank_rad))
    return {"along_cable_m": float(np.abs(along).max()), "across_cable_m": float(across.max()),
            "airspeed_mps": float(dv.max()), "bank_deg": float(max(dbank.max(), 0.0)),
            "along_rms_m": float(np.sqrt(np.mean(along**2))), "across_rms_m": float(np.sqrt(np.mean(across**2)))}
