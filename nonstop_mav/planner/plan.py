"""Plans: a mission with its designed orbit and the certified checks of that orbit."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..mission import Mission
from ..paper.geometry import Lemma1Warning, make_grasp
from ..paper.verify import Problem1Report, verify_forces
from .air_response import AirPrediction, predict
from .constraints import ConstraintReport, check_mission_orbit
from .designer import Design, design, held_wrench
from .kinematics import Orbit
from .stiffness import Sensitivity, pose_sensitivity


@dataclass(frozen=True)
class Plan:
    """A mission and its orbit, with the certified checks of that orbit."""

    mission: Mission
    method: str
    orbit: Orbit
    report: ConstraintReport
    problem1: Problem1Report
    sensitivity: Sensitivity
    plan_time_s: float | None = 0.0  # the design's wall time; None for a plan read from its file (a file keeps no timing)
    info: dict | None = None
    route: Any = None  # planner.route.RoutePlan when the mission has a route (orbit: its first hold)

    @property
    def air(self) -> AirPrediction:
        """The load's predicted errors in the mission's air (planner.air_response; the orbit's,
        a route's first hold)."""
        cached = self.__dict__.get("_air")
        if cached is None:
            cached = predict(self.mission, self.orbit)
            object.__setattr__(self, "_air", cached)
        return cached

    @property
    def holds_in_air(self) -> bool:
        """Flyable, and the load predicted inside flight.safety with margin in the mission's air."""
        return self.feasible and self.air.within

    @property
    def feasible(self) -> bool:
        ok = self.report.feasible and self.problem1.solves(wrench_rtol=1e-9)
        return ok and (self.route is None or self.route.feasible)

    @property
    def targets(self):
        """What the team flies (a TargetSource with the Orbit's reading side): the route, or the orbit."""
        return self.orbit if self.route is None else self.route

    def load_goal_ned_m(self, t_s: np.ndarray) -> np.ndarray:
        """Where the load is meant to be at times t_s (T, 3), NED m."""
        t = np.asarray(t_s, float)
        if self.route is None:
            return np.tile(self.orbit.load_pos_ned_m, (len(t), 1))
        return self.route.load_goal_ned_m(t)


def checked_plan(m: Mission, method: str, orbit: Orbit, report: ConstraintReport | None = None,
                 plan_time_s: float | None = 0.0, info: dict | None = None) -> Plan:
    """A Plan of `orbit` with every check: the flight constraints (certified, unless the
    designer's report is passed), the paper's Problem 1 conditions and the load's sensitivity."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", Lemma1Warning)
        grasp = make_grasp(m.load.attachments_frd_m)
    w = held_wrench(m)
    if report is None:
        report = check_mission_orbit(orbit, m)
    p1 = verify_forces(grasp, w, orbit.force)
    sens = pose_sensitivity(orbit, m.load.mass_kg, m.load.inertia_kgm2)
    return Plan(m, method, orbit, report, p1, sens, plan_time_s, info)


def make_plan(m: Mission, progress=None, warm: Orbit | None = None) -> Plan:
    """Design the mission's orbit with its method and check it (progress(str): long searches'
    news; warm: search next to this orbit; see designer.design_fixed_wing)."""
    d: Design = design(m, progress, warm)
    return checked_plan(m, d.method, d.orbit, d.report, d.plan_time_s, d.info)
