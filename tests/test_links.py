"""The team's links under faults and strangers, over real sockets on 127.0.0.1.

Authority and MAVLink 2 signing (hijack attempts change nothing: the flight is bit for bit the
one flown without them), the ground-station link (PX4 mode names, parameters, commands, the
team abort), the companions' failsafe (streamer stalled, killed and restarted, the hold expiring
into the safe action), degraded radios, link states, SIGTERM, bad command lines, fuzzing.

Normal figures of n5 in lockstep over 40 s, after the first period (the baseline fixture):
load 0.0091 m, 0.16 deg. A streamer stalled or restarted, bridged by the companions, leaves the
load within 0.033 m and 0.57 deg (STALL_M, STALL_DEG: twice that); a lowering, the team's safe
action, within 0.046 m and 0.96 deg (DESCENT_M, DESCENT_DEG: twice that).
"""

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from attacks import FlightThread, GroundStation, RecordingRelay, command_long, every_attack, mutations, udp_ports
from harness import cli_mission, free_ports, ideal_yaml, plan_file

from nonstop_mav.carriers.ideal import KinematicCarrier
from nonstop_mav.flight.fly import FlyOptions, LinkSpec, fly
from nonstop_mav.mavlink.bridge import MAX_QUEUE, Outlet, VehicleBridge
from nonstop_mav.mavlink.conventions import (
    IGNORE_YAW,
    IGNORE_YAW_RATE,
    MODE_LOITER,
    MODE_MANUAL,
    MODE_OFFBOARD,
    STREAMER_COMPID,
    STREAMER_SYSID,
    mavlink2,
    new_parser,
    px4_main_sub,
    tick_ms,
)
from nonstop_mav.mavlink.signing import Verifier, new_key, pack_next, pack_wire, sign_outgoing, timestamp_now, write_key
from nonstop_mav.mavlink.streamer import TICK_BLOCK, Streamer, StreamerConfig
from nonstop_mav.mavlink.udp import LinkImpairment, UdpSocket
from nonstop_mav.mission import load_mission
from nonstop_mav.physics.geodesy import GeodeticOrigin
from nonstop_mav.planner.plan import make_plan

ROOT = Path(__file__).resolve().parents[1]
M = mavlink2
NORMAL_M, NORMAL_DEG = 0.0091, 0.159  # n5 after the first period (measured; the baseline fixture re-measures it)
STALL_M, STALL_DEG = 0.07, 1.2  # twice the worst measured: 0.0332 m (the 3 s stall), 0.575 deg (the 10 s stall)
DESCENT_M, DESCENT_DEG = 0.10, 2.0  # twice the worst measured: 0.0457 m (MAVProxy's abort), 0.964 deg (the lowering after the hold)


@pytest.fixture(scope="module")
def n5_plan(n5_ideal_plan):
    return n5_ideal_plan


def team_key_file(tmp_path) -> tuple[Path, str, bytes]:
    passphrase, key = new_key()
    path = tmp_path / "team.key"
    write_key(path, passphrase)
    return path, passphrase, key


def relayed_flight(plan, tmp_path, duration_s, gcs: GroundStation, key_path, **kw):
    """A lockstep flight whose carrier 0 is reached through a recording relay."""
    ports = free_ports(plan.orbit.n)
    relay = RecordingRelay(ports[0])
    relay.start()
    seps = [f"udpout:127.0.0.1:{relay.port}"] + [f"udpout:127.0.0.1:{p}" for p in ports[1:]]
    opts = FlyOptions(duration_s=duration_s, lockstep=True, gcs=gcs.url, out=tmp_path, progress=False, signing=str(key_path),
                      products=False, endpoints=[f"udpout:127.0.0.1:{p}" for p in ports], streamer_endpoints=seps, **kw)
    return FlightThread(plan, opts), ports, relay


@pytest.fixture(scope="module")
def baseline(n5_plan, tmp_path_factory):
    """n5, 40 s in lockstep through the relay, nobody interfering."""
    tmp = tmp_path_factory.mktemp("baseline")
    key_path, _, _ = team_key_file(tmp)
    gcs = GroundStation()
    ft, _, relay = relayed_flight(n5_plan, tmp / "out", 40.0, gcs, key_path)
    ft.start()
    while ft.is_alive():
        gcs.pump(0.1)
    s = ft.result()
    relay.close()
    gcs.close()
    return s


def load_figures(s, key="load_position_error_m"):
    return s[key]["max"], s[key]["rms"]


def test_baseline_is_a_clean_flight(baseline):
    s = baseline
    print(f"baseline: {s['load_position_error_m']} m, {s['load_attitude_error_deg']} deg")
    assert s["status"] == "ok" and s["status_reasons"] == [] and s["refused"] == {}
    assert s["final_companion_modes"] == ["LINK"] * 5 and s["failsafe"]["events"] == []
    assert abs(s["load_position_error_m"]["max"] / NORMAL_M - 1) < 0.1
    assert abs(s["load_attitude_error_deg"]["max"] / NORMAL_DEG - 1) < 0.1


def test_every_hijack_attempt_is_refused_and_changes_nothing(n5_plan, baseline, tmp_path):
    """The issue's attacks on a signed team in flight: MAVProxy-style mode changes to every
    carrier (its own port and the GCS link), a stranger's setpoints far away, mode changes and
    setpoints signed with a wrong key as the streamer, forged SYSTEM_TIME to the streamer as
    systems 1-5, and a replay of what the streamer sent to carrier 0. None is obeyed: the flight
    is bit for bit the baseline."""
    key_path, _, _ = team_key_file(tmp_path)
    gcs = GroundStation()  # without the key: unsigned
    ft, ports, relay = relayed_flight(n5_plan, tmp_path / "out", 40.0, gcs, key_path)
    ft.start()
    spid = ft.streamer_pid()
    gcs.wait_sim_time(3.0)
    sports = udp_ports(spid)
    assert len(sports) == 6  # one per carrier and the load node's link
    sent = every_attack(gcs, ports, sports, relay)
    t_attacks_end = gcs.sim_time_s()
    while ft.is_alive():
        gcs.pump(0.1)
    s = ft.result()
    relay.close()
    gcs.close()
    print(f"attacks until t = {t_attacks_end:.1f} s; refused {s['refused']}, streamer refused {s['streamer']['refused']}")
    assert t_attacks_end < 39.0  # the attacks hit the flight, not its end
    assert s["refused"] == {"unsigned": sent["unsigned"], "bad signature": sent["bad signature"], "replayed": sent["replayed"]}
    assert s["streamer"]["refused"] == {"datagram from a stranger's address": sent["forged clock"]}
    # 0 obeyed: the same flight as without the attacks, to the last bit
    for k in ("load_position_error_m", "load_attitude_error_deg", "carrier_tracking_error_m", "tension_n", "airspeed_mps"):
        assert s[k] == baseline[k], k
    assert s["status"] == "ok" and s["final_modes"] == ["OFFBOARD"] * 5 and s["final_companion_modes"] == ["LINK"] * 5
    assert s["link_losses"] == [] and s["streamer"]["status"] == "ok"


def test_frames_packed_without_pymavlink_objects_are_pymavlinks_bytes():
    """pack_wire (the streamer's setpoints) gives the bytes pymavlink
    packs, signed and unsigned, over a sequence-number wrap, with payloads whose trailing bytes
    are zero (MAVLink 2 cuts them; one byte stays of an all-zero payload); pymavlink parses them
    and their signatures check."""
    rng = np.random.default_rng(7)
    _, key = new_key()
    for signed in (True, False):
        ours, theirs, reader = new_parser(3, 1), new_parser(3, 1), new_parser(200, 1)
        if signed:
            ahead = timestamp_now() + 3_000_000  # 30 s ahead: keep_clock leaves it be
            for m in (ours, theirs):
                sign_outgoing(m, key, 13)
                m.signing.timestamp = ahead
        ours.seq = theirs.seq = 250
        check = Verifier(key if signed else None)
        for k in range(300):
            name = ("SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT", "LOCAL_POSITION_NED")[k % 3]
            cls = mavlink2.mavlink_map[getattr(mavlink2, "MAVLINK_MSG_ID_" + name)]
            fields = {}
            for f, ty in zip(cls.fieldnames, cls.fieldtypes):
                if k % 7 == 0 or (k % 5 == 0 and f in cls.ordered_fieldnames[-3:]):
                    fields[f] = 0  # zero tails and all-zero payloads
                elif ty == "float":
                    fields[f] = float(np.float32(rng.normal(0, 300)))
                else:
                    bits = int(ty[4:-2]) if ty.startswith("uint") else int(ty[3:-2])
                    fields[f] = int(rng.integers(0, 2 ** (bits - 1)))
            got = pack_wire(ours, cls, tuple(fields[f] for f in cls.ordered_fieldnames))
            want = pack_next(theirs, cls(**fields))
            assert got == want, (signed, k, name)
            (msg,) = reader.parse_buffer(got)
            assert msg.get_type() == name and check.check(msg.get_msgbuf(), 3, 1) is None
        assert ours.seq == theirs.seq == (250 + 300) % 256 and ours.signing.timestamp == theirs.signing.timestamp


def test_the_streamers_setpoints_carry_the_plans_targets_as_blocks_of_32_ticks_gave_them(n5_realistic_plan):
    """The streamer evaluates the targets TICK_BLOCK ticks at a time and packs each tick's floats
    straight from the block: from a first tick off any block boundary, over three blocks, every
    setpoint's position, velocity and acceleration are the float64s the blocks of 32 ticks gave
    before (numpy's SIMD loops give a multiple of 32 the same bits; blocks of 1 or 7 differed by
    up to 5e-13 m), and its bytes are what pack_wire makes of them, so flights stay the same."""
    plan = n5_realistic_plan
    n = plan.orbit.n
    s = Streamer(plan.targets, plan.mission.origin, StreamerConfig(["udpout:127.0.0.1:9"] * n), log=lambda m: None)
    reference = new_parser(STREAMER_SYSID, STREAMER_COMPID)
    j0, count = 37, 2 * TICK_BLOCK + 5
    blocks = [plan.targets.targets(np.array([tick_ms(k, 50.0) / 1000.0 for k in range(j, j + 32)]))
              for j in range(j0, j0 + count, 32)]
    cls = mavlink2.MAVLink_set_position_target_local_ned_message
    for j in range(j0, j0 + count):
        pos, vel, acc = (a[(j - j0) % 32] for a in blocks[(j - j0) // 32])
        want_floats = np.concatenate([pos, vel, acc], axis=1)
        assert np.array_equal(np.array(s._tick(j)[3]), want_floats), j
        for i in range(n):
            want = pack_wire(reference, cls, (tick_ms(j, 50.0), *want_floats[i].tolist(), 0.0, 0.0, IGNORE_YAW | IGNORE_YAW_RATE, i + 1, 1,
                                              mavlink2.MAV_FRAME_LOCAL_NED))
            assert s._setpoint_frame(i, j) == want, (j, i)
    for sock in s.socks:
        sock.close()


def test_streamer_trusts_only_signed_plausible_clocks():
    """The streamer's side: from its carrier's own address, an unsigned SYSTEM_TIME and a signed
    one that jumps 3000 s in a moment are refused; the genuine clock is kept."""
    _, key = new_key()
    vehicle = UdpSocket(bind=("127.0.0.1", 0))

    class Still:
        n = 1

        def targets(self, t):
            t = np.atleast_1d(t)
            z = np.zeros((len(t), 1, 3))
            return z + [0, 0, -50.0], z + [18.0, 0, 0], z

    s = Streamer(Still(), GeodeticOrigin(47.0, 8.0, 400.0), StreamerConfig([f"udpout:127.0.0.1:{vehicle.port}"], key=key), log=lambda m: None)
    good, plain = new_parser(1, 1), new_parser(1, 1)
    sign_outgoing(good, key, 1)
    to = ("127.0.0.1", s.socks[0].port)
    vehicle.sock.sendto(good.system_time_encode(0, 1000).pack(good), to)
    s._receive(0.2)
    assert s.clock == [1.0]
    vehicle.sock.sendto(plain.system_time_encode(0, 2000).pack(plain), to)
    vehicle.sock.sendto(good.system_time_encode(0, 3_000_000).pack(good), to)
    time.sleep(0.05)
    s._receive(0.2)
    assert s.clock == [1.0] and s.report.refused == {"unsigned": 1, "clock jump": 1}
    vehicle.sock.sendto(good.system_time_encode(0, 1040).pack(good), to)  # 40 ms later: plausible
    s._receive(0.2)
    assert s.clock == [1.04]
    for x in s.socks:
        x.close()
    vehicle.close()


def test_ground_station_link_modes_parameters_commands_and_the_team_abort(n5_plan, baseline, tmp_path):
    """A ground station on the GCS link sees PX4 modes (pymavlink's decoder, MAVProxy's), gets
    parameters (the integer byte-wise, as PX4 sends it) even unsigned, is answered DENIED to
    MANUAL (signed or not), and its signed LOITER is the team abort: every companion lowers the
    formation together, and the load comes down with it inside DESCENT_M and DESCENT_DEG."""
    key_path, _, key = team_key_file(tmp_path)
    gcs = GroundStation(key=key)
    ports = free_ports(5)
    # 100 s: the ramp (55 s) ends inside the flight even if the abort lands late (the ground
    # station reads the flight's clock from its telemetry: measured 0.07 s behind at the abort)
    opts = FlyOptions(duration_s=100.0, lockstep=True, gcs=gcs.url, out=tmp_path / "out", progress=False, signing=str(key_path),
                      products=False, endpoints=[f"udpout:127.0.0.1:{p}" for p in ports])
    ft = FlightThread(n5_plan, opts)
    ft.start()
    gcs.wait_sim_time(3.0)
    assert sorted(k for k in gcs.heartbeats if k <= 5) == [1, 2, 3, 4, 5]
    assert {gcs.mode_name(i) for i in range(1, 6)} == {"OFFBOARD"}
    assert {gcs.heartbeats[i].autopilot for i in range(1, 6)} == {M.MAV_AUTOPILOT_PX4}
    unsigned = new_parser(255, 190)
    gcs.sock.sendto(unsigned.param_request_list_encode(0, 0).pack(unsigned), gcs.peer)
    main, sub = px4_main_sub(MODE_MANUAL)
    for i in range(1, 6):
        gcs.send(command_long(gcs.mav, i, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub))
    gcs.sock.sendto(command_long(unsigned, 3, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub).pack(unsigned), gcs.peer)
    gcs.pump(1.0)
    ids = {i: int(np.frombuffer(np.float32(p["SYSID_THISMAV"]).tobytes(), np.int32)[0]) for i, p in gcs.params.items() if "SYSID_THISMAV" in p}
    assert ids == {i: i for i in range(1, 6)}
    assert all(gcs.params[i]["NAV_FS_HOLD"] == 60.0 for i in range(1, 6))
    denied = sorted(src for src, cmd, res in gcs.acks if cmd == M.MAV_CMD_DO_SET_MODE and res == M.MAV_RESULT_DENIED)
    assert denied == [1, 2, 3, 3, 4, 5]
    gcs.wait_sim_time(20.0)
    main, sub = px4_main_sub(MODE_LOITER)
    gcs.send(command_long(gcs.mav, 1, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub))
    t_abort = gcs.sim_time_s()
    while ft.is_alive():
        gcs.pump(0.1)
    s = ft.result()
    gcs.pump(0.5)
    gcs.close()
    sa = s["failsafe"]["safe_action"]
    print(f"team abort at {t_abort:.2f} s, {gcs.lost} messages lost to the ground station: {sa}")
    assert (1, M.MAV_CMD_DO_SET_MODE, M.MAV_RESULT_ACCEPTED) in gcs.acks
    assert (1, "team safe action: lowering the load") in gcs.texts
    starts = {t for _, (t, mode) in s["failsafe"]["events"] if mode == "DESCEND"}
    assert len(starts) == 1 and abs(starts.pop() - t_abort) < 0.5  # all five at the same instant
    assert s["status"] == "degraded" and any(r.startswith("the failsafe flew: DESCEND") for r in s["status_reasons"])
    # the ramp (8.40 m at a mean 0.5 m/s, 16.8 s) runs to its floor or the flight's end; the load's
    # error from the lowered pose during the descent 0.037 m, 0.80 deg
    ramp_s = sa["depth_m"] / sa["rate_mps"]
    if 100.0 - t_abort > ramp_s + 1.0:
        assert sa["lowered_m"] == pytest.approx(sa["depth_m"], abs=0.05)
    else:
        assert 0.0 < sa["lowered_m"] < sa["depth_m"]
    assert sa["load_position_error_m_max"] < DESCENT_M and sa["load_attitude_error_deg_max"] < DESCENT_DEG
    assert s["slack_events"] == 0 and s["final_modes"] == ["OFFBOARD"] * 5
    assert s["final_companion_modes"] in (["DESCEND"] * 5, ["LOW"] * 5)  # LOW once the ramp reached its floor


def wall_flight(plan, tmp_path, duration_s, mission_path=None, **kw):
    ports = free_ports(plan.orbit.n)
    gcs = GroundStation()
    opts = FlyOptions(duration_s=duration_s, gcs=gcs.url, out=tmp_path / "out", progress=False, products=False,
                      endpoints=[f"udpout:127.0.0.1:{p}" for p in ports], **kw)
    return FlightThread(plan, opts), gcs, ports


def finish(ft, gcs):
    while ft.is_alive():
        gcs.pump(0.1)
    s = ft.result()
    gcs.close()
    return s


def companion_events(s, sysid=None):
    return [(round(t, 3), m) for i, (t, m) in s["failsafe"]["events"] if sysid is None or i == sysid]


@pytest.mark.xdist_group("wallclock")  # real time: the silence is seen within 2 s of the wall clock (conftest.py)
@pytest.mark.parametrize("stall_s", [3.0, 10.0])
def test_a_stalled_streamer_is_bridged_by_the_companions(n5_plan, tmp_path, stall_s):
    """SIGSTOP the streamer 4 s into a real-time flight, SIGCONT stall_s later: fly reports it
    silent within 2 s, the companions fly the plan meanwhile, the streamer retakes control in
    phase, and the load stays inside STALL_M and STALL_DEG, without slack."""
    ft, gcs, _ = wall_flight(n5_plan, tmp_path, 4.0 + stall_s + 8.0)
    ft.start()
    pid = ft.streamer_pid()
    gcs.wait_sim_time(4.0)
    t_stop, w_stop = gcs.sim_time_s(), time.time()
    os.kill(pid, signal.SIGSTOP)
    gcs.pump(stall_s)
    os.kill(pid, signal.SIGCONT)
    t_cont = gcs.sim_time_s()
    s = finish(ft, gcs)
    ev = s["streamer"]["events"]
    print(f"stall {stall_s} s: {ev}; companions {companion_events(s, 1)}; load {s['whole_flight']}")
    silent = next(e for e in ev if e["event"].startswith("streamer silent"))
    assert silent["wall_time_s"] - w_stop < 2.0  # measured 1.7 s
    assert any(e["event"] == "streamer heard again" for e in ev)
    for i in range(1, 6):
        (t_hold, m1), (t_back, m2) = companion_events(s, i)
        assert (m1, m2) == ("HOLD", "LINK")
        assert t_stop < t_hold < t_stop + 0.5 and t_cont - 0.1 < t_back < t_cont + 1.0
    w = s["whole_flight"]
    assert w["load_position_error_m"]["max"] < STALL_M and w["load_attitude_error_deg"]["max"] < STALL_DEG
    assert s["slack_events"] == 0 and s["status"] == "degraded" and s["final_companion_modes"] == ["LINK"] * 5


@pytest.mark.xdist_group("wallclock")  # real time: a new process must start and take over before the flight ends (conftest.py)
def test_a_killed_streamer_is_seen_at_once_and_a_new_one_retakes_control(n5_plan, tmp_path):
    """SIGKILL the streamer 4 s in; `nonstop-mav stream` started 2 s later (with the flight's
    plan and key) retakes control mid-flight, in phase; the load never notices."""
    ft, gcs, ports = wall_flight(n5_plan, tmp_path, 16.0)
    ft.start()
    pid = ft.streamer_pid()
    gcs.wait_sim_time(4.0)
    w_kill = time.time()
    os.kill(pid, signal.SIGKILL)
    gcs.pump(2.0)
    d = ideal_yaml(ROOT / "missions" / "n5.yaml")
    d["flight"]["carriers"] = [f"udpout:127.0.0.1:{p}" for p in ports]
    (tmp_path / "m.yaml").write_text(yaml.safe_dump(d))
    out = tmp_path / "out"
    new = subprocess.Popen([sys.executable, "-m", "nonstop_mav", "stream", str(tmp_path / "m.yaml"), "--plan", str(out / "plan.json"),
                            "--signing", str(out / "team.key"), "--duration", "16"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    s = finish(ft, gcs)
    o, e = new.communicate(timeout=60)
    print(f"restart: {s['streamer']['events']}; companions {companion_events(s, 1)}; load {s['whole_flight']}")
    assert new.returncode == 0, e
    rep = json.loads(o)
    assert rep["status"] == "ok" and min(rep["setpoints_sent"]) > 100
    died = s["streamer"]["events"][0]
    assert died["event"] == "streamer died" and died["wall_time_s"] - w_kill < 0.5
    for i in range(1, 6):
        assert [m for _, m in companion_events(s, i)] == ["HOLD", "LINK"]
    w = s["whole_flight"]
    assert w["load_position_error_m"]["max"] < STALL_M and w["load_attitude_error_deg"]["max"] < STALL_DEG
    assert s["slack_events"] == 0 and s["final_companion_modes"] == ["LINK"] * 5


def test_after_the_hold_the_team_lowers_the_load_together(tmp_path):
    """flight.failsafe.hold_s 5: with the streamer dead, the companions hold the orbit 5 s, then
    lower the formation to its floor (8.40 m down: the lowest carrier's altitude floor, less
    2 m, at a mean 0.5 m/s) and hold there; the load comes down with it inside DESCENT_M and
    DESCENT_DEG."""
    d = ideal_yaml(ROOT / "missions" / "n5.yaml")
    d["flight"]["failsafe"] = {"hold_s": 5}
    mf = tmp_path / "m.yaml"
    mf.write_text(yaml.safe_dump(d))
    plan = make_plan(load_mission(mf))
    ports = free_ports(5)
    gcs = GroundStation()
    # LOW at 26.1 s (measured HOLD 4.55 s, DESCEND 9.30 s, then the 16.8 s ramp), so LOW by the
    # end of 34 s even after a kill 7 s later than here
    opts = FlyOptions(duration_s=34.0, lockstep=True, gcs=gcs.url, out=tmp_path / "out", progress=False, products=False,
                      endpoints=[f"udpout:127.0.0.1:{p}" for p in ports])
    ft = FlightThread(plan, opts)
    ft.start()
    pid = ft.streamer_pid()
    gcs.wait_sim_time(4.0)
    os.kill(pid, signal.SIGKILL)
    s = finish(ft, gcs)
    sa = s["failsafe"]["safe_action"]
    print(f"safe action: {sa}; events {companion_events(s, 1)}")
    for i in range(1, 6):
        (t_hold, m1), (t_desc, m2), (t_low, m3) = companion_events(s, i)
        assert (m1, m2, m3) == ("HOLD", "DESCEND", "LOW")
        assert abs(t_desc - (t_hold - 0.25 + 5.0)) < 0.05  # the hold counts from the last setpoint
        assert abs(t_low - t_desc - sa["depth_m"] / 0.5) < 0.05
    assert abs(sa["depth_m"] - 8.405) < 0.01 and abs(sa["lowered_m"] - sa["depth_m"]) < 1e-9
    # measured during the descent: 0.043 m, 0.96 deg from the lowered pose
    assert sa["load_position_error_m_max"] < DESCENT_M and sa["load_attitude_error_deg_max"] < DESCENT_DEG
    assert s["slack_events"] == 0 and s["status"] == "degraded" and s["final_companion_modes"] == ["LOW"] * 5


def test_lossy_links_hold_the_load_within_centimetres_and_a_degree(n5_plan, baseline, tmp_path):
    """20 % random loss and 200 ms outages every 2 s on every carrier's incoming link: each outage
    is a companion's takeover and hand-back, a small capture each time. Against the baseline's
    0.0091 m and 0.16 deg that is four to five times (measured 5.31x, 3.95x): the load still
    within 5 cm and 0.7 deg."""
    ports = free_ports(5)
    opts = FlyOptions(duration_s=40.0, lockstep=True, gcs=None, out=tmp_path, progress=False, products=False,
                      endpoints=[f"udpout:127.0.0.1:{p}" for p in ports], link=LinkSpec(0.2, 0.2, 0.5, 0.0, 1))
    s = fly(n5_plan, opts, log=lambda m: None)
    r_pos = s["load_position_error_m"]["max"] / baseline["load_position_error_m"]["max"]
    r_att = s["load_attitude_error_deg"]["max"] / baseline["load_attitude_error_deg"]["max"]
    print(f"lossy links: dropped {s['dropped_by_impairment']}, load {s['load_position_error_m']} m ({r_pos:.3f}x), "
          f"{s['load_attitude_error_deg']} deg ({r_att:.3f}x); companion takeovers {len(companion_events(s)) // 2}")
    assert s["dropped_by_impairment"] > 0.2 * sum(s["setpoints_received"])
    assert r_pos < 8.0 and r_att < 8.0 and s["slack_events"] == 0  # measured 5.31x, 3.95x
    assert s["load_position_error_m"]["max"] < 0.1 and s["load_attitude_error_deg"]["max"] < 1.25  # measured 0.048 m, 0.63 deg
    # Each outage is bridged by that carrier's companion and handed back when setpoints resume
    # (measured 0.02 to 0.27 s each); one may still be open when the flight ends. No safe action.
    assert s["status"] in ("ok", "degraded")
    for sysid in range(1, 6):
        ev = companion_events(s, sysid)
        assert all(m == ("HOLD", "LINK")[k % 2] for k, (_, m) in enumerate(ev)), ev
        assert all(t1 - t0 < 0.6 for (t0, _), (t1, _) in zip(ev[::2], ev[1::2])), ev
        assert len(ev) % 2 == 0 or ev[-1][0] > 40.0 - 0.6, ev


@pytest.mark.xdist_group("wallclock")  # 2x real time: losses and returns inside their windows (conftest.py)
def test_every_carriers_link_state_is_right(n5_plan, tmp_path):
    """All five radios dead from 4 s to 11 s (real time x2): five losses, five regained."""
    ft, gcs, _ = wall_flight(n5_plan, tmp_path, 16.0, speedup=2.0, link_down={i: (4.0, 11.0) for i in range(5)})
    ft.start()
    s = finish(ft, gcs)
    print(f"link losses {s['link_losses']}")
    losses = s["link_losses"]
    assert sorted(x["carrier"] for x in losses) == [0, 1, 2, 3, 4]
    assert all(9.0 <= x["lost_at_s"] <= 10.5 and x["regained_at_s"] is not None and 11.0 <= x["regained_at_s"] <= 12.5 for x in losses)
    assert s["final_companion_modes"] == ["LINK"] * 5 and "5 link losses" in s["status_reasons"]


def children(pid: int) -> list[int]:
    out = []
    for st in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = st.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(st.parent.name))
    return out


@pytest.mark.xdist_group("wallclock")  # a flight in real time (conftest.py)
@pytest.mark.parametrize("group", [False, True])
def test_sigterm_ends_a_flight_like_ctrl_c_and_takes_the_streamer_along(n5_plan, tmp_path, group):
    """SIGTERM to fly alone (a service manager) or to its whole process group (a batch system,
    `timeout`): the flight ends terminated, its files whole, and the streamer's report kept."""
    mf, pf = cli_mission(tmp_path), plan_file(tmp_path, n5_plan)
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "nonstop_mav", "fly", str(mf), "--plan", str(pf), "--duration", "600", "--gcs", "off",
                          "--json", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                         start_new_session=group)
    try:
        t0 = time.time()
        part = out / ".flight.tlog.part"
        # flying: the tlog grows with the carriers' telemetry (heartbeats alone while arming are
        # a few hundred bytes a second)
        while not (part.exists() and part.stat().st_size > 50_000) and time.time() - t0 < 60:
            time.sleep(0.2)
        time.sleep(1.5)
        kids = children(p.pid)
        assert kids  # the streamer
        if group:
            os.killpg(p.pid, signal.SIGTERM)  # fly, its streamer and the fork server at once
        else:
            p.send_signal(signal.SIGTERM)  # to fly alone, as a service manager would
        o, e = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 143 and "Traceback" not in e
    s = json.loads(o)
    assert s["status"] == "terminated" and s["sim_time_s"] > 1.0 and "terminated (SIGTERM)" in s["status_reasons"]
    assert s["streamer"]["status"] != "streamer did not report" and s["streamer"]["messages_received"] > 0  # its report came back
    for f in ("flight.tlog", "flight.csv", "flight.png", "plan.json"):
        assert (out / f).stat().st_size > 0
    assert not (out / ".flight.tlog.part").exists()
    time.sleep(0.5)
    for k in kids:  # gone, or a zombie waiting for a reaper
        stat = Path(f"/proc/{k}/stat")
        assert not stat.exists() or stat.read_text().split(")")[-1].split()[0] == "Z", f"process {k} outlived fly"


def descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        kids = children(todo.pop())
        out += kids
        todo += kids
    return out


def test_a_lockstep_flight_killed_outright_takes_its_streamer_and_fork_server_along(n5_plan, tmp_path):
    """SIGKILL to a lockstep fly (the OOM killer, a sweep worker killed): its vehicles' clock
    stops, yet its streamer ends and then the fork server it was forked from; before, the
    streamer (watching only its parent, the fork server) streamed on for ever and held the
    server alive."""
    mf, pf = cli_mission(tmp_path), plan_file(tmp_path, n5_plan)
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "nonstop_mav", "fly", str(mf), "--plan", str(pf), "--lockstep", "--duration", "600",
                          "--gcs", "off", "--quiet", "--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    try:
        t0 = time.time()
        part = out / ".flight.tlog.part"
        while not (part.exists() and part.stat().st_size > 50_000) and time.time() - t0 < 60:
            time.sleep(0.1)
        left = descendants(p.pid)
        assert len(left) >= 2  # the fork server and the streamer, at least
        p.kill()
        p.wait(timeout=10)
        t_kill = time.time()
        while time.time() - t_kill < 3.0:  # all gone 0.30 s after the kill here
            left = [k for k in left if Path(f"/proc/{k}/stat").exists()
                    and Path(f"/proc/{k}/stat").read_text().split(")")[-1].split()[0] != "Z"]
            if not left:
                break
            time.sleep(0.1)
        print(f"the flight's processes gone {time.time() - t_kill:.2f} s after SIGKILL")
    finally:
        if p.poll() is None:
            p.kill()
        for k in descendants(p.pid) + left:
            try:
                os.kill(k, signal.SIGKILL)
            except ProcessLookupError:
                pass
    assert not left, f"processes {left} outlived the killed flight"


@pytest.mark.parametrize("args, says", [
    (["--out", "/proc/nonstop-mav"], "--out /proc/nonstop-mav: cannot create directory"),
    (["--out", "EXISTING"], "exists and is not a directory"),
    (["--out", "/dev/null"], "--out /dev/null: exists and is not a directory"),
    (["--duration", "nan"], "--duration: must be a number"),
    (["--duration", "inf"], "--duration: must be a number"),
    (["--duration", "0"], "--duration: must be a number"),
    (["--speedup", "nan"], "--speedup: must be a number"),
    (["--speedup", "-2"], "--speedup: must be a number"),
    (["--link-loss", "1"], "--link-loss: must be a number in [0, 1)"),
    (["--signing", "NOKEY"], "no such key file"),
    (["--dialect", "px4", "--carriers", "ideal"], "--dialect px4: only the jsbsim carriers have an autopilot"),
    (["--dialect", "ardupilot", "--carriers", "kinematic"], "--dialect ardupilot: only the jsbsim carriers have an autopilot"),
])
def test_bad_command_lines_get_one_line_and_exit_2(tmp_path, args, says):
    (tmp_path / "existing").write_text("x")
    args = [a.replace("EXISTING", str(tmp_path / "existing")).replace("NOKEY", str(tmp_path / "nokey")) for a in args]
    r = subprocess.run([sys.executable, "-m", "nonstop_mav", "fly", str(ROOT / "missions" / "n5.yaml"), *args], capture_output=True,
                       text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2 and says in r.stderr and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert sorted(x.name for x in tmp_path.iterdir()) == ["existing"]  # nothing written


def bridge(key=None):
    sock = UdpSocket(bind=("127.0.0.1", 0))
    c = KinematicCarrier(1 / 120)
    c.reset(np.zeros(3), np.array([18.0, 0, 0]), np.zeros(3), np.zeros(3))
    return VehicleBridge(1, c, sock, GeodeticOrigin(47.0, 8.0, 400.0), Outlet(None, None), key=key), sock


def take_control(b, mav, send):
    main, sub = px4_main_sub(MODE_OFFBOARD)
    send(command_long(mav, 1, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub).pack(mav))
    send(command_long(mav, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).pack(mav))
    assert b.controller == (mav.srcSystem, mav.srcComponent) and b.armed and b.mode == MODE_OFFBOARD


def test_peers_and_queues_are_bounded():
    """Signing off (the ideal mode): ground stations from 200 ever-new ports keep at most
    MAX_PEERS replies going besides the controller's; the controller's setpoints stamped 1 h ahead are refused, and 2000
    within the window fill the queue only to MAX_QUEUE."""
    b, sock = bridge()
    ctl = new_parser(STREAMER_SYSID, STREAMER_COMPID)
    b.handle(command_long(ctl, 1, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, *px4_main_sub(MODE_OFFBOARD)).pack(ctl), 0.0,
             addr=("127.0.0.1", 9))
    b.handle(command_long(ctl, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).pack(ctl), 0.0, addr=("127.0.0.1", 9))
    gcs = new_parser(255, 190)
    for port in range(20000, 20200):
        b.handle(gcs.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(gcs), 0.0, addr=("127.0.0.1", port))
    assert len(sock.peers) == sock.MAX_PEERS + 1 and sock.peers[0] == ("127.0.0.1", 9)  # the controller, and four others
    sp = (1, 1, M.MAV_FRAME_LOCAL_NED, 0, 0, 0, -50, 18, 0, 0, 0, 0, 0, 0, 0)
    b.handle(ctl.set_position_target_local_ned_encode(3_600_000, *sp).pack(ctl), 0.0, addr=("127.0.0.1", 9))
    assert b.queue == [] and b.stats.refused == {"setpoint stamped too far ahead": 1}
    for ms in range(2000):
        b.handle(ctl.set_position_target_local_ned_encode(ms, *sp).pack(ctl), 0.0, addr=("127.0.0.1", 9))
    assert len(b.queue) == MAX_QUEUE and b.stats.refused["setpoint queue full"] == 2000 - MAX_QUEUE
    sock.close()


class Recorded(Outlet):
    """The ground-station link and .tlog of a bridge under test: every packet kept."""

    def __init__(self):
        super().__init__(None, None)
        self.packets: list[bytes] = []

    def copy(self, time_s, packet):
        self.packets.append(packet)


def count_types(packets: list[bytes]) -> dict[str, int]:
    parser, out = new_parser(), {}
    for p in packets:
        for m in parser.parse_buffer(p) or []:
            out[m.get_type()] = out.get(m.get_type(), 0) + 1
    return out


def test_the_controller_sets_its_links_streams_and_the_ground_station_keeps_all():
    """MAV_CMD_SET_MESSAGE_INTERVAL: the controller's turns ATTITUDE off and VFR_HUD to 2 Hz on
    its link, and 0 turns ATTITUDE back to its default; a stranger's is DENIED, so is a rate
    above the default, and an id that is not streamed is UNSUPPORTED. The ground-station link
    keeps every stream at its default rate, and its packets' sequence numbers count up one by
    one."""
    sock = UdpSocket(bind=("127.0.0.1", 0))
    ctl_sock = UdpSocket(bind=("127.0.0.1", 0))
    c = KinematicCarrier(1 / 60)
    c.reset(np.zeros(3), np.array([18.0, 0, 0]), np.zeros(3), np.zeros(3))
    out = Recorded()
    b = VehicleBridge(1, c, sock, GeodeticOrigin(47.0, 8.0, 400.0), out)
    ctl, stranger = new_parser(STREAMER_SYSID, STREAMER_COMPID), new_parser(7, 1)
    at = ("127.0.0.1", ctl_sock.port)

    def send(mav, msg):
        b.handle(msg.pack(mav), b.time_s, addr=at if mav is ctl else ("127.0.0.1", 9))

    take_control(b, ctl, lambda data: b.handle(data, 0.0, addr=at))
    interval = M.MAV_CMD_SET_MESSAGE_INTERVAL
    send(stranger, command_long(stranger, 1, interval, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, -1))
    send(ctl, command_long(ctl, 1, interval, M.MAVLINK_MSG_ID_ATTITUDE, -1))
    send(ctl, command_long(ctl, 1, interval, M.MAVLINK_MSG_ID_VFR_HUD, 500_000))
    send(ctl, command_long(ctl, 1, interval, M.MAVLINK_MSG_ID_BATTERY_STATUS, 100_000))
    send(ctl, command_long(ctl, 1, interval, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 50_000))

    def fly_for(seconds):
        rx = []
        for _ in range(int(round(seconds * 60))):
            st2 = c.step(np.zeros(3))
            b.publish(b.time_s + 1 / 60, st2, 0.0)
            rx += [d for d, _, _ in ctl_sock.recv_all()]
        return rx

    out.packets.clear()
    rx = fly_for(10.0)
    link, ground = count_types(rx), count_types(out.packets)
    parser = new_parser()
    acks = [(m.target_system, m.result) for d in rx for m in parser.parse_buffer(d) or []
            if m.get_type() == "COMMAND_ACK" and m.command == interval]
    assert acks == [(7, M.MAV_RESULT_DENIED)] + [(STREAMER_SYSID, r) for r in (M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_ACCEPTED,
                                                                               M.MAV_RESULT_UNSUPPORTED, M.MAV_RESULT_DENIED)]
    assert b.stats.refused == {"command from another than the controller": 1}
    # a stream sends at the first step (t = 1/60 s), then on its period's grid up to t = 10 s; the
    # link's 2 Hz VFR_HUD takes every other slot of the 4 Hz grid (0.5 s, 1 s, ...)
    assert link.get("ATTITUDE", 0) == 0 and link["VFR_HUD"] == 21 and link["LOCAL_POSITION_NED"] == 101
    assert ground["ATTITUDE"] == 101 and ground["VFR_HUD"] == 41 and ground["LOCAL_POSITION_NED"] == 101
    send(ctl, command_long(ctl, 1, interval, M.MAVLINK_MSG_ID_ATTITUDE, 0))
    assert count_types(fly_for(5.0))["ATTITUDE"] == 50
    seqs = [p[4] for p in out.packets]
    assert all((b_ - a_) % 256 == 1 for a_, b_ in zip(seqs, seqs[1:])) and len(set(seqs)) == 256
    sock.close()
    ctl_sock.close()


def test_fuzzed_datagrams_change_nothing():
    """10^4 random and mutated datagrams (of genuine signed packets) at a signed carrier under
    control: no exception, nothing obeyed, and it still flies its controller's setpoints."""
    _, key = new_key()
    b, sock = bridge(key)
    ctl = new_parser(STREAMER_SYSID, STREAMER_COMPID)
    sign_outgoing(ctl, key, 3)
    sent = []

    def send(raw):
        sent.append(raw)
        b.handle(raw, 0.0, addr=("127.0.0.1", 9))

    take_control(b, ctl, send)
    sp = (1, 1, M.MAV_FRAME_LOCAL_NED, 0, 0, 0, -50, 18, 0, 0, 0, 0, 0, 0, 0)
    send(ctl.set_position_target_local_ned_encode(20, *sp).pack(ctl))
    send(ctl.param_set_encode(1, 1, b"NAV_FS_HOLD", 1.0, M.MAV_PARAM_TYPE_REAL32).pack(ctl))  # refused: read-only
    genuine = list(sent)  # what a listener recorded: every copy now is a replay
    state = (b.mode, b.armed, b.controller, len(b.queue), b.latest_ms)
    accepted = b.verifier.counts["accepted"]
    for raw in mutations(random.Random(7), genuine, 10_000):
        b.handle(raw, 0.0, addr=("127.0.0.1", 9))
    assert (b.mode, b.armed, b.controller, len(b.queue), b.latest_ms) == state
    assert b.verifier.counts["accepted"] == accepted
    print(f"fuzz: {b.stats.malformed} malformed, signatures {b.verifier.counts}, refused {b.stats.refused}")
    send(ctl.set_position_target_local_ned_encode(40, *sp).pack(ctl))
    assert b.latest_ms == 40 and len(b.queue) == 2
    sock.close()


class MavProxy:
    """MAVProxy 1.8.75 (the test extra) driven through its console, its output collected."""

    def __init__(self, master: str, cwd: Path, init: str = ""):
        exe = Path(sys.executable).with_name("mavproxy.py")
        self.p = subprocess.Popen([sys.executable, str(exe), f"--master={master}", "--no-state", f"--cmd={init}"], cwd=cwd,
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)

    def type(self, line: str) -> None:
        self.p.stdin.write(line + "\n")
        self.p.stdin.flush()

    def close(self) -> str:
        self.p.terminate()
        try:
            out, _ = self.p.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            self.p.kill()
            out, _ = self.p.communicate()
        return out


@pytest.mark.xdist_group("wallclock")  # real time: MAVProxy's commands land at their moments of the flight (conftest.py)
def test_mavproxy_sees_the_team_right_and_commands_nothing_it_should_not(n5_plan, tmp_path):
    """Real MAVProxy with the team's passphrase on the GCS link: the carriers' PX4 modes by name,
    their parameters, MANUAL answered DENIED, and its LOITER (the team abort) accepted. A second
    MAVProxy without the key on carrier 3's own port hears nothing and its `mode` changes
    nothing. (MAVProxy 1.8.75's own `mode NAME` cannot send to a PX4 vehicle: pymavlink's
    set_mode packs PX4's mode tuple as one float; `long DO_SET_MODE base main sub` is what works.)"""
    key_path, passphrase, _ = team_key_file(tmp_path)
    ports = free_ports(6)
    opts = FlyOptions(duration_s=36.0, gcs=f"udpout:127.0.0.1:{ports[5]}", out=tmp_path / "out", progress=False, signing=str(key_path),
                      products=False, endpoints=[f"udpout:127.0.0.1:{p}" for p in ports[:5]])
    ft = FlightThread(n5_plan, opts)
    ft.start()
    ft.streamer_pid()
    gcs = MavProxy(f"udpin:127.0.0.1:{ports[5]}", tmp_path, f"signing key {passphrase}; set param_ftp 0")
    stranger = MavProxy(f"udpout:127.0.0.1:{ports[2]}", tmp_path)
    time.sleep(8.0)
    for line in ("vehicle 2", "param fetch"):
        gcs.type(line)
        time.sleep(1.0)
    time.sleep(2.0)
    gcs.type("param show SYSID_THISMAV")
    gcs.type("long DO_SET_MODE 1 1 0")  # MANUAL
    stranger.type("long DO_SET_MODE 1 1 0")
    time.sleep(2.0)
    gcs.type("long DO_SET_MODE 1 4 3")  # AUTO.LOITER: the team abort
    s = ft.result()
    g, x = gcs.close(), stranger.close()
    print(f"MAVProxy: {s['status']} {s['status_reasons']}; refused {s['refused']}; safe action {s['failsafe']['safe_action']}")
    assert "Mode OFFBOARD" in g and all(f"Detected vehicle {i}:1" in g for i in range(1, 6))
    assert "SYSID_THISMAV    2" in g
    assert "DO_SET_MODE: DENIED" in g and "DO_SET_MODE: ACCEPTED" in g and "team safe action: lowering the load" in g
    assert "Detected vehicle" not in x and s["refused"]["unsigned"] > 0
    assert s["refused"]["mode change from another than the controller"] == 1
    starts = {t for _, (t, mode) in s["failsafe"]["events"] if mode == "DESCEND"}
    # the floor is 8.40 m down: LOW 16.8 s into the lowering (measured: the abort at 13.95 s), before
    # the flight's end at 36 s
    assert len(starts) == 1 and s["final_companion_modes"] == ["LOW"] * 5 and s["slack_events"] == 0
    sa = s["failsafe"]["safe_action"]
    assert sa["load_position_error_m_max"] < DESCENT_M and sa["load_attitude_error_deg_max"] < DESCENT_DEG  # measured 0.046 m, 0.88 deg


def test_a_lossy_link_drops_the_same_packets_however_they_interleave():
    """The impairment's fate of a packet is fixed by the seed and the packet, not by how many
    came before it: the same setpoints and heartbeats, in another order and after a different
    number of pre-flight packets (which are never lost), meet the same fate."""
    mav = new_parser(STREAMER_SYSID, STREAMER_COMPID)
    sp = [mav.set_position_target_local_ned_encode(20 * k, 1, 1, 1, 0, 0.0, 0.0, -100.0, 0, 0, 0, 0, 0, 0, 0, 0).pack(mav)
          for k in range(400)]
    hb = [mav.heartbeat_encode(6, 8, 0, 0, 4).pack(mav) for _ in range(20)]

    def fates(order, pre):
        imp = LinkImpairment(loss=0.2, seed=7)
        for p in hb[:pre]:
            assert imp.passes(0.0, p)  # before the start: a good link
        imp.start(0.0)
        return {i: imp.passes(0.01 * j + 0.01, pkts[i]) for j, i in enumerate(order)}, imp

    pkts = sp + hb
    sp_idx, hb_idx = list(range(400)), list(range(400, 420))
    a, ia = fates(sp_idx + hb_idx, pre=3)
    rng = np.random.default_rng(0)
    b, ib = fates(list(rng.permutation(sp_idx)) + hb_idx, pre=11)
    assert a == b and ia.dropped == ib.dropped
    assert 0.15 < ia.dropped / len(pkts) < 0.25  # measured 0.212 for this seed: the loss asked for


def test_what_lands_around_the_start_changes_no_packets_fate():
    """In lockstep the streamer sends its first half second of setpoints ahead, and may retry its
    arming, while the team takes off; which of those land before the flight's clock runs is a
    wall-clock race (a campaign's runs on a busy machine and their replays alone ran it either
    way). A setpoint for an instant of the flight meets the flight's radio wherever it lands,
    and a retried command that lands after the start does not move the fate of the streamer's
    later requests, which are drawn by their content."""
    mav = new_parser(STREAMER_SYSID, STREAMER_COMPID)
    ahead = [mav.set_position_target_local_ned_encode(20 * k, 1, 1, 1, 0, 0.0, 0.0, -100.0, 0, 0, 0, 0, 0, 0, 0, 0).pack(mav)
             for k in range(26)]  # tick 0 (the take-off's) and the half second ahead
    arm = mav.command_long_encode(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav)
    mutes = [mav.command_long_encode(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msgid, -1, 0, 0, 0, 0, 0).pack(mav)
             for msgid in (0, 1, 30, 33, 74, 251)]

    def fates(landed_before: int, retries_after: int) -> dict:
        imp = LinkImpairment(loss=0.3, seed=11)
        imp.expect_start(0.0)
        got = {k: imp.passes(0.0, ahead[k]) for k in range(landed_before)}
        imp.start(0.0)
        for _ in range(retries_after):
            imp.passes(0.0, arm)
        got.update({k: imp.passes(0.02, ahead[k]) for k in range(landed_before, len(ahead))})
        got.update({("mute", j): imp.passes(0.5, p) for j, p in enumerate(mutes)})
        return got

    a = fates(0, 0)
    assert a == fates(13, 2) == fates(26, 1)
    assert a[0]  # the take-off's setpoint is never lost: without it no carrier would be ready
    lost = sorted(str(k) for k, ok in a.items() if not ok)
    assert 5 <= len(lost) <= 14, lost  # measured 8 of the 32 (3 of them requests) at 0.3 loss


def test_an_outage_takes_the_setpoints_of_its_instants_wherever_they_land():
    """In lockstep the streamer runs up to half a second ahead, and at which of the simulation's
    ticks a setpoint lands is a wall-clock race: an outage takes the setpoints for the instants
    it covers, however early they arrived."""
    mav = new_parser(STREAMER_SYSID, STREAMER_COMPID)
    sps = [mav.set_position_target_local_ned_encode(20 * k, 1, 1, 1, 0, 0.0, 0.0, -100.0, 0, 0, 0, 0, 0, 0, 0, 0).pack(mav)
           for k in range(1, 1001)]  # 20 s at 50 Hz

    def fates(lead_s: float) -> list[bool]:
        imp = LinkImpairment(burst_s=0.3, burst_rate_hz=0.5, seed=5)
        imp.expect_start(0.0)
        imp.start(0.0)
        return [imp.passes(max(0.0, 0.02 * k - lead_s), p) for k, p in enumerate(sps, 1)]

    a = fates(0.0)
    assert a == fates(0.13) == fates(0.5)
    lost = a.count(False)
    assert 40 <= lost <= 150, lost  # measured 75: five outages of 15 setpoints in the 20 s
