"""Fuzzing every carrier's link while `fly` runs in real time (wall clock, signing on).

A separate process sends PER_BRIDGE random and mutated datagrams to each carrier's port at
RATE per bridge per second: random bytes, and mutations (bit flips, truncations, extensions,
splices, header bytes) of a pool of well-formed MAVLink 2 packets of the kinds a vehicle acts on
(setpoints, commands, mode changes, parameters, signing setup, time), unsigned, signed with a
wrong key, and signed with the team's key but an hour old (what a recording of the streamer
would hold). It prints what fly measured against a flight without the fuzz: the real-time
factor, the setpoint rate, the load's figures, and what was refused.

    python benchmarks/fuzz_links.py [--per-bridge 100000] [--rate 2000] [--mission missions/n5.yaml]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import random
import socket
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from attacks import GroundStation, command_long, mutations  # noqa: E402
from harness import free_ports  # noqa: E402

from nonstop_mav.flight.fly import FlyOptions, fly  # noqa: E402
from nonstop_mav.mavlink.conventions import STREAMER_COMPID, STREAMER_LINK_ID, STREAMER_SYSID, mavlink2, new_parser  # noqa: E402
from nonstop_mav.mavlink.signing import new_key, read_key, sign_outgoing, write_key  # noqa: E402
from nonstop_mav.mission import load_mission  # noqa: E402
from nonstop_mav.planner.plan import make_plan  # noqa: E402

M = mavlink2


def packet_pool(team_key: bytes, n: int, rng: random.Random) -> list[bytes]:
    """Well-formed packets for carriers 1..n: unsigned, wrongly signed, and team-signed an hour ago."""
    senders = [new_parser(255, 190), new_parser(STREAMER_SYSID, STREAMER_COMPID), new_parser(STREAMER_SYSID, STREAMER_COMPID)]
    sign_outgoing(senders[1], new_key()[1], STREAMER_LINK_ID)
    sign_outgoing(senders[2], team_key, STREAMER_LINK_ID)
    senders[2].signing.timestamp -= 3600 * 100_000
    pool = []
    for mav in senders:
        for sysid in range(1, n + 1):
            for _ in range(20):
                f = [rng.uniform(-1e3, 1e3) for _ in range(12)]
                msgs = [
                    mav.set_position_target_local_ned_encode(rng.randrange(1 << 32), sysid, 1, M.MAV_FRAME_LOCAL_NED, rng.randrange(1 << 16), *f[:11]),
                    mav.set_position_target_global_int_encode(rng.randrange(1 << 32), sysid, 1, M.MAV_FRAME_GLOBAL_INT, 0,
                                                              rng.randrange(-900000000, 900000000), rng.randrange(-1800000000, 1800000000), *f[:9]),
                    command_long(mav, sysid, rng.choice([M.MAV_CMD_DO_SET_MODE, M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_REQUEST_MESSAGE,
                                                         M.MAV_CMD_NAV_LAND, rng.randrange(1 << 16)]), *f[:7]),
                    mav.set_mode_encode(sysid, rng.randrange(256), rng.randrange(1 << 32)),
                    mav.param_set_encode(sysid, 1, b"NAV_FS_HOLD", f[0], M.MAV_PARAM_TYPE_REAL32),
                    mav.param_request_list_encode(sysid, 1),
                    mav.setup_signing_encode(sysid, 1, [rng.randrange(256) for _ in range(32)], rng.randrange(1 << 48)),
                    mav.system_time_encode(rng.randrange(1 << 63), rng.randrange(1 << 32)),
                    mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0),
                ]
                pool += [m.pack(mav) for m in msgs]
    return pool


def fuzzer(ports: list[int], key_path: str, per_bridge: int, rate: float, start, counts) -> None:
    rng = random.Random(1)
    key = read_key(key_path)
    pool = packet_pool(key, len(ports), rng)
    streams = [mutations(random.Random(100 + i), pool, per_bridge) for i in range(len(ports))]
    socks = []
    for _ in ports:  # a new source port every 1000 datagrams: strangers come and go
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        socks.append(s)
    start.wait()
    t0 = time.perf_counter()
    for k in range(per_bridge):
        for i, p in enumerate(ports):
            try:
                socks[i].sendto(next(streams[i]), ("127.0.0.1", p))
            except OSError:
                pass
            if k % 1000 == 999:
                socks[i].close()
                socks[i] = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks[i].bind(("127.0.0.1", 0))
        counts.value = k + 1
        lag = t0 + (k + 1) / rate - time.perf_counter()
        if lag > 0:
            time.sleep(lag)


def flight(plan, out: Path, duration_s: float, key_path: Path, fuzz: tuple[int, float] | None):
    ports = free_ports(plan.orbit.n)
    gcs = GroundStation()
    opts = FlyOptions(duration_s=duration_s, gcs=gcs.url, out=out, progress=False, signing=str(key_path),
                      endpoints=[f"udpout:127.0.0.1:{p}" for p in ports])
    ctx = mp.get_context("spawn")
    proc = None
    if fuzz is not None:
        start, counts = ctx.Event(), ctx.Value("q", 0)
        proc = ctx.Process(target=fuzzer, args=(ports, str(key_path), fuzz[0], fuzz[1], start, counts), daemon=True)
        proc.start()
    import threading

    res = {}
    th = threading.Thread(target=lambda: res.update(fly(plan, opts, log=lambda m: None)), daemon=True)
    th.start()
    if proc is not None:
        gcs.wait_sim_time(2.0, timeout_s=120)
        start.set()
    while th.is_alive():
        gcs.pump(0.1)
    sent = None
    if proc is not None:
        sent = counts.value
        proc.terminate()
        proc.join()
    gcs.close()
    return res, sent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-bridge", type=int, default=100_000)
    ap.add_argument("--rate", type=float, default=2000.0, help="datagrams per bridge per wall second")
    ap.add_argument("--mission", default=str(ROOT / "missions" / "n5.yaml"))
    ap.add_argument("--out", default="/tmp/nonstop-mav-fuzz")
    args = ap.parse_args()
    plan = make_plan(load_mission(Path(args.mission)))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    key_path = out / "team.key"
    key_path.unlink(missing_ok=True)
    write_key(key_path, new_key()[0])
    duration = 2.0 + args.per_bridge / args.rate + 3.0
    print(f"{plan.mission.name}: {plan.orbit.n} bridges, {args.per_bridge} datagrams each at {args.rate:g}/s, {duration:.0f} s in real time")
    rows = []
    for name, fz in (("clean", None), ("fuzzed", (args.per_bridge, args.rate))):
        s, sent = flight(plan, out / name, duration, key_path, fz)
        rows.append((name, s, sent))
        print(f"{name:>7}: status {s['status']}, real-time factor {s['real_time_factor']:.4f}, setpoint rate "
              f"{s['setpoint_rate_hz']['min']:.2f}-{s['setpoint_rate_hz']['max']:.2f} Hz, phase skew p99 {s['phase_skew_ms']['p99']:.2f} ms, "
              f"load {s['load_position_error_m']['max']:.3f} m / {s['load_attitude_error_deg']['max']:.2f} deg, "
              f"companion takeovers {sum(1 for _, (t, m) in s['failsafe']['events'] if m == 'HOLD')}"
              + (f", sent {sent} per bridge" if sent is not None else ""))
        if sent is not None:
            print(f"         refused {s['refused']}; malformed {s['malformed_packets']}; final modes {s['final_modes']}")
    c, f = rows[0][1], rows[1][1]
    print(f"ratio fuzzed/clean: real-time factor {f['real_time_factor'] / c['real_time_factor']:.4f}, "
          f"load position {f['load_position_error_m']['max'] / c['load_position_error_m']['max']:.3f}, "
          f"attitude {f['load_attitude_error_deg']['max'] / c['load_attitude_error_deg']['max']:.3f}")


if __name__ == "__main__":
    main()
