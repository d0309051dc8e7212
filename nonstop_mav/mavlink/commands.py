"""What a simulated vehicle does on commands: VehicleBridge's command side (a mixin), COMMAND_LONG
(arm, DO_SET_MODE, REQUEST_MESSAGE, SET_MESSAGE_INTERVAL in us), SET_MODE under the controller
rule with the ground station's team abort, and the parameter protocol (list and read to anyone,
set only by the controller, within the dialect's ranges)."""

from __future__ import annotations

import math
import struct
import time

from .conventions import GCS_COMPID, GCS_SYSID, mavlink2
from .telemetry import SEVERITY_WARNING

M = mavlink2


def _is_gcs(src_system: int, src_component: int) -> bool:
    return src_system == GCS_SYSID or src_component == GCS_COMPID


class VehicleCommands:
    """The command side of VehicleBridge (a mixin: it works on the bridge's dialect, modes,
    controller, parameters, carrier and stats, which VehicleBridge.__init__ sets)."""

    def _ack(self, cmd: int, result: int, src: tuple[int, int], time_s: float) -> None:
        self._send(self.mav.command_ack_encode(cmd, result, 0, 0, src[0], src[1]), time_s)

    def _command(self, msg, time_s: float, src: tuple[int, int], addr) -> None:
        cmd = msg.command
        if cmd == M.MAV_CMD_DO_SET_MODE:
            custom = self.d.custom_mode_of_command(msg.param2, msg.param3)
            self._set_mode(int(msg.param1), custom, time_s, src, addr, ack=cmd)
            return
        if cmd in (M.MAV_CMD_REQUEST_MESSAGE, M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES):
            what = int(msg.param1) if cmd == M.MAV_CMD_REQUEST_MESSAGE else M.MAVLINK_MSG_ID_AUTOPILOT_VERSION
            self._ack(cmd, M.MAV_RESULT_ACCEPTED if what in (M.MAVLINK_MSG_ID_HEARTBEAT, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
                      else M.MAV_RESULT_UNSUPPORTED, src, time_s)
            if what == M.MAVLINK_MSG_ID_HEARTBEAT:
                self.heartbeat(time_s)
            elif what == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
                self._send(self.mav.autopilot_version_encode(self.d.capabilities, self.d.version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                             0, 0, self.sysid), time_s)
            return
        if cmd not in (M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_SET_MESSAGE_INTERVAL):
            self._ack(cmd, M.MAV_RESULT_UNSUPPORTED, src, time_s)  # whoever asks: nothing else is implemented
            return
        if src != self.controller:
            why = "not the controller" if self.controller is not None else "no controller yet"
            self._refuse("command from another than the controller", src, time_s, f"denied {src[0]}/{src[1]}: {why}")
            self._ack(cmd, M.MAV_RESULT_DENIED, src, time_s)
            return
        if cmd == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            self._ack(cmd, self._set_interval(msg.param1, msg.param2), src, time_s)
            return
        result = M.MAV_RESULT_ACCEPTED
        if msg.param1 == 1:
            self.armed = True
        elif msg.param1 == 0 and time_s <= 0:
            self.armed = False
        else:
            result = M.MAV_RESULT_DENIED  # a flying fixed-wing does not stop its motor on request
        self._ack(cmd, result, src, time_s)
        if result == M.MAV_RESULT_ACCEPTED:
            self.heartbeat(time_s)

    def _set_interval(self, msg_id: float, interval_us: float) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL (the controller's): the interval of one telemetry stream
        on this socket's link, in microseconds: -1 off, 0 the default, or at least the default
        period (a stream is sent on its default schedule, so no faster; DENIED). The outlet's
        streams (ground station, .tlog) do not change. Returns the MAV_RESULT."""
        name = self.stream_by_id.get(msg_id)
        if name is None:
            return M.MAV_RESULT_UNSUPPORTED
        if interval_us == -1:
            self.link_periods_s[name] = None
        elif interval_us == 0:
            self.link_periods_s[name] = self.periods_s[name]
        elif math.isfinite(interval_us) and interval_us * 1e-6 >= self.periods_s[name] - 1e-9:
            self.link_periods_s[name] = interval_us * 1e-6
        else:
            return M.MAV_RESULT_DENIED
        return M.MAV_RESULT_ACCEPTED

    def _set_mode(self, base: int, custom: int, time_s: float, src: tuple[int, int], addr, ack: int | None) -> None:
        """A mode change (COMMAND_LONG DO_SET_MODE, acknowledged, or the SET_MODE message)."""
        result = M.MAV_RESULT_ACCEPTED
        d = self.d
        taking = self.controller is None and custom == d.follow and not _is_gcs(*src)
        if not base & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED or custom not in d.modes:
            result = M.MAV_RESULT_DENIED
        elif taking and d.stream_before_mode and not self._streaming(src):
            result = M.MAV_RESULT_DENIED  # PX4: OFFBOARD only once setpoints arrive at >= 2 Hz
            self._refuse("OFFBOARD before a setpoint stream", src, time_s)
        elif src == self.controller or taking:
            if self.controller is None:
                self.controller, self.controller_addr = src, addr
                if addr is not None:
                    self.sock.add_peer(addr, pin=True)
                self.statustext(time_s, f"controller {src[0]}/{src[1]} took control")
            if custom != self.mode:
                self.mode = custom
                self.statustext(time_s, f"mode {d.mode_name(custom)}")
                if custom == d.follow:
                    self._guided_point = None
            if custom != d.follow:
                self.queue.clear()
        elif _is_gcs(*src) and custom == d.loiter and self.on_abort is not None and self.on_abort(time_s):
            self.statustext(time_s, f"team abort from {src[0]}/{src[1]}: safe action", SEVERITY_WARNING)
        else:
            result = M.MAV_RESULT_DENIED
            why = f"a GCS may only abort ({d.mode_name(d.loiter)})" if _is_gcs(*src) else "not the controller"
            self._refuse("mode change from another than the controller", src, time_s, f"denied {src[0]}/{src[1]}: {why}")
        if ack is not None:
            self._ack(ack, result, src, time_s)
        if result == M.MAV_RESULT_ACCEPTED:
            self.heartbeat(time_s)

    def _streaming(self, src: tuple[int, int]) -> bool:
        """Whether src's setpoints arrive at 2 Hz or more now (its last three within a second,
        the newest within half a second; wall clock, as PX4 times its offboard signal)."""
        a = self._stream_wall.get(src, [])
        return len(a) == 3 and a[-1] - a[0] <= 1.0 and time.time() - a[-1] <= 0.5

    def _param(self, t: str, msg, time_s: float, src: tuple[int, int]) -> None:
        """The parameter protocol: list and read to anyone; set only by the controller, and only
        the dialect's settable parameters within their range (the autopilot is retuned at once);
        every set is answered with the value the parameter has afterwards."""
        names = list(self.params)

        def value(i):
            name = names[i]
            prm, v = self.params[name]
            kind = prm.kind if prm is not None else M.MAV_PARAM_TYPE_REAL32
            if kind != M.MAV_PARAM_TYPE_REAL32 and self.d.int_params == "bytewise":  # PX4: the int's bytes in the float
                v = struct.unpack("<f", struct.pack("<i", int(v)))[0]
            elif kind != M.MAV_PARAM_TYPE_REAL32:
                v = float(int(v))  # ArduPilot: the int cast to float
            self._send(self.mav.param_value_encode(name.encode(), v, kind, len(names), i), time_s)

        if t == "PARAM_REQUEST_LIST":
            for i in range(len(names)):
                value(i)
            return
        pid = msg.param_id.decode(errors="replace") if isinstance(msg.param_id, bytes) else str(msg.param_id)
        pid = pid.rstrip("\x00")
        idx = names.index(pid) if pid in names else (int(msg.param_index) if t == "PARAM_REQUEST_READ" else -1)
        if not 0 <= idx < len(names):
            self._refuse("unknown parameter", src, time_s)
            return
        if t == "PARAM_SET":
            self._param_set(names[idx], float(msg.param_value), src, time_s)
        value(idx)

    def _param_set(self, name: str, raw: float, src: tuple[int, int], time_s: float) -> None:
        prm = self.params[name][0]
        if prm is None or prm.settable is None:
            self._refuse("parameter is read-only", src, time_s, f"{name} is read-only here")
            return
        if src != self.controller:
            self._refuse("parameter set from another than the controller", src, time_s)
            return
        v = raw
        if prm.kind != M.MAV_PARAM_TYPE_REAL32 and self.d.int_params == "bytewise":
            v = float(struct.unpack("<i", struct.pack("<f", raw))[0])
        lo, hi = (float(self.params[b][1]) if isinstance(b, str) else b for b in prm.settable)  # a bound may be another parameter
        if not (math.isfinite(v) and lo <= v <= hi):
            self._refuse("parameter out of range", src, time_s, f"{name} = {v:g} is outside [{lo:g}, {hi:g}]")
            return
        self.params[name] = (prm, v)
        self.stats.params_set[name] = self.stats.params_set.get(name, 0) + 1
        if self.lockstep:  # a PARAM_SET carries no time: it rides on the setpoint after it, so the flight replays exactly
            self._pending_settings[prm.field] = v
        else:
            self.carrier.tune(**{prm.field: v})
