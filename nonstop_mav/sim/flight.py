"""Fly a planned orbit in simulation: start in the planned state, log every step, measure.

The flight starts in the planned state: load at its held pose and at rest, every carrier at its
planned hook position and velocity for phase 0, the cables at the planned tension (a plan made
with stretch has rest length + T/k = planned length; the paper's own plans ignore stretch and
start the cables at their rest length, which is where its vertical offset comes from).
"""

from __future__ import annotations

import csv
import math
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..carriers.base import Carrier, Setpoint
from ..frames import R_to_euler
from ..kinematics import Orbit
from .cables import Cables
from .loop import Simulation
from .rigid import LoadParams, LoadState, R_to_quat, quat_to_R, rotation_angle_deg


@dataclass
class FlightLog:
    """Arrays over the N logged steps (SI, NED): load pose, every carrier and cable, the plan."""

    time_s: np.ndarray
    load_pos_ned_m: np.ndarray
    load_vel_ned_mps: np.ndarray
    load_quat_wxyz: np.ndarray
    hook_pos_ned_m: np.ndarray  # (N, n, 3)
    hook_vel_ned_mps: np.ndarray
    target_pos_ned_m: np.ndarray  # the plan at the same time
    airspeed_mps: np.ndarray  # (N, n)
    roll_rad: np.ndarray
    pitch_rad: np.ndarray
    yaw_rad: np.ndarray
    throttle: np.ndarray
    tension_n: np.ndarray
    slack_events: int
    retension_events: int
    modes: list[list[str]]

    @property
    def n(self) -> int:
        return self.tension_n.shape[1]


class Recorder:
    """Collects StepRecords; log() turns them into a FlightLog (targets filled in afterwards
    from the plan when not given per step)."""

    def __init__(self):
        self.rows: dict[str, list] = {k: [] for k in ("t", "lp", "lv", "lq", "hp", "hv", "tp", "V", "roll", "pitch", "yaw", "thr", "T", "mode")}

    def add(self, rec, target_pos=None):
        r = self.rows
        r["t"].append(rec.time_s)
        r["lp"].append(rec.load.pos_ned_m)
        r["lv"].append(rec.load.vel_ned_mps)
        r["lq"].append(rec.load.quat_wxyz)
        r["hp"].append([s.hook_pos_ned_m for s in rec.carriers])
        r["hv"].append([s.hook_vel_ned_mps for s in rec.carriers])
        r["tp"].append(target_pos)
        r["V"].append([s.airspeed_mps for s in rec.carriers])
        r["roll"].append([s.roll_rad for s in rec.carriers])
        r["pitch"].append([s.pitch_rad for s in rec.carriers])
        r["yaw"].append([s.yaw_rad for s in rec.carriers])
        r["thr"].append([s.throttle for s in rec.carriers])
        r["T"].append(rec.tension_n)
        r["mode"].append([s.mode for s in rec.carriers])

    def log(self, sim: Simulation, orbit: Orbit | None = None) -> FlightLog:
        r = self.rows
        if orbit is not None:
            r["tp"] = list(orbit.at_time(np.array(r["t"])).pos_ned_m)
        a = {k: np.array(v, dtype=float) for k, v in r.items() if k != "mode"}
        return FlightLog(a["t"], a["lp"], a["lv"], a["lq"], a["hp"], a["hv"], a["tp"], a["V"], a["roll"], a["pitch"], a["yaw"],
                         a["thr"], a["T"], sim.events.slack_events, sim.events.retension_events, r["mode"])


def cables_for(orbit: Orbit, stiffness_n_per_m: float, damping_ns_per_m: float) -> Cables:
    """Cables whose rest length makes the planned length carry the planned tension at phase 0.

    For a plan made with this stiffness that is the plan's own rest length. For a plan that
    ignores stretch (the paper's) the planned length is constant while the tension varies, so
    only the start can match; the varying elongation then moves the load, as the paper says.
    """
    k0 = orbit.at_time(np.array([0.0]))
    rest = k0.cable_length_m[0] - k0.tension_n[0] / stiffness_n_per_m
    return Cables(rest, stiffness_n_per_m, damping_ns_per_m)


def auto_substeps(orbit: Orbit, load: LoadParams, cables: Cables, dt_s: float, h_omega: float = 1.0) -> int:
    """Load substeps per carrier step so that RK4 sees h * omega_max <= h_omega, with omega_max
    the fastest load mode (hooks held) at the start, plus the cables' damping rate."""
    from ..sensitivity import load_stiffness, mode_frequencies_sq

    kin = orbit.at_phase(np.array([0.0]))
    R = orbit.R_ned_from_frd
    K = load_stiffness(kin, orbit.b_frd_m, R, cables.stiffness_n_per_m)[0]
    w2 = mode_frequencies_sq(K, load.mass_kg, R @ load.inertia_frd_kgm2 @ R.T)
    damp = cables.damping_ns_per_m * orbit.n / load.mass_kg
    omega = math.sqrt(max(float(w2.max()), 0.0)) + damp
    return max(1, int(math.ceil(dt_s * omega / h_omega)))


def simulate_orbit(orbit: Orbit, load: LoadParams, cables: Cables, carriers: list[Carrier], duration_s: float,
                   *, substeps: int | None = None, progress: Callable[[float, Simulation], None] | None = None,
                   progress_every_s: float = 1.0, stop: Callable[[], bool] | None = None) -> FlightLog:
    """Fly `orbit` for duration_s with the given carriers (setpoints straight from the plan).

    substeps None: auto_substeps (converged: halving h changes nothing that matters, see tests).
    """
    if substeps is None:
        substeps = auto_substeps(orbit, load, cables, carriers[0].dt_s)
    sim = Simulation(load, orbit.b_frd_m, cables, carriers, orbit.wind_ned_mps, substeps)
    k0 = orbit.at_time(np.array([0.0]))
    held = LoadState(orbit.load_pos_ned_m.copy(), np.zeros(3), R_to_quat(orbit.R_ned_from_frd), np.zeros(3))
    rec = sim.start(held, 0.0, k0.pos_ned_m[0], k0.vel_ned_mps[0], k0.acc_ned_mps2[0])
    out = Recorder()
    out.add(rec, k0.pos_ned_m[0])
    steps = int(round(duration_s / sim.dt_s))
    # The plan at every step, evaluated once on the whole array rather than step by step. The
    # running sum repeats the simulation clock's own additions, so the times are its times.
    kin = orbit.at_time(np.concatenate([[0.0], np.cumsum(np.full(steps, sim.dt_s))]))
    next_report = progress_every_s
    for k in range(steps):
        t = sim.time_s
        sps = [Setpoint(t, kin.pos_ned_m[k, i], kin.vel_ned_mps[k, i], kin.acc_ned_mps2[k, i]) for i in range(orbit.n)]
        rec = sim.step(sps)
        out.add(rec, kin.pos_ned_m[k + 1])
        if progress is not None and sim.time_s >= next_report:
            progress(sim.time_s, sim)
            next_report += progress_every_s
        if stop is not None and stop():
            break
    return out.log(sim)


# ----------------------------------------------------------------------------- measures


def load_errors(log: FlightLog, held_pos_ned_m: np.ndarray, held_R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Load position error (m, 3-D) and attitude error (deg, rotation angle) at every step."""
    pos_err = np.linalg.norm(log.load_pos_ned_m - held_pos_ned_m, axis=1)
    att_err = np.array([rotation_angle_deg(quat_to_R(q), held_R) for q in log.load_quat_wxyz])
    return pos_err, att_err


def flight_metrics(log: FlightLog, orbit: Orbit, skip_s: float | None = None) -> dict:
    """The flight's figures; load errors after the first orbit period (or skip_s)."""
    skip = orbit.period_s if skip_s is None else skip_s
    after = log.time_s >= skip - 1e-9
    if not np.any(after):
        after = np.ones_like(log.time_s, bool)
    pe, ae = load_errors(log, orbit.load_pos_ned_m, orbit.R_ned_from_frd)
    dz = log.load_pos_ned_m[:, 2] - orbit.load_pos_ned_m[2]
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


def write_csv(log: FlightLog, path: str | Path, decimate: int = 1) -> None:
    """The flight as CSV (one row per logged step): time, load pose, each carrier's state,
    airspeed, bank and tension. Written to a temp file and renamed: never half a file."""
    path = Path(path)
    n = log.n
    head = ["time_s", "load_n_m", "load_e_m", "load_d_m", "load_qw", "load_qx", "load_qy", "load_qz", "load_roll_deg", "load_pitch_deg", "load_yaw_deg"]
    for i in range(n):
        head += [f"c{i}_n_m", f"c{i}_e_m", f"c{i}_d_m", f"c{i}_vn_mps", f"c{i}_ve_mps", f"c{i}_vd_mps", f"c{i}_airspeed_mps",
                 f"c{i}_bank_deg", f"c{i}_pitch_deg", f"c{i}_yaw_deg", f"c{i}_throttle", f"c{i}_tension_n", f"c{i}_target_err_m", f"c{i}_mode"]
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(head)
            for k in range(0, len(log.time_s), decimate):
                R = quat_to_R(log.load_quat_wxyz[k])
                roll, pitch, yaw = np.degrees(R_to_euler(R))
                row = [f"{log.time_s[k]:.4f}", *(f"{x:.5f}" for x in log.load_pos_ned_m[k]), *(f"{x:.7f}" for x in log.load_quat_wxyz[k]),
                       f"{roll:.4f}", f"{pitch:.4f}", f"{yaw:.4f}"]
                for i in range(n):
                    err = np.linalg.norm(log.hook_pos_ned_m[k, i] - log.target_pos_ned_m[k, i])
                    row += [*(f"{x:.4f}" for x in log.hook_pos_ned_m[k, i]), *(f"{x:.4f}" for x in log.hook_vel_ned_mps[k, i]),
                            f"{log.airspeed_mps[k, i]:.3f}", f"{np.degrees(log.roll_rad[k, i]):.3f}", f"{np.degrees(log.pitch_rad[k, i]):.3f}",
                            f"{np.degrees(log.yaw_rad[k, i]):.3f}", f"{log.throttle[k, i]:.3f}", f"{log.tension_n[k, i]:.4f}",
                            f"{err:.4f}", log.modes[k][i]]
                w.writerow(row)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class WallClock:
    """Progress helper: real-time factor of a run so far."""

    def __init__(self):
        self.t0 = time.perf_counter()

    def factor(self, sim_time_s: float) -> float:
        return sim_time_s / max(time.perf_counter() - self.t0, 1e-9)


def load_params(m) -> LoadParams:
    """LoadParams of a Mission's load."""
    return LoadParams(m.load.mass_kg, m.load.inertia_kgm2, m.load.drag_area_m2)


JSBSIM_CONTROL_DT_S = 1.0 / 60.0
"""The JSBSim carriers' control step: autopilot at 60 Hz, JSBSim itself at 120 Hz."""


def make_carriers(kind: str, m, *, dt_s: float | None = None, count: int | None = None) -> list[Carrier]:
    """One carrier per attachment (or `count`): "jsbsim" (the mission's aircraft model with its
    autopilot), "ideal" (the paper's point mass) or "kinematic" (a perfect tracker)."""
    from ..carriers.ideal import IdealCarrier, KinematicCarrier

    n = m.n if count is None else count
    if kind == "jsbsim":
        from ..carriers.jsbsim_carrier import JSBSimCarrier

        # The autopilot at 60 Hz over JSBSim at 120 Hz: measured on n5 and n10, tracking and load
        # errors match the 120 Hz autopilot to 0.5 %, at 1.7 to 2.6 times the speed.
        dt = dt_s or JSBSIM_CONTROL_DT_S
        return [JSBSimCarrier(m.aircraft.model, m.origin, dt_s=dt, fdm_steps=max(1, int(round(dt * 120.0))), wind_ned_mps=m.wind_ned_mps)
                for _ in range(n)]
    if kind == "ideal":
        return [IdealCarrier(dt_s=dt_s or 4e-3) for _ in range(n)]
    if kind == "kinematic":
        return [KinematicCarrier(dt_s=dt_s or 1.0 / 120.0) for _ in range(n)]
    raise ValueError(f"unknown carrier kind {kind!r} (jsbsim, ideal, kinematic)")


def quasi_static_offset(log: FlightLog, orbit: Orbit, stiffness_n_per_m: float, rest_length_m: np.ndarray) -> np.ndarray:
    """The load pose deviation (N, 6: shift m, rotation rad, NED) that the static sensitivity
    predicts from each cable's length error at every logged step.

    A cable's length error is the carrier's error along it plus the stretch the plan did not
    provide: planned length - (rest + planned T / k). With this, the flown load offset is
    explained (or not) by cable geometry alone, with no dynamics.
    """
    from ..sensitivity import error_wrench, load_stiffness

    kin = orbit.at_time(log.time_s)
    d = kin.q_frd @ orbit.R_ned_from_frd.T
    e_track = np.einsum("tij,tij->ti", log.hook_pos_ned_m - kin.pos_ned_m, d)
    e_stretch = kin.cable_length_m - (rest_length_m + kin.tension_n / stiffness_n_per_m)
    e = e_track + e_stretch
    K = load_stiffness(kin, orbit.b_frd_m, orbit.R_ned_from_frd, stiffness_n_per_m)
    Je = error_wrench(kin, orbit.b_frd_m, orbit.R_ned_from_frd, stiffness_n_per_m)
    return np.linalg.solve(K, np.einsum("tjn,tn->tj", Je, e)[..., None])[..., 0]
