"""What a simulated vehicle sends: VehicleBridge's sending side (a mixin), its HEARTBEAT and mode
as its stack names them, SYSTEM_TIME, STATUSTEXT and the telemetry streams (simulation clock, s;
positions NED from the mission's origin), each on the vehicle's own link at the period its
controller set and to the Outlet (ground station, .tlog) at the default period; the state sent
is the carrier's estimator's where it has one (reported_state)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..carriers.base import CarrierState
from ..physics.geodesy import ned_to_geodetic
from .conventions import mavlink2
from .signing import pack_next
from .tlog import EPOCH_US, TlogWriter
from .udp import UdpSocket

M = mavlink2
SEVERITY_NOTICE = M.MAV_SEVERITY_NOTICE
SEVERITY_WARNING = M.MAV_SEVERITY_WARNING


def reported_state(st: CarrierState) -> CarrierState:
    """What the vehicle reports: its estimator's state where it has one (a real autopilot
    knows nothing better), the truth only for a carrier that flies on the truth."""
    nav = st.nav
    if nav is None:
        return st
    return dataclasses.replace(st, hook_pos_ned_m=nav.hook_pos_ned_m, vel_ned_mps=nav.hook_vel_ned_mps,
                               roll_rad=nav.rpy_rad[0], pitch_rad=nav.rpy_rad[1], yaw_rad=nav.rpy_rad[2],
                               body_rates_frd_rps=nav.pqr_rps, airspeed_mps=nav.airspeed_mps)


class Outlet:
    """Where a vehicle's packets go besides its own peer: the ground station and the .tlog."""

    def __init__(self, gcs: UdpSocket | None, tlog: TlogWriter | None):
        self.gcs, self.tlog = gcs, tlog

    def copy(self, time_s: float, packet: bytes) -> None:
        if self.gcs is not None:
            self.gcs.send(packet)
        if self.tlog is not None:
            self.tlog.write(time_s, packet)


class VehicleTelemetry:
    """The sending side of VehicleBridge (a mixin: it works on the bridge's parser, socket,
    outlet, origin, dialect, modes and telemetry schedules, which VehicleBridge.__init__ sets)."""

    def _send(self, msg, time_s: float, to_peer: bool = True) -> None:
        packet = pack_next(self.mav, msg)
        if to_peer and not self.link_down:
            self.sock.send(packet)
        self.outlet.copy(time_s, packet)

    @property
    def link_down(self) -> bool:
        """Fault injection: the radio is dead from link_down_at_s until link_up_at_s (None: for good)."""
        return (self.link_down_at_s is not None and self.time_s >= self.link_down_at_s
                and (self.link_up_at_s is None or self.time_s < self.link_up_at_s))

    def _heartbeat_msg(self):
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            base |= M.MAV_MODE_FLAG_SAFETY_ARMED
        if self.reported_mode == self.d.follow:
            base |= M.MAV_MODE_FLAG_GUIDED_ENABLED
        elif self.reported_mode == self.d.loiter:
            base |= M.MAV_MODE_FLAG_AUTO_ENABLED
        status = M.MAV_STATE_ACTIVE if self.armed else M.MAV_STATE_STANDBY
        return self.mav.heartbeat_encode(M.MAV_TYPE_FIXED_WING, self.d.autopilot, base, self.reported_mode, status)

    def mode_label(self, st: CarrierState) -> str:
        """The carrier's mode as its stack names it (for logs): the companion's own modes as they
        are (HOLD, DESCEND, LOW), the autopilot's fallback as the stack shows it (PX4 LOITER;
        ArduPlane stays in GUIDED and circles: GUIDED.LOITER), else the commanded mode."""
        d = self.d
        if st.mode == "LOITER" and self.mode == d.follow:
            name = d.mode_name(d.lapse_mode)
            return f"{name}.LOITER" if d.lapse_mode == d.follow else name
        if st.mode == "OFFBOARD":
            return d.mode_name(self.mode)
        return st.mode

    def heartbeat(self, time_s: float) -> None:
        self._send(self._heartbeat_msg(), time_s)

    def _system_time_msg(self, time_s: float):
        return self.mav.system_time_encode(EPOCH_US + int(round(time_s * 1e6)), int(round(time_s * 1000)))

    def system_time(self, time_s: float) -> None:
        """SYSTEM_TIME now: in lockstep it tells the streamer where the clock stands."""
        self._send(self._system_time_msg(time_s), time_s)

    def statustext(self, time_s: float, text: str, severity: int = SEVERITY_NOTICE) -> None:
        self._send(self.mav.statustext_encode(severity, text.encode()[:50]), time_s)

    def publish(self, time_s: float, st: CarrierState, tension_n: float) -> None:
        """Telemetry due at time_s (simulation clock), on each link at its own periods."""
        self.time_s = time_s
        self._tension_n = tension_n
        self._track_mode(time_s, st)
        if time_s + 1e-9 < self._next_due:
            return
        st = reported_state(st)
        nxt, nxt_link = self._next, self._next_link
        for name, period in self.periods_s.items():
            if time_s + 1e-9 < nxt[name]:
                continue
            nxt[name] = max(nxt[name] + period, time_s)
            link_period = self.link_periods_s[name]
            peer = link_period is not None and time_s + 1e-9 >= nxt_link[name]
            if peer:  # then the first slot of the default schedule at least link_period on
                nxt_link[name] = time_s + link_period - 0.5 * period
            self._send(self._telemetry(name, time_s, st, tension_n), time_s, to_peer=peer)
        self._next_due = min(nxt.values())

    def _telemetry(self, name: str, time_s: float, st: CarrierState, tension_n: float):
        """The telemetry message `name` (a key of TELEMETRY_PERIODS_S) of state st at time_s."""
        ms = int(round(time_s * 1000))
        if name == "HEARTBEAT":
            return self._heartbeat_msg()
        if name == "SYS_STATUS":
            sensors = M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL | M.MAV_SYS_STATUS_SENSOR_GPS
            healthy = sensors | M.MAV_SYS_STATUS_GEOFENCE  # no fence, and none breached (MAVProxy reads this bit)
            cur = st.aero.current_a if st.aero is not None else 0.0
            return self.mav.sys_status_encode(sensors, sensors, healthy, 200, 16000, int(cur * 100), -1, 0, 0, 0, 0, 0, 0)
        if name == "SYSTEM_TIME":
            return self._system_time_msg(time_s)
        if name == "GLOBAL_POSITION_INT":
            lat, lon, alt = ned_to_geodetic(self.origin, np.asarray(st.hook_pos_ned_m))
            v = st.vel_ned_mps
            hdg = int(round(math.degrees(st.yaw_rad) * 100)) % 36000
            return self.mav.global_position_int_encode(ms, int(round(float(lat) * 1e7)), int(round(float(lon) * 1e7)),
                                                       int(round(float(alt) * 1000)), int(round(-st.hook_pos_ned_m[2] * 1000)),
                                                       int(round(v[0] * 100)), int(round(v[1] * 100)), int(round(v[2] * 100)), hdg)
        if name == "LOCAL_POSITION_NED":
            p, v = st.hook_pos_ned_m, st.vel_ned_mps
            return self.mav.local_position_ned_encode(ms, p[0], p[1], p[2], v[0], v[1], v[2])
        if name == "ATTITUDE":
            return self.mav.attitude_encode(ms, st.roll_rad, st.pitch_rad, st.yaw_rad, *st.body_rates_frd_rps)
        if name == "VFR_HUD":
            v = st.vel_ned_mps
            return self.mav.vfr_hud_encode(st.airspeed_mps, math.hypot(v[0], v[1]), int(round(math.degrees(st.yaw_rad))) % 360,
                                           int(round(100 * st.throttle)), float(self.origin.alt_m - st.hook_pos_ned_m[2]), -v[2])
        if name == "NAMED_VALUE_FLOAT":  # the load cell's reading where one is fitted
            return self.mav.named_value_float_encode(ms, b"TENSION", float(tension_n if st.load_cell_n is None else st.load_cell_n))
        if name == "NAMED_VALUE_INT":
            return self.mav.named_value_int_encode(ms, b"REFUSED", sum(self.stats.refused.values()))
        if name == "WIND":  # ArduPilot's: where the wind comes from (deg), its 3-D speed, its down component
            w = st.air_wind_ned_mps if st.air_wind_ned_mps is not None else (0.0, 0.0, 0.0)
            return self.mav.wind_encode(math.degrees(math.atan2(-w[1], -w[0])) % 360.0, math.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2), w[2])
        raise KeyError(name)

    def _track_mode(self, time_s: float, st: CarrierState) -> None:
        """The mode a ground station sees: the commanded one, or LOITER when the autopilot fell
        back after losing its setpoints (said once, with the reason); a companion that took
        over the orbit, or began the team's safe action, says so too."""
        mode = self.mode
        d = self.d
        lapsed = self.mode == d.follow and st.mode == "LOITER"
        if lapsed and d.lapse_mode != d.follow:
            mode = d.lapse_mode
        if lapsed != self._lapsed:
            self._lapsed = lapsed
            if lapsed:
                self.statustext(time_s, "setpoints lost: loitering around the last target", SEVERITY_WARNING)
            elif self.mode == d.follow:
                self.statustext(time_s, f"setpoints resumed: {d.mode_name(d.follow)}")
        if mode != self.reported_mode:
            self.reported_mode = mode
            self.heartbeat(time_s)
        if st.mode != self._companion_mode:
            texts = {"HOLD": ("ground link lost: companion flies the plan", SEVERITY_WARNING),
                     "DESCEND": ("team safe action: lowering the load", SEVERITY_WARNING),
                     "LOW": ("team safe action: holding at the floor", SEVERITY_WARNING)}
            if st.mode in texts:
                self.statustext(time_s, *texts[st.mode])
            elif self._companion_mode == "HOLD" and st.mode == "OFFBOARD":
                self.statustext(time_s, "ground link back: streamer in control")
            self._companion_mode = st.mode
