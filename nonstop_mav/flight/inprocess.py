"""Flights without MAVLink: the mission's carriers, load and lines in one process, for experiments
that script the flight (the load loop's identification and step responses).

The same carriers and load simulation as `fly` (team.team_carriers, team.team_load_sim), flying a
TargetSource directly; with a load controller, it is fed by the load's own GNSS/INS
(the mission's load_sensors: rate, latency, noise) as the streamer's is over the load's link,
and the carriers take their setpoints from it every setpoint_period_s (what the streamer knows
when it sends). `fly` remains the tool: the MAVLink path, the tlog, the status.
"""

from __future__ import annotations

from typing import Callable

from ..carriers.base import TargetSource
from ..carriers.sensing import LoadSensor
from ..control.load import LoadController
from ..mission import Mission
from ..planner.kinematics import Orbit
from ..sim.fleet import LocalFleet
from ..sim.load import LoadSim, StepRecord
from ..sim.log import FlightLog
from ..sim.loop import planned_start, simulate
from .team import sample_load, team_carriers, team_load_sim


def fly_in_process(m: Mission, orbit: Orbit, duration_s: float, *, targets: TargetSource | None = None,
                   controller: LoadController | None = None, on_step: Callable[[StepRecord, LoadSim], None] | None = None,
                   seed: int | None = None, setpoint_period_s: float = 0.1, kind: str = "jsbsim", route=None) -> FlightLog:
    """Fly `orbit` for duration_s from its planned start: the carriers after `targets` (default
    the controller, else the orbit), the controller (if any) observing the load's sensor, and
    on_step(record, load_sim) after every step (scripted events: a new goal, a heavier load);
    kind: the carriers (carriers.factory.CARRIER_KINDS; "kinematic" tracks perfectly); route: the
    planner.route.RoutePlan flown instead of the orbit (its first hold)."""
    plan = orbit if route is None else route
    seed = m.seed if seed is None else seed
    fleet = LocalFleet(team_carriers(m, plan, kind, seed=seed), targets or controller or plan)
    fleet.BLOCK = max(1, int(round(setpoint_period_s / fleet.dt_s)))
    load_sim = team_load_sim(m, orbit, fleet.dt_s, seed=seed, duration_s=duration_s)
    observers = []
    if on_step is not None:
        observers.append(lambda rec: on_step(rec, load_sim))
    if controller is not None:
        sensor = LoadSensor(m.load_sensors, seed)

        def observe(rec: StepRecord) -> None:
            sample_load(sensor, rec)
            for r in sensor.delivered(rec.time_s):
                controller.observe(r.valid_s, r.pos_ned_m, r.R_ned_from_frd, r.vel_ned_mps, r.omega_ned_rps)

        observers.append(observe)
    return simulate(fleet, load_sim, planned_start(orbit), duration_s, targets=plan, observers=tuple(observers))
