"""`nonstop-mav fly`: the whole chain over real UDP sockets.

This process runs the one simulation loop (sim.loop.simulate) with a MavlinkFleet: the load,
the cables and the carriers (JSBSim or ideal), each carrier behind a MAVLink bridge on
127.0.0.1, and the load's publisher; a second process runs the streamer, which knows the
vehicles only by their connection strings. Clocks:

- wall clock (speedup X, 1 = real time): the simulation keeps pace with the wall clock and
  carriers apply setpoints as they arrive;
- lockstep: as fast as the CPU allows and deterministic: before each step the simulation waits
  until every carrier holds the setpoint of that instant (a carrier whose link has died is not
  waited for beyond a second of wall time).

The flight starts once every carrier is armed in OFFBOARD with its first setpoint. Ctrl-C
stops the run cleanly; the logs written so far are kept.
"""

from __future__ import annotations

import multiprocessing as mp
import queue
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..carriers.factory import make_carriers
from ..errors import InputError
from ..mavlink.bridge import LoadPublisher
from ..mavlink.conventions import default_endpoints
from ..mavlink.streamer import StreamerConfig
from ..physics.rotations import R_to_euler, quat_to_R, rotation_angle_deg
from ..planner.plan import Plan
from ..planner.plan_file import save_plan
from ..plots import plot_flight
from ..sim.load import LoadSim, StepRecord
from ..sim.log import write_csv
from ..sim.loop import Progress, planned_start, simulate
from ..sim.metrics import flight_metrics
from ..sim.rigid import LoadParams
from .host import FlightAborted, MavlinkFleet, bind_ports
from .streamer_process import run_streamer_process


@dataclass
class FlyOptions:
    duration_s: float | None = None  # None: the mission's flight.duration_s
    speedup: float = 1.0
    lockstep: bool = False
    carriers: str = "jsbsim"  # or "ideal"
    frame: str = "local"  # setpoint message: local (LOCAL_NED) or global (GLOBAL_INT)
    gcs: str | None = "mission"  # "mission": the mission's flight.gcs; None: off
    out: Path = Path("out")
    progress: bool = True
    endpoints: list[str] | None = None  # override the mission's flight.carriers
    link_down: dict[int, float] = field(default_factory=dict)  # fault injection: carrier -> sim time
    stop_sending: dict[int, float] = field(default_factory=dict)  # fault injection in the streamer
    connect_timeout_s: float = 30.0


def load_observer(pub: LoadPublisher, orbit):
    """An observer that publishes the load's pose and its errors from the held pose whenever
    the publisher is due (the pose is not converted on the steps in between)."""
    def observe(rec: StepRecord) -> None:
        if rec.time_s + 1e-9 >= pub.next_s:
            ld = rec.load
            R = quat_to_R(ld.quat_wxyz)
            pub.publish(rec.time_s, ld.pos_ned_m, ld.vel_ned_mps, R_to_euler(R),
                        float(np.linalg.norm(ld.pos_ned_m - orbit.load_pos_ned_m)), rotation_angle_deg(R, orbit.R_ned_from_frd))
    return observe


def fly(plan: Plan, opts: FlyOptions, log=None) -> dict:
    """Fly a plan over MAVLink; returns the summary (the `fly --json` object)."""
    say = log or (lambda s: print(s, file=sys.stderr, flush=True))
    m = plan.mission
    orbit = plan.orbit
    n = orbit.n
    duration = float(opts.duration_s if opts.duration_s is not None else m.flight.duration_s)
    rate = m.flight.setpoint_rate_hz
    endpoints = list(opts.endpoints or m.flight.carriers or default_endpoints(n))
    if len(endpoints) != n:
        raise InputError(f"flight.carriers: {len(endpoints)} endpoints for {n} carriers")
    ports = bind_ports(endpoints)
    gcs_spec = m.flight.gcs if opts.gcs == "mission" else opts.gcs
    # the carriers first: a model JSBSim cannot load, or a state it cannot trim, stops the flight
    # before anything is written
    carriers = make_carriers(opts.carriers, n, model=m.aircraft.model, origin=m.origin, wind_ned_mps=m.wind_ned_mps)
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    plan_path = out / "plan.json"
    save_plan(plan, plan_path)

    ctx = mp.get_context("spawn")
    results = ctx.Queue()
    stop = ctx.Event()
    scfg = StreamerConfig(endpoints=endpoints, rate_hz=rate, frame=opts.frame, lockstep=opts.lockstep, speedup=opts.speedup,
                          duration_s=duration, connect_timeout_s=opts.connect_timeout_s, stop_sending=dict(opts.stop_sending))
    proc = ctx.Process(target=run_streamer_process, args=(str(plan_path), scfg, results, stop), daemon=True)
    fleet = MavlinkFleet(carriers, ports, m.origin, gcs_spec, str(out / "flight.tlog"), lockstep=opts.lockstep,
                         speedup=opts.speedup, rate_hz=rate, gcs_source="flight.gcs" if opts.gcs == "mission" else "--gcs",
                         link_down=dict(opts.link_down),
                         connect_timeout_s=2 * opts.connect_timeout_s + 30.0, controller_alive=proc.is_alive, say=say)
    load_sim = LoadSim(LoadParams.of(m.load), orbit.b_frd_m, orbit.cables, fleet.dt_s, orbit.wind_ned_mps)
    observers = [load_observer(LoadPublisher(m.origin, fleet.outlet), orbit)]
    if opts.progress:
        observers.append(Progress(orbit, m.aircraft.airspeed_min_mps, say=say))

    status = "ok"
    flog = None
    proc.start()
    try:
        flog = simulate(fleet, load_sim, planned_start(orbit), duration, targets=orbit, observers=tuple(observers))
        if flog.interrupted:
            status = "interrupted"
    except FlightAborted as e:
        status = str(e)
    except KeyboardInterrupt:  # while the carriers were being reset: nothing has flown
        status = "interrupted"
    finally:
        wall_total = time.perf_counter() - (fleet.wall_start or time.perf_counter())
        stop.set()
        try:
            srep = results.get(timeout=15.0)
        except queue.Empty:
            srep = {"status": "streamer did not report", "setpoints_sent": [], "link_losses": []}
        proc.join(timeout=5.0)
        if proc.is_alive():
            proc.terminate()
        host_stats = fleet.finish()
    if flog is None:
        return {"status": status, "mission": m.name, "carriers": n, "files": {"plan": str(plan_path), "tlog": str(out / "flight.tlog")}}
    write_csv(flog, out / "flight.csv", decimate=max(1, int(round(0.05 / fleet.dt_s))))
    ac = m.aircraft
    plot_flight(flog, orbit, out / "flight.png", f"{m.name}: {opts.carriers} carriers over MAVLink",
                (ac.airspeed_min_mps, ac.airspeed_max_mps), (ac.tension_min_n, ac.tension_max_n))
    if status == "ok" and srep.get("status") != "ok":
        status = srep["status"]
    return _summary(status, plan, flog, host_stats, srep, wall_total, rate, opts, out)


def _summary(status, plan, flog, host_stats, srep, wall_total, rate, opts, out) -> dict:
    orbit = plan.orbit
    met = flight_metrics(flog, orbit)
    rates = [(h["applied"] - 1) / (h["last_s"] - h["first_s"]) for h in host_stats
             if h["first_s"] is not None and h["last_s"] is not None and h["last_s"] > h["first_s"]]
    # Phase skew: for each setpoint instant every carrier received, the spread of wall arrival.
    arrivals = [h["arrival_wall_s"] for h in host_stats]
    common = set.intersection(*(set(a) for a in arrivals)) if arrivals else set()
    spreads = np.array([max(a[k] for a in arrivals) - min(a[k] for a in arrivals) for k in sorted(common)])
    return {
        "status": status,
        "mission": plan.mission.name,
        "carriers": orbit.n,
        "carrier_model": opts.carriers,
        "clock": "lockstep" if opts.lockstep else f"wall x{opts.speedup:g}",
        "sim_time_s": met["sim_time_s"],
        "wall_time_s": wall_total,
        "real_time_factor": met["sim_time_s"] / max(wall_total, 1e-9),
        "load_position_error_m": met["load_position_error_m"],
        "load_attitude_error_deg": met["load_attitude_error_deg"],
        "carrier_tracking_error_m": met["carrier_tracking_error_m"],
        "airspeed_mps": met["airspeed_mps"],
        "bank_deg_max": met["bank_deg_max"],
        "tension_n": met["tension_n"],
        "slack_events": met["slack_events"],
        "setpoints_received": [h["received"] for h in host_stats],
        "setpoint_rate_hz": {"requested": rate, "min": float(min(rates)) if rates else 0.0, "max": float(max(rates)) if rates else 0.0},
        "phase_skew_ms": {"max": float(spreads.max() * 1000) if spreads.size else None,
                          "p99": float(np.percentile(spreads, 99) * 1000) if spreads.size else None},
        "link_losses": srep.get("link_losses", []),
        "final_modes": [h["mode"] for h in host_stats],
        "malformed_packets": sum(h["malformed"] for h in host_stats),
        "files": {k: str(out / f) for k, f in (("plan", "plan.json"), ("tlog", "flight.tlog"), ("csv", "flight.csv"), ("plot", "flight.png"))},
    }
