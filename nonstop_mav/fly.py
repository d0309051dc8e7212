"""`nonstop-mav fly`: the whole chain over real UDP sockets.

This process runs the simulation (load, cables, JSBSim or ideal carriers) with one MAVLink
bridge per carrier on 127.0.0.1 and the load's publisher; a second process runs the streamer,
which knows the vehicles only by their connection strings. Clocks:

- wall clock (speedup X, 1 = real time): the simulation keeps pace with the wall clock and
  carriers apply setpoints as they arrive;
- lockstep: as fast as the CPU allows and deterministic: before each step the simulation waits
  until every carrier holds the setpoint of that instant (a carrier whose link has died is not
  waited for beyond a second of wall time).

The flight starts once every carrier is armed in OFFBOARD with its first setpoint. Ctrl-C
stops the run cleanly; the logs written so far are kept.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import queue
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InputError
from .frames import R_to_euler
from .mavlink.bridge import LoadPublisher
from .mavlink.conventions import default_endpoints
from .mavlink.streamer import StreamerConfig, run_streamer_process
from .plan import Plan, save_plan
from .sim.flight import Recorder, auto_substeps, cables_for, flight_metrics, load_params, write_csv
from .sim.loop import Simulation
from .sim.rigid import LoadState, R_to_quat, quat_to_R, rotation_angle_deg
from .vehicles import VehicleHost, bind_ports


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
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    plan_path = out / "plan.json"
    save_plan(plan, plan_path)

    host = VehicleHost(m, ports, opts.carriers, gcs_spec, str(out / "flight.tlog"), opts.lockstep, rate, dict(opts.link_down))
    load_pub = LoadPublisher(m.origin, host.outlet, orbit.load_pos_ned_m)

    cables = cables_for(orbit, m.cables.stiffness_n_per_m, m.cables.damping_ns_per_m)
    lp = load_params(m)
    dt = host.dt_s
    sim = Simulation(lp, orbit.b_frd_m, cables, None, orbit.wind_ned_mps, substeps=auto_substeps(orbit, lp, cables, dt), dt_s=dt)
    k0 = orbit.at_time(np.array([0.0]))
    pos0, vel0, acc0 = k0.pos_ned_m[0], k0.vel_ned_mps[0], k0.acc_ned_mps2[0]

    held = LoadState(orbit.load_pos_ned_m.copy(), np.zeros(3), R_to_quat(orbit.R_ned_from_frd), np.zeros(3))
    rec = sim.start(held, 0.0, pos0, vel0, acc0, reset=lambda forces: host.reset(pos0, vel0, acc0, forces))
    recorder = Recorder()
    recorder.add(rec)

    ctx = mp.get_context("spawn")
    results = ctx.Queue()
    stop = ctx.Event()
    scfg = StreamerConfig(endpoints=endpoints, rate_hz=rate, frame=opts.frame, lockstep=opts.lockstep, speedup=opts.speedup,
                          duration_s=duration, connect_timeout_s=opts.connect_timeout_s, stop_sending=dict(opts.stop_sending))
    proc = ctx.Process(target=run_streamer_process, args=(str(plan_path), scfg, results, stop), daemon=True)
    proc.start()

    status = "ok"
    t_start_wall = None
    ac = m.aircraft
    worst_margin = math.inf
    host_stats: list[dict] = []
    try:
        # Wait on the ground clock (t = 0) until the streamer has taken control of everyone.
        next_hb = 0.0
        deadline = time.perf_counter() + opts.connect_timeout_s + 30.0
        while True:
            w = time.perf_counter()
            hb = w >= next_hb
            if hb:
                next_hb = w + 0.2
            if host.ground(hb):
                break
            if not proc.is_alive() or w > deadline:
                status = "no streamer took control of every carrier"
                raise _Abort()
            time.sleep(0.01)
        say(f"fly: {n} carriers armed in OFFBOARD; flying {duration:g} s {'in lockstep' if opts.lockstep else f'at {opts.speedup:g}x real time'}")
        t_start_wall = time.perf_counter()
        next_progress = 5.0
        steps = int(round(duration / dt))
        for _ in range(steps):
            t = sim.time_s
            rec = sim.advance_load(host.step(t, sim.hook_forces(), sim.last.tension_n))
            recorder.add(rec)
            ld = rec.load
            if rec.time_s + 1e-9 >= load_pub.next_s or (opts.progress and rec.time_s >= next_progress):
                R = quat_to_R(ld.quat_wxyz)
                pos_err = float(np.linalg.norm(ld.pos_ned_m - orbit.load_pos_ned_m))
                att_err = rotation_angle_deg(R, orbit.R_ned_from_frd)
                rpy = R_to_euler(R)
                load_pub.publish(rec.time_s, ld.pos_ned_m, ld.vel_ned_mps, rpy, pos_err, att_err)
            worst_margin = min(worst_margin, min(st.airspeed_mps for st in rec.carriers) - ac.airspeed_min_mps)
            if opts.progress and rec.time_s >= next_progress:
                wall = time.perf_counter() - t_start_wall
                say(f"t = {rec.time_s:7.1f} s  {rec.time_s / max(wall, 1e-9):6.1f}x real time  airspeed margin {worst_margin:5.2f} m/s  "
                    f"load error {pos_err:6.3f} m {att_err:5.2f} deg  modes {','.join(st.mode[:3] for st in rec.carriers)}")
                next_progress += 5.0
            if not opts.lockstep:
                host.idle_until(t_start_wall + rec.time_s / opts.speedup, rec.time_s)
    except KeyboardInterrupt:
        status = "interrupted"
    except _Abort:
        pass
    finally:
        wall_total = time.perf_counter() - (t_start_wall or time.perf_counter())
        stop.set()
        try:
            srep = results.get(timeout=15.0)
        except queue.Empty:
            srep = {"status": "streamer did not report", "setpoints_sent": [], "link_losses": []}
        proc.join(timeout=5.0)
        if proc.is_alive():
            proc.terminate()
        host_stats = host.finish()
    flog = recorder.log(sim, orbit)
    write_csv(flog, out / "flight.csv", decimate=max(1, int(round(0.05 / dt))))
    from .plots import plot_flight

    plot_flight(flog, orbit, out / "flight.png", f"{m.name}: {opts.carriers} carriers over MAVLink",
                (ac.airspeed_min_mps, ac.airspeed_max_mps), (ac.tension_min_n, ac.tension_max_n))
    if status == "ok" and srep.get("status") != "ok":
        status = srep["status"]
    return _summary(status, plan, flog, host_stats, srep, wall_total, rate, opts, out)


class _Abort(Exception):
    pass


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
