"""What a simulated vehicle takes as a setpoint: VehicleBridge's setpoint side (a mixin), each
dialect's reading of SET_POSITION_TARGET_LOCAL_NED / GLOBAL_INT and SET_ATTITUDE_TARGET (the
generic vehicle every field; PX4 a path through the point; ArduPlane attitude targets and a
guided altitude; NED from the mission's origin, m, m/s, m/s^2), and the queued setpoint that is
due handed to the carrier (simulation clock, s)."""

from __future__ import annotations

import math

import numpy as np

from ..carriers.base import Setpoint
from ..physics.geodesy import geodetic_to_ned
from ..physics.rotations import R_to_euler, quat_to_R
from .conventions import IGNORE_ACC, IGNORE_POS, IGNORE_VEL, mavlink2

M = mavlink2

SETPOINT_STALE_S = 0.5
"""A setpoint stamped this far behind the vehicle's clock is dropped, not flown (PX4's offboard
loss timeout is of this order): after a stall, what was queued is history."""

ATT_IGNORE_THRUST = 0b01000000  # SET_ATTITUDE_TARGET type_mask bits
ATT_IGNORE_ATTITUDE = 0b10000000
PX4_SETPOINT_TYPE_BITS = 0x7000  # type_mask bits 12-14: takeoff, land, loiter, idle setpoints (PX4)
PX4_LOITER_SETPOINT = 0x3000


def _px4_path(sp: Setpoint, mask: int) -> Setpoint | None:
    """What PX4's fixed-wing offboard takes of a position target: with position and horizontal
    velocity, the path through the point tangent to the velocity (vz and speed dropped), its
    curvature from the acceleration's horizontal normal part; a position alone (or a loiter
    setpoint type) is loitered around; velocity or acceleration without a position, and the
    takeoff, land and idle setpoint types, are not supported (None)."""
    kind = mask & PX4_SETPOINT_TYPE_BITS
    if sp.pos_ned_m is None or (kind and kind != PX4_LOITER_SETPOINT):
        return None
    v = sp.vel_ned_mps
    if v is None or kind == PX4_LOITER_SETPOINT or math.hypot(v[0], v[1]) < 1e-3:
        return Setpoint(sp.time_s, sp.pos_ned_m, np.zeros(3), np.zeros(3))
    vh = np.array([v[0], v[1], 0.0])
    acc = np.zeros(3)
    if sp.acc_ned_mps2 is not None:
        t = vh / np.linalg.norm(vh)
        ah = np.array([sp.acc_ned_mps2[0], sp.acc_ned_mps2[1], 0.0])
        acc = ah - np.dot(ah, t) * t
    return Setpoint(sp.time_s, sp.pos_ned_m, vh, acc)


class VehicleSetpoints:
    """The setpoint side of VehicleBridge (a mixin: it works on the bridge's dialect, origin,
    carrier, queue and stats, which VehicleBridge.__init__ sets)."""

    def _setpoint(self, t: str, msg) -> Setpoint | None:
        """The Setpoint a message gives under this dialect's rules (None: not honoured)."""
        if t == "SET_ATTITUDE_TARGET":
            return self._attitude_setpoint(msg)
        sp = self._position_setpoint(t, msg)
        if sp is None or self.d.setpoints == "full":
            return sp
        if self.d.setpoints == "path":
            return _px4_path(sp, int(msg.type_mask))
        return self._ardupilot_altitude(t, sp)

    def _attitude_setpoint(self, msg) -> Setpoint | None:
        """SET_ATTITUDE_TARGET: roll and pitch from the quaternion, throttle from thrust; body
        rates are not used (ArduPlane ignores them; for PX4 they would replace the attitude,
        which nonstop-mav's autopilot does not take). Generic: not honoured."""
        mask = int(msg.type_mask)
        if self.d.setpoints == "full" or mask & ATT_IGNORE_ATTITUDE or mask & ATT_IGNORE_THRUST:
            return None
        q = [float(v) for v in msg.q]
        thrust = float(msg.thrust)
        n = math.sqrt(sum(v * v for v in q))
        if not all(math.isfinite(v) for v in q + [thrust]) or n < 1e-6 or not 0.0 <= thrust <= 1.0:
            return None
        roll, pitch, _ = R_to_euler(quat_to_R(np.array(q) / n))
        return Setpoint(msg.time_boot_ms / 1000.0, attitude=(roll, pitch, thrust))

    def _ardupilot_altitude(self, t: str, sp: Setpoint) -> Setpoint | None:
        """ArduPlane GUIDED takes only the altitude of SET_POSITION_TARGET_GLOBAL_INT: the guided
        point (where it loiters) moves to that height. LOCAL_NED is not honoured."""
        if t != "SET_POSITION_TARGET_GLOBAL_INT" or sp.pos_ned_m is None:
            return None
        guided = self.carrier.state.hook_pos_ned_m if self._guided_point is None else self._guided_point
        self._guided_point = np.array([guided[0], guided[1], sp.pos_ned_m[2]])
        return Setpoint(sp.time_s, self._guided_point.copy(), np.zeros(3), np.zeros(3))

    def _position_setpoint(self, t: str, msg) -> Setpoint | None:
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

    def apply_due(self, time_s: float, tolerance_s: float) -> None:
        """Give the carrier the newest queued setpoint whose time has come (time <= now + tol,
        and past any impairment's latency)."""
        if not self.queue:
            return
        last = self.applied_time_s if self.applied_time_s is not None else -math.inf
        last = max(last, time_s - SETPOINT_STALE_S)
        due = [e for e in self.queue if last < e[0].time_s <= time_s + tolerance_s and e[1] <= time_s + 1e-9]
        if not due:
            if self.queue and self.queue[0][0].time_s <= last:
                self.queue = [e for e in self.queue if e[0].time_s > last]  # older than what flies: stale
            return
        sp = max(due, key=lambda e: e[0].time_s)[0]
        self.queue = [e for e in self.queue if e[0].time_s > sp.time_s]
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
        return self.armed and self.mode == self.d.follow and self.latest_ms >= 0
