"""The team a flight flies, assembled from a plan: the carriers (their sensors, model error,
air, autopilot dialect and guidance, each told its planned pull), the load and its lines in the
world's truth (World: where it differs from the plan), the observers that publish the load's
pose and its sensor's measurements (NED, m; attitude errors in deg) and the failsafe worked out
from the plan (descent in m, rates in m/s)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..carriers.companion import FailsafeConfig
from ..carriers.autopilot.fixed_wing import GUIDANCES
from ..carriers.factory import make_carriers
from ..carriers.sensing import LoadSensor
from ..mavlink.load_link import LoadNode, LoadPublisher
from ..mavlink.dialects import autopilot_fields
from ..mavlink.dialects import dialect as get_dialect
from ..mission import Mission
from ..physics.rotations import R_to_euler, R_to_quat, quat_to_R, rotation_angle_deg
from ..planner.lines import PlannedPull
from ..planner.plan import Plan
from ..sim.air import LoadAir, flight_air
from ..sim.load import LoadSim, StepRecord
from ..sim.rigid import LoadParams


@dataclass(frozen=True)
class World:
    """The truth where it differs from what the plan assumed (None: as planned), for campaigns
    that fly one plan in many worlds: the wind (NED, m/s) on the carriers and the load, the
    load's mass (kg) and attachment points (load FRD, m), the lines' axial stiffness (N/m), the
    seed of the sensors' noise, the model error and the turbulence, and the sensors
    (carriers.sensing.SensorConfig), model error (carriers.model_error.ModelErrorConfig) and air
    (physics.air.AirConfig) themselves (None: the mission's), and the carriers' guidance
    (carriers.autopilot.fixed_wing.GUIDANCES; None: the designed one)."""

    wind_ned_mps: tuple[float, float, float] | None = None
    load_mass_kg: float | None = None
    attachments_frd_m: tuple[tuple[float, float, float], ...] | None = None
    stiffness_n_per_m: float | None = None
    seed: int | None = None
    sensors: object | None = None
    model_error: object | None = None
    air: object | None = None
    guidance: str | None = None

    def mission(self, m: Mission) -> Mission:
        """m with this world's sensors, model error and air where it gives them."""
        changes = {k: getattr(self, k) for k in ("sensors", "model_error", "air") if getattr(self, k) is not None}
        return dataclasses.replace(m, **changes) if changes else m


def team_carriers(m: Mission, orbit, kind: str = "jsbsim", wind_ned_mps=None, seed: int | None = None,
                  dialect: str = "generic", guidance: str = "designed") -> list:
    """The mission's carriers as a flight flies them: its sensors, model error and air (seeded
    by `seed`, default the mission's; the flight's one turbulence field, sim.air.flight_air, which
    team_load_sim builds the same from the same seed), in the given steady wind (default the mission's), each
    told the pull its plan puts on it (its load cell's direction, or the whole pull without one),
    their autopilots flying the semantics of the flight stack `dialect` (mavlink/dialects.py) with
    the guidance `guidance` (GUIDANCES: "designed", or "legacy" for comparison)."""
    wind = np.asarray(m.wind_ned_mps if wind_ned_mps is None else wind_ned_mps, float)
    seed = m.seed if seed is None else seed
    carriers = make_carriers(kind, m.n, model=m.aircraft.model, origin=m.origin, wind_ned_mps=wind, sensors=m.sensors,
                             model_error=m.model_error, seed=seed, air=m.air,
                             autopilot={**GUIDANCES[guidance], **autopilot_fields(get_dialect(dialect))},
                             flight_air=flight_air(m.air, wind, getattr(orbit, "hold", orbit), seed))  # a route's air: its first hold's
    pull = PlannedPull(orbit)
    for i, c in enumerate(carriers):
        c.set_planned_pull(pull.of(i))
    return carriers


def team_load_sim(m: Mission, orbit, dt_s: float, world: World | None = None, wind_ned_mps=None, seed: int | None = None,
                  duration_s: float = 3600.0) -> LoadSim:
    """The load and its lines as a flight simulates them, the world's truth (World: the true
    attachments, stiffness and mass) in place of the plan's, in the flight's one air (the field
    team_carriers' carriers fly through; the independent model: the load's own generator over
    duration_s)."""
    w = world or World()
    wind = np.asarray(m.wind_ned_mps if wind_ned_mps is None else wind_ned_mps, float)
    b_true = orbit.b_frd_m if w.attachments_frd_m is None else np.asarray(w.attachments_frd_m, float)
    cables = orbit.cables if w.stiffness_n_per_m is None else dataclasses.replace(orbit.cables, stiffness_n_per_m=float(w.stiffness_n_per_m))
    load = LoadParams.of(m.load)
    if w.load_mass_kg is not None:
        load = dataclasses.replace(load, mass_kg=float(w.load_mass_kg))
    lines = None if orbit.line is None else orbit.line.lines
    if lines is not None and w.stiffness_n_per_m is not None:
        # a line of another stiffness than planned: its elastic is that much stiffer (the
        # line's own compliance, a few percent of the whole, kept)
        scale = float(w.stiffness_n_per_m) / orbit.cables.stiffness_n_per_m
        lines = dataclasses.replace(lines, elastic=dataclasses.replace(lines.elastic, stiffness_length_n=lines.elastic.stiffness_length_n * scale))
    seed = m.seed if seed is None else seed
    air = flight_air(m.air, wind, orbit, seed)
    load_air = None
    if not air.one_field:  # the independent model: the load's own generator, at its height, of the flight's intensity
        load_air = LoadAir(dataclasses.replace(m.air, turbulence=air.turbulence), wind, -float(orbit.load_pos_ned_m[2]), seed,
                           0.0, duration_s + 1.0)
    return LoadSim(load, b_true, cables, dt_s, wind, lines=lines, load_air=load_air, air_field=air)


def sample_load(sensor: LoadSensor, rec: StepRecord) -> None:
    """Give the load's sensor the true state of the step rec when it is due a sample (the
    sensor keeps its own rate)."""
    ld = rec.load
    if rec.time_s + 1e-9 >= sensor.next_s:
        R = quat_to_R(ld.quat_wxyz)
        sensor.sample(rec.time_s, ld.pos_ned_m, ld.vel_ned_mps, R, R @ ld.omega_frd_rps)


def load_node_observer(plan: Plan, sensor: LoadSensor, pub: LoadPublisher, node: LoadNode | None = None,
                       down: tuple[float, float] | None = None):
    """The load's own node as an observer: its sensor sampled from the true state every step (at
    its own rate and latency), what it delivers sent on the team's load link (node; None: no load
    controller listens) and published to ground stations as the node measured it, with its errors
    from the load's goal (the held pose, or where the route has it); the truth stays in the
    flight's log. down: the load link is dead in that window (fault injection)."""
    R_goal = plan.orbit.R_ned_from_frd

    def observe(rec: StepRecord) -> None:
        sample_load(sensor, rec)
        for r in sensor.delivered(rec.time_s):
            if node is not None and not (down is not None and down[0] <= rec.time_s < down[1]):
                node.send(rec.time_s, r.valid_s, r.pos_ned_m, r.vel_ned_mps, R_to_quat(r.R_ned_from_frd), r.omega_ned_rps)
            if r.valid_s + 1e-9 >= pub.next_s:
                goal = plan.load_goal_ned_m(np.array([r.valid_s]))[0]
                pub.publish(r.valid_s, r.pos_ned_m, r.vel_ned_mps, R_to_euler(r.R_ned_from_frd),
                            float(np.linalg.norm(r.pos_ned_m - goal)), rotation_angle_deg(r.R_ned_from_frd, R_goal))
    return observe


def failsafe_config(plan: Plan) -> FailsafeConfig:
    """The mission's failsafe, with the descent "floor" worked out from the plan: as far as the
    lowest point of any carrier's orbit stays 2 m above the altitude floor."""
    fs = plan.mission.flight.failsafe
    depth = fs.descent_m
    if depth == "floor":
        lowest = float(np.min(plan.report.extremes["altitude_agl_min_m"]))
        depth = max(0.0, lowest - plan.mission.aircraft.altitude_min_agl_m - 2.0)
    return FailsafeConfig(takeover_s=fs.takeover_s, hold_s=fs.hold_s, descent_m=float(depth), descent_mps=fs.descent_mps)
