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

The summary's status says what happened to the load:
- ok: every limit held, no slack, no failsafe used;
- degraded: the load held, but something did not (the reasons are listed); a limit the plan
  itself breaks (the paper's missions) was the planner's to report and is not counted again;
- lost: the load left its safety envelope (flight.safety) at some moment of the flight.
Load errors are measured from where the load is meant to be: the held pose, lowered with the
formation once the team's safe action has begun (load_reference).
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

from ..carriers.companion import FailsafeConfig, descent_m
from ..carriers.autopilot.fixed_wing import GUIDANCES
from ..carriers.factory import make_carriers
from ..errors import InputError
from ..carriers.sensing import LoadSensor
from ..control.load import LoadControlConfig
from ..mavlink.bridge import LoadNode, LoadPublisher
from ..mavlink.conventions import default_endpoints
from ..mavlink.signing import new_key, read_key, write_key
from ..mavlink.dialects import autopilot_fields
from ..mavlink.dialects import dialect as get_dialect
from ..mavlink.streamer import StreamerConfig
from ..mavlink.udp import LinkImpairment, UdpSocket
from ..mission import Mission
from ..physics.rotations import R_to_euler, R_to_quat, quat_to_R, rotation_angle_deg
from ..planner.air_response import MARGIN, predict
from ..planner.lines import PlannedPull
from ..planner.plan import Plan
from ..planner.plan_file import save_plan
from ..plots import plot_flight
from ..sim.air import LoadAir, flight_air
from ..sim.load import LoadSim, StepRecord
from ..sim.log import FlightLog, write_csv
from ..sim.loop import Progress, planned_start, simulate
from ..sim.metrics import flight_metrics, load_errors
from ..sim.rigid import LoadParams
from .host import FlightAborted, MavlinkFleet, bind_ports
from .promise import plan_check
from .streamer_process import run_streamer_process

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


def load_node_observer(sensor: LoadSensor, node: LoadNode, down: tuple[float, float] | None = None):
    """An observer that gives the load's sensor the true state every step and sends what it
    delivers on the load's link (the sensor keeps its own rate and latency); down: the link
    is dead in that window (fault injection)."""
    def observe(rec: StepRecord) -> None:
        ld = rec.load
        if rec.time_s + 1e-9 >= sensor.next_s:
            R = quat_to_R(ld.quat_wxyz)
            sensor.sample(rec.time_s, ld.pos_ned_m, ld.vel_ned_mps, R, R @ ld.omega_frd_rps)
        for r in sensor.delivered(rec.time_s):
            if down is not None and down[0] <= rec.time_s < down[1]:
                continue
            node.send(rec.time_s, r.valid_s, r.pos_ned_m, r.vel_ned_mps, R_to_quat(r.R_ned_from_frd), r.omega_ned_rps)
    return observe


def load_observer(pub: LoadPublisher, plan: Plan):
    """An observer that publishes the load's pose and its errors from its goal (the held pose,
    or where the route has it) whenever the publisher is due (the pose is not converted on the
    steps in between)."""
    R_goal = plan.orbit.R_ned_from_frd

    def observe(rec: StepRecord) -> None:
        if rec.time_s + 1e-9 >= pub.next_s:
            ld = rec.load
            R = quat_to_R(ld.quat_wxyz)
            goal = plan.load_goal_ned_m(np.array([rec.time_s]))[0]
            pub.publish(rec.time_s, ld.pos_ned_m, ld.vel_ned_mps, R_to_euler(R),
                        float(np.linalg.norm(ld.pos_ned_m - goal)), rotation_angle_deg(R, R_goal))
    return observe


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


def failsafe_config(plan: Plan) -> FailsafeConfig:
    """The mission's failsafe, with the descent "floor" worked out from the plan: as far as the
    lowest point of any carrier's orbit stays 2 m above the altitude floor."""
    fs = plan.mission.flight.failsafe
    depth = fs.descent_m
    if depth == "floor":
        lowest = float(np.min(plan.report.extremes["altitude_agl_min_m"]))
        depth = max(0.0, lowest - plan.mission.aircraft.altitude_min_agl_m - 2.0)
    return FailsafeConfig(takeover_s=fs.takeover_s, hold_s=fs.hold_s, descent_m=float(depth), descent_mps=fs.descent_mps)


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
    if opts.free_ports:
        ports = [0] * n  # bound by the fleet below; the streamer is told the ports it got
    else:
        endpoints = list(opts.endpoints or m.flight.carriers or default_endpoints(n))
        if len(endpoints) != n:
            raise InputError(f"flight.carriers: {len(endpoints)} endpoints for {n} carriers")
        ports = bind_ports(endpoints)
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
    fleet = MavlinkFleet(carriers, ports, m.origin, gcs_spec, str(out / "flight.tlog"), lockstep=opts.lockstep,
                         speedup=opts.speedup, rate_hz=rate, gcs_source="flight.gcs" if opts.gcs == "mission" else "--gcs",
                         plan=flown, failsafe=failsafe, key=key, impairment=impair, params=params, dialect=get_dialect(dialect),
                         link_down=dict(opts.link_down),
                         connect_timeout_s=2 * opts.connect_timeout_s + 30.0, say=say)
    if opts.free_ports:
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
    observers = [load_observer(LoadPublisher(m.origin, fleet.outlet, key), plan), watch]
    if node is not None:
        observers.append(load_node_observer(LoadSensor(m.load_sensors, seed), node, opts.load_link_down))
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
    summary["lockstep_waits_given_up"] = fleet.stall_events  # which carrier lockstep stopped waiting for, when
    ac = m.aircraft
    if opts.products:
        plot_flight(flog, plan.targets, out / "flight.png", f"{m.name}: {opts.carriers} carriers over MAVLink",
                    (ac.airspeed_min_mps, ac.airspeed_max_mps), (ac.tension_min_n, ac.tension_max_n), load_ref_ned_m=ref)
    return summary


def route_figures(plan: Plan, flog: FlightLog, ref: np.ndarray) -> dict:
    """A route's flight, segment by segment: the load's errors from its moving goal (RMS and
    largest), and where the flight ended against where the route ends."""
    pe, ae = load_errors(flog, ref, plan.orbit.R_ned_from_frd)
    rows = []
    t_end = float(flog.time_s[-1])
    last = len(plan.route.segments) - 1
    for k, sg in enumerate(plan.route.segments):
        # the last hold goes on for as long as the flight does; a segment the flight cut ends with it
        sel = (flog.time_s >= sg.t0_s) & ((flog.time_s < sg.t1_s) | (k == last))
        if not sel.any():
            continue
        end = t_end if (k == last or t_end < sg.t1_s) else sg.t1_s
        rows.append({"kind": sg.kind, "start_s": sg.t0_s, "end_s": end, "planned_end_s": sg.t1_s,
                     "load_position_error_m": {"rms": float(np.sqrt(np.mean(pe[sel] ** 2))), "max": float(pe[sel].max())},
                     "load_attitude_error_deg": {"rms": float(np.sqrt(np.mean(ae[sel] ** 2))), "max": float(ae[sel].max())}})
    end = plan.route.segments[-1].x0_ned_m
    return {"planned_duration_s": plan.route.duration_s, "flown_to_s": float(flog.time_s[-1]),
            "load_end_ned_m": flog.load_pos_ned_m[-1].tolist(), "route_end_ned_m": end.tolist(),
            "carried_m": float(np.linalg.norm(flog.load_pos_ned_m[-1] - plan.orbit.load_pos_ned_m)),
            "route_length_m": float(np.linalg.norm(end - plan.orbit.load_pos_ned_m)), "segments": rows}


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


def load_reference(plan: Plan, flog: FlightLog, failsafe: FailsafeConfig, host_stats: list[dict], srep: dict):
    """Where the load is meant to be at each logged step (steps, 3), and when the team's safe
    action began: the held position, lowered by the mean of the carriers' descents (each from
    its companion's DESCEND, else from the streamer's switch to the safe action). (None, None)
    when no carrier began one."""
    t0s = []
    for h in host_stats:
        comp = h["companion"]
        t0 = next((t for t, mo in comp["events"] if mo == "DESCEND"), None) if comp else None
        t0s.append(t0 if t0 is not None else srep.get("safe_action_s"))
    goal = None if plan.route is None else plan.load_goal_ned_m(flog.time_s)  # a route's goal moves
    if all(t is None or t >= flog.time_s[-1] for t in t0s):
        return goal, None
    d = sum(descent_m(flog.time_s, t0, failsafe.descent_m, failsafe.descent_mps)[0] for t0 in t0s if t0 is not None) / len(t0s)
    ref = plan.load_goal_ned_m(flog.time_s)
    ref[:, 2] += d
    return ref, min(t for t in t0s if t is not None)


def classify(plan: Plan, flog: FlightLog, met: dict, host_stats: list[dict], watch_events: list[dict],
             srep: dict, load_ref_ned_m=None, check: dict | None = None) -> tuple[str, list[str]]:
    """ok, degraded or lost, with the reasons (see the module docstring)."""
    m = plan.mission
    safe = m.flight.safety
    ref = plan.orbit.load_pos_ned_m if load_ref_ned_m is None else load_ref_ned_m
    pe, ae = load_errors(flog, ref, plan.orbit.R_ned_from_frd)
    if pe.max() > safe.load_position_error_max_m or ae.max() > safe.load_attitude_error_max_deg:
        return "lost", [f"the load left its safety envelope: {pe.max():.2f} m and {ae.max():.1f} deg "
                        f"(flight.safety: {safe.load_position_error_max_m:g} m, {safe.load_attitude_error_max_deg:g} deg)"]
    reasons = []
    ac = m.aircraft
    ex = plan.report.extremes
    if m.design.method == "fixed-wing" and not plan.feasible:
        # flown anyway: a flight of a plan that breaks a limit is not ok, whatever it met
        # (the paper's method is judged against the limits its plan keeps, below)
        name, carrier, margin, _, _ = plan.report.worst
        why = f"{name} on carrier {carrier}: margin {margin:+.3g}" if not plan.report.feasible else "its route"
        reasons.append(f"flown from a plan that is not flyable ({why})")
    elif plan.feasible and not plan.holds_in_air:
        a = plan.air
        reasons.append(f"flown from a plan NOT FLYABLE IN THIS AIR (predicted {a.attitude_max_deg:.1f} deg, "
                       f"{a.position_max_m:.2f} m at worst: less than {MARGIN:g}x inside flight.safety)")
    if met["slack_events"] > 0:
        reasons.append(f"{met['slack_events']} slack events")
    if plan.feasible and check is not None:
        # A flyable plan promised its limits inside the tracking budget: every broken one is named.
        reasons += [f"the plan's promise broken: {x}" for x in check["broken"]]
    else:
        # A limit the plan itself breaks (the paper's missions crawl at under 1 m/s) was reported
        # by the planner; the flight is judged against the limits its plan keeps.
        if flog.tension_n.max() > ac.tension_max_n and ex["tension_max_n"].max() <= ac.tension_max_n:
            reasons.append(f"tension {flog.tension_n.max():.1f} N above the {ac.tension_max_n:g} N limit")
        if flog.airspeed_mps.min() < ac.airspeed_min_mps and ex["airspeed_min_mps"].min() >= ac.airspeed_min_mps:
            reasons.append(f"airspeed {flog.airspeed_mps.min():.1f} m/s below the {ac.airspeed_min_mps:g} m/s floor")
    modes = {mo for row in flog.modes for mo in row}
    if any(mo == "LOITER" or mo.endswith(".LOITER") for mo in modes):
        reasons.append("a carrier's autopilot fell back to loitering")
    if modes & {"HOLD", "DESCEND", "LOW"}:
        reasons.append("the failsafe flew: " + ", ".join(sorted(modes & {"HOLD", "DESCEND", "LOW"})))
    if srep.get("link_losses"):
        reasons.append(f"{len(srep['link_losses'])} link losses")
    if watch_events:
        reasons.append("; ".join(e["event"] for e in watch_events))
    died = any(e["event"] == "streamer died" for e in watch_events)
    if srep.get("status") not in ("ok", None) and not died:  # a dead streamer reports nothing
        reasons.append(f"streamer: {srep['status']}")
    return ("degraded" if reasons else "ok"), reasons


def _remove_new(out: Path, existed: set[str] | None) -> None:
    """Take back what a flight that never started wrote into `out` (its key, plan and empty
    .tlog): bad input leaves nothing half-made. existed: the folder's names before (None: the
    folder itself was new)."""
    for p in out.iterdir():
        if existed is None or p.name not in existed:
            p.unlink(missing_ok=True)
    if existed is None:
        out.rmdir()


def _world_flown(m: Mission, orbit) -> dict:
    """Which world the flight flew: its name and what of the realistic world was in it."""
    t = m.air.turbulence
    return {"name": m.world, "sensors": None if m.sensors is None else ("rtk" if m.sensors.gnss.horizontal_sigma_m < 0.1 else "gnss"),
            "load_cell": m.sensors is not None and m.sensors.load_cell is not None, "model_error": m.model_error is not None,
            "turbulence": None if t is None or t.model == "none" else (
                f"{t.model} {t.severity}" if t.wind_at_20ft_mps is None else f"{t.model}, wind at 20 ft {t.wind_at_20ft_mps:.2f} m/s"), "gust": m.air.gust is not None,
            "lines": orbit.line is not None}


def _summary(status, plan, flog, host_stats, srep, watch_events, wall_total, rate, opts, out, key_source, failsafe,
             ref, t_safe) -> dict:
    """The `fly --json` object; ref, t_safe: load_reference's (where the load is meant to be)."""
    orbit = plan.targets
    met = flight_metrics(flog, orbit, load_ref_ned_m=ref)
    whole = flight_metrics(flog, orbit, skip_s=0.0, load_ref_ned_m=ref)
    check = plan_check(plan, flog, t_safe if t_safe is not None else np.inf, ref)
    w = opts.world  # the air flown: a campaign run's own turbulence and wind
    air_prediction = predict(w.mission(plan.mission), plan.orbit, wind_ned_mps=w.wind_ned_mps)
    verdict, reasons = classify(plan, flog, met, host_stats, watch_events, srep, ref, check)
    safe_action = None
    if t_safe is not None:
        pe, ae = load_errors(flog, ref, orbit.R_ned_from_frd)
        during = flog.time_s >= t_safe
        safe_action = {"start_s": t_safe, "depth_m": failsafe.descent_m, "rate_mps": failsafe.descent_mps,
                       "lowered_m": float(ref[-1, 2] - orbit.load_pos_ned_m[2]),
                       "load_position_error_m_max": float(pe[during].max()), "load_attitude_error_deg_max": float(ae[during].max())}
    if status is None:
        status = verdict
    else:
        reasons = [status] + reasons
        if verdict == "lost":
            status = "lost"
    rates = [(h["applied"] - 1) / (h["last_s"] - h["first_s"]) for h in host_stats
             if h["first_s"] is not None and h["last_s"] is not None and h["last_s"] > h["first_s"]]
    # Phase skew: for each setpoint instant every carrier received, the spread of its arrival.
    arrivals = [h["arrival_wall_s"] for h in host_stats]
    common = set.intersection(*(set(a) for a in arrivals)) if arrivals else set()
    spreads = np.array([max(a[k] for a in arrivals) - min(a[k] for a in arrivals) for k in sorted(common)])
    # The longest a carrier flew on one setpoint (its stamps' spacing): past SETPOINT_STALE_S its
    # autopilot would have stopped extrapolating it.
    gaps_ms = [int(np.diff(sorted(a)).max()) if len(a) > 1 else None for a in arrivals]
    refused: dict[str, int] = {}
    params_set: dict[str, int] = {}  # what the vehicles' controller retuned (a PX4 team's phase hold sets its trim)
    for h in host_stats:
        for k, v in h["refused"].items():
            refused[k] = refused.get(k, 0) + v
        for k, v in h["parameters_set"].items():
            params_set[k] = params_set.get(k, 0) + v
    return {
        "status": status,
        "status_reasons": reasons,
        "mission": plan.mission.name,
        "carriers": orbit.n,
        "carrier_model": opts.carriers,
        "clock": "lockstep" if opts.lockstep else f"wall x{opts.speedup:g}",
        "signing": key_source,
        "world": {k: v for k, v in dataclasses.asdict(opts.world).items() if v is not None},  # where the truth differed from the plan
        "simulated_world": _world_flown(opts.world.mission(plan.mission), orbit),
        # the streamer's load controller: measurements it used, largest move, events (None: off)
        "load_control": srep.get("load_control"),
        "sim_time_s": met["sim_time_s"],
        "wall_time_s": wall_total,
        "real_time_factor": met["sim_time_s"] / max(wall_total, 1e-9),
        "load_position_error_m": met["load_position_error_m"],
        "load_attitude_error_deg": met["load_attitude_error_deg"],
        "whole_flight": {"load_position_error_m": whole["load_position_error_m"], "load_attitude_error_deg": whole["load_attitude_error_deg"]},
        "carrier_tracking_error_m": met["carrier_tracking_error_m"],
        "airspeed_mps": met["airspeed_mps"],
        "bank_deg_max": met["bank_deg_max"],
        "tension_n": met["tension_n"],
        "slack_events": met["slack_events"],
        "setpoints_received": [h["received"] for h in host_stats],
        "setpoint_rate_hz": {"requested": rate, "min": float(min(rates)) if rates else 0.0, "max": float(max(rates)) if rates else 0.0},
        "setpoint_gap_ms_max": gaps_ms,
        "phase_skew_ms": {"max": float(spreads.max() * 1000) if spreads.size else None,
                          "p99": float(np.percentile(spreads, 99) * 1000) if spreads.size else None},
        "link_losses": srep.get("link_losses", []),
        "streamer": {"status": srep.get("status"), "events": watch_events, "refused": srep.get("refused", {}),
                     "safe_action_s": srep.get("safe_action_s"), "messages_received": srep.get("messages_received"),
                     "cpu_s": srep.get("cpu_s")},
        "refused": refused,
        "parameters_set": params_set,
        "plan_check": check,
        # the load's errors the plan predicted in the mission's air (planner.air_response) beside the flown ones
        "air": {"predicted": air_prediction.as_dict(),
                "flown": {"attitude_rms_deg": met["load_attitude_error_deg"]["rms"], "attitude_max_deg": met["load_attitude_error_deg"]["max"],
                          "position_rms_m": met["load_position_error_m"]["rms"], "position_max_m": met["load_position_error_m"]["max"]}},
        "route": None if plan.route is None else route_figures(plan, flog, ref),
        "failsafe": {"takeover_s": failsafe.takeover_s, "hold_s": failsafe.hold_s, "descent_m": failsafe.descent_m,
                     "safe_action": safe_action,
                     "events": [[h["sysid"], e] for h in host_stats if h["companion"] for e in h["companion"]["events"]],
                     "link_setpoints_ignored": sum(h["companion"]["link_setpoints_ignored"] for h in host_stats if h["companion"])},
        "dropped_by_impairment": sum(h["dropped_by_impairment"] for h in host_stats),
        "final_modes": [h["mode"] for h in host_stats],  # the autopilots' (HEARTBEAT), what a ground station shows
        "final_companion_modes": [h["companion"]["mode"] if h["companion"] else None for h in host_stats],
        "malformed_packets": sum(h["malformed"] for h in host_stats),
        "files": {k: str(out / f) for k, f in (("plan", "plan.json"), ("tlog", "flight.tlog"), ("csv", "flight.csv"), ("plot", "flight.png"))
                  if opts.products or k in ("plan", "tlog")},
    }
