"""`nonstop-mav fly`: the whole chain over real UDP sockets.

This process runs the one simulation loop (sim.loop.simulate) with a MavlinkFleet: the load,
the cables and the carriers (JSBSim or ideal), each carrier with its companion computer behind a
MAVLink bridge on 127.0.0.1, and the load's publisher; a second process runs the streamer, which
knows the vehicles only by their connection strings. Every link is signed with the team's key
unless signing is off. Clocks:

- wall clock (speedup X, 1 = real time): the simulation keeps pace with the wall clock and
  carriers apply setpoints as they arrive;
- lockstep: as fast as the CPU allows and deterministic: before each step the simulation waits
  until every carrier holds the setpoint of that instant (a carrier whose link has died is not
  waited for beyond a second of wall time; its companion flies on).

The flight starts once every carrier is armed in OFFBOARD with its first setpoint. The flight
watches its streamer: a streamer that dies or falls silent is reported within 2 s (the
companions fly the plan meanwhile). Ctrl-C and SIGTERM stop the run cleanly; the logs written so
far are kept and the streamer is stopped with the flight.

The team's pieces (carriers, load, observers) are flight/team.py's; the summary and its status
(ok, degraded, lost) flight/status.py's.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing as mp
import os
import queue
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import InputError
from ..carriers.sensing import LoadSensor
from ..control.load import LoadControlConfig
from ..mavlink.load_link import LoadNode, LoadPublisher
from ..mavlink.conventions import default_endpoints
from ..mavlink.signing import new_key, read_key, write_key
from ..mavlink.dialects import dialect as get_dialect
from ..mavlink.streamer import StreamerConfig
from ..mavlink.udp import LinkImpairment, UdpSocket
from ..mission import Mission
from ..planner.plan import Plan
from ..planner.plan_file import save_plan
from ..plots import plot_flight
from ..sim.load import StepRecord
from ..sim.log import FlightLog, write_csv
from ..sim.loop import Progress, planned_start, simulate
from .host import FlightAborted, MavlinkFleet, bind_ports, ports_taken
from .status import _summary, load_reference
from .streamer_process import run_streamer_process
from .team import World, failsafe_config, load_node_observer, team_carriers, team_load_sim


STREAMER_SILENT_S = 1.5
"""A streamer not heard by any carrier for this long (wall clock) is reported as silent (checked
four times a second: within 1.75 s)."""


@dataclass
class LinkSpec:
    """A degraded radio on every carrier's link, on purpose (mavlink.udp.LinkImpairment)."""

    loss: float = 0.0
    burst_s: float = 0.0
    burst_rate_hz: float = 0.0
    latency_s: float = 0.0
    seed: int = 0


@dataclass
class FlyOptions:
    duration_s: float | None = None  # None: the mission's flight.duration_s
    speedup: float = 1.0
    lockstep: bool = False
    carriers: str = "jsbsim"  # or "ideal", "kinematic"
    dialect: str = "mission"  # "mission": flight.dialect; or "generic", "px4", "ardupilot"
    frame: str = "local"  # setpoint message: local (LOCAL_NED) or global (GLOBAL_INT)
    gcs: str | None = "mission"  # "mission": the mission's flight.gcs; None: off
    out: Path = Path("out")
    progress: bool = True
    signing: str = "mission"  # "mission": flight.signing; "off"; "auto"; or a key file
    link: LinkSpec = field(default_factory=LinkSpec)
    endpoints: list[str] | None = None  # override the mission's flight.carriers
    streamer_endpoints: list[str] | None = None  # where the streamer connects (default: endpoints), e.g. a radio relay
    link_down: dict[int, float | tuple[float, float]] = field(default_factory=dict)  # fault injection: carrier -> sim time (or (down, up))
    stop_sending: dict[int, float] = field(default_factory=dict)  # fault injection in the streamer
    connect_timeout_s: float = 30.0
    world: World = field(default_factory=World)
    load_control: str = "mission"  # "on", "off", or "mission": the mission's load_control
    load_link_down: tuple[float, float] | None = None  # fault injection: the load's link dead from, until (sim s)
    free_ports: bool = False  # the simulated carriers take any free ports (many flights on one host)
    streamer_log: bool = True  # the streamer's lines on stderr (a campaign's runs keep quiet)
    products: bool = True  # flight.csv and flight.png (a campaign run whose files are not kept skips them)
    on_log: Callable[[FlightLog], None] | None = None  # handed the flight's log (benchmarks that need every step)
    wind_replan: bool = False  # the streamer watches the wind and moves the team to a plan for a new one (control/wind.py)
    wind_budget_s: float = 8.0  # the flight time a replan has from its decision to its transition (the planning must fit)


STREAM_RATE_MIN_HZ = {"px4": 2.0, "ardupilot": 1.0}
"""The slowest setpoint stream each stack flies: PX4 takes OFFBOARD only from a stream of 2 Hz or
more (its offboard 'proof of life'); ArduPlane's attitude targets lapse after GUIDED_TIMEOUT."""


def load_control_on(m: Mission, opts: "FlyOptions") -> bool:
    """Whether the flight flies the load controller: --load-control, else the mission's load_control."""
    return m.load_control if opts.load_control == "mission" else opts.load_control == "on"


def flight_dialect(m: Mission, opts: "FlyOptions") -> str:
    """The dialect a flight flies (--dialect, else flight.dialect), checked against its carriers
    and setpoint rate, and a route against what flies one (the generic vehicle): InputError
    naming the option or field otherwise."""
    d = m.flight.dialect if opts.dialect == "mission" else opts.dialect
    source = f"--dialect {d}" if opts.dialect != "mission" else f"flight.dialect: {d}"
    get_dialect(d)
    if d != "generic" and opts.carriers != "jsbsim":
        raise InputError(f"{source}: only the jsbsim carriers have an autopilot to fly it (--carriers {opts.carriers})")
    if m.route is not None and d != "generic":
        raise InputError(f"{source}: a route is flown by the generic vehicle only (the stacks' adapters hold one orbit)")
    if opts.wind_replan and (m.route is not None or d != "generic"):
        why = "a route" if m.route is not None else f"the {d} dialect (its adapters hold one orbit's wind)"
        raise InputError(f"--wind-replan: replans one held orbit flown by the generic vehicle, not {why}")
    stale = LoadControlConfig.stale_s
    if load_control_on(m, opts) and m.load_sensors.rate_hz * stale < 1.0:
        raise InputError(f"load_sensors.rate_hz: the load controller fades a measurement older than {stale:g} s, so it needs "
                         f"{1.0 / stale:g} Hz or more, got {m.load_sensors.rate_hz:g}")
    low = STREAM_RATE_MIN_HZ.get(d)
    if low is not None and m.flight.setpoint_rate_hz < low:
        raise InputError(f"flight.setpoint_rate_hz: {source} needs a setpoint stream of at least {low:g} Hz, "
                         f"got {m.flight.setpoint_rate_hz:g}")
    return d


def flight_duration_s(plan: Plan, duration_s: float | None) -> float:
    """How long a flight or stream runs: duration_s (--duration) if given, else the mission's
    flight.duration_s, which for a route with none written is the route's own length."""
    if duration_s is not None:
        return float(duration_s)
    written = isinstance(plan.mission.source.get("flight"), dict) and "duration_s" in plan.mission.source["flight"]
    if plan.route is not None and not written:
        return float(math.ceil(plan.route.duration_s))
    return float(plan.mission.flight.duration_s)


class StreamerWatch:
    """An observer that checks the streamer four times a wall second: a process that died, or a
    controller no carrier has heard for STREAMER_SILENT_S, is reported (once per episode)."""

    def __init__(self, proc, fleet: MavlinkFleet, say):
        self.proc, self.fleet, self.say = proc, fleet, say
        self.events: list[dict] = []
        self.dead = False
        self.silent = False
        self._next = 0.0

    def __call__(self, rec: StepRecord) -> None:
        w = time.perf_counter()
        if w < self._next:
            return
        self._next = w + 0.25
        if not self.dead and not self.proc.is_alive():
            self.dead = True
            self._event("streamer died", rec.time_s)
        gap = self.fleet.controller_silent_s()
        if gap is not None and gap > STREAMER_SILENT_S and not self.silent:
            self.silent = True
            self._event(f"streamer silent for {gap:.1f} s", rec.time_s)
        elif gap is not None and gap < 0.5 and self.silent:
            self.silent = False
            self._event("streamer heard again", rec.time_s)

    def _event(self, what: str, t: float) -> None:
        self.events.append({"event": what, "sim_time_s": round(t, 3), "wall_time_s": round(time.perf_counter(), 3)})
        self.say(f"fly: {what} (t = {t:.1f} s)")


def team_key(m: Mission, opts: FlyOptions, out: Path) -> tuple[bytes | None, str]:
    """The team's signing key and where it came from: a key file, a new key written to
    out/team.key for this flight, or None (signing off)."""
    choice = m.flight.signing if opts.signing == "mission" else opts.signing
    if choice == "off":
        return None, "off"
    if choice == "auto":
        path = out / "team.key"
        path.unlink(missing_ok=True)
        passphrase, key = new_key()
        write_key(path, passphrase)
        return key, str(path)
    return read_key(choice), choice


def streamer_context():
    """How the streamer's process starts: forked from multiprocessing's fork server, which has
    imported the package once (a campaign worker flies hundreds of flights, and a fresh
    interpreter importing numpy, scipy and pymavlink costs about a CPU second each); spawned
    where there is no fork server. Never a plain fork: the flight's process has threads."""
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        # Every child runs the main script's imports again (CPython 3.11's fork server ignores
        # "__main__" in this list). The console script's are the CLI's, which import everything,
        # matplotlib and JSBSim included: a third of a CPU second per flight, unless the server
        # has imported them already.
        ctx.set_forkserver_preload(["nonstop_mav.cli"])
        return ctx
    return mp.get_context("spawn")


def start_fork_server() -> bool:
    """Have the streamer's fork server running (started now if it is not: it imports the
    package, 0.86 s here); False where there is none (spawn). A process forked from it has no
    handle on it: called there, it starts that process's own server."""
    ctx = streamer_context()
    if ctx.get_start_method() != "forkserver":
        return False
    p = ctx.Process(target=os.getpid)
    p.start()
    p.join()
    return True


def fly(plan: Plan, opts: FlyOptions, log=None) -> dict:
    """Fly a plan over MAVLink; returns the summary (the `fly --json` object)."""
    say = log or (lambda s: print(s, file=sys.stderr, flush=True))
    m = opts.world.mission(plan.mission)  # the world flown: a campaign run's sensors, model error, air
    orbit = plan.orbit  # the lines, attachments and start (a route's first hold)
    flown = plan.targets  # what the team flies: the orbit, or the route
    n = orbit.n
    duration = flight_duration_s(plan, opts.duration_s)
    rate = m.flight.setpoint_rate_hz
    free = opts.free_ports
    if not free:
        endpoints = list(opts.endpoints or m.flight.carriers or default_endpoints(n))
        if len(endpoints) != n:
            raise InputError(f"flight.carriers: {len(endpoints)} endpoints for {n} carriers")
        ports = bind_ports(endpoints)
        taken = [] if opts.endpoints or m.flight.carriers else ports_taken(ports)
        if taken:  # the default ports, held by another flight on this machine: fly on free ones (ports a mission names stay its own)
            free = True
            say(f"nonstop-mav: warning: the default carrier ports {ports[0]}-{ports[-1]} are taken (another flight on this "
                f"machine?): the carriers listen on free ports, in the summary's carrier_endpoints; both flights' telemetry "
                f"goes to the same ground station port unless --gcs says otherwise")
    if free:
        ports = [0] * n  # bound by the fleet below; the streamer is told the ports it got
    gcs_spec = m.flight.gcs if opts.gcs == "mission" else opts.gcs
    w = opts.world
    wind = np.asarray(w.wind_ned_mps if w.wind_ned_mps is not None else m.wind_ned_mps, float)
    # the carriers first: a model JSBSim cannot load stops the flight before anything is written
    seed = m.seed if w.seed is None else int(w.seed)
    dialect = flight_dialect(m, opts)
    load_control = load_control_on(m, opts)
    carriers = team_carriers(m, flown, opts.carriers, wind, seed, dialect, w.guidance or "designed")
    out = Path(opts.out)
    existed = {p.name for p in out.iterdir()} if out.is_dir() else None
    out.mkdir(parents=True, exist_ok=True)
    key, key_source = team_key(m, opts, out)
    plan_path = out / "plan.json"
    save_plan(plan, plan_path)
    failsafe = failsafe_config(plan)

    ln = opts.link
    impair = None
    if ln.loss > 0 or ln.burst_s > 0 or ln.latency_s > 0:
        def impair(i):
            return LinkImpairment(ln.loss, ln.burst_s, ln.burst_rate_hz, ln.latency_s, seed=ln.seed * 1000 + i)
    params = {"NAV_FS_TAKEOVER": failsafe.takeover_s, "NAV_FS_HOLD": failsafe.hold_s,
              "NAV_FS_DESCENT": failsafe.descent_m, "NAV_FS_DESC_RATE": failsafe.descent_mps}
    try:
        fleet = MavlinkFleet(carriers, ports, m.origin, gcs_spec, str(out / "flight.tlog"), lockstep=opts.lockstep,
                             speedup=opts.speedup, rate_hz=rate, gcs_source="flight.gcs" if opts.gcs == "mission" else "--gcs",
                             plan=flown, failsafe=failsafe, key=key, impairment=impair, params=params, dialect=get_dialect(dialect),
                             link_down=dict(opts.link_down),
                             connect_timeout_s=2 * opts.connect_timeout_s + 30.0, say=say, progress=opts.progress)
    except InputError:  # a port taken, a ground station that cannot be reached: nothing of this flight is left
        _remove_new(out, existed)
        raise
    if free:
        endpoints = [f"udpout:127.0.0.1:{sk.port}" for sk in fleet.socks]

    node = node_sock = None
    if load_control:  # the load's sensor node on its own link, for the streamer's load controller
        node_sock = UdpSocket(bind=("127.0.0.1", 0))
        ls = m.load_sensors
        node = LoadNode(node_sock, key, LinkImpairment(ls.link_loss_frac, seed=seed) if ls.link_loss_frac > 0 else None)
    ctx = streamer_context()
    results = ctx.Queue()
    stop = ctx.Event()
    scfg = StreamerConfig(endpoints=list(opts.streamer_endpoints or endpoints), rate_hz=rate, frame=opts.frame, lockstep=opts.lockstep, speedup=opts.speedup,
                          duration_s=duration, connect_timeout_s=opts.connect_timeout_s, key=key,
                          hold_after_loss_s=failsafe.takeover_s + failsafe.hold_s, stop_sending=dict(opts.stop_sending),
                          load_endpoint=None if node is None else f"udpout:127.0.0.1:{node_sock.port}",
                          load_latency_s=m.load_sensors.latency_s, dialect=dialect, wind_replan=opts.wind_replan,
                          wind_budget_s=opts.wind_budget_s)
    proc = ctx.Process(target=run_streamer_process, args=(plan, scfg, results, stop, failsafe),
                       kwargs={"quiet": not opts.streamer_log, "owner_pid": os.getpid()}, daemon=True)
    fleet.controller_alive = proc.is_alive
    load_sim = team_load_sim(m, orbit, fleet.dt_s, w, wind, seed, duration)
    watch = StreamerWatch(proc, fleet, say)
    observers = [load_node_observer(plan, LoadSensor(m.load_sensors, seed), LoadPublisher(m.origin, fleet.outlet, key), node,
                                    opts.load_link_down), watch]
    if opts.progress:
        observers.append(Progress(orbit, m.aircraft.airspeed_min_mps, say=say,
                                  goal=None if plan.route is None else (lambda t: plan.load_goal_ned_m(np.array([t]))[0])))

    status = None
    flog = None
    never_started = False
    proc.start()
    try:
        flog = simulate(fleet, load_sim, planned_start(orbit), duration, targets=flown, observers=tuple(observers))
        if flog.interrupted:
            status = "interrupted"
    except FlightAborted as e:
        status = str(e)
    except KeyboardInterrupt:  # while the carriers were being reset: nothing has flown
        status = "interrupted"
    except InputError:  # the world has no start for this plan (no trim): nothing flew
        never_started = True
        raise
    finally:
        wall_total = time.perf_counter() - (fleet.wall_start or time.perf_counter())
        stop.set()
        # nothing flew: no report is used, and a streamer still waiting for heartbeats would keep
        # this run its whole wait (an unflyable campaign run took 17 s more)
        srep = _streamer_report(proc, results, wait_s=0.0 if never_started else 15.0)
        host_stats = fleet.finish()
        if node_sock is not None:
            node_sock.close()
        if never_started:
            _remove_new(out, existed)
    if flog is None:
        return {"status": status, "mission": m.name, "carriers": n, "files": {"plan": str(plan_path), "tlog": str(out / "flight.tlog")}}
    flown_route = srep.pop("flown_targets", None)
    if flown_route is not None:  # the wind watch replanned: the log and figures against what was flown
        plan = dataclasses.replace(plan, route=flown_route)
        flog = dataclasses.replace(flog, target_pos_ned_m=flown_route.targets(flog.time_s)[0])
    if opts.on_log is not None:
        opts.on_log(flog)
    if opts.products:
        write_csv(flog, out / "flight.csv", decimate=max(1, int(round(0.05 / fleet.dt_s))))
    ref, t_safe = load_reference(plan, flog, failsafe, host_stats, srep)
    summary = _summary(status, plan, flog, host_stats, srep, watch.events, wall_total, rate, opts, out, key_source, failsafe,
                       ref, t_safe)
    if opts.wind_replan:
        ww = srep.get("wind_watch") or {}
        segs = summary.pop("route")["segments"] if flown_route is not None else []
        summary["route"] = None
        summary["wind_replan"] = {"replans": ww.get("replans", []), "refused": ww.get("refused", []), "segments": segs,
                                  "estimates": ww.get("estimates", [])}
    summary["dialect"] = dialect  # the flight stack the carriers spoke and flew
    summary["carrier_endpoints"] = endpoints  # where the carriers listened (a `stream` joins them there)
    summary["lockstep_waits_given_up"] = fleet.stall_events  # which carrier lockstep stopped waiting for, when
    ac = m.aircraft
    if opts.products:
        plot_flight(flog, plan.targets, out / "flight.png", f"{m.name}: {opts.carriers} carriers over MAVLink",
                    (ac.airspeed_min_mps, ac.airspeed_max_mps), (ac.tension_min_n, ac.tension_max_n), load_ref_ned_m=ref)
    return summary


def _streamer_report(proc, results, wait_s: float = 15.0) -> dict:
    """The streamer's report, waiting (up to wait_s) only while it is alive to send one; then it
    is stopped."""
    deadline = time.perf_counter() + wait_s
    rep = None
    while rep is None and time.perf_counter() < deadline:
        try:
            rep = results.get(timeout=0.2)
        except queue.Empty:
            if not proc.is_alive():
                break
    proc.join(timeout=min(2.0, wait_s))
    if proc.is_alive():
        proc.terminate()
        proc.join(timeout=2.0)
    return rep or {"status": "streamer did not report", "setpoints_sent": [], "link_losses": [], "refused": {}}


def _remove_new(out: Path, existed: set[str] | None) -> None:
    """Take back what a flight that never started wrote into `out` (its key, plan and empty
    .tlog): bad input leaves nothing half-made. existed: the folder's names before (None: the
    folder itself was new)."""
    for p in out.iterdir():
        if existed is None or p.name not in existed:
            p.unlink(missing_ok=True)
    if existed is None:
        out.rmdir()
