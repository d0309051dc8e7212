"""The MAVLink-hosted fleet: every carrier behind its own MAVLink bridge on a UDP port.

MavlinkFleet implements sim.fleet.Fleet. It owns the carriers (JSBSim or ideal), each with its
companion computer (carriers/companion.py: it flies the plan itself when the ground link
fails) and its VehicleBridge on 127.0.0.1, plus the ground-station link and the .tlog. reset()
puts the carriers in their planned state and waits, on the ground clock (t = 0), until a
controller (the streamer) has armed every carrier in OFFBOARD with a first setpoint. Each step
it reads the sockets (the ground station's link too: its requests go to the bridges, whose
authority rules decide), waits for the setpoints of the instant (lockstep) or keeps pace with
the wall clock, hands the carriers their due setpoints, steps them and publishes their telemetry.

(Running part of the fleet in a worker process was measured: with the autopilot at 60 Hz the
exchange costs about what it saves on two cores, so everything stays in one process.)
"""

from __future__ import annotations

import dataclasses
import select
import time
from typing import Callable

import numpy as np

from ..carriers.base import Carrier, CarrierState, TargetSource
from ..carriers.companion import CompanionCarrier, FailsafeConfig
from ..errors import InputError
from ..mavlink.bridge import Outlet, VehicleBridge
from ..mavlink.dialects import GENERIC, Dialect
from ..mavlink.conventions import carrier_sysid, parse_udp_endpoint, tick_index, tick_ms
from ..mavlink.tlog import TlogWriter
from ..mavlink.udp import LinkImpairment, UdpSocket
from ..physics.geodesy import GeodeticOrigin

LOCKSTEP_GIVE_UP_S = 1.0
"""Lockstep: a carrier whose setpoints stopped is waited for this long (wall clock), then
flown on without them (its autopilot will loiter)."""


class FlightAborted(Exception):
    """The flight could not start (no controller took every carrier); the message says why."""


def bind_ports(endpoints: list[str]) -> list[int]:
    """Ports the simulated vehicles listen on, from the streamer's udpout strings (checked)."""
    ports = []
    for i, ep in enumerate(endpoints):
        try:
            kind, host, port = parse_udp_endpoint(ep)
        except ValueError as e:
            raise InputError(f"flight.carriers[{i}]: {e}") from None
        if kind != "udpout" or host not in ("127.0.0.1", "localhost"):
            raise InputError(f"flight.carriers[{i}]: a simulated carrier listens on 127.0.0.1, so the streamer needs udpout:127.0.0.1:PORT, got {ep!r}")
        ports.append(port)
    if len(set(ports)) != len(ports):
        raise InputError("flight.carriers: two carriers on one port")
    return ports


def ports_taken(ports: list[int]) -> list[int]:
    """Those of `ports` another process listens on (UDP, 127.0.0.1) at this moment."""
    taken = []
    for port in ports:
        try:
            UdpSocket(bind=("127.0.0.1", port)).close()
        except OSError:
            taken.append(port)
    return taken


def gcs_target(gcs: str, source: str = "--gcs") -> tuple[str, int]:
    """(host, port) of a ground-station link string udpout:HOST:PORT; errors name `source`."""
    try:
        kind, host, port = parse_udp_endpoint(gcs)
    except ValueError as e:
        raise InputError(f"{source}: {e}") from None
    if kind != "udpout":
        raise InputError(f"{source}: telemetry is sent out to a ground station: use udpout:HOST:PORT, got {gcs!r}")
    return host, port


def gcs_socket(gcs: str | None, source: str = "--gcs") -> UdpSocket | None:
    """The ground-station link (telemetry out to udpout:HOST:PORT), or None; errors name `source`."""
    if gcs is None:
        return None
    host, port = gcs_target(gcs, source)
    return UdpSocket(bind=("127.0.0.1" if host in ("127.0.0.1", "localhost") else "0.0.0.0", 0), target=(host, port))


class MavlinkFleet:
    """Carriers behind MAVLink bridges on `ports`, clocked in lockstep or at `speedup` x real time.

    plan: the team's TargetSource, loaded into every carrier's companion (None: no companions,
    a carrier whose setpoints stop falls back to its autopilot's loiter); failsafe: the
    companions' rule; key: the team's signing key (None: signing off); impairment: a function
    carrier index -> LinkImpairment of its radio (None: a clean link). controller_alive() is
    asked while waiting for control; connect_timeout_s bounds that wait. link_down: fault
    injection, carrier index -> simulation time its radio link dies, or (dies, comes back).
    """

    def __init__(self, carriers: list[Carrier], ports: list[int], origin: GeodeticOrigin, gcs: str | None,
                 tlog_path: str, *, lockstep: bool, speedup: float, rate_hz: float, gcs_source: str = "--gcs",
                 plan: TargetSource | None = None, failsafe: FailsafeConfig | None = None, key: bytes | None = None,
                 impairment: Callable[[int], LinkImpairment] | None = None, params: dict[str, float] | None = None,
                 dialect: Dialect = GENERIC,
                 link_down: dict[int, float | tuple[float, float]] | None = None, connect_timeout_s: float = 60.0,
                 controller_alive: Callable[[], bool] = lambda: True, say=None, progress: bool = True):
        self.lockstep, self.speedup, self.rate_hz = lockstep, speedup, rate_hz
        self.connect_timeout_s, self.controller_alive = connect_timeout_s, controller_alive
        self.say = say or (lambda s: None)
        self.progress = progress  # the start's line (events are said whatever it is)
        self.socks: list[UdpSocket] = []
        self.gcs = None
        try:
            for i, port in enumerate(ports):
                try:
                    self.socks.append(UdpSocket(bind=("127.0.0.1", port)))
                except OSError as e:
                    raise InputError(f"flight.carriers[{i}]: cannot listen on 127.0.0.1:{port} ({e.strerror})") from None
            self.gcs = gcs_socket(gcs, gcs_source)
        except InputError:
            self.close()
            raise
        if plan is not None:
            carriers = [CompanionCarrier(c, i, plan, failsafe or FailsafeConfig(), rate_hz) for i, c in enumerate(carriers)]
        self.carriers = carriers
        self.companions = [c for c in carriers if isinstance(c, CompanionCarrier)]
        self.tlog = TlogWriter(tlog_path)
        self.outlet = Outlet(self.gcs, self.tlog)
        self.bridges = [VehicleBridge(carrier_sysid(i), c, s, origin, self.outlet, lockstep, key=key,
                                      impairment=impairment(i) if impairment is not None else None,
                                      on_abort=self.team_abort if self.companions else None, params=params, dialect=dialect)
                        for i, (c, s) in enumerate(zip(carriers, self.socks))]
        self.aborted_at_s: float | None = None
        for i, when in (link_down or {}).items():
            down, up = (when, None) if isinstance(when, (int, float)) else when
            self.bridges[i].link_down_at_s = float(down)
            self.bridges[i].link_up_at_s = None if up is None else float(up)
        self.dt_s = carriers[0].dt_s
        self.tol = 1e-6 if lockstep else 1.0 / rate_hz
        self.stalled = [False] * len(self.bridges)
        self.stall_events: list[dict] = []  # lockstep waits that gave up: which carrier, when
        self.wall_start: float | None = None  # wall clock at the flight's t = 0 (after control was taken)

    @property
    def n(self) -> int:
        return len(self.carriers)

    # --- Fleet
    def reset(self, pos_ned_m, vel_ned_mps, acc_ned_mps2, hook_force_ned_n, time_s: float) -> list[CarrierState]:
        """Carriers in their planned state, then wait until the controller holds all of them."""
        states = [c.reset(pos_ned_m[i], vel_ned_mps[i], acc_ned_mps2[i], hook_force_ned_n[i], time_s) for i, c in enumerate(self.carriers)]
        for b in self.bridges:
            if b.impairment is not None:
                b.impairment.expect_start(time_s)
        self._wait_for_control(time_s)
        for b in self.bridges:  # a degraded radio degrades the flight, not the take-off
            if b.impairment is not None:
                b.impairment.start(time_s)
        d = self.bridges[0].d
        if self.progress:
            self.say(f"fly: {self.n} carriers armed in {d.mode_name(d.follow)}; flying "
                     f"{'in lockstep' if self.lockstep else f'at {self.speedup:g}x real time'}")
        self.wall_start = time.perf_counter()
        return states

    def step(self, time_s: float, hook_force_ned_n: np.ndarray) -> list[CarrierState]:
        for b in self.bridges:
            b.poll(time_s)
        self._poll_gcs(time_s)
        if self.lockstep:
            self._wait_for_setpoints(time_s)
        for b in self.bridges:
            b.apply_due(time_s, self.tol)
        states = [c.step(hook_force_ned_n[i]) for i, c in enumerate(self.carriers)]
        t1 = time_s + self.dt_s
        for i, b in enumerate(self.bridges):
            b.publish(t1, states[i], float(np.linalg.norm(hook_force_ned_n[i])))
            if b.d is not GENERIC:  # the log names modes as the stack does (generic: they are the same)
                states[i] = dataclasses.replace(states[i], mode=b.mode_label(states[i]))
        if not self.lockstep:
            self._idle_until(self.wall_start + t1 / self.speedup, t1)
        return states

    # --- the ground station and the team
    def _poll_gcs(self, time_s: float) -> None:
        """What a ground station sends back over its link goes to every bridge: each acts on what
        is addressed to it, under its own authority rules."""
        if self.gcs is None:
            return
        for data, _addr, arrival in self.gcs.recv_all():
            for b in self.bridges:
                b.handle(data, time_s, arrival)

    def team_abort(self, time_s: float) -> bool:
        """The team abort (a ground station's LOITER): every companion begins the safe action now."""
        if self.aborted_at_s is None:
            self.aborted_at_s = time_s
            for c in self.companions:
                c.begin_safe_action(time_s)
        return True

    def controller_silent_s(self) -> float | None:
        """Wall seconds since any carrier last heard its controller (None before control)."""
        heard = [b.stats.controller_heard_wall_s for b in self.bridges if b.stats.controller_heard_wall_s is not None]
        return time.time() - max(heard) if heard else None

    # --- clocks
    def _wait_for_control(self, time_s: float) -> None:
        """On the ground clock: answer the controller until every carrier is ready to fly."""
        next_hb = 0.0
        deadline = time.perf_counter() + self.connect_timeout_s
        listeners = [set(b.sock.peers) for b in self.bridges]
        while True:
            w = time.perf_counter()
            if w >= next_hb:
                next_hb = w + 0.2
                for b in self.bridges:
                    b.heartbeat(time_s)
            for i, b in enumerate(self.bridges):
                b.poll(time_s)
                if set(b.sock.peers) != listeners[i]:  # a new listener hears a heartbeat now, not at the next beat
                    listeners[i] = set(b.sock.peers)
                    b.heartbeat(time_s)
            self._poll_gcs(time_s)
            if all(b.ready for b in self.bridges):
                return
            if not self.controller_alive() or w > deadline:
                raise FlightAborted("no streamer took control of every carrier")
            select.select(self.socks, [], [], 0.01)  # its commands are answered as they arrive

    def _idle_until(self, wall_deadline: float, t: float) -> None:
        """Wall-clock mode: until the next step is due, read setpoints the moment they arrive
        (so their arrival, and the phase skew between carriers, is measured to the microsecond
        rather than to the step)."""
        while True:
            left = wall_deadline - time.perf_counter()
            if left <= 0:
                return
            ready, _, _ = select.select(self.socks, [], [], left)
            for s in ready:
                self.bridges[self.socks.index(s)].poll(t)

    def _wait_for_setpoints(self, t: float) -> None:
        """Lockstep: block until every live carrier holds the setpoint of instant t."""
        need_ms = tick_ms(tick_index(t, self.rate_hz), self.rate_hz)
        bs = self.bridges
        for i, b in enumerate(bs):
            if b.has_setpoint_for(need_ms):
                self.stalled[i] = False
        waiting = [i for i, b in enumerate(bs) if not b.has_setpoint_for(need_ms) and not b.link_down and not self.stalled[i]]
        if not waiting:
            return
        t0 = time.perf_counter()
        next_prompt = 0.0
        while waiting:
            w = time.perf_counter()
            if w >= next_prompt:
                for i in waiting:  # tell the streamer where the clock stands
                    bs[i].system_time(t)
                next_prompt = w + 0.02
            select.select([self.socks[i] for i in waiting], [], [], 0.01)
            for i in waiting:
                bs[i].poll(t)
            if w - t0 > LOCKSTEP_GIVE_UP_S:
                for i in waiting:
                    self.stalled[i] = True
                    why = "its radio link is down" if bs[i].link_down else f"last setpoint {bs[i].latest_ms / 1000:.2f} s"
                    self.say(f"fly: lockstep waited {LOCKSTEP_GIVE_UP_S:g} s for carrier {i} (system {bs[i].sysid}) at "
                             f"t = {t:.2f} s: no setpoint arrived ({why}); flying it on without")
                    self.stall_events.append({"carrier": i, "sysid": bs[i].sysid, "time_s": round(t, 3)})
                return
            waiting = [i for i in waiting if not bs[i].has_setpoint_for(need_ms)]

    # --- the end
    def finish(self) -> list[dict]:
        """Per carrier: final mode and what it measured of the stream; closes everything."""
        out = []
        for i, b in enumerate(self.bridges):
            st = b.stats
            c = self.carriers[i]
            comp = ({"mode": c.mode, "events": c.events, "link_setpoints_ignored": c.link_setpoints_ignored}
                    if isinstance(c, CompanionCarrier) else None)
            out.append({"sysid": b.sysid, "mode": b.d.mode_name(b.reported_mode), "received": st.setpoints_received,
                        "applied": st.setpoints_applied, "first_s": st.first_setpoint_s, "last_s": st.last_setpoint_s,
                        "malformed": st.malformed, "refused": dict(st.refused), "signatures": dict(b.verifier.counts),
                        "parameters_set": dict(st.params_set),
                        "controller": b.controller, "companion": comp,
                        "dropped_by_impairment": b.impairment.dropped if b.impairment is not None else 0,
                        "arrival_wall_s": dict(st.arrival_wall_s)})
        self.tlog.close()
        self.close()
        return out

    def close(self) -> None:
        for s in self.socks:
            s.close()
        if self.gcs is not None:
            self.gcs.close()
