"""The planner side of MAVLink: stream hook targets as SET_POSITION_TARGET_* to every carrier.

The streamer knows no plans: it is handed a TargetSource (carriers.base; the plan's orbit is
one) and faces any MAVLink vehicles reachable by udpout connection strings, simulated or not.
It announces itself (1 Hz HEARTBEAT), waits for each carrier's heartbeat, takes control
(MAV_CMD_DO_SET_MODE to OFFBOARD, then arm; each retried until acknowledged, with the first
setpoint already streaming, as PX4 requires), then streams position, velocity and acceleration at the
setpoint rate, all carriers on one shared phase clock (the tick grid of conventions), and
reports a carrier whose heartbeats stop for LINK_LOST_AFTER_S.

Clocks: with wall_clock the phase clock is the vehicles' clock (time_boot_ms of their
telemetry, the simulation clock for simulated vehicles) extrapolated with the wall clock times
the speed-up; in lockstep the streamer runs ahead of the simulation's reported time by a small
window and the simulation waits for each instant's setpoints.
"""

from __future__ import annotations

import math
import select
import sys
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..carriers.base import TargetSource
from ..physics.geodesy import GeodeticOrigin, ned_to_geodetic
from ..physics.rotations import R_to_quat, euler_to_R, quat_to_R
from .conventions import (
    IGNORE_YAW,
    IGNORE_YAW_RATE,
    LINK_LOST_AFTER_S,
    LOAD_SYSID,
    SETPOINT_RATE_HZ_DEFAULT,
    STREAMER_COMPID,
    STREAMER_LINK_ID,
    STREAMER_SYSID,
    TELEMETRY_MSGIDS,
    carrier_sysid,
    mavlink2,
    new_parser,
    parse_datagram,
    parse_udp_endpoint,
    tick_index,
    tick_ms,
)
from .dialects import dialect as get_dialect
from .signing import Verifier, pack_next, pack_wire, sign_outgoing
from .udp import UdpSocket

M = mavlink2
CLOCK_STREAMS = ("HEARTBEAT", "SYSTEM_TIME", "LOCAL_POSITION_NED")
"""The telemetry a streamer in lockstep keeps on its link: liveness and the vehicle's clock
(and the hook's position, which a phase hold reads)."""
GUIDANCE_STREAMS = CLOCK_STREAMS + ("ATTITUDE", "VFR_HUD", "NAMED_VALUE_FLOAT")
"""... and what companion-side guidance reads besides (attitude, airspeed, the load cell's TENSION)."""
WIND_STREAMS = CLOCK_STREAMS + ("VFR_HUD",)
"""... and what the wind watch reads (velocity over ground and airspeed)."""
ATTITUDE_LEAD_S = 0.1
"""Lockstep lead for attitude targets: they close the position loop through the telemetry, so
they are computed from the vehicle's state at most this long before the time they are for."""
PHASE_HOLD_PERIOD_S = 0.5
"""PX4: how often the phase hold sets FW_AIRSPD_TRIM. PX4 saves a changed parameter to its
storage (autosave), so no faster than the hold needs (control/stack.py PathPhaseHold)."""
LOCKSTEP_NAP_FRACTION = 0.4
"""Lockstep: after sending, the streamer sleeps while the vehicles' clock runs about this
fraction of the lead (at its measured pace, at most LOCKSTEP_NAP_MAX_S) instead of waking at
every telemetry datagram. Two 3-period n5 flights at once on two cores took 5.83 s a run waking
at every datagram (about 270 times a wall second), 5.45 s napping (a flight alone 5.08 s either
way): each wake preempted a flight's simulation and cost it more than the streamer's own work.
The flight is the same either way: in lockstep its ticks go by the vehicles' clock."""
LOCKSTEP_NAP_MAX_S = 0.02
TICK_BLOCK = 512
"""The streamer evaluates the targets of this many ticks at once (about 10 s at 50 Hz): numpy's
overhead per call is most of a small block's cost (n5: 16 us a tick in blocks of 32, 5 us in
blocks of 512 or more). A multiple of 32, so that every tick's floats come out of the same SIMD
loops as in the blocks of 32 before (bit for bit: the flights are the same; blocks of 1 or 7
differed in the last bits)."""
APM_TYPE_MASK = 0b00000111  # SET_ATTITUDE_TARGET: body rates ignored; attitude and thrust used


@dataclass
class StreamerConfig:
    endpoints: list[str]
    rate_hz: float = SETPOINT_RATE_HZ_DEFAULT
    frame: str = "local"  # "local" (SET_POSITION_TARGET_LOCAL_NED) or "global" (..._GLOBAL_INT)
    lockstep: bool = False
    speedup: float = 1.0
    duration_s: float = 120.0
    connect_timeout_s: float = 30.0
    lead_s: float = 0.5  # lockstep: how far ahead of the reported clock to stream
    key: bytes | None = None  # the team's signing key (None: signing off)
    hold_after_loss_s: float | None = None  # a carrier silent this long after its last message: team safe action (None: never)
    stop_sending: dict[int, float] = field(default_factory=dict)  # fault injection: carrier -> sim time
    load_endpoint: str | None = None  # the load's sensor node, udpout:HOST:PORT (None: no load link)
    load_latency_s: float = 0.1  # lockstep: the load sensor's latency, for the measurements' deterministic cut-off
    dialect: str = "generic"  # the vehicles' flight stack (mavlink/dialects.py)
    wind_replan: bool = False  # watch the wind and move the team to a plan for a new one (control/wind.py)
    wind_budget_s: float = 8.0  # the flight time a replan has, from its decision to its transition


@dataclass
class StreamReport:
    """What the streamer did and saw. refused: per reason, received packets it did not trust
    (strangers' addresses, missing or bad signatures, replays, clock jumps it cannot explain);
    safe_action_s: when it switched the team to the safe action (None: never)."""

    status: str = "ok"
    setpoints_sent: list[int] = field(default_factory=list)
    link_losses: list[dict] = field(default_factory=list)
    sim_time_s: float = 0.0
    messages_received: int = 0
    malformed_received: int = 0
    refused: dict[str, int] = field(default_factory=dict)
    safe_action_s: float | None = None
    cpu_s: float | None = None  # CPU seconds its process used (set by the process that ran it)
    load_messages: int = 0  # load measurements handed to the load controller
    load_control: dict | None = None  # what the load controller did (None: none)
    wind_watch: dict | None = None  # the wind watch's estimates and replans (None: none)
    flown_targets: object = None  # the TargetSource flown at the end, when the wind watch changed it


def _from_target(sock: UdpSocket, addr: tuple[str, int]) -> bool:
    """Whether a datagram came from the address the socket sends to (localhost: any local address
    on that port)."""
    return addr == sock.target or (addr[1] == sock.target[1] and sock.target[0] == "localhost")


class Streamer:
    """Streams `targets` (hook targets in local NED at `origin`) to the vehicles of cfg.endpoints.

    It trusts only its own carriers: a datagram must come from the address it streams to, and,
    with a team key, be signed (mavlink/signing.py); a clock jump no elapsed time explains is
    refused, not adopted. safe_action(t0) -> TargetSource: the team's safe action from t0, which
    the streamer switches everyone to when one carrier has been silent for
    cfg.hold_after_loss_s (that carrier's companion goes there on its own; the others follow it
    together).
    """

    MAX_CLOCK_RATE = {True: 1000.0, False: 1.5}  # lockstep, wall clock (times the speed-up)

    def __init__(self, targets: TargetSource, origin: GeodeticOrigin, cfg: StreamerConfig, log=None,
                 safe_action: Callable[[float], TargetSource] | None = None, load_control=None, stack=None, wind_watch=None):
        self.targets, self.origin, self.cfg = targets, origin, cfg
        self.d = get_dialect(cfg.dialect)
        # stack: per carrier, what the flight stack needs besides the setpoints (control/stack.py):
        # PX4 PathPhaseHold, ArduPlane CompanionGuidance; None for the generic vehicle
        self.stack = stack
        if self.d.name != "generic" and (stack is None or len(stack) != len(cfg.endpoints)):
            raise ValueError(f"dialect {self.d.name}: the streamer needs one phase hold or guidance per carrier")
        self.lead_s = min(cfg.lead_s, ATTITUDE_LEAD_S) if self.d.setpoints == "attitude" else cfg.lead_s
        self._telemetry: list[list[tuple]] = [[] for _ in cfg.endpoints]  # per carrier: (t, kind, values) not yet fed
        self._next_trim = [0.0] * len(cfg.endpoints)
        self._plan_t: float | None = None  # _plan_at's last time and its answer
        self._plan_pv: tuple | None = None
        self.safe_action = safe_action
        # load_control: observe(t, pos, R, vel, omega) with each load measurement from
        # cfg.load_endpoint, move_and_rate(t) -> hook moves (T, n, 3) added to every setpoint
        # (control.load.LoadController); None: the plan as it is
        self.load_control = load_control
        # wind_watch: observe_velocity / observe_airspeed(i, t, value) with each carrier's
        # reports, poll(t) -> a new TargetSource to fly from now on, or None (control.wind.WindWatch)
        self.wind_watch = wind_watch
        self.n = len(cfg.endpoints)
        self.log = log or (lambda s: print(s, file=sys.stderr, flush=True))
        self.socks = []
        for ep in cfg.endpoints:
            kind, host, port = parse_udp_endpoint(ep)
            if kind != "udpout":
                raise ValueError(f"{ep!r}: the streamer connects out to vehicles; use udpout:HOST:PORT")
            self.socks.append(UdpSocket(bind=("127.0.0.1" if host in ("127.0.0.1", "localhost") else "0.0.0.0", 0), target=(host, port)))
        self.mav = new_parser(STREAMER_SYSID, STREAMER_COMPID)
        if cfg.key is not None:
            sign_outgoing(self.mav, cfg.key, STREAMER_LINK_ID)
        self.verifier = Verifier(cfg.key)
        apm = self.d.autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA  # its telemetry has ArduPilot's own messages
        self.parsers = [new_parser(ardupilotmega=apm) for _ in range(self.n)]
        self.clock_wall = [None] * self.n  # wall time of each vehicle's last clock update
        self.report = StreamReport(setpoints_sent=[0] * self.n)
        self.seen_hb = [False] * self.n
        self.acked = [{M.MAV_CMD_DO_SET_MODE: False, M.MAV_CMD_COMPONENT_ARM_DISARM: False} for _ in range(self.n)]
        self.clock = [0.0] * self.n  # latest time_boot_ms seen per vehicle (s)
        self.offset = -math.inf  # wall-clock mode: sim time = speedup * wall + offset
        self.last_heard = [0.0] * self.n  # in the shared clock
        self.lost = [False] * self.n
        self.next_tick = [0] * self.n
        self._ticks: dict[int, tuple] = {}
        self.load_sock = None
        if cfg.load_endpoint is not None:
            _, host, port = parse_udp_endpoint(cfg.load_endpoint)
            self.load_sock = UdpSocket(bind=("127.0.0.1" if host in ("127.0.0.1", "localhost") else "0.0.0.0", 0), target=(host, port))
            self.load_parser = new_parser()
            self._load_half: dict[int, dict] = {}  # time_boot_ms -> the messages of one output so far
            self._load_pending: list[tuple] = []  # lockstep: measurements received, not yet due
        self._moves: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._pace_from = (0.0, 0.0)  # lockstep: (wall, vehicles' clock) the pace is measured from
        self._pace = 0.0  # lockstep: the vehicles' clock's pace (s a wall second; 0: not known yet)
        self.controlling = False  # every carrier accepted control (the phase hold runs from then)

    # --- plumbing
    def _send(self, i: int, msg) -> None:
        self.socks[i].send(pack_next(self.mav, msg))

    def _refuse(self, reason: str) -> None:
        self.report.refused[reason] = self.report.refused.get(reason, 0) + 1

    def _heartbeat_all(self) -> None:
        for i in range(self.n):
            self._send(i, self.mav.heartbeat_encode(M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE))
        if self.load_sock is not None:  # the load's node sends to whoever it heard this from
            self.load_sock.send(pack_next(self.mav, self.mav.heartbeat_encode(
                M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE)))

    def _receive_load(self) -> None:
        """The load node's outputs: a LOCAL_POSITION_NED and an ATTITUDE_QUATERNION of one
        time_boot_ms make one measurement for the load controller; a stranger's, unsigned or
        malformed packet is refused as on the carriers' links."""
        for data, addr, _ in self.load_sock.recv_all():
            if not _from_target(self.load_sock, addr):
                self._refuse("datagram from a stranger's address")
                continue
            for msg in parse_datagram(self.load_parser, data):
                t = msg.get_type()
                if t == "BAD_DATA":
                    self.report.malformed_received += 1
                    continue
                if msg.get_srcSystem() != LOAD_SYSID or t not in ("LOCAL_POSITION_NED", "ATTITUDE_QUATERNION"):
                    continue
                why = self.verifier.check(msg.get_msgbuf(), msg.get_srcSystem(), msg.get_srcComponent())
                if why is not None:
                    self._refuse(why)
                    continue
                half = self._load_half.setdefault(msg.time_boot_ms, {})
                half[t] = msg
                if len(half) == 2:
                    del self._load_half[msg.time_boot_ms]
                    for old in [k for k in self._load_half if k < msg.time_boot_ms]:
                        del self._load_half[old]  # a half whose other half was lost
                    self._observe_load(msg.time_boot_ms / 1000.0, half["LOCAL_POSITION_NED"], half["ATTITUDE_QUATERNION"])

    def _observe_load(self, valid_s: float, lp, aq) -> None:
        if self.load_control is None:
            return
        self.report.load_messages += 1
        m = (valid_s, np.array([lp.x, lp.y, lp.z]), quat_to_R(np.array([aq.q1, aq.q2, aq.q3, aq.q4])),
             np.array([lp.vx, lp.vy, lp.vz]), np.array([aq.rollspeed, aq.pitchspeed, aq.yawspeed]))
        if self.cfg.lockstep:
            self._load_pending.append(m)
        else:
            self.load_control.observe(*m)

    def _feed_load_control(self, tick_s: float) -> None:
        """Lockstep: give the controller, in time order, every measurement the load's node sent
        before the vehicles' clock reached tick_s - lead (valid that long before, less the
        sensor's latency and a margin of a few steps). Those are in the load socket once the
        clock that released the tick was heard, so the moves of a tick do not depend on how the
        processes were scheduled: the same flight, bit for bit."""
        self._receive_load()
        cut = tick_s - self.lead_s - self.cfg.load_latency_s - 0.05
        due = sorted((m for m in self._load_pending if m[0] <= cut), key=lambda m: m[0])
        if due:
            self._load_pending = [m for m in self._load_pending if m[0] > cut]
            for m in due:
                self.load_control.observe(*m)

    def _receive(self, timeout_s: float) -> None:
        r, _, _ = select.select(self.socks + ([self.load_sock] if self.load_sock is not None else []), [], [], max(timeout_s, 0.0))
        wall = time.perf_counter()
        if self.load_sock is not None and self.load_sock in r:
            self._receive_load()
        for i, s in enumerate(self.socks):
            if s not in r:
                continue
            for data, addr, _ in s.recv_all():
                if not _from_target(s, addr):
                    self._refuse("datagram from a stranger's address")
                    continue
                for msg in parse_datagram(self.parsers[i], data):
                    t = msg.get_type()
                    if t == "BAD_DATA":
                        self.report.malformed_received += 1
                        continue
                    if msg.get_srcSystem() != carrier_sysid(i):
                        continue
                    why = self.verifier.check(msg.get_msgbuf(), msg.get_srcSystem(), msg.get_srcComponent())
                    if why is not None:
                        self._refuse(why)
                        continue
                    ms = getattr(msg, "time_boot_ms", None)
                    if ms is not None and ms > 0 and not self._plausible_clock(i, ms / 1000.0, wall):
                        self._refuse("clock jump")
                        continue
                    self.report.messages_received += 1
                    self.last_heard[i] = self.now()
                    if t == "HEARTBEAT":
                        self.seen_hb[i] = True
                    elif self.stack is not None and (t in ("LOCAL_POSITION_NED", "ATTITUDE", "VFR_HUD", "WIND")
                                                     or (t == "NAMED_VALUE_FLOAT" and msg.name == "TENSION")):
                        self._keep_telemetry(i, t, msg)
                    elif t == "COMMAND_ACK" and msg.result == M.MAV_RESULT_ACCEPTED and msg.command in self.acked[i]:
                        self.acked[i][msg.command] = True
                    if ms is not None and ms > 0:
                        ts = ms / 1000.0
                        if ts > self.clock[i]:
                            self.clock[i], self.clock_wall[i] = ts, wall
                        self.offset = max(self.offset, ts - self.cfg.speedup * wall)
                        self.last_heard[i] = max(self.last_heard[i], self.now())
                    if self.wind_watch is not None and t in ("LOCAL_POSITION_NED", "VFR_HUD"):
                        self._watch_wind(i, t, msg)

    def _watch_wind(self, i: int, t: str, msg) -> None:
        if t == "LOCAL_POSITION_NED":
            v = np.array([msg.vx, msg.vy, msg.vz], float)
            if np.all(np.isfinite(v)):
                self.wind_watch.observe_velocity(i, msg.time_boot_ms / 1000.0, v)
        elif math.isfinite(msg.airspeed):  # VFR_HUD: with the clock of the report it follows
            self.wind_watch.observe_airspeed(i, self.clock[i], float(msg.airspeed))

    def _poll_wind(self, t_s: float) -> None:
        """Before the ticks from t_s on are sent: a new plan from the wind watch is flown from
        here (it is the old one until its transition, which starts later than any tick sent)."""
        new = self.wind_watch.poll(t_s)
        if new is not None:
            self.targets, self._ticks, self._plan_t = new, {}, None
            self.report.flown_targets = new
            if self.load_control is not None:
                self.load_control.follow(new)

    def _keep_telemetry(self, i: int, t: str, msg) -> None:
        """What the stack adapters read, kept until its time is due (lockstep) or handed on now."""
        if t == "LOCAL_POSITION_NED":
            entry = (msg.time_boot_ms / 1000.0, t, (np.array([msg.x, msg.y, msg.z]), np.array([msg.vx, msg.vy, msg.vz])))
        elif t == "ATTITUDE":
            entry = (msg.time_boot_ms / 1000.0, t, ((msg.roll, msg.pitch, msg.yaw), (msg.rollspeed, msg.pitchspeed, msg.yawspeed)))
        elif t == "VFR_HUD":  # VFR_HUD and WIND have no time of their own: they come with the clock last heard
            entry = (self.clock[i], t, float(msg.airspeed))
        elif t == "NAMED_VALUE_FLOAT":
            entry = (msg.time_boot_ms / 1000.0, t, float(msg.value))
        else:
            zd = float(msg.speed_z)
            wh = math.sqrt(max(float(msg.speed) ** 2 - zd * zd, 0.0))
            a = math.radians(float(msg.direction))  # where it comes from
            entry = (self.clock[i], t, np.array([-wh * math.cos(a), -wh * math.sin(a), zd]))
        if not np.all(np.isfinite(np.asarray(entry[2], float))):
            return  # a vehicle's nonsense is not fed to its guidance
        self._telemetry[i].append(entry)
        if not self.cfg.lockstep:
            self._feed_stack(i, math.inf)
        elif len(self._telemetry[i]) > 4096:
            del self._telemetry[i][:-4096]

    def _feed_stack(self, i: int, cut_s: float) -> None:
        """Hand carrier i's adapter, in time order, the telemetry stamped at or before cut_s."""
        due = [e for e in self._telemetry[i] if e[0] <= cut_s]
        if not due:
            return
        self._telemetry[i] = [e for e in self._telemetry[i] if e[0] > cut_s]
        a = self.stack[i]
        for t, kind, v in due:
            if self.d.setpoints == "attitude":
                if kind == "LOCAL_POSITION_NED":
                    a.observe_position(t, *v)
                elif kind == "ATTITUDE":
                    a.observe_attitude(*v)
                elif kind == "WIND":
                    a.observe_wind(v)
                elif kind == "NAMED_VALUE_FLOAT":
                    a.observe_tension(v)
                else:
                    a.observe_airspeed(v)
            elif kind == "LOCAL_POSITION_NED":
                pos, vel = self._plan_at(t)
                a.observe(t, v[0], pos[i], vel[i])

    def _plan_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The team's planned hook positions and velocities at t, (n, 3): every carrier reports on
        the same telemetry schedule, so one evaluation serves the team."""
        if self._plan_t != t:
            pos, vel, _ = self.targets.targets(np.array([t]))
            self._plan_t, self._plan_pv = t, (pos[0], vel[0])
        return self._plan_pv

    def _plausible_clock(self, i: int, ts: float, wall: float) -> bool:
        """A vehicle's clock may run ahead only as fast as the simulation can: at most
        MAX_CLOCK_RATE times the wall time since its last update, plus a second."""
        if self.clock_wall[i] is None:
            return ts <= self.cfg.duration_s + 3600.0 if self.cfg.lockstep else True
        rate = self.MAX_CLOCK_RATE[self.cfg.lockstep] * (1.0 if self.cfg.lockstep else self.cfg.speedup)
        return ts <= self.clock[i] + rate * (wall - self.clock_wall[i]) + 1.0

    def now(self) -> float:
        """The shared phase clock (s)."""
        if self.cfg.lockstep:
            return max(self.clock)
        if self.offset == -math.inf:
            return 0.0
        return max(0.0, self.cfg.speedup * time.perf_counter() + self.offset)

    # --- setpoints
    def tick_time(self, j: int) -> float:
        return tick_ms(j, self.cfg.rate_hz) / 1000.0

    def _unsent(self, cache: dict) -> dict:
        """A per-tick cache without the ticks every carrier has sent, nor those more than 512
        behind the foremost (a carrier that far behind is silent). (Clearing it all made a
        carrier that lagged behind the others get moves computed again from a controller that
        had seen more of the load: which carrier lagged was a wall-clock race.)"""
        done = max(min(self.next_tick), max(self.next_tick) - 512)
        return {k: v for k, v in cache.items() if k >= done}

    def _tick(self, j: int):
        """Tick j's targets: (pos, vel, acc) (n, 3) and, per carrier, the nine floats of its
        setpoint (position, velocity, acceleration) as the wire takes them."""
        if j not in self._ticks:
            if len(self._ticks) > 4096:
                self._ticks = self._unsent(self._ticks)
            pos, vel, acc = self.targets.targets(np.array([self.tick_time(k) for k in range(j, j + TICK_BLOCK)]))
            wire = np.concatenate([pos, vel, acc], axis=2).tolist()
            for k_i in range(TICK_BLOCK):
                self._ticks[j + k_i] = (pos[k_i], vel[k_i], acc[k_i], wire[k_i])
        return self._ticks[j]

    def _setpoint_frame(self, i: int, j: int) -> bytes:
        """Carrier i's setpoint for tick j, packed for the wire (position targets without a
        pymavlink message object: signing.pack_wire)."""
        pos, vel, acc, wire = self._tick(j)
        ms = tick_ms(j, self.cfg.rate_hz)
        mask = IGNORE_YAW | IGNORE_YAW_RATE
        if self.load_control is None and self.d.setpoints == "full" and self.cfg.frame == "local":
            # the plan as it is: the tick's floats straight to the wire
            return pack_wire(self.mav, M.MAVLink_set_position_target_local_ned_message,
                             (ms, *wire[i], 0.0, 0.0, mask, carrier_sysid(i), 1, M.MAV_FRAME_LOCAL_NED))
        p, v, a = pos[i], vel[i], acc[i]
        if self.load_control is not None:
            d, rate, dd = self._load_move(j)
            p, v, a = p + d[i], v + rate[i], a + dd[i]
        if self.d.setpoints == "attitude":
            return pack_next(self.mav, self._attitude_msg(i, j, ms, p, v, a))
        if self.d.setpoints == "path" and self.controlling:  # PX4: the learnt height lag added
            p = p + np.array([0.0, 0.0, self.stack[i].altitude_offset_m(self.tick_time(j))])
        if self.cfg.frame == "global":
            lat, lon, alt = ned_to_geodetic(self.origin, p)
            return pack_wire(self.mav, M.MAVLink_set_position_target_global_int_message,
                             (ms, int(round(float(lat) * 1e7)), int(round(float(lon) * 1e7)), float(alt), *v.tolist(), *a.tolist(),
                              0.0, 0.0, mask, carrier_sysid(i), 1, M.MAV_FRAME_GLOBAL_INT))
        return pack_wire(self.mav, M.MAVLink_set_position_target_local_ned_message,
                         (ms, *p.tolist(), *v.tolist(), *a.tolist(), 0.0, 0.0, mask, carrier_sysid(i), 1, M.MAV_FRAME_LOCAL_NED))

    def _attitude_msg(self, i: int, j: int, ms: int, p, v, a):
        """ArduPlane: SET_ATTITUDE_TARGET of the companion guidance for tick j, from the
        telemetry up to the tick's time less the lead (lockstep; on the wall clock all of it)."""
        t_j = self.tick_time(j)
        if self.cfg.lockstep:
            self._feed_stack(i, t_j - self.lead_s)
        roll, pitch, throttle = self.stack[i].attitude(t_j, p, v, a)
        q = [float(x) for x in R_to_quat(euler_to_R(roll, pitch, 0.0))]
        return self.mav.set_attitude_target_encode(ms, carrier_sysid(i), 1, APM_TYPE_MASK, q, 0.0, 0.0, 0.0, throttle)

    def _phase_hold(self, i: int, j: int) -> None:
        """PX4: every PHASE_HOLD_PERIOD_S, the trim airspeed (FW_AIRSPD_TRIM, the speed PX4 flies
        its offboard path at) that keeps carrier i on the shared phase, before tick j's setpoint."""
        t_j = self.tick_time(j)
        if t_j + 1e-9 < self._next_trim[i]:
            return
        self._next_trim[i] = t_j + PHASE_HOLD_PERIOD_S
        if self.cfg.lockstep:
            self._feed_stack(i, t_j - self.lead_s)
        ahead = np.arange(j, j + int(round(PHASE_HOLD_PERIOD_S * self.cfg.rate_hz)), 5)  # the plan over the trim's period
        va = self.stack[i].airspeed(t_j + 0.5 * PHASE_HOLD_PERIOD_S, np.array([self._tick(int(k))[1][i] for k in ahead]))
        self._send(i, self.mav.param_set_encode(carrier_sysid(i), 1, b"FW_AIRSPD_TRIM", va, M.MAV_PARAM_TYPE_REAL32))

    def _load_move(self, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The load controller's hook moves at tick j, their rate and acceleration, (n, 3) NED (m,
        m/s, m/s^2): computed when tick j is first sent, so every carrier's setpoint of a tick
        carries the same move."""
        if j not in self._moves:
            if len(self._moves) > 1024:
                self._moves = self._unsent(self._moves)
            if self.cfg.lockstep:
                self._feed_load_control(self.tick_time(j))
            d, rate, dd = self.load_control.move_and_rate(np.array([self.tick_time(j)]))
            self._moves[j] = (d[0], rate[0], dd[0])
        return self._moves[j]

    def _send_tick(self, i: int, j: int) -> None:
        stop = self.cfg.stop_sending.get(i)
        if stop is not None and self.tick_time(j) >= stop:
            return
        if self.d.setpoints == "path" and self.controlling:
            self._phase_hold(i, j)
        self.socks[i].send(self._setpoint_frame(i, j))
        self.report.setpoints_sent[i] += 1

    # --- phases
    def connect(self) -> bool:
        t0 = time.perf_counter()
        t_end = t0 + self.cfg.connect_timeout_s
        next_hb, next_say = 0.0, t0 + 5.0
        while not all(self.seen_hb):
            w = time.perf_counter()
            missing = [self.cfg.endpoints[i] for i in range(self.n) if not self.seen_hb[i]]
            if w > t_end:
                self.report.status = f"no heartbeat from {', '.join(missing)} within {self.cfg.connect_timeout_s:g} s"
                return False
            if w >= next_say:  # a team that is not there yet is said while waiting, not only at the end
                next_say = w + 5.0
                self.log(f"streamer: waiting for {len(missing)} of {self.n} carriers ({', '.join(missing[:3])}"
                         f"{', ...' if len(missing) > 3 else ''}): no heartbeat in {w - t0:.0f} s, "
                         f"{t_end - w:.0f} s more")
            if w >= next_hb:
                self._heartbeat_all()
                next_hb = w + 0.2
            self._receive(0.05)
        self.log(f"streamer: {self.n} carriers answered")
        return True

    def _start_tick(self) -> int:
        """The tick of the phase clock now: a streamer started mid-flight streams from here."""
        return tick_index(self.now(), self.cfg.rate_hz)

    def take_control(self) -> bool:
        t_end = time.perf_counter() + self.cfg.connect_timeout_s
        # PX4 takes OFFBOARD only from a setpoint stream already running at >= 2 Hz (for a second)
        next_try = time.perf_counter() + 1.2 if self.d.stream_before_mode else 0.0
        next_stream = 0.0
        last_tick = -1
        armed_asked = [False] * self.n
        while not all(all(a.values()) for a in self.acked):
            w = time.perf_counter()
            if w > t_end:
                bad = [i for i in range(self.n) if not all(self.acked[i].values())]
                self.report.status = f"carriers {bad} did not accept OFFBOARD mode and arming"
                return False
            j0 = self._start_tick()
            if j0 != last_tick or w >= next_try or w >= next_stream:  # a setpoint stream must exist before OFFBOARD;
                last_tick, next_stream = j0, w + 0.1  # mid-flight at the setpoint rate, so a carrier's companion hands over once
                for i in range(self.n):
                    self._send_tick(i, j0)
            retry = w >= next_try
            if retry:
                next_try = w + 0.3
                self._heartbeat_all()
            for i in range(self.n):
                if not self.acked[i][M.MAV_CMD_DO_SET_MODE]:
                    if retry:
                        p2, p3 = self.d.command_params_of_mode(self.d.follow)
                        self._send(i, self.mav.command_long_encode(carrier_sysid(i), 1, M.MAV_CMD_DO_SET_MODE, 0,
                                                                   M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, p2, p3, 0, 0, 0, 0))
                elif not self.acked[i][M.MAV_CMD_COMPONENT_ARM_DISARM] and (retry or not armed_asked[i]):
                    armed_asked[i] = True  # arm as soon as OFFBOARD made us the controller, then on the retry clock
                    self._send(i, self.mav.command_long_encode(carrier_sysid(i), 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
            self._receive(0.02)
        j0 = self._start_tick()
        self.controlling = True
        for i in range(self.n):
            self._send_tick(i, j0)
            self.next_tick[i] = j0
            if self.cfg.lockstep:
                self._mute_unread_streams(i)
        self.log(f"streamer: every carrier is armed in {self.d.mode_name(self.d.follow)}; streaming")
        return True

    def _mute_unread_streams(self, i: int) -> None:
        """Lockstep: ask carrier i to stop sending this link the telemetry the streamer does not
        read (it reads only a clock and liveness: HEARTBEAT, SYSTEM_TIME, LOCAL_POSITION_NED), as
        a companion computer configures its link. Receiving, verifying and decoding the rest cost
        more CPU than anything else the streamer does. A simulated vehicle's ground-station link
        keeps every stream; a lost request only costs CPU. Not done on the wall clock: there the
        link to a real vehicle may be shared with a ground station."""
        keep = GUIDANCE_STREAMS if self.d.setpoints == "attitude" else WIND_STREAMS if self.wind_watch is not None else CLOCK_STREAMS
        for name, msgid in TELEMETRY_MSGIDS.items():
            if name not in keep:
                self._send(i, self.mav.command_long_encode(carrier_sysid(i), 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                                           msgid, -1, 0, 0, 0, 0, 0))

    def stream(self, stop_event=None) -> None:
        cfg = self.cfg
        period = 1.0 / cfg.rate_hz
        next_hb = 0.0  # in the phase clock
        next_wall = 0.0  # before the vehicles' clock runs, heartbeats and setpoints go by the wall
        next_keepalive = 0.0
        self.last_heard = [self.now()] * self.n
        w_prev = time.perf_counter()
        while True:
            if stop_event is not None and stop_event.is_set():
                break
            t = self.now()
            if t >= cfg.duration_s + 2 * period:
                break
            w = time.perf_counter()
            if w - w_prev > 0.5 and not cfg.lockstep:
                # This process did not run (stopped, or starved of CPU): a carrier's silence it
                # could not listen to is not counted against the carrier's link.
                self.last_heard = [h + (w - w_prev) * cfg.speedup for h in self.last_heard]
                self.log(f"streamer: did not run for {w - w_prev:.1f} s")
            w_prev = w
            if (t > 0.0 and t >= next_hb) or (t == 0.0 and w >= next_wall):
                self._heartbeat_all()
                next_hb, next_wall = t + 1.0, w + 0.2
            if self.wind_watch is not None and self.controlling:
                self._poll_wind(self.tick_time(min(self.next_tick)) if cfg.lockstep else t)
            if cfg.lockstep:
                for i in range(self.n):
                    # never behind the vehicle's clock: after a stall, resume from its present
                    self.next_tick[i] = max(self.next_tick[i], tick_index(self.clock[i], cfg.rate_hz))
                    limit = min(self.clock[i] + self.lead_s, cfg.duration_s + period)
                    if self.wind_watch is not None:  # a plan being made holds the flight to real time
                        limit = min(limit, self.wind_watch.send_limit() + self.lead_s)
                    while self.tick_time(self.next_tick[i]) <= limit:
                        self._send_tick(i, self.next_tick[i])
                        self.next_tick[i] += 1
                self._nap()
                self._receive(0.005)
            else:
                if t == 0.0:
                    if w >= next_keepalive:  # keep the first setpoint alive until the clock runs
                        for i in range(self.n):
                            self._send_tick(i, 0)
                        next_keepalive = w + period
                    self._receive(0.005)
                else:
                    j = tick_index(t, cfg.rate_hz)
                    for i in range(self.n):
                        if j >= self.next_tick[i]:
                            self._send_tick(i, j)
                            self.next_tick[i] = j + 1
                    self._receive(min(max((self.tick_time(j + 1) - self.now()) / cfg.speedup, 0.0), 0.02))
            self._watch_links()
        self.report.sim_time_s = self.now()
        if self.load_control is not None:
            self.report.load_control = self.load_control.summary()
        if self.wind_watch is not None:
            self.report.wind_watch = self.wind_watch.summary()

    def _nap(self) -> None:
        """Lockstep: sleep while the vehicles' clock runs LOCKSTEP_NAP_FRACTION of the lead, at
        its pace over the last 0.2 wall seconds or more (the clock steps with the telemetry, a
        tenth of a second of flight at a time: a shorter window mostly sees no step, or one)."""
        w, t = time.perf_counter(), self.now()
        w0, t0 = self._pace_from
        if t0 <= 0.0:
            self._pace_from = (w, t)  # from when the clock runs
        elif w - w0 >= 0.2:
            self._pace = (t - t0) / (w - w0)  # simulated seconds per wall second
            self._pace_from = (w, t)
        if self._pace > 0.0:
            time.sleep(min(LOCKSTEP_NAP_MAX_S, LOCKSTEP_NAP_FRACTION * self.lead_s / self._pace))

    def _watch_links(self) -> None:
        t = self.now()
        for i in range(self.n):
            silent = t - self.last_heard[i]
            if not self.lost[i] and silent > LINK_LOST_AFTER_S:
                self.lost[i] = True
                self.report.link_losses.append({"carrier": i, "sysid": carrier_sysid(i), "lost_at_s": round(t, 3),
                                                "silent_s": round(silent, 3), "regained_at_s": None})
                self.log(f"streamer: LINK LOST to carrier {i} (system {carrier_sysid(i)}): no message for {silent:.1f} s")
                hold = self.cfg.hold_after_loss_s
                if hold is not None and self.safe_action is not None and self.report.safe_action_s is None:
                    # that carrier's companion begins the safe action after its hold: all follow it together
                    t0 = self.last_heard[i] + hold
                    self.targets, self._ticks = self.safe_action(t0), {}
                    if self.load_control is not None:  # the safe action is flown as it is
                        self.report.load_control = self.load_control.summary()
                        self.load_control = None
                    self.report.safe_action_s = round(t0, 3)
                    self.log(f"streamer: the team follows carrier {i} into the safe action at t = {t0:.2f} s")
            elif self.lost[i] and silent < 1.0:
                self.lost[i] = False
                open_loss = next(x for x in reversed(self.report.link_losses) if x["carrier"] == i)
                open_loss["regained_at_s"] = round(t, 3)
                self.log(f"streamer: link to carrier {i} regained")

    def run(self, stop_event=None) -> StreamReport:
        """Connect, take control, stream until the flight ends or stop_event (anything with
        is_set()) is set."""
        try:
            if self.connect() and self.take_control():
                self.stream(stop_event)
        finally:
            for s in self.socks:
                s.close()
        return self.report
