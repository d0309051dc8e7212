"""Simulated vehicles: the carriers with their MAVLink bridges.

A VehicleHost owns the carriers (JSBSim or ideal) and, for each, its VehicleBridge on its own
UDP port, plus the ground-station link and the .tlog. Each simulation step the flight loop
hands it the cable forces; it reads the sockets, waits for the setpoints of the instant
(lockstep), steps the carriers, publishes their telemetry and returns their states.

(Running part of the fleet in a worker process was measured: with the autopilot at 60 Hz the
exchange costs about what it saves on two cores, so everything stays in one process.)
"""

from __future__ import annotations

import math
import select
import time

import numpy as np

from .carriers.base import CarrierState
from .errors import InputError
from .mavlink.bridge import Outlet, UdpSocket, VehicleBridge
from .mavlink.conventions import MODE_NAMES, carrier_sysid, parse_udp_endpoint
from .mavlink.tlog import TlogWriter
from .mission import Mission

LOCKSTEP_GIVE_UP_S = 1.0
"""Lockstep: a carrier whose setpoints stopped is waited for this long (wall clock), then
flown on without them (its autopilot will loiter)."""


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


class VehicleHost:
    def __init__(self, m: Mission, ports: list[int], carrier_kind: str, gcs: str | None, tlog_path: str,
                 lockstep: bool, rate_hz: float, link_down: dict[int, float] | None = None):
        from .sim.flight import make_carriers

        self.lockstep, self.rate_hz = lockstep, rate_hz
        self.socks: list[UdpSocket] = []
        self.gcs = None
        try:
            for i, port in enumerate(ports):
                try:
                    self.socks.append(UdpSocket(bind=("127.0.0.1", port)))
                except OSError as e:
                    raise InputError(f"flight.carriers[{i}]: cannot listen on 127.0.0.1:{port} ({e.strerror})") from None
            if gcs is not None:
                try:
                    kind, host, port = parse_udp_endpoint(gcs)
                except ValueError as e:
                    raise InputError(f"--gcs: {e}") from None
                if kind != "udpout":
                    raise InputError(f"--gcs: telemetry is sent out to a ground station: use udpout:HOST:PORT, got {gcs!r}")
                self.gcs = UdpSocket(bind=("127.0.0.1" if host in ("127.0.0.1", "localhost") else "0.0.0.0", 0), target=(host, port))
        except InputError:
            self.close()
            raise
        self.carriers = make_carriers(carrier_kind, m)
        self.tlog = TlogWriter(tlog_path)
        self.outlet = Outlet(self.gcs, self.tlog)
        self.bridges = [VehicleBridge(carrier_sysid(i), c, s, m.origin, self.outlet, lockstep)
                        for i, (c, s) in enumerate(zip(self.carriers, self.socks))]
        for i, t_down in (link_down or {}).items():
            self.bridges[i].link_down_at_s = float(t_down)
        self.dt_s = self.carriers[0].dt_s
        self.tol = 1e-6 if lockstep else 1.0 / rate_hz
        self.stalled = [False] * len(self.bridges)

    def reset(self, pos, vel, acc, forces) -> list[CarrierState]:
        return [c.reset(pos[i], vel[i], acc[i], forces[i], 0.0) for i, c in enumerate(self.carriers)]

    def ground(self, heartbeat: bool) -> bool:
        """On the ground clock (t = 0): answer the streamer; True when all are ready to fly."""
        if heartbeat:
            for b in self.bridges:
                b.heartbeat(0.0)
        for b in self.bridges:
            b.poll(0.0)
        return all(b.ready for b in self.bridges)

    def step(self, t: float, forces: np.ndarray, tensions: np.ndarray) -> list[CarrierState]:
        for b in self.bridges:
            b.poll(t)
        if self.lockstep:
            self._wait_for_setpoints(t)
        for b in self.bridges:
            b.apply_due(t, self.tol)
        states = [c.step(forces[i]) for i, c in enumerate(self.carriers)]
        t1 = t + self.dt_s
        for i, b in enumerate(self.bridges):
            b.publish(t1, states[i], float(tensions[i]))
        return states

    def idle_until(self, wall_deadline: float, t: float) -> None:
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
        rate = self.rate_hz
        need_ms = int(round(math.floor(t * rate + 1e-9) * 1000.0 / rate))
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
                return
            waiting = [i for i in waiting if not bs[i].has_setpoint_for(need_ms)]

    def finish(self) -> list[dict]:
        """Per carrier: final mode and what it measured of the stream; closes everything."""
        out = []
        for b in self.bridges:
            st = b.stats
            out.append({"sysid": b.sysid, "mode": MODE_NAMES[b.reported_mode], "received": st.setpoints_received,
                        "applied": st.setpoints_applied, "first_s": st.first_setpoint_s, "last_s": st.last_setpoint_s,
                        "malformed": st.malformed, "arrival_wall_s": dict(st.arrival_wall_s)})
        self.tlog.close()
        self.close()
        return out

    def close(self) -> None:
        for s in self.socks:
            s.close()
        if self.gcs is not None:
            self.gcs.close()
