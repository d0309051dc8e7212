"""The one simulation loop: a fleet of carriers (any hosting) pulling a rigid load on cables.

    states = fleet.reset(planned hook states, cable forces)      # once
    every step: fleet.step(t, cable forces) -> states -> load.advance(states) -> record, observers

The same loop runs the in-process flights (sim.fleet.LocalFleet, tests and benchmarks) and the
MAVLink flights of `nonstop-mav fly` (flight.host.MavlinkFleet). Observers see every step
(progress lines, the load's telemetry); Ctrl-C ends the loop with the log kept.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..carriers.base import TargetSource
from ..physics.rotations import R_to_quat, quat_to_R, rotation_angle_deg
from ..planner.kinematics import Orbit
from .fleet import Fleet
from .load import LoadSim, StepRecord
from .log import FlightLog, Recorder
from .rigid import LoadParams, LoadState

Observer = Callable[[StepRecord], None]


@dataclass(frozen=True)
class Start:
    """Where a flight starts (SI, NED): time_s, the load's state, and every hook's position,
    velocity and acceleration (n, 3) that the carriers start out flying."""

    time_s: float
    load: LoadState
    hook_pos_ned_m: np.ndarray
    hook_vel_ned_mps: np.ndarray
    hook_acc_ned_mps2: np.ndarray


def planned_start(orbit: Orbit, time_s: float = 0.0) -> Start:
    """The planned state at time_s: the load at rest at its held pose, every hook on its orbit.

    With a plan that includes the stretch the cables then carry the planned tension; a plan that
    ignores it (the paper's) starts its cables at the planned length instead.
    """
    pos, vel, acc = orbit.targets(np.array([time_s]))
    held = LoadState(orbit.load_pos_ned_m.copy(), np.zeros(3), R_to_quat(orbit.R_ned_from_frd), np.zeros(3))
    return Start(time_s, held, pos[0], vel[0], acc[0])


def simulate(fleet: Fleet, load_sim: LoadSim, start: Start, duration_s: float, *, targets: TargetSource | None = None,
             observers: tuple[Observer, ...] = (), stop: Callable[[], bool] | None = None) -> FlightLog:
    """Fly `fleet` with the load for duration_s from `start`; the log, with `targets` (the plan)
    beside the flown hooks. stop() True, or Ctrl-C, ends the flight early (log.interrupted)."""
    forces = load_sim.hook_forces_at(start.load, start.hook_pos_ned_m, start.hook_vel_ned_mps, start.hook_acc_ned_mps2)
    states = fleet.reset(start.hook_pos_ned_m, start.hook_vel_ned_mps, start.hook_acc_ned_mps2, forces, start.time_s)
    rec = load_sim.start(start.load, start.time_s, states, start.hook_acc_ned_mps2)
    recorder = Recorder()
    recorder.add(rec)
    interrupted = False
    try:
        with _interrupts_between_steps() as pending:
            for _ in range(int(round(duration_s / load_sim.dt_s))):
                rec = load_sim.advance(fleet.step(load_sim.time_s, load_sim.hook_forces()))
                recorder.add(rec)
                for observe in observers:
                    observe(rec)
                if pending or (stop is not None and stop()):
                    interrupted = True
                    break
    except KeyboardInterrupt:  # a SIGINT handler not ours to take over
        interrupted = True
    ev = load_sim.events
    return recorder.log(ev.slack_events, ev.retension_events, targets, interrupted)


@contextlib.contextmanager
def _interrupts_between_steps():
    """Ctrl-C ends the loop after the step it arrives in, never inside one: a KeyboardInterrupt
    raised mid-step skipped the step's later observers and, inside the recorder, left its
    columns of unequal lengths (the likely cause of a CI run whose interrupted `fly` exited 1,
    not 130). Yields a list that is non-empty once the signal came. Only the main thread's
    default handler is taken over."""
    pending: list[int] = []
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield pending
        return
    signal.signal(signal.SIGINT, lambda signum, frame: pending.append(signum))
    try:
        yield pending
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def simulate_orbit(orbit: Orbit, load: LoadParams, fleet: Fleet, duration_s: float, *, substeps: int | None = None,
                   observers: tuple[Observer, ...] = ()) -> FlightLog:
    """Fly `orbit` from its planned start with an in-process fleet and the orbit's cables.

    substeps None: auto_substeps (converged: halving h changes nothing that matters, see tests).
    """
    load_sim = LoadSim(load, orbit.b_frd_m, orbit.cables, fleet.dt_s, orbit.wind_ned_mps, substeps,
                       lines=None if orbit.line is None else orbit.line.lines)
    return simulate(fleet, load_sim, planned_start(orbit), duration_s, targets=orbit, observers=observers)


class Progress:
    """An observer that prints one line every `every_s` simulated seconds: time, real-time
    factor, the smallest airspeed margin so far, the load's errors and the carriers' modes."""

    def __init__(self, orbit: Orbit, airspeed_min_mps: float, every_s: float = 5.0, say=None, goal=None):
        """goal(t) -> (3,): where the load should be at t (NED m; None: the orbit's held position)."""
        self.orbit, self.vmin, self.every_s, self.goal = orbit, airspeed_min_mps, every_s, goal
        self.say = say or (lambda s: print(s, file=sys.stderr, flush=True))
        self.next_s = every_s
        self.margin = np.inf
        self.t0_wall: float | None = None

    def __call__(self, rec: StepRecord) -> None:
        if self.t0_wall is None:
            self.t0_wall = time.perf_counter() - 1e-9
        self.margin = min(self.margin, min(st.airspeed_mps for st in rec.carriers) - self.vmin)
        if rec.time_s < self.next_s:
            return
        self.next_s += self.every_s
        ld = rec.load
        goal = self.orbit.load_pos_ned_m if self.goal is None else self.goal(rec.time_s)
        pos_err = float(np.linalg.norm(ld.pos_ned_m - goal))
        att_err = rotation_angle_deg(quat_to_R(ld.quat_wxyz), self.orbit.R_ned_from_frd)
        rtf = rec.time_s / (time.perf_counter() - self.t0_wall)
        self.say(f"t = {rec.time_s:7.1f} s  {rtf:6.1f}x real time  airspeed margin {self.margin:5.2f} m/s  "
                 f"load error {pos_err:6.3f} m {att_err:5.2f} deg  modes {','.join(st.mode[:3] for st in rec.carriers)}")
