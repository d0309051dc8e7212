"""The simulation side of MAVLink: one MAVLink 2 vehicle per carrier, and the load's publisher.

A VehicleBridge owns a UDP socket bound on 127.0.0.1 (the way a SITL autopilot listens) and
answers whoever talks to it. Each simulation step the flight loop calls poll() (read every
waiting datagram, act on what is addressed to this vehicle), apply_due() (hand the carrier the
latest setpoint that is due) and publish() (telemetry at autopilot-like rates, stamped with the
simulation clock). Everything it sends also goes to the ground-station link and the .tlog.

Malformed datagrams, messages for other vehicles and unknown messages change nothing.
"""

from __future__ import annotations

import math
import socket
import struct
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from ..carriers.base import Carrier, CarrierState, Setpoint
from ..physics.geodesy import GeodeticOrigin, geodetic_to_ned, ned_to_geodetic
from .conventions import (
    CARRIER_COMPID,
    IGNORE_ACC,
    IGNORE_POS,
    IGNORE_VEL,
    LOAD_SYSID,
    MODE_LOITER,
    MODE_MANUAL,
    MODE_NAMES,
    MODE_OFFBOARD,
    TELEMETRY_PERIODS_S,
    mavlink2,
    new_parser,
    parse_datagram,
)
from .tlog import EPOCH_US, TlogWriter

M = mavlink2
SEVERITY_NOTICE = M.MAV_SEVERITY_NOTICE
SEVERITY_WARNING = M.MAV_SEVERITY_WARNING


_SO_TIMESTAMPNS = 35  # Linux: the kernel stamps each datagram's arrival (struct timespec, CLOCK_REALTIME)
_STAMP_SPACE = socket.CMSG_SPACE(16)


def _kernel_stamp(ancillary) -> float:
    """The receive timestamp among a datagram's ancillary data (s since the epoch), else now."""
    for level, kind, data in ancillary:
        if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(data) >= 16:
            sec, nsec = struct.unpack("qq", data[:16])
            return sec + 1e-9 * nsec
    return time.time()


class UdpSocket:
    """A non-blocking UDP socket that replies to every peer it has heard from (like pymavlink's
    udpin), or sends to one fixed address (udpout).

    recv_all() returns each datagram with its arrival time: the kernel's receive timestamp where
    the platform gives one (Linux), so the arrival is measured when the datagram reached the
    socket and not when this process got round to reading it; time.time() otherwise.
    """

    def __init__(self, bind: tuple[str, int] | None = None, target: tuple[str, int] | None = None):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
            self._stamped = sys.platform.startswith("linux")
        except OSError:
            self._stamped = False
        if bind is not None:
            self.sock.bind(bind)  # no SO_REUSEADDR: two vehicles on one port must fail loudly
        self.target = target
        self.peers: list[tuple[str, int]] = [] if target is None else [target]

    @property
    def port(self) -> int:
        return self.sock.getsockname()[1]

    def recv_all(self) -> list[tuple[bytes, tuple[str, int], float]]:
        """Every waiting datagram as (data, sender, arrival time in s since the epoch)."""
        out = []
        while True:
            try:
                if self._stamped:
                    data, anc, _flags, addr = self.sock.recvmsg(65535, _STAMP_SPACE)
                    arrival = _kernel_stamp(anc)
                else:
                    (data, addr), arrival = self.sock.recvfrom(65535), time.time()
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:  # e.g. ICMP port unreachable reported on a udpout socket
                continue
            if self.target is None and addr not in self.peers:
                self.peers.append(addr)
            out.append((data, addr, arrival))

    def send(self, packet: bytes) -> None:
        for p in self.peers:
            try:
                self.sock.sendto(packet, p)
            except OSError:
                pass  # nobody listening (a ground station that is not running): not our problem

    def fileno(self) -> int:
        return self.sock.fileno()

    def close(self) -> None:
        self.sock.close()


class Outlet:
    """Where a vehicle's packets go besides its own peer: the ground station and the .tlog."""

    def __init__(self, gcs: UdpSocket | None, tlog: TlogWriter | None):
        self.gcs, self.tlog = gcs, tlog

    def copy(self, time_s: float, packet: bytes) -> None:
        if self.gcs is not None:
            self.gcs.send(packet)
        if self.tlog is not None:
            self.tlog.write(time_s, packet)


@dataclass
class BridgeStats:
    """What one vehicle measured about the stream it received (simulation clock)."""

    setpoints_received: int = 0
    setpoints_applied: int = 0
    first_setpoint_s: float | None = None
    last_setpoint_s: float | None = None
    malformed: int = 0
    ignored: int = 0
    commands: int = 0
    arrival_wall_s: dict[int, float] = field(default_factory=dict)  # setpoint time_boot_ms -> arrival (s since the epoch)


class VehicleBridge:
    """MAVLink face of one simulated carrier (system id sysid, component 1, fixed wing).

    Setpoints are honoured only in OFFBOARD mode and while armed; each carries its phase-clock
    time in time_boot_ms and is applied when the simulation reaches that time (lockstep) or on
    arrival (wall clock). When the carrier's autopilot falls back to loitering after a setpoint
    timeout, the HEARTBEAT's mode says LOITER and a STATUSTEXT says why.
    """

    def __init__(self, sysid: int, carrier: Carrier, sock: UdpSocket, origin: GeodeticOrigin, outlet: Outlet,
                 lockstep: bool = False):
        self.sysid, self.carrier, self.sock, self.origin, self.outlet = sysid, carrier, sock, origin, outlet
        self.lockstep = lockstep
        self.mav = new_parser(sysid, CARRIER_COMPID)
        self.parser = new_parser()
        self.armed = False
        self.mode = MODE_MANUAL
        self.reported_mode = MODE_MANUAL
        self.queue: list[Setpoint] = []
        self.latest_ms = -1  # time_boot_ms of the newest setpoint received
        self.applied_time_s: float | None = None
        self.stats = BridgeStats()
        self._next = {name: 0.0 for name in TELEMETRY_PERIODS_S}
        self._next_due = 0.0  # min of _next: most steps have nothing to send
        self._tension_n = 0.0
        self.link_down_at_s: float | None = None  # fault injection: the radio link dies then
        self.time_s = 0.0

    # --- sending
    def _send(self, msg, time_s: float, to_peer: bool = True) -> None:
        packet = msg.pack(self.mav)
        if to_peer and not self.link_down:
            self.sock.send(packet)
        self.outlet.copy(time_s, packet)

    @property
    def link_down(self) -> bool:
        return self.link_down_at_s is not None and self.time_s >= self.link_down_at_s

    def heartbeat(self, time_s: float) -> None:
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            base |= M.MAV_MODE_FLAG_SAFETY_ARMED
        if self.reported_mode == MODE_OFFBOARD:
            base |= M.MAV_MODE_FLAG_GUIDED_ENABLED
        elif self.reported_mode == MODE_LOITER:
            base |= M.MAV_MODE_FLAG_AUTO_ENABLED
        status = M.MAV_STATE_ACTIVE if self.armed else M.MAV_STATE_STANDBY
        self._send(self.mav.heartbeat_encode(M.MAV_TYPE_FIXED_WING, M.MAV_AUTOPILOT_GENERIC, base, self.reported_mode, status), time_s)

    def system_time(self, time_s: float) -> None:
        """SYSTEM_TIME now: in lockstep it tells the streamer where the clock stands."""
        self._send(self.mav.system_time_encode(EPOCH_US + int(round(time_s * 1e6)), int(round(time_s * 1000))), time_s)

    def statustext(self, time_s: float, text: str, severity: int = SEVERITY_NOTICE) -> None:
        self._send(self.mav.statustext_encode(severity, text.encode()[:50]), time_s)

    def publish(self, time_s: float, st: CarrierState, tension_n: float) -> None:
        """Telemetry due at time_s (simulation clock)."""
        self.time_s = time_s
        self._tension_n = tension_n
        self._track_mode(time_s, st)
        if time_s + 1e-9 < self._next_due:
            return
        nxt = self._next
        ms = int(round(time_s * 1000))
        for name, period in TELEMETRY_PERIODS_S.items():
            if time_s + 1e-9 < nxt[name]:
                continue
            nxt[name] = max(nxt[name] + period, time_s)
            if name == "HEARTBEAT":
                self.heartbeat(time_s)
            elif name == "SYS_STATUS":
                sensors = M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL | M.MAV_SYS_STATUS_SENSOR_GPS
                cur = st.aero.current_a if st.aero is not None else 0.0
                self._send(self.mav.sys_status_encode(sensors, sensors, sensors, 200, 16000, int(cur * 100), -1, 0, 0, 0, 0, 0, 0), time_s)
            elif name == "SYSTEM_TIME":
                self.system_time(time_s)
            elif name == "GLOBAL_POSITION_INT":
                lat, lon, alt = ned_to_geodetic(self.origin, np.asarray(st.hook_pos_ned_m))
                v = st.vel_ned_mps
                hdg = int(round(math.degrees(st.yaw_rad) * 100)) % 36000
                self._send(self.mav.global_position_int_encode(ms, int(round(float(lat) * 1e7)), int(round(float(lon) * 1e7)),
                                                               int(round(float(alt) * 1000)), int(round(-st.hook_pos_ned_m[2] * 1000)),
                                                               int(round(v[0] * 100)), int(round(v[1] * 100)), int(round(v[2] * 100)), hdg), time_s)
            elif name == "LOCAL_POSITION_NED":
                p, v = st.hook_pos_ned_m, st.vel_ned_mps
                self._send(self.mav.local_position_ned_encode(ms, p[0], p[1], p[2], v[0], v[1], v[2]), time_s)
            elif name == "ATTITUDE":
                self._send(self.mav.attitude_encode(ms, st.roll_rad, st.pitch_rad, st.yaw_rad, *st.body_rates_frd_rps), time_s)
            elif name == "VFR_HUD":
                v = st.vel_ned_mps
                self._send(self.mav.vfr_hud_encode(st.airspeed_mps, math.hypot(v[0], v[1]), int(round(math.degrees(st.yaw_rad))) % 360,
                                                   int(round(100 * st.throttle)), float(self.origin.alt_m - st.hook_pos_ned_m[2]), -v[2]), time_s)
            elif name == "NAMED_VALUE_FLOAT":
                self._send(self.mav.named_value_float_encode(ms, b"TENSION", float(tension_n)), time_s)
        self._next_due = min(nxt.values())

    def _track_mode(self, time_s: float, st: CarrierState) -> None:
        """The mode a ground station sees: the commanded one, or LOITER when the autopilot fell
        back after losing its setpoints (said once, with the reason)."""
        mode = self.mode
        if self.mode == MODE_OFFBOARD and st.mode == "LOITER":
            mode = MODE_LOITER
        if mode != self.reported_mode:
            old = self.reported_mode
            self.reported_mode = mode
            if mode == MODE_LOITER and old == MODE_OFFBOARD:
                self.statustext(time_s, "setpoints lost: loitering around the last target", SEVERITY_WARNING)
            elif mode == MODE_OFFBOARD and old == MODE_LOITER:
                self.statustext(time_s, "setpoints resumed: OFFBOARD")
            self.heartbeat(time_s)

    # --- receiving
    def poll(self, time_s: float) -> None:
        """Read and act on every waiting datagram."""
        self.time_s = time_s
        for data, _addr, arrival in self.sock.recv_all():
            if self.link_down:
                continue  # the radio is dead: nothing arrives
            self.handle(data, time_s, arrival)

    def handle(self, data: bytes, time_s: float, arrival_s: float | None = None) -> None:
        """Act on one datagram received at arrival_s (s since the epoch; default: now)."""
        self._arrival_s = time.time() if arrival_s is None else arrival_s
        msgs = parse_datagram(self.parser, data)
        if not msgs:
            self.stats.malformed += 1
        for msg in msgs:
            t = msg.get_type()
            if t == "BAD_DATA":
                self.stats.malformed += 1
                continue
            if self.outlet.tlog is not None:
                self.outlet.tlog.write(time_s, msg.get_msgbuf())
            try:
                self._dispatch(t, msg, time_s)
            except (ValueError, TypeError, AttributeError, OverflowError):
                self.stats.malformed += 1  # a well-formed packet with nonsense in it

    def _addressed(self, msg) -> bool:
        ts, tc = getattr(msg, "target_system", 0), getattr(msg, "target_component", 0)
        return ts in (0, self.sysid) and tc in (0, CARRIER_COMPID)

    def _dispatch(self, t: str, msg, time_s: float) -> None:
        if t in ("SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT"):
            if not self._addressed(msg) or msg.target_system != self.sysid:
                self.stats.ignored += 1
                return
            sp = self._setpoint(t, msg)
            if sp is None:
                self.stats.ignored += 1
                return
            self.stats.setpoints_received += 1
            if self.mode != MODE_OFFBOARD or not self.armed:
                self.stats.ignored += 1
                return
            ms = int(msg.time_boot_ms)
            self.stats.arrival_wall_s.setdefault(ms, self._arrival_s)
            self.latest_ms = max(self.latest_ms, ms)
            self.queue.append(sp)
        elif t == "COMMAND_LONG":
            if not self._addressed(msg) or msg.target_system != self.sysid:
                self.stats.ignored += 1
                return
            self.stats.commands += 1
            self._command(msg, time_s)
        elif t == "PARAM_REQUEST_LIST" and self._addressed(msg):
            # Ground stations ask for parameters before they settle; we have one to show.
            self._send(self.mav.param_value_encode(b"SYSID_THISMAV", float(self.sysid), M.MAV_PARAM_TYPE_INT32, 1, 0), time_s)
        elif t == "MISSION_REQUEST_LIST" and self._addressed(msg):
            self._send(self.mav.mission_count_encode(msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type), time_s)
        else:
            self.stats.ignored += 1

    def _setpoint(self, t: str, msg) -> Setpoint | None:
        mask = int(msg.type_mask)
        if t == "SET_POSITION_TARGET_LOCAL_NED":
            if msg.coordinate_frame != M.MAV_FRAME_LOCAL_NED:
                return None
            pos = None if mask & IGNORE_POS else np.array([msg.x, msg.y, msg.z])
        else:
            frame = msg.coordinate_frame
            if frame not in (M.MAV_FRAME_GLOBAL_INT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
                return None
            pos = None
            if not mask & IGNORE_POS:
                alt = msg.alt + (self.origin.alt_m if frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT else 0.0)
                pos = geodetic_to_ned(self.origin, msg.lat_int * 1e-7, msg.lon_int * 1e-7, alt)
        vel = None if mask & IGNORE_VEL else (msg.vx, msg.vy, msg.vz)
        acc = None if mask & IGNORE_ACC else (msg.afx, msg.afy, msg.afz)
        vals = [x for x in (pos, vel, acc) if x is not None]
        if not vals or not all(math.isfinite(v) for x in vals for v in x):
            return None
        return Setpoint(msg.time_boot_ms / 1000.0, pos, None if vel is None else np.array(vel), None if acc is None else np.array(acc))

    def _command(self, msg, time_s: float) -> None:
        cmd = msg.command
        result = M.MAV_RESULT_ACCEPTED
        if cmd == M.MAV_CMD_COMPONENT_ARM_DISARM:
            if msg.param1 == 1:
                self.armed = True
            elif msg.param1 == 0:
                if time_s > 0:
                    result = M.MAV_RESULT_DENIED  # a flying fixed-wing does not stop its motor on request
                else:
                    self.armed = False
            else:
                result = M.MAV_RESULT_DENIED
        elif cmd == M.MAV_CMD_DO_SET_MODE:
            custom = int(msg.param2)
            if int(msg.param1) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and custom in MODE_NAMES:
                if custom != self.mode:
                    self.mode = custom
                    self.statustext(time_s, f"mode {MODE_NAMES[custom]}")
                if custom != MODE_OFFBOARD:
                    self.queue.clear()
            else:
                result = M.MAV_RESULT_DENIED
        elif cmd == M.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == M.MAVLINK_MSG_ID_HEARTBEAT:
            self.heartbeat(time_s)
        else:
            result = M.MAV_RESULT_UNSUPPORTED
        self._send(self.mav.command_ack_encode(cmd, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()), time_s)
        if cmd in (M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_DO_SET_MODE) and result == M.MAV_RESULT_ACCEPTED:
            self.heartbeat(time_s)

    # --- handing setpoints to the carrier
    def apply_due(self, time_s: float, tolerance_s: float) -> None:
        """Give the carrier the newest queued setpoint whose time has come (time <= now + tol)."""
        if not self.queue:
            return
        due = [sp for sp in self.queue if sp.time_s <= time_s + tolerance_s]
        if not due:
            return
        sp = max(due, key=lambda s: s.time_s)
        self.queue = [s for s in self.queue if s.time_s > sp.time_s]
        self.carrier.set_setpoint(sp)
        self.applied_time_s = sp.time_s
        self.stats.setpoints_applied += 1
        if self.stats.first_setpoint_s is None:
            self.stats.first_setpoint_s = time_s
        self.stats.last_setpoint_s = time_s

    def has_setpoint_for(self, ms: int) -> bool:
        return self.latest_ms >= ms

    @property
    def ready(self) -> bool:
        """Armed, in OFFBOARD and holding the first setpoint: ready to start the clock."""
        return self.armed and self.mode == MODE_OFFBOARD and self.latest_ms >= 0


class LoadPublisher:
    """The load's pose for ground stations: a MAV_TYPE_GENERIC vehicle, system id 100."""

    def __init__(self, origin: GeodeticOrigin, outlet: Outlet):
        self.origin, self.outlet = origin, outlet
        self.mav = new_parser(LOAD_SYSID, 1)
        self._next_hb = 0.0
        self._next_pos = 0.0

    @property
    def next_s(self) -> float:
        """When the next message is due (the caller skips computing the pose before then)."""
        return min(self._next_hb, self._next_pos)

    def publish(self, time_s: float, pos_ned_m, vel_ned_mps, rpy_rad, pos_err_m: float, att_err_deg: float) -> None:
        """The load's pose (m, m/s, rad; NED) and its errors from the held pose (m, deg), as
        GLOBAL_POSITION_INT, ATTITUDE and NAMED_VALUE_FLOAT POS_ERR / ATT_ERR at 10 Hz."""
        ms = int(round(time_s * 1000))
        out = []
        if time_s + 1e-9 >= self._next_hb:
            self._next_hb = max(self._next_hb + 1.0, time_s)
            out.append(self.mav.heartbeat_encode(M.MAV_TYPE_GENERIC, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE))
        if time_s + 1e-9 >= self._next_pos:
            self._next_pos = max(self._next_pos + 0.1, time_s)
            lat, lon, alt = ned_to_geodetic(self.origin, np.asarray(pos_ned_m))
            v = vel_ned_mps
            out.append(self.mav.global_position_int_encode(ms, int(round(float(lat) * 1e7)), int(round(float(lon) * 1e7)), int(round(float(alt) * 1000)),
                                                           int(round(-pos_ned_m[2] * 1000)), int(round(v[0] * 100)), int(round(v[1] * 100)),
                                                           int(round(v[2] * 100)), int(round(math.degrees(rpy_rad[2]) * 100)) % 36000))
            out.append(self.mav.attitude_encode(ms, *rpy_rad, 0.0, 0.0, 0.0))
            out.append(self.mav.named_value_float_encode(ms, b"POS_ERR", float(pos_err_m)))
            out.append(self.mav.named_value_float_encode(ms, b"ATT_ERR", float(att_err_deg)))
        for msg in out:
            self.outlet.copy(time_s, msg.pack(self.mav))
