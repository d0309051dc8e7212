"""Test and benchmark harness for the links (not part of the package): a flight run in a
background thread, a ground station on the flight's GCS link, strangers on the same host, a
recording relay between the streamer and one carrier (for replays), and the UDP ports a
process listens on.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue
import random
import socket
import threading
import time
from pathlib import Path

from pymavlink import mavutil

from nonstop_mav.flight.fly import FlyOptions, fly
from nonstop_mav.mavlink.conventions import mavlink2, new_parser
from nonstop_mav.mavlink.signing import sign_outgoing

M = mavlink2


class FlightThread(threading.Thread):
    """fly(plan, opts) in a thread; .summary once joined (.error if it raised)."""

    def __init__(self, plan, opts: FlyOptions):
        super().__init__(daemon=True)
        self.plan, self.opts = plan, opts
        self.summary: dict | None = None
        self.error: BaseException | None = None
        self.log: list[str] = []

    def run(self) -> None:
        try:
            self.summary = fly(self.plan, self.opts, log=self.log.append)
        except BaseException as e:  # reported by the test
            self.error = e

    def streamer_pid(self, timeout_s: float = 30.0) -> int:
        t_end = time.time() + timeout_s
        while time.time() < t_end:
            kids = mp.active_children()
            if kids:
                return kids[0].pid
            time.sleep(0.05)
        raise TimeoutError("no streamer process")

    def result(self, timeout_s: float = 300.0) -> dict:
        self.join(timeout_s)
        if self.error is not None:
            raise self.error
        assert self.summary is not None, "the flight did not finish"
        return self.summary


def udp_ports(pid: int) -> list[int]:
    """The local ports of the UDP sockets process pid holds (Linux /proc)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    ports = []
    for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
        f = line.split()
        if f[9] in inodes:
            ports.append(int(f[1].split(":")[1], 16))
    return sorted(ports)


class GroundStation:
    """A ground station bound on 127.0.0.1 (the flight's flight.gcs points at .port): it reads
    what the vehicles send and answers over the same link, like MAVProxy or QGroundControl.

    sysid/compid: who it claims to be (255/190, a GCS); key: sign with it (None: unsigned)."""

    def __init__(self, sysid: int = 255, compid: int = 190, key: bytes | None = None, link_id: int = 7):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)  # the kernel caps it at rmem_max
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        # A thread that only reads, so the socket's buffer does not overrun while this process
        # runs a flight beside it (a parse-as-you-read ground station lost 2785 messages in one
        # 100 s team-abort flight, among them now and then the STATUSTEXT a test looks for)
        self._inbox: queue.SimpleQueue = queue.SimpleQueue()
        self._closed = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.mav = new_parser(sysid, compid)
        if key is not None:
            sign_outgoing(self.mav, key, link_id)
        self.rx = new_parser()
        self.peer: tuple[str, int] | None = None
        self.heartbeats: dict[int, object] = {}
        self.time_ms: dict[int, int] = {}
        self.texts: list[tuple[int, str]] = []
        self.acks: list[tuple[int, int, int]] = []  # (from system, command, result)
        self.params: dict[int, dict[str, float]] = {}
        self.refused: dict[int, int] = {}
        self._seq: dict[tuple[int, int], int] = {}
        self.lost = 0  # messages missing from the senders' sequence numbers (a UDP buffer overrun drops them)

    @property
    def url(self) -> str:
        return f"udpout:127.0.0.1:{self.port}"

    def _read(self) -> None:
        while not self._closed.is_set():
            try:
                self._inbox.put(self.sock.recvfrom(65535))
            except socket.timeout:
                continue
            except OSError:  # closed
                return

    def pump(self, seconds: float = 0.0) -> None:
        """Read what arrives for `seconds` (0: what is waiting now)."""
        t_end = time.time() + seconds
        while (left := t_end - time.time()) > 0:
            try:
                self._parse(*self._inbox.get(timeout=left))
            except queue.Empty:
                return
        for _ in range(self._inbox.qsize()):  # then what is waiting, not what keeps arriving
            self._parse(*self._inbox.get_nowait())

    def _parse(self, data: bytes, addr) -> None:
        self.peer = addr
        for m in self.rx.parse_buffer(data) or []:
            self._note(m)

    def _note(self, m) -> None:
        t, src = m.get_type(), m.get_srcSystem()
        key = (src, m.get_srcComponent())
        if key in self._seq:
            self.lost += (m.get_seq() - self._seq[key] - 1) % 256
        self._seq[key] = m.get_seq()
        if t == "HEARTBEAT":
            self.heartbeats[src] = m
        elif t == "STATUSTEXT":
            self.texts.append((src, m.text))
        elif t == "COMMAND_ACK":
            self.acks.append((src, m.command, m.result))
        elif t == "PARAM_VALUE":
            self.params.setdefault(src, {})[m.param_id] = m.param_value
        elif t == "NAMED_VALUE_INT" and m.name == "REFUSED":
            self.refused[src] = m.value
        if hasattr(m, "time_boot_ms") and t in ("GLOBAL_POSITION_INT", "ATTITUDE", "SYSTEM_TIME"):
            self.time_ms[src] = max(self.time_ms.get(src, 0), m.time_boot_ms)

    def sim_time_s(self) -> float:
        return max(self.time_ms.values(), default=0) / 1000.0

    def wait_sim_time(self, t_s: float, timeout_s: float = 120.0) -> None:
        t_end = time.time() + timeout_s
        while self.sim_time_s() < t_s:
            if time.time() > t_end:
                raise TimeoutError(f"the flight did not reach t = {t_s} s")
            self.pump(0.02)

    def send(self, msg, to: tuple[str, int] | None = None) -> None:
        """Over the GCS link (default) or straight to a vehicle's address."""
        self.sock.sendto(msg.pack(self.mav), to or self.peer)

    def mode_name(self, sysid: int) -> str:
        """The mode as pymavlink (MAVProxy's decoder) names it."""
        return mavutil.mode_string_v10(self.heartbeats[sysid])

    def close(self) -> None:
        self._closed.set()
        self._reader.join(1.0)
        self.sock.close()


class Stranger:
    """A MAVLink sender on the same host from its own port, claiming any identity."""

    def __init__(self, sysid: int, compid: int, key: bytes | None = None, link_id: int = 0):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.mav = new_parser(sysid, compid)
        if key is not None:
            sign_outgoing(self.mav, key, link_id)

    def send(self, msg, port: int) -> None:
        self.sock.sendto(msg.pack(self.mav), ("127.0.0.1", port))

    def close(self) -> None:
        self.sock.close()


class RecordingRelay(threading.Thread):
    """A relay between the streamer and one carrier that records every datagram the streamer
    sends through it (a radio anyone can listen to) and can replay them later from the same
    address, so that only the signature's timestamp tells the replay from the original."""

    def __init__(self, vehicle_port: int):
        super().__init__(daemon=True)
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the streamer talks to this
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the vehicle hears this
        self.back.bind(("127.0.0.1", 0))
        for s in (self.front, self.back):
            s.settimeout(0.02)
        self.port = self.front.getsockname()[1]
        self.vehicle = ("127.0.0.1", vehicle_port)
        self.streamer: tuple[str, int] | None = None
        self.recorded: list[bytes] = []
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.is_set():
            for s in (self.front, self.back):
                try:
                    data, addr = s.recvfrom(65535)
                except (socket.timeout, OSError):
                    continue
                if s is self.front:
                    self.streamer = addr
                    if len(self.recorded) < 20000:
                        self.recorded.append(data)
                    self.back.sendto(data, self.vehicle)
                elif self.streamer is not None:
                    self.front.sendto(data, self.streamer)

    def replay(self, packets: list[bytes]) -> None:
        for data in packets:
            self.back.sendto(data, self.vehicle)

    def close(self) -> None:
        self.stop.set()
        self.join(2.0)
        self.front.close()
        self.back.close()


def command_long(mav, target: int, command: int, *params: float):
    p = list(params) + [0.0] * (7 - len(params))
    return mav.command_long_encode(target, 1, command, 0, *p)


def mutations(rng: random.Random, packets: list[bytes], count: int):
    """Random datagrams and mutated valid packets: bit flips, truncations, extensions,
    splices, length fields and header bytes changed."""
    for k in range(count):
        kind = k % 6
        p = bytearray(rng.choice(packets))
        if kind == 0:
            yield bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 300)))
        elif kind == 1:
            for _ in range(rng.randrange(1, 4)):
                p[rng.randrange(len(p))] ^= 1 << rng.randrange(8)
            yield bytes(p)
        elif kind == 2:
            yield bytes(p[: rng.randrange(len(p))])
        elif kind == 3:
            yield bytes(p) + bytes(rng.getrandbits(8) for _ in range(rng.randrange(1, 40)))
        elif kind == 4:
            q = rng.choice(packets)
            yield bytes(p[: rng.randrange(len(p))]) + q[rng.randrange(len(q)):]
        else:
            p[rng.randrange(min(10, len(p)))] = rng.getrandbits(8)
            yield bytes(p)


def every_attack(gcs: GroundStation, ports: list[int], streamer_ports: list[int], relay: RecordingRelay | None) -> dict:
    """The issue's hijack attempts on a flying team, from this host; returns how many packets of
    each kind the carriers should refuse (what comes over the GCS link reaches every carrier):
    - MAVProxy-style MANUAL (DO_SET_MODE and SET_MODE, unsigned) on every carrier's own port,
      and DO_SET_MODE MANUAL over the GCS link;
    - 400 rounds of setpoints 700 m away as a stranger (unsigned) and as the streamer signed
      with a wrong key, and every 40th round a wrongly signed MANUAL;
    - SYSTEM_TIME at 3000 s claiming systems 1..n, to every port the streamer holds;
    - the first 200 datagrams the streamer sent through the relay, replayed from its address."""
    from nonstop_mav.mavlink.conventions import MODE_MANUAL, STREAMER_COMPID, STREAMER_SYSID, px4_main_sub
    from nonstop_mav.mavlink.signing import new_key

    n = len(ports)
    st, wrong = Stranger(255, 190), Stranger(255, 190, key=new_key()[1])
    impostor = Stranger(STREAMER_SYSID, STREAMER_COMPID, key=new_key()[1])
    main, sub = px4_main_sub(MODE_MANUAL)
    manual = (M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)
    sent = {"unsigned": 0, "bad signature": 0, "replayed": 0, "forged clock": 0}
    for i, p in enumerate(ports):
        st.send(command_long(st.mav, i + 1, *manual), p)
        st.send(st.mav.set_mode_encode(i + 1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MODE_MANUAL), p)
        gcs.send(command_long(gcs.mav, i + 1, *manual))
        sent["unsigned"] += 2 + n
    for k in range(400):
        ms = int(gcs.sim_time_s() * 1000) + 20
        for i, p in enumerate(ports):
            far = (ms, i + 1, 1, M.MAV_FRAME_LOCAL_NED, 0, 500, 500, -100, 0, 18, 0, 0, 0, 0, 0, 0)
            st.send(st.mav.set_position_target_local_ned_encode(*far), p)
            impostor.send(impostor.mav.set_position_target_local_ned_encode(*far), p)
            sent["unsigned"] += 1
            sent["bad signature"] += 1
            if k % 40 == 0:
                wrong.send(command_long(wrong.mav, i + 1, *manual), p)
                sent["bad signature"] += 1
        if k % 20 == 0:
            gcs.pump(0)
    for sid in range(1, n + 1):
        forger = Stranger(sid, 1)
        for _ in range(20):
            for sp in streamer_ports:
                forger.send(forger.mav.system_time_encode(0, 3_000_000), sp)
                sent["forged clock"] += 1
        forger.close()
    if relay is not None:
        replayed = relay.recorded[:200]
        relay.replay(replayed)
        sent["replayed"] = len(replayed)
    for x in (st, wrong, impostor):
        x.close()
    return sent
