"""Plans: a mission with its designed orbit, the summary people read, and the plan file.

The plan file is JSON. It embeds the mission as parsed from YAML (so a plan is self-contained
and re-validated on load) and the orbit's coefficients. Python writes floats with repr, which
round-trips exactly, so `fly` and the streamer fly bit for bit the orbit the designer made.
"""

from __future__ import annotations

import json
import os
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .constraints import CONSTRAINTS, UNITS, ConstraintReport, check_orbit
from .design import Design, design
from .errors import InputError
from .geometry import Lemma1Warning, gravity_wrench, make_grasp
from .kinematics import Orbit, TimeLaw
from .mission import Mission, parse_mission
from .periodic import TrigSeries
from .sensitivity import Sensitivity, pose_sensitivity
from .verify import Problem1Report, verify_forces

PLAN_FORMAT = "nonstop-mav-plan"
PLAN_VERSION = 1


@dataclass(frozen=True)
class Plan:
    """A mission and its orbit, with the certified checks of that orbit."""

    mission: Mission
    method: str
    orbit: Orbit
    report: ConstraintReport
    problem1: Problem1Report
    sensitivity: Sensitivity
    plan_time_s: float = 0.0
    info: dict | None = None

    @property
    def feasible(self) -> bool:
        return self.report.feasible and self.problem1.solves(wrench_rtol=1e-9)


def _load_checks(m: Mission, orbit: Orbit) -> tuple[Problem1Report, Sensitivity]:
    """The paper's conditions on the orbit's forces and the load's sensitivity."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", Lemma1Warning)
        grasp = make_grasp(m.load.attachments_frd_m)
    w = gravity_wrench(m.load.mass_kg, m.load.R_ned_from_frd)
    p1 = verify_forces(grasp, w, orbit.force)
    sens = pose_sensitivity(orbit, m.load.mass_kg, m.load.inertia_kgm2, m.cables.stiffness_n_per_m)
    return p1, sens


def make_plan(m: Mission) -> Plan:
    """Design the mission's orbit with its method and check it."""
    d: Design = design(m)
    p1, sens = _load_checks(m, d.orbit)
    return Plan(m, d.method, d.orbit, d.report, p1, sens, d.plan_time_s, d.info)


# ----------------------------------------------------------------------------- summary


def summary(plan: Plan) -> dict:
    """The plan as one JSON-ready dict (the `plan --json` output)."""
    r, ex = plan.report, plan.report.extremes
    vmin, vmax = float(ex["airspeed_min_mps"].min()), float(ex["airspeed_max_mps"].max())
    name, carrier, margin, norm, phase = r.worst
    carriers = []
    for i in range(plan.orbit.n):
        carriers.append({
            "carrier": i,
            "airspeed_mps": {"min": float(ex["airspeed_min_mps"][i]), "max": float(ex["airspeed_max_mps"][i])},
            "bank_deg_max": float(ex["bank_max_deg"][i]),
            "flight_path_angle_deg_max": float(ex["flight_path_angle_max_deg"][i]),
            "tension_n": {"min": float(ex["tension_min_n"][i]), "max": float(ex["tension_max_n"][i])},
            "cable_length_m": {"rest": float(plan.orbit.rest_length_m[i]), "min": float(ex["cable_length_min_m"][i]), "max": float(ex["cable_length_max_m"][i])},
            "closest_neighbour": {"carrier": r.neighbour[i][0], "distance_m": r.neighbour[i][1]},
            "margins": {c: float(r.margin[c][i]) for c in CONSTRAINTS},
            "tilt_deg_per_m": float(plan.sensitivity.tilt_deg_per_m[i]),
            "shift_m_per_m": float(plan.sensitivity.shift_m_per_m[i]),
        })
    w2 = float(np.min(ex["load_mode_freq_sq_min"]))
    return {
        "feasible": bool(plan.feasible),
        "mission": plan.mission.name,
        "method": plan.method,
        "n": plan.orbit.n,
        "period_s": plan.orbit.period_s,
        "speed_ratio": vmax / vmin,
        "airspeed_mps": {"min": vmin, "max": vmax},
        "bank_deg_max": float(ex["bank_max_deg"].max()),
        "flight_path_angle_deg_max": float(ex["flight_path_angle_max_deg"].max()),
        "thrust_accel_mps2": {"min": float(ex["thrust_accel_min_mps2"].min()), "max": float(ex["thrust_accel_max_mps2"].max())},
        "tension_n": {"min": float(ex["tension_min_n"].min()), "max": float(ex["tension_max_n"].max())},
        "separation_m_min": float(min(d for _, d in r.neighbour)),
        "altitude_agl_m_min": float(ex["altitude_agl_min_m"].min()),
        "wrench_residual": plan.problem1.wrench_residual,
        "wrench_residual_bound": plan.problem1.wrench_residual_bound,
        "bearing_rate_min": plan.problem1.bearing_rate_min,
        "load_mode_freq_hz_min": float(np.sqrt(w2) / (2 * np.pi)) if w2 > 0 else None,
        "sensitivity": {
            "tilt_deg_per_m": plan.sensitivity.tilt_max,
            "shift_m_per_m": plan.sensitivity.shift_max,
            "stiffness_n_per_m": plan.sensitivity.stiffness_n_per_m,
        },
        "binding": {"constraint": name, "carrier": carrier, "margin": margin, "unit": UNITS[name], "normalized": norm,
                    "phase_deg": float(np.degrees(phase))},
        "violations": r.violations(),
        "plan_time_s": plan.plan_time_s,
        "carriers": carriers,
    }


def format_table(plan: Plan) -> str:
    """The readable report `nonstop-mav plan` prints."""
    sm = summary(plan)
    lines = [f"mission {sm['mission']}: method {sm['method']}, {sm['n']} carriers, period {sm['period_s']:.2f} s, "
             f"planned in {sm['plan_time_s']:.2f} s"]
    hdr = f"{'carrier':>7} {'airspeed [m/s]':>15} {'bank':>6} {'fpa':>5} {'tension [N]':>12} {'cable [m]':>10} {'closest':>14} {'tilt':>8}"
    lines += [hdr, f"{'':>7} {'min - max':>15} {'[deg]':>6} {'[deg]':>5} {'min - max':>12} {'rest':>10} {'(carrier: m)':>14} {'[deg/m]':>8}"]
    for c in sm["carriers"]:
        nb = c["closest_neighbour"]
        lines.append(
            f"{c['carrier']:>7} {c['airspeed_mps']['min']:7.2f} - {c['airspeed_mps']['max']:5.2f} {c['bank_deg_max']:6.1f} "
            f"{c['flight_path_angle_deg_max']:5.1f} {c['tension_n']['min']:5.2f} - {c['tension_n']['max']:5.2f} "
            f"{c['cable_length_m']['rest']:10.1f} {nb['carrier']:>6}: {nb['distance_m']:6.1f} {c['tilt_deg_per_m']:8.1f}")
    b = sm["binding"]
    f_hz = sm["load_mode_freq_hz_min"]
    lines += [
        f"speed ratio {sm['speed_ratio']:.3f}; wrench residual {sm['wrench_residual']:.1e}; bearing rate min {sm['bearing_rate_min']:.4f}; "
        f"slowest load mode {'unstable' if f_hz is None else f'{f_hz:.2f} Hz'}",
        f"sensitivity at k = {sm['sensitivity']['stiffness_n_per_m']:g} N/m: load tilt {sm['sensitivity']['tilt_deg_per_m']:.1f} deg "
        f"and shift {sm['sensitivity']['shift_m_per_m']:.2f} m per metre of carrier error along a cable",
        f"binding constraint: {b['constraint']} on carrier {b['carrier']}, margin {b['margin']:.3g} {b['unit']} "
        f"({100 * b['normalized']:.1f} % of its limit) at phase {b['phase_deg']:.0f} deg",
    ]
    if sm["feasible"]:
        lines.append("FLYABLE: every margin is positive over the whole orbit")
    else:
        lines.append("NOT FLYABLE:")
        lines += [f"  {v}" for v in sm["violations"]] or ["  the paper's conditions fail (see wrench residual, bearing rate)"]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- plan file


def plan_to_dict(plan: Plan) -> dict:
    o = plan.orbit
    return {
        "format": PLAN_FORMAT,
        "version": PLAN_VERSION,
        "method": plan.method,
        "mission": plan.mission.source,
        "orbit": {
            "force_coef_n": o.force.coef.tolist(),
            "rest_length_m": o.rest_length_m.tolist(),
            "stiffness_n_per_m": o.stiffness_n_per_m,
            "time_law_coef_s_per_rad": o.time_law.tau.coef.tolist(),
            "carrier_mass_kg": o.carrier_mass_kg,
        },
        "summary": summary(plan),
    }


def write_json_atomic(path: Path, obj: dict) -> None:
    """Write JSON so that a reader never sees half a file (temp file + rename)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(obj, f, indent=1)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_plan(plan: Plan, path: str | Path) -> None:
    write_json_atomic(Path(path), plan_to_dict(plan))


def load_plan(path: str | Path) -> Plan:
    """Read a plan file back exactly; raises InputError with one line per problem."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: no such plan file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read ({e})") from None
    except json.JSONDecodeError as e:
        raise InputError(f"{path}: not a plan file (invalid JSON at line {e.lineno}: {e.msg})") from None
    if not isinstance(data, dict) or data.get("format") != PLAN_FORMAT:
        raise InputError(f"{path}: not a nonstop-mav plan file (format must be {PLAN_FORMAT!r})")
    if data.get("version") != PLAN_VERSION:
        raise InputError(f"{path}: plan version {data.get('version')!r} is not supported (expected {PLAN_VERSION})")
    try:
        m = parse_mission(data["mission"])
    except InputError as e:
        raise InputError([f"{path}: embedded mission: {line}" for line in e.lines]) from None
    except KeyError:
        raise InputError(f"{path}: plan has no mission") from None
    try:
        od = data["orbit"]
        coef = np.array(od["force_coef_n"], dtype=float)
        rest = np.array(od["rest_length_m"], dtype=float)
        tau = np.array(od["time_law_coef_s_per_rad"], dtype=float)
        k = od["stiffness_n_per_m"]
        mass = float(od["carrier_mass_kg"])
        method = str(data["method"])
    except (KeyError, TypeError, ValueError) as e:
        raise InputError(f"{path}: orbit section is malformed ({e})") from None
    n = m.n
    if coef.ndim != 3 or coef.shape[1:] != (n, 3) or coef.shape[0] % 2 != 1:
        raise InputError(f"{path}: orbit.force_coef_n must have shape (1 + 2H, {n}, 3), got {coef.shape}")
    if rest.shape != (n,) or tau.ndim != 1 or tau.shape[0] % 2 != 1 or tau[0] <= 0:
        raise InputError(f"{path}: orbit.rest_length_m or time_law_coef_s_per_rad is malformed")
    orbit = Orbit(
        b_frd_m=m.load.attachments_frd_m, force=TrigSeries(coef), rest_length_m=rest,
        stiffness_n_per_m=None if k is None else float(k), time_law=TimeLaw(TrigSeries(tau)),
        load_pos_ned_m=m.load.position_ned_m, R_ned_from_frd=m.load.R_ned_from_frd, wind_ned_mps=m.wind_ned_mps,
        carrier_mass_kg=mass,
    )
    report = check_orbit(orbit, m.aircraft, m.load, m.design.tilt_sensitivity_max_deg_per_m)
    p1, sens = _load_checks(m, orbit)
    return Plan(m, method, orbit, report, p1, sens, float(data.get("summary", {}).get("plan_time_s", 0.0)), None)
