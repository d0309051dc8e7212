"""The streamer's own process: it streams the orbit of the plan the flight hands it.

Plans are the planner's and the streamer is the MAVLink layer's, which knows none: this is
where the two meet (the orbit is the streamer's TargetSource, the team's safe action its
LoweredTargets). The process ends with the flight: when told to, when its parent dies (Linux:
the kernel's parent-death signal; elsewhere a check of its parent's id), when the flight's
process is gone, and on SIGTERM (its report still sent if it can be within TERM_GRACE_S: a
batch system or `timeout` signals the whole group, and the flight waits for it). Its parent is
the flight (spawn) or multiprocessing's fork server (forkserver), which exits once the flight
and every child it forked have.
"""

from __future__ import annotations

import ctypes
import dataclasses
import os
import resource
import select
import signal
import sys
import threading

from ..carriers.companion import FailsafeConfig, LoweredTargets
from ..carriers.jsbsim_carrier import airframe_model, default_autopilot_config
from ..control.load import ROUTE_LEARNING_GAIN, LoadControlConfig, LoadController
from ..control.stack import CompanionGuidance, PathPhaseHold
from ..control.wind import WindWatch, WindWatchConfig
from ..mavlink.dialects import autopilot_fields
from ..mavlink.dialects import dialect as get_dialect
from ..mavlink.streamer import StreamReport, Streamer, StreamerConfig
from ..planner.lines import PlannedPull

_PR_SET_PDEATHSIG = 1
TERM_GRACE_S = 3.0  # after SIGTERM, the time the streamer has to stop and send its report before it exits anyway


def _die_with_parent() -> None:
    """Ask the kernel to SIGTERM this process when its parent dies (Linux only)."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
        except (OSError, AttributeError):
            pass


class _Stop:
    """is_set(): the flight said stop, SIGTERM came, the parent is gone (this process was
    re-parented), or the flight's process is gone. The last matters under the fork server: it is
    this process's parent, and it lives on while this process does (each child holds the
    server's liveness pipe), so a streamer whose flight was killed in lockstep, its vehicles'
    clock stopped, streamed on for ever and kept the server alive (seen with a killed sweep
    worker)."""

    def __init__(self, event, parent_pid: int, owner_pid: int | None = None):
        self.event, self.parent_pid = event, parent_pid
        self.terminated = False
        self.owner_pid = owner_pid
        self.owner_fd = None  # a pidfd: readable once the owner has exited (no pid reuse to fear)
        if owner_pid is not None and hasattr(os, "pidfd_open"):
            try:
                self.owner_fd = os.pidfd_open(owner_pid)
            except ProcessLookupError:
                self.terminated = True
            except OSError:  # a kernel without pidfds: its pid is polled instead
                pass

    def owner_gone(self) -> bool:
        if self.owner_fd is not None:
            return bool(select.select([self.owner_fd], [], [], 0)[0])
        if self.owner_pid is None:
            return False
        try:
            os.kill(self.owner_pid, 0)
        except ProcessLookupError:
            return True
        except PermissionError:
            pass
        return False

    def is_set(self) -> bool:
        return self.terminated or self.event.is_set() or os.getppid() != self.parent_pid or self.owner_gone()

    def on_sigterm(self, *_) -> None:
        """Stop streaming and send the report; exit 143 regardless once TERM_GRACE_S has passed
        (a streamer still connecting does not look at the flag)."""
        if not self.terminated:
            self.terminated = True
            timer = threading.Timer(TERM_GRACE_S, os._exit, args=(143,))
            timer.daemon = True  # a streamer that finishes first exits at once
            timer.start()


def team_streamer(plan, cfg: StreamerConfig, failsafe: FailsafeConfig | None, log=None) -> Streamer:
    """A streamer of the plan's orbit that follows a carrier it loses into the team's safe action
    (failsafe None: no companions, no safe action), with the load controller when the config
    has a load link (its moves held inside the plan's tracking budget along each cable)."""
    safe = None
    if failsafe is not None:
        def safe(t0, orbit=plan.targets, fs=failsafe):
            return LoweredTargets(orbit, t0, fs.descent_m, fs.descent_mps)
    control = None
    if cfg.load_endpoint is not None:
        ac = plan.mission.aircraft
        cfg_lc = LoadControlConfig() if plan.route is None else LoadControlConfig(learning_gain=ROUTE_LEARNING_GAIN)
        control = LoadController(plan.targets, cfg_lc, limit_m=plan.mission.design.tracking_budget.along_cable_m,
                                 tension_range_n=(ac.tension_min_n, ac.tension_max_n))
    watch = None
    if cfg.wind_replan:
        watch = WindWatch(plan, WindWatchConfig(planning_budget_s=cfg.wind_budget_s), log=log or (lambda s: print(s, file=sys.stderr, flush=True)))
    return Streamer(plan.targets, plan.mission.origin, cfg, log=log, safe_action=safe, load_control=control,
                    stack=stack_adapters(plan, cfg.dialect), wind_watch=watch)


def stack_adapters(plan, dialect: str) -> list | None:
    """What the streamer adds per carrier for the flight stack (control/stack.py): PX4's phase
    hold, ArduPlane's companion guidance (with the carrier's airframe model and limits, the
    plan's wind and line pulls); None for the generic vehicle."""
    m = plan.mission
    if dialect == "generic":
        return None
    airframe, fig = airframe_model(m.aircraft.model)
    cfg = dataclasses.replace(default_autopilot_config(fig), **autopilot_fields(get_dialect(dialect)))
    if dialect == "px4":  # trims inside the mission's airspeed band as well as the airframe's
        band = (max(cfg.airspeed_min_mps, m.aircraft.airspeed_min_mps), min(cfg.airspeed_max_mps, m.aircraft.airspeed_max_mps))
        return [PathPhaseHold(m.wind_ned_mps, band, plan.orbit.time_law.period_s) for _ in range(plan.orbit.n)]
    pull = PlannedPull(plan.orbit)
    return [CompanionGuidance(airframe, cfg, m.wind_ned_mps, pull.of(i), m.origin.alt_m) for i in range(plan.orbit.n)]


def run_streamer_process(plan, cfg: StreamerConfig, result_queue, stop_event, failsafe: FailsafeConfig | None = None,
                         ready_event=None, quiet: bool = False, owner_pid: int | None = None) -> None:
    """Entry point of the streamer process; its report goes back on result_queue.

    plan: the Plan flown, pickled across by multiprocessing (about 20 kB for n5). Reading back
    the plan.json the flight writes would give the same plan bit for bit, but it solves the
    lines again and checks the orbit: 0.24 s of every flight's start-up, spent while the
    carriers wait for control.

    Ctrl-C reaches the whole process group; the flight decides, and stops this process through
    stop_event, so the report still comes back. failsafe: the companions' rule, which the
    streamer follows when it loses a carrier (None: no companions). quiet: no lines on stderr
    (what it saw is in its report all the same). owner_pid: the flight's process, whose end
    ends this one (None: only the parent is watched).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    stop = _Stop(stop_event, os.getppid(), owner_pid)
    signal.signal(signal.SIGTERM, stop.on_sigterm)
    _die_with_parent()
    try:
        s = team_streamer(plan, cfg, failsafe, log=(lambda line: None) if quiet else None)
        if ready_event is not None:
            ready_event.set()
        rep = s.run(stop)
    except Exception as e:  # noqa: BLE001 - the parent reports it as the run's status
        rep = StreamReport(status=f"streamer failed: {type(e).__name__}: {e}")
    use = resource.getrusage(resource.RUSAGE_SELF)
    rep.cpu_s = use.ru_utime + use.ru_stime  # this process's whole life, start-up included
    result_queue.put(rep.__dict__)
