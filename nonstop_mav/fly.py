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
import select
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InputError
from .mavlink.bridge import LoadPublisher, Outlet, UdpSocket, VehicleBridge
from .mavlink.conventions import MODE_NAMES, carrier_sysid, default_endpoints, parse_udp_endpoint
from .mavlink.streamer import StreamerConfig, run_streamer_process
from .mavlink.tlog import TlogWriter
from .plan import Plan, save_plan
from .sim.flight import Recorder, auto_substeps, cables_for, flight_metrics, load_errors, load_params, make_carriers, write_csv
from .sim.loop import Simulation
from .sim.rigid import LoadState, R_to_quat, quat_to_R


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


def _bind_carriers(endpoints: list[str]) -> list[UdpSocket]:
    socks = []
    try:
        for i, ep in enumerate(endpoints):
            try:
                kind, host, port = parse_udp_endpoint(ep)
            except ValueError as e:
                raise InputError(f"flight.carriers[{i}]: {e}") from None
            if kind != "udpout" or host not in ("127.0.0.1", "localhost"):
                raise InputError(f"flight.carriers[{i}]: a simulated carrier listens on 127.0.0.1, so the streamer needs udpout:127.0.0.1:PORT, got {ep!r}")
            try:
                socks.append(UdpSocket(bind=("127.0.0.1", port)))
            except OSError as e:
                raise InputError(f"flight.carriers[{i}]: cannot listen on 127.0.0.1:{port} ({e.strerror})") from None
    except InputError:
        for s in socks:
            s.close()
        raise
    return socks


def _gcs_socket(spec: str | None) -> UdpSocket | None:
    if spec is None:
        return None
    try:
        kind, host, port = parse_udp_endpoint(spec)
    except ValueError as e:
        raise InputError(f"--gcs: {e}") from None
    if kind != "udpout":
        raise InputError(f"--gcs: telemetry is sent out to a ground station: use udpout:HOST:PORT, got {spec!r}")
    return UdpSocket(bind=("127.0.0.1" if host in ("127.0.0.1", "localhost") else "0.0.0.0", 0), target=(host, port))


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
    gcs_spec = m.flight.gcs if opts.gcs == "mission" else opts.gcs
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)

    socks = _bind_carriers(endpoints)
    gcs = _gcs_socket(gcs_spec)
    plan_path = out / "plan.json"
    save_plan(plan, plan_path)
    tlog = TlogWriter(out / "flight.tlog")
    outlet = Outlet(gcs, tlog)

    carriers = make_carriers(opts.carriers, m)
    cables = cables_for(orbit, m.cables.stiffness_n_per_m, m.cables.damping_ns_per_m)
    lp = load_params(m)
    sim = Simulation(lp, orbit.b_frd_m, cables, carriers, orbit.wind_ned_mps, substeps=auto_substeps(orbit, lp, cables, carriers[0].dt_s))
    k0 = orbit.at_time(np.array([0.0]))
    held = LoadState(orbit.load_pos_ned_m.copy(), np.zeros(3), R_to_quat(orbit.R_ned_from_frd), np.zeros(3))
    rec = sim.start(held, 0.0, k0.pos_ned_m[0], k0.vel_ned_mps[0], k0.acc_ned_mps2[0])
    bridges = [VehicleBridge(carrier_sysid(i), carriers[i], socks[i], m.origin, outlet, opts.lockstep) for i in range(n)]
    for i, t_down in opts.link_down.items():
        bridges[i].link_down_at_s = float(t_down)
    load_pub = LoadPublisher(m.origin, outlet, orbit.load_pos_ned_m)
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
    wall0 = time.perf_counter()
    t_start_wall = None
    ac = m.aircraft
    worst_margin = math.inf
    try:
        # Wait on the ground clock (t = 0) until the streamer has taken control of everyone.
        next_hb = 0.0
        deadline = time.perf_counter() + opts.connect_timeout_s + 30.0
        while not all(b.ready for b in bridges):
            w = time.perf_counter()
            if w >= next_hb:
                for i, b in enumerate(bridges):
                    b.heartbeat(0.0)
                next_hb = w + 0.2
            select.select(socks, [], [], 0.02)
            for b in bridges:
                b.poll(0.0)
            if not proc.is_alive() or w > deadline:
                status = "no streamer took control of every carrier"
                raise _Abort()
        say(f"fly: {n} carriers armed in OFFBOARD; flying {duration:g} s {'in lockstep' if opts.lockstep else f'at {opts.speedup:g}x real time'}")
        t_start_wall = time.perf_counter()
        stalled = [False] * n
        next_progress = 5.0
        steps = int(round(duration / sim.dt_s))
        tol = 1e-6 if opts.lockstep else 1.0 / rate
        for _ in range(steps):
            t = sim.time_s
            for b in bridges:
                b.poll(t)
            if opts.lockstep:
                _wait_for_setpoints(bridges, socks, t, rate, stalled)
            for b in bridges:
                b.apply_due(t, tol)
            rec = sim.step()
            recorder.add(rec)
            for i, b in enumerate(bridges):
                b.publish(rec.time_s, rec.carriers[i], float(rec.tension_n[i]))
            ld = rec.load
            if rec.time_s + 1e-9 >= load_pub.next_s or (opts.progress and rec.time_s >= next_progress):
                R = quat_to_R(ld.quat_wxyz)
                pos_err = float(np.linalg.norm(ld.pos_ned_m - orbit.load_pos_ned_m))
                att_err = float(np.degrees(np.arccos(np.clip((np.trace(orbit.R_ned_from_frd.T @ R) - 1) / 2, -1, 1))))
                rpy = (float(np.arctan2(R[2, 1], R[2, 2])), float(np.arcsin(np.clip(-R[2, 0], -1, 1))), float(np.arctan2(R[1, 0], R[0, 0])))
                load_pub.publish(rec.time_s, ld.pos_ned_m, ld.vel_ned_mps, rpy, pos_err, att_err)
            worst_margin = min(worst_margin, min(st.airspeed_mps for st in rec.carriers) - ac.airspeed_min_mps)
            if opts.progress and rec.time_s >= next_progress:
                wall = time.perf_counter() - t_start_wall
                say(f"t = {rec.time_s:7.1f} s  {rec.time_s / max(wall, 1e-9):6.1f}x real time  airspeed margin {worst_margin:5.2f} m/s  "
                    f"load error {pos_err:6.3f} m {att_err:5.2f} deg  modes {','.join(st.mode[:3] for st in rec.carriers)}")
                next_progress += 5.0
            if not opts.lockstep:
                lag = t_start_wall + rec.time_s / opts.speedup - time.perf_counter()
                if lag > 0:
                    time.sleep(lag)
    except KeyboardInterrupt:
        status = "interrupted"
    except _Abort:
        pass
    finally:
        stop.set()
        try:
            srep = results.get(timeout=15.0)
        except queue.Empty:
            srep = {"status": "streamer did not report", "setpoints_sent": [], "link_losses": []}
        proc.join(timeout=5.0)
        if proc.is_alive():
            proc.terminate()
        tlog.close()
        for s in socks:
            s.close()
        if gcs is not None:
            gcs.close()
    wall_total = time.perf_counter() - (t_start_wall or wall0)
    flog = recorder.log(sim, orbit)
    write_csv(flog, out / "flight.csv", decimate=max(1, int(round(0.05 / sim.dt_s))))
    from .plots import plot_flight

    plot_flight(flog, orbit, out / "flight.png", f"{m.name}: {opts.carriers} carriers over MAVLink",
                (ac.airspeed_min_mps, ac.airspeed_max_mps), (ac.tension_min_n, ac.tension_max_n))
    if status == "ok" and srep.get("status") != "ok":
        status = srep["status"]
    return _summary(status, plan, flog, bridges, srep, wall_total, rate, opts, out)


class _Abort(Exception):
    pass


def _wait_for_setpoints(bridges, socks, t, rate, stalled) -> None:
    """Lockstep: block until every live carrier holds the setpoint of instant t."""
    need_ms = int(round(math.floor(t * rate + 1e-9) * 1000.0 / rate))
    waiting = [i for i, b in enumerate(bridges) if not b.has_setpoint_for(need_ms) and not b.link_down]
    for i in range(len(bridges)):
        if bridges[i].has_setpoint_for(need_ms):
            stalled[i] = False
    waiting = [i for i in waiting if not stalled[i]]
    if not waiting:
        return
    t0 = time.perf_counter()
    next_prompt = 0.0
    while waiting:
        w = time.perf_counter()
        if w >= next_prompt:
            for i in waiting:  # tell the streamer where the clock stands
                bridges[i]._send(bridges[i].mav.system_time_encode(1_767_225_600_000_000 + int(t * 1e6), int(round(t * 1000))), t)
            next_prompt = w + 0.02
        select.select([socks[i] for i in waiting], [], [], 0.01)
        for i in waiting:
            bridges[i].poll(t)
        if w - t0 > 1.0:
            for i in waiting:
                stalled[i] = True  # its setpoints stopped: fly on, its autopilot will loiter
            return
        waiting = [i for i in waiting if not bridges[i].has_setpoint_for(need_ms)]


def _summary(status, plan, flog, bridges, srep, wall_total, rate, opts, out) -> dict:
    orbit = plan.orbit
    met = flight_metrics(flog, orbit)
    received = [b.stats.setpoints_received for b in bridges]
    rates = []
    for b in bridges:
        st = b.stats
        if st.first_setpoint_s is not None and st.last_setpoint_s is not None and st.last_setpoint_s > st.first_setpoint_s:
            rates.append((st.setpoints_applied - 1) / (st.last_setpoint_s - st.first_setpoint_s))
    # Phase skew: for each setpoint instant every carrier received, the spread of wall arrival.
    common = set.intersection(*(set(b.stats.arrival_wall_s) for b in bridges)) if bridges else set()
    spreads = np.array([max(b.stats.arrival_wall_s[k] for b in bridges) - min(b.stats.arrival_wall_s[k] for b in bridges) for k in sorted(common)])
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
        "setpoints_received": received,
        "setpoint_rate_hz": {"requested": rate, "min": float(min(rates)) if rates else 0.0, "max": float(max(rates)) if rates else 0.0},
        "phase_skew_ms": {"max": float(spreads.max() * 1000) if spreads.size else None,
                          "p99": float(np.percentile(spreads, 99) * 1000) if spreads.size else None},
        "link_losses": srep.get("link_losses", []),
        "final_modes": [MODE_NAMES[b.reported_mode] for b in bridges],
        "malformed_packets": sum(b.stats.malformed for b in bridges),
        "files": {k: str(out / f) for k, f in (("plan", "plan.json"), ("tlog", "flight.tlog"), ("csv", "flight.csv"), ("plot", "flight.png"))},
    }
