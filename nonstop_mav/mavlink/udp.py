"""UDP for MAVLink: a socket with kernel receive timestamps and a bounded peer table, and an
impairment that degrades a link on purpose (loss, bursts, latency) for tests and benchmarks."""

from __future__ import annotations

import bisect
import hashlib
import socket
import struct
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from .conventions import mavlink2 as M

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
    """A non-blocking UDP socket that sends to one fixed address (udpout) or, bound (udpin), to
    the peers its owner accepts with add_peer(): at most MAX_PEERS, the least recently heard
    dropped first, so a flood of strangers from ever-new ports cannot grow it.

    recv_all() returns each datagram with its arrival time: the kernel's receive timestamp where
    the platform gives one (Linux), so the arrival is measured when the datagram reached the
    socket and not when this process got round to reading it; time.time() otherwise.
    """

    MAX_PEERS = 4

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
        self.pinned: tuple[str, int] | None = None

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
            out.append((data, addr, arrival))

    def add_peer(self, addr: tuple[str, int], pin: bool = False) -> None:
        """Reply to addr from now on (a bound socket): the most recent MAX_PEERS are kept, and
        the pinned peer (the vehicle's controller, at its latest address: a restarted streamer
        replaces the old one) is never dropped."""
        if self.target is not None:
            return
        if pin:
            self.pinned = addr
        if addr in self.peers:
            if self.peers[-1] != addr:
                self.peers.remove(addr)
                self.peers.append(addr)
        else:
            self.peers.append(addr)
        while len(self.peers) > self.MAX_PEERS + (self.pinned is not None):
            self.peers.remove(next(p for p in self.peers if p != self.pinned))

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


SETPOINT_MSGIDS = (M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED, M.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT)
"""Messages whose payload starts with their time_boot_ms (MAVLink orders fields by size)."""


def _setpoint_stamp_s(packet: bytes) -> float | None:
    """A MAVLink 2 setpoint's time_boot_ms in seconds; None for any other packet."""
    if len(packet) >= 14 and packet[0] == 0xFD and int.from_bytes(packet[7:10], "little") in SETPOINT_MSGIDS:
        return int.from_bytes(packet[10:14], "little") / 1000.0
    return None


@dataclass
class LinkImpairment:
    """A radio link degraded on purpose, on the simulation clock (so lockstep stays deterministic).

    loss: the share of packets dropped at random; bursts of burst_s seconds in which every packet
    is dropped arrive at random at burst_rate_hz on average (a Poisson process); latency_s
    delays what gets through. Nothing is lost before the flight's clock runs (start()): the
    team takes off on a good link.

    Seeded, and the same packets are dropped however the packets interleave: a setpoint's fate
    is drawn from (seed, message, its time_boot_ms), any other message's from (seed, message, its
    payload, how many of that payload came before it), the bursts from a generator of their own
    on the simulation clock, a setpoint meeting the outage of the instant it is for and any other
    message the outage of its arrival. (A single generator drawn packet by packet made a lockstep flight
    depend on how many heartbeats happened to arrive before the start, a wall-clock accident;
    counting a message's kind rather than its content let a retried arming command that happened
    to arrive after the start decide which of the streamer's later requests were lost.)
    """

    loss: float = 0.0
    burst_s: float = 0.0
    burst_rate_hz: float = 0.0
    latency_s: float = 0.0
    seed: int = 0
    dropped: int = 0
    passed: int = 0
    started: bool = False
    flight_from_s: float | None = None  # the time the flight's clock runs from (expect_start, or start)
    _rng: np.random.Generator = field(init=False, repr=False)
    _counts: dict = field(init=False, repr=False, default_factory=dict)
    _burst_starts: list = field(init=False, repr=False, default_factory=list)  # drawn as far as asked, in order
    _burst_ends: list = field(init=False, repr=False, default_factory=list)

    def __post_init__(self):
        self._rng = np.random.default_rng([self.seed, 1])

    @property
    def active(self) -> bool:
        return self.loss > 0 or (self.burst_s > 0 and self.burst_rate_hz > 0) or self.latency_s > 0

    def expect_start(self, time_s: float) -> None:
        """The flight's clock will run from time_s: a setpoint for a later instant is the
        flight's, whether it arrives before start() or after (in lockstep the streamer sends
        its first half second ahead while the team takes off, and which of those arrive before
        the start is a wall-clock race)."""
        self.flight_from_s = time_s

    def start(self, time_s: float) -> None:
        """The flight's clock runs from time_s: from now on packets can be lost."""
        self.started = True
        if self.flight_from_s is None:
            self.flight_from_s = time_s

    def _in_burst(self, t_s: float) -> bool:
        """Whether an outage covers time t_s: the outages are one Poisson sequence from the
        flight's start, drawn in order as far as asked, so asking in any order gives the same."""
        if not (self.burst_s > 0 and self.burst_rate_hz > 0) or self.flight_from_s is None or t_s < self.flight_from_s:
            return False
        starts, ends = self._burst_starts, self._burst_ends
        while not starts or starts[-1] <= t_s:
            begin = (ends[-1] if ends else self.flight_from_s) + self._rng.exponential(1.0 / self.burst_rate_hz)
            starts.append(begin)
            ends.append(begin + self.burst_s)
        k = bisect.bisect_right(starts, t_s) - 1
        return k >= 0 and t_s < ends[k]

    def _uniform(self, packet: bytes, setpoint: bool) -> float:
        """A uniform draw in [0, 1) fixed by the seed and the packet's identity (setpoint: a
        setpoint's, by its time_boot_ms)."""
        if len(packet) >= 14 and packet[0] == 0xFD:
            msgid = int.from_bytes(packet[7:10], "little")
            if setpoint:
                ident = b"%d:" % msgid + bytes(packet[10:14])
            else:  # its content, and how many of the same content came before it
                body = b"%d:" % msgid + bytes(packet[10:10 + packet[1]])
                k = self._counts[body] = self._counts.get(body, 0) + 1
                ident = body + b"#%d" % k
        else:
            k = self._counts[-1] = self._counts.get(-1, 0) + 1
            ident = b"?#%d" % k
        h = hashlib.blake2b(ident, digest_size=8, key=b"%d" % self.seed).digest()
        return int.from_bytes(h, "little") / 2.0**64

    def passes(self, time_s: float, packet: bytes) -> bool:
        """Whether `packet`, received at time_s, gets through."""
        stamp_s = _setpoint_stamp_s(packet)
        if not self.started and (stamp_s is None or self.flight_from_s is None or stamp_s <= self.flight_from_s):
            return True  # the take-off's: nothing is lost before the flight
        # a setpoint meets the outage of the instant it is for: in lockstep the streamer runs
        # ahead, and at which of the simulation's ticks it lands is a wall-clock race
        ok = not self._in_burst(time_s if stamp_s is None else stamp_s) and not (self.loss > 0 and self._uniform(packet, stamp_s is not None) < self.loss)
        if ok:
            self.passed += 1
        else:
            self.dropped += 1
        return ok
