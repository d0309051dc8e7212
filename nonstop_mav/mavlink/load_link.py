"""The load's MAVLink: LoadPublisher, its pose and errors for ground stations (a generic vehicle,
system LOAD_SYSID, through the Outlet), and LoadNode, its own sensor node's radio link to the
team's controller (pose NED from the mission's origin, m, m/s; attitude as a quaternion)."""

from __future__ import annotations

import math

import numpy as np

from ..physics.geodesy import GeodeticOrigin, ned_to_geodetic
from .conventions import LOAD_SYSID, STREAMER_SYSID, carrier_link_id, mavlink2, new_parser, parse_datagram
from .signing import Verifier, pack_next, sign_outgoing
from .telemetry import Outlet
from .udp import LinkImpairment, UdpSocket

M = mavlink2


class LoadPublisher:
    """The load's pose for ground stations: a MAV_TYPE_GENERIC vehicle, system id 100."""

    def __init__(self, origin: GeodeticOrigin, outlet: Outlet, key: bytes | None = None):
        self.origin, self.outlet = origin, outlet
        self.mav = new_parser(LOAD_SYSID, 1)
        if key is not None:
            sign_outgoing(self.mav, key, carrier_link_id(LOAD_SYSID))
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
            self.outlet.copy(time_s, pack_next(self.mav, msg))


class LoadNode:
    """The load's own sensor node on its own radio link: system LOAD_SYSID, component 2, sending
    its estimated pose to the team's controller (the streamer) once it has heard the
    controller's heartbeat, signed with the team key where the controller's is. Each output is
    one datagram of LOCAL_POSITION_NED and ATTITUDE_QUATERNION with the time it is valid for in
    time_boot_ms (the link's loss takes or leaves the pair together); the angular rates are the
    quaternion message's (NED, not body: rollspeed, pitchspeed, yawspeed carry x, y, z)."""

    COMPID = 2

    def __init__(self, sock: UdpSocket, key: bytes | None = None, impairment: LinkImpairment | None = None):
        self.sock, self.impairment = sock, impairment
        self.mav = new_parser(LOAD_SYSID, self.COMPID)
        if key is not None:
            sign_outgoing(self.mav, key, carrier_link_id(LOAD_SYSID) + 1)
        self.verifier = Verifier(key)
        self.parser = new_parser()
        self.sent = self.dropped = self.refused = 0

    def poll(self) -> None:
        """Learn the controller's address from its (signed) heartbeat; anything else is ignored."""
        for data, addr, _ in self.sock.recv_all():
            for msg in parse_datagram(self.parser, data):
                if msg.get_type() != "HEARTBEAT" or msg.get_srcSystem() != STREAMER_SYSID:
                    continue
                if self.verifier.check(msg.get_msgbuf(), msg.get_srcSystem(), msg.get_srcComponent()) is not None:
                    self.refused += 1
                    continue
                self.sock.add_peer(addr, pin=True)

    def send(self, time_s: float, valid_s: float, pos_ned_m, vel_ned_mps, quat_wxyz, omega_ned_rps) -> None:
        """One output, valid at valid_s, on the link at time_s (s, the flight's clock; SI, NED)."""
        self.poll()
        ms = int(round(valid_s * 1000))
        p, v, q, w = (np.asarray(a, float) for a in (pos_ned_m, vel_ned_mps, quat_wxyz, omega_ned_rps))
        pkt = (pack_next(self.mav, self.mav.local_position_ned_encode(ms, *map(float, p), *map(float, v)))
               + pack_next(self.mav, self.mav.attitude_quaternion_encode(ms, *map(float, q), *map(float, w))))
        if self.impairment is not None and not self.impairment.started:
            self.impairment.start(time_s)
        if self.impairment is not None and not self.impairment.passes(time_s, pkt):
            self.dropped += 1
            return
        self.sock.send(pkt)
        self.sent += 1
