"""The simulation side of MAVLink: one MAVLink 2 vehicle per carrier (the load's links: load_link.py).

Each vehicle speaks one flight stack's dialect (mavlink/dialects.py: generic, px4, ardupilot):
its HEARTBEAT and modes, AUTOPILOT_VERSION, parameters, and which setpoints it honours and how
(the generic vehicle takes every SET_POSITION_TARGET field; PX4 a path through the point;
ArduPlane attitude targets and a guided altitude). tests/test_dialects.py holds them row by row.

A VehicleBridge owns a UDP socket bound on 127.0.0.1 (the way a SITL autopilot listens). Each
simulation step the flight loop calls poll() (read every waiting datagram, act on what may act
on this vehicle), apply_due() (hand the carrier the latest setpoint that is due) and publish()
(telemetry at autopilot-like rates, stamped with the simulation clock). Everything it sends also
goes to the ground-station link and the .tlog.

What a vehicle obeys (its authority rules):
- With signing on (a team key), every packet must carry a good signature with a timestamp above
  the last of its stream (mavlink/signing.py); everything else is refused and counted.
- The controller is the system and component that first put the vehicle into the stack's
  offboard mode (OFFBOARD; ArduPlane's GUIDED; PX4 only once its setpoints stream). From
  then on only the controller's setpoints and commands are obeyed. A ground station (system
  255, or component MAV_COMP_ID_MISSIONPLANNER) can never become the controller.
- A ground station may send one command: the team abort, MAV_CMD_DO_SET_MODE to the stack's
  loiter (PX4's AUTO.LOITER, ArduPlane's LOITER).
  It is accepted (when the vehicle has a companion to run the team's safe action, see
  carriers/companion.py) and handed to on_abort, which applies it to the whole team at once;
  a lone carrier loitering would drop the load on the others. Every other command from anyone
  but the controller is answered COMMAND_ACK DENIED; setpoints from anyone else are ignored.
- Read-only requests (parameters, AUTOPILOT_VERSION, HEARTBEAT, the mission count) are answered
  to anyone, signed or not, at most UNSIGNED_ANSWERS_PER_S a second when unsigned: they reveal
  no more than the telemetry every listener hears. Only the controller may set a parameter,
  and only the dialect's settable ones inside their range (the autopilot is retuned; in
  lockstep with the next setpoint); every other PARAM_SET is answered with the unchanged value.
  An unsigned or wrongly signed command is answered COMMAND_ACK DENIED (at the same bounded
  rate) and changes nothing.
- Setpoints stamped more than SETPOINT_FUTURE_S ahead are refused, and at most MAX_QUEUE wait.
- The controller may slow or stop each telemetry stream on the vehicle's socket
  (MAV_CMD_SET_MESSAGE_INTERVAL, as on PX4 per MAVLink instance); the ground-station link and
  the .tlog keep the default periods of conventions.TELEMETRY_PERIODS_S.
Refusals are counted per reason in stats.refused, sent as NAMED_VALUE_INT REFUSED at 1 Hz, and
said once per source in a STATUSTEXT. Malformed datagrams and unknown messages change nothing.

Here: the vehicle, what it receives and whom it obeys; what it sends is telemetry.py's, how it
reads a setpoint setpoints.py's, its commands, modes and parameters commands.py's (mixins).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..carriers.base import Carrier, Setpoint
from ..physics.geodesy import GeodeticOrigin
from .commands import VehicleCommands, _is_gcs
from .conventions import (CARRIER_COMPID, TELEMETRY_MSGIDS, TELEMETRY_PERIODS_S, apm2, carrier_link_id, mavlink2, new_parser,
                          parse_datagram)
from .dialects import GENERIC, Dialect
from .setpoints import VehicleSetpoints
from .signing import Verifier, sign_outgoing
from .telemetry import SEVERITY_WARNING, Outlet, VehicleTelemetry
from .udp import LinkImpairment, UdpSocket

M = mavlink2

SETPOINT_FUTURE_S = 2.0
"""A setpoint stamped further ahead of the vehicle's clock than this is refused (the streamer
runs at most half a second ahead)."""
MAX_QUEUE = 256
UNSIGNED_ANSWERS_PER_S = 20.0
READ_ONLY = {"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "MISSION_REQUEST_LIST"}
READ_ONLY_COMMANDS = {M.MAV_CMD_REQUEST_MESSAGE, M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES}
STREAM_BY_ID = {float(i): name for name, i in TELEMETRY_MSGIDS.items()}
"""The telemetry streams by SET_MESSAGE_INTERVAL's param1 (a float)."""


class RateBudget:
    """At most rate_per_s events a (wall) second, in bursts of up to `burst`: a token bucket."""

    def __init__(self, rate_per_s: float, burst: float):
        self.rate, self.burst = rate_per_s, burst
        self.tokens, self.t = burst, time.monotonic()

    def take(self) -> bool:
        now = time.monotonic()
        self.tokens = min(self.burst, self.tokens + (now - self.t) * self.rate)
        self.t = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        return False


@dataclass
class BridgeStats:
    """What one vehicle measured about the stream it received (simulation clock).

    refused: per reason, what was not obeyed; controller_heard_s: when the controller was last
    heard (simulation time); arrival_wall_s: setpoint time_boot_ms -> arrival (s since the epoch)."""

    setpoints_received: int = 0
    setpoints_applied: int = 0
    first_setpoint_s: float | None = None
    last_setpoint_s: float | None = None
    malformed: int = 0
    ignored: int = 0
    commands: int = 0
    refused: dict[str, int] = field(default_factory=dict)
    unsigned_reads: int = 0  # read-only requests answered without a signature
    params_set: dict[str, int] = field(default_factory=dict)  # parameter name -> sets accepted
    controller_heard_s: float | None = None
    controller_heard_wall_s: float | None = None
    arrival_wall_s: dict[int, float] = field(default_factory=dict)


class VehicleBridge(VehicleTelemetry, VehicleSetpoints, VehicleCommands):
    """MAVLink face of one simulated carrier (system id sysid, component 1, fixed wing).

    Setpoints are honoured only from the controller, in OFFBOARD and while armed; each carries
    its phase-clock time in time_boot_ms and is applied when the simulation reaches that time
    (lockstep) or on arrival (wall clock). key: the team's signing key (None: signing off);
    impairment: a degraded radio on purpose; on_abort(time_s) -> bool: the team abort (None: a
    ground station's abort is denied); params: the team's read-only parameters (the companion's rule), besides
    the dialect's own; dialect: the flight stack it speaks (mavlink/dialects.py).
    When the carrier's autopilot falls back to loitering after a setpoint timeout, the
    HEARTBEAT's mode says LOITER and a STATUSTEXT says why; so does a companion holding the orbit.
    """

    def __init__(self, sysid: int, carrier: Carrier, sock: UdpSocket, origin: GeodeticOrigin, outlet: Outlet,
                 lockstep: bool = False, *, key: bytes | None = None, impairment: LinkImpairment | None = None,
                 on_abort: Callable[[float], bool] | None = None, params: dict[str, float] | None = None,
                 dialect: Dialect = GENERIC):
        self.sysid, self.carrier, self.sock, self.origin, self.outlet = sysid, carrier, sock, origin, outlet
        self.lockstep = lockstep
        self.mav = new_parser(sysid, CARRIER_COMPID, ardupilotmega=dialect.autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA)
        if key is not None:
            sign_outgoing(self.mav, key, carrier_link_id(sysid))
        self.verifier = Verifier(key)
        self.parser = new_parser()
        self.impairment = impairment
        self.on_abort = on_abort
        self.d = dialect
        # the stack's own parameters (its system id, the autopilot settings it names), then the
        # team's (the companion's rule): name -> (dialect Param or None, value)
        settings = carrier.autopilot_settings()
        self.params: dict[str, tuple] = {}
        for prm in dialect.params:
            v = float(sysid) if prm.field is None else settings.get(prm.field)
            if v is not None:
                self.params[prm.name] = (prm, float(v))
        for name, v in (params or {}).items():
            self.params[name] = (None, float(v))
        self.armed = False
        self.mode = dialect.manual
        self.reported_mode = dialect.manual
        self._stream_wall: dict[tuple[int, int], list[float]] = {}  # source -> arrival of its last setpoints (wall s)
        self._pending_settings: dict[str, float] = {}  # lockstep: a parameter set waits for the next setpoint
        self.controller: tuple[int, int] | None = None
        self.controller_addr: tuple[str, int] | None = None
        self.queue: list[tuple[Setpoint, float]] = []  # (setpoint, earliest simulation time to apply it)
        self.latest_ms = -1  # time_boot_ms of the newest setpoint received
        self.applied_time_s: float | None = None
        self.stats = BridgeStats()
        self._told: set = set()  # (source, reason) already said in a STATUSTEXT
        self._answers = RateBudget(UNSIGNED_ANSWERS_PER_S, UNSIGNED_ANSWERS_PER_S)
        # The outlet (ground station, .tlog) gets every stream at its default period; this socket's
        # peers get those packets, or fewer: its controller may slow or stop a stream on this link
        # (SET_MESSAGE_INTERVAL; None: off). Every packet goes to the outlet, so the ground
        # station's sequence numbers have no gaps.
        self.periods_s = {**TELEMETRY_PERIODS_S, **dialect.telemetry}  # the stack's streams and default periods
        self.stream_by_id = {**STREAM_BY_ID, **{float(getattr(apm2, f"MAVLINK_MSG_ID_{k}")): k for k in dialect.telemetry}}
        self.link_periods_s: dict[str, float | None] = dict(self.periods_s)
        self._next = {name: 0.0 for name in self.periods_s}
        self._next_link = {name: 0.0 for name in self.periods_s}
        self._next_due = 0.0  # min of _next: most steps have nothing to send
        self._tension_n = 0.0
        self.link_down_at_s: float | None = None  # fault injection: the radio link dies then
        self.link_up_at_s: float | None = None  # ... and comes back then (None: never)
        self.time_s = 0.0
        self._companion_mode = None
        self._lapsed = False
        self._guided_point: np.ndarray | None = None  # ArduPlane: the point GUIDED loiters about

    def poll(self, time_s: float) -> None:
        """Read and act on every waiting datagram."""
        self.time_s = time_s
        for data, addr, arrival in self.sock.recv_all():
            if self.link_down:
                continue  # the radio is dead: nothing arrives
            self.handle(data, time_s, arrival, addr)

    def handle(self, data: bytes, time_s: float, arrival_s: float | None = None, addr: tuple[str, int] | None = None) -> None:
        """Act on one datagram received at arrival_s (s since the epoch; default: now) from addr."""
        if self.impairment is not None and not self.impairment.passes(time_s, data):
            return
        self._arrival_s = time.time() if arrival_s is None else arrival_s
        msgs = parse_datagram(self.parser, data)
        if not msgs:
            self.stats.malformed += 1
        for msg in msgs:
            t = msg.get_type()
            if t == "BAD_DATA":
                self.stats.malformed += 1
                continue
            src = (msg.get_srcSystem(), msg.get_srcComponent())
            why = self.verifier.check(msg.get_msgbuf(), *src)
            if why is not None:
                read_only = t in READ_ONLY or (t == "COMMAND_LONG" and msg.command in READ_ONLY_COMMANDS)
                if why == "unsigned" and read_only and self._answers.take():
                    self.stats.unsigned_reads += 1
                    self._dispatch_guarded(t, msg, time_s, src, None)
                    continue
                self._refuse(why, src, time_s)
                if t == "COMMAND_LONG" and self._addressed(msg) and self._answers.take():
                    self._ack(msg.command, M.MAV_RESULT_DENIED, src, time_s)
                continue
            if self.outlet.tlog is not None:
                self.outlet.tlog.write(time_s, msg.get_msgbuf())
            if addr is not None and (src == self.controller or self.controller is None or _is_gcs(*src)):
                # who hears this vehicle: its controller (never dropped), ground stations, and
                # before anyone took control whoever talked to it
                self.sock.add_peer(addr, pin=src == self.controller)
            if src == self.controller:
                self.stats.controller_heard_s = time_s
                self.stats.controller_heard_wall_s = self._arrival_s
            self._dispatch_guarded(t, msg, time_s, src, addr)

    def _dispatch_guarded(self, t: str, msg, time_s: float, src: tuple[int, int], addr) -> None:
        try:
            self._dispatch(t, msg, time_s, src, addr)
        except (ValueError, TypeError, AttributeError, OverflowError):
            self.stats.malformed += 1  # a well-formed packet with nonsense in it

    def _refuse(self, reason: str, src: tuple[int, int], time_s: float, say: str | None = None) -> None:
        self.stats.refused[reason] = self.stats.refused.get(reason, 0) + 1
        if (src, reason) not in self._told and len(self._told) < 64:
            self._told.add((src, reason))
            self.statustext(time_s, say or f"refused {src[0]}/{src[1]}: {reason}", SEVERITY_WARNING)

    def _addressed(self, msg) -> bool:
        ts, tc = getattr(msg, "target_system", 0), getattr(msg, "target_component", 0)
        return ts in (0, self.sysid) and tc in (0, CARRIER_COMPID)

    def _dispatch(self, t: str, msg, time_s: float, src: tuple[int, int], addr) -> None:
        if t in ("SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT") or (
                t == "SET_ATTITUDE_TARGET" and self.d.setpoints != "full"):
            if not self._addressed(msg) or msg.target_system != self.sysid:
                self.stats.ignored += 1
                return
            if self.controller is None:
                # PX4's rule: a setpoint stream comes before OFFBOARD (remembered per source)
                arrivals = self._stream_wall.setdefault(src, [])
                arrivals.append(self._arrival_s)
                del arrivals[:-3]
                self.stats.ignored += 1
                return
            if src != self.controller:
                self._refuse("setpoint from another than the controller", src, time_s)
                return
            sp = self._setpoint(t, msg)
            if sp is None:
                self.stats.ignored += 1
                return
            self.stats.setpoints_received += 1
            if self.mode != self.d.follow or not self.armed:
                self.stats.ignored += 1
                return
            if self._pending_settings:  # lockstep: a parameter set takes effect with the next setpoint
                sp = dataclasses.replace(sp, settings=self._pending_settings)
                self._pending_settings = {}
            if sp.time_s > time_s + SETPOINT_FUTURE_S:
                self._refuse("setpoint stamped too far ahead", src, time_s)
                return
            ms = int(msg.time_boot_ms)
            self.stats.arrival_wall_s.setdefault(ms, self._arrival_s)
            if len(self.stats.arrival_wall_s) > 1 << 17:  # a day of ticks at most
                self.stats.arrival_wall_s.pop(next(iter(self.stats.arrival_wall_s)))
            self.latest_ms = max(self.latest_ms, ms)
            delay = self.impairment.latency_s if self.impairment is not None else 0.0
            self.queue.append((sp, time_s + delay))
            if len(self.queue) > MAX_QUEUE:
                self.queue.pop(0)
                self._refuse("setpoint queue full", src, time_s)
        elif t == "COMMAND_LONG":
            if not self._addressed(msg) or msg.target_system != self.sysid:
                self.stats.ignored += 1
                return
            self.stats.commands += 1
            self._command(msg, time_s, src, addr)
        elif t == "SET_MODE":
            if msg.target_system != self.sysid:
                self.stats.ignored += 1
                return
            self._set_mode(int(msg.base_mode), int(msg.custom_mode), time_s, src, addr, ack=None)
        elif t in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET") and self._addressed(msg):
            self._param(t, msg, time_s, src)
        elif t == "MISSION_REQUEST_LIST" and self._addressed(msg):
            self._send(self.mav.mission_count_encode(msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type), time_s)
        else:
            self.stats.ignored += 1
