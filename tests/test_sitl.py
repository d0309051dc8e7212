"""SITL integration: the whole chain over real UDP sockets on 127.0.0.1.

Simulation with JSBSim carriers and their MAVLink bridges in this process, the streamer in its
own process, an independent pymavlink client on the ground-station port. Every process and
socket is gone at the end of each test.
"""

import csv
import json
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from harness import cli_mission, free_ports, ideal_mission, ideal_yaml, plan_file
from pymavlink import mavutil

from nonstop_mav.carriers.ideal import KinematicCarrier
from nonstop_mav.flight.fly import FlyOptions, fly
from nonstop_mav.mavlink.bridge import Outlet, UdpSocket, VehicleBridge
from nonstop_mav.mavlink.conventions import MODE_MANUAL, MODE_OFFBOARD, mavlink2, new_parser, px4_main_sub
from nonstop_mav.physics.geodesy import GeodeticOrigin, geodetic_to_ned
from nonstop_mav.planner.plan import make_plan

ROOT = Path(__file__).resolve().parents[1]




class GroundStation(threading.Thread):
    """An independent pymavlink client listening where a ground station would."""

    def __init__(self, port):
        super().__init__(daemon=True)
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255)
        self.heartbeats, self.positions, self.texts = {}, {}, []
        self.stop = threading.Event()

    def run(self):
        while not self.stop.is_set():
            msg = self.conn.recv_match(blocking=True, timeout=0.2)
            if msg is None:
                continue
            t, src = msg.get_type(), msg.get_srcSystem()
            if t == "HEARTBEAT":
                self.heartbeats[src] = msg.type
            elif t == "GLOBAL_POSITION_INT":
                self.positions.setdefault(src, []).append((msg.lat, msg.lon, msg.relative_alt))
            elif t == "STATUSTEXT":
                self.texts.append((src, msg.text))

    def close(self):
        self.stop.set()
        self.join(timeout=5)
        self.conn.close()


@pytest.fixture(scope="module")
def n5_plan(n5_ideal_plan):
    return n5_ideal_plan


def test_n5_lockstep_three_periods_with_a_ground_station(n5_plan, tmp_path):
    *carrier_ports, gcs_port = free_ports(6)
    gcs = GroundStation(gcs_port)
    gcs.start()
    # Somebody keeps throwing junk at carrier 3's port during the flight.
    junk_stop = threading.Event()

    def junk():
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        frames = [b"\xfd\x09\x00\x00garbage", b"\x00" * 300, bytes(range(256)), b"\xfe\x05\x01"]
        while not junk_stop.is_set():
            for f in frames:
                s.sendto(f, ("127.0.0.1", carrier_ports[3]))
            time.sleep(0.05)
        s.close()

    jt = threading.Thread(target=junk, daemon=True)
    jt.start()
    try:
        opts = FlyOptions(duration_s=3 * n5_plan.orbit.period_s, lockstep=True, gcs=f"udpout:127.0.0.1:{gcs_port}", out=tmp_path,
                          progress=False, endpoints=[f"udpout:127.0.0.1:{p}" for p in carrier_ports])
        s = fly(n5_plan, opts)
    finally:
        junk_stop.set()
        jt.join(timeout=5)
        time.sleep(0.3)
        gcs.close()
    assert s["status"] == "ok", s["status"]
    assert s["sim_time_s"] >= 3 * n5_plan.orbit.period_s - 0.02
    print(f"n5 lockstep over MAVLink: load {s['load_position_error_m']} m, {s['load_attitude_error_deg']} deg, "
          f"airspeed {s['airspeed_mps']}, tension {s['tension_n']}")
    assert s["load_position_error_m"]["max"] < 0.02  # measured 0.0091 m (0.030 m on 5 N/m lines)
    assert s["load_attitude_error_deg"]["max"] < 0.32  # measured 0.159 deg (0.467 deg on 5 N/m lines)
    assert s["airspeed_mps"]["min"] >= 14.0 and s["slack_events"] == 0
    assert s["final_modes"] == ["OFFBOARD"] * 5 and s["link_losses"] == []
    assert s["malformed_packets"] > 0  # the junk arrived and changed nothing
    # The ground station saw five fixed-wing vehicles, their positions, and the load.
    fw = sorted(k for k, v in gcs.heartbeats.items() if v == mavlink2.MAV_TYPE_FIXED_WING)
    assert fw == [1, 2, 3, 4, 5]
    assert all(len(gcs.positions.get(i, [])) > 10 for i in fw)
    assert 100 in gcs.heartbeats and len(gcs.positions.get(100, [])) > 10
    # The ground station's last position of carrier 0 (system 1) is where the simulation had it:
    # within the 1.8 m it flies between two 10 Hz messages (the CSV logs every 0.05 s).
    lat, lon, ralt = gcs.positions[1][-1]
    rows = list(csv.DictReader((tmp_path / "flight.csv").open()))
    origin = n5_plan.mission.origin
    seen = geodetic_to_ned(origin, lat * 1e-7, lon * 1e-7, origin.alt_m + ralt * 1e-3)
    flown = np.array([[float(r[f"c0_{a}_m"]) for a in "ned"] for r in rows[-4:]])
    assert np.linalg.norm(flown - seen, axis=1).min() < 1.9
    # The .tlog reads back with pymavlink's own log reader, one record per message sent.
    log = mavutil.mavlink_connection(str(tmp_path / "flight.tlog"))
    counts = {}
    while (m := log.recv_match()) is not None:
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    T = 3 * n5_plan.orbit.period_s
    print(f"tlog: {counts.get('SET_POSITION_TARGET_LOCAL_NED', 0)} setpoints, {counts.get('GLOBAL_POSITION_INT', 0)} positions, "
          f"{counts.get('HEARTBEAT', 0)} heartbeats over {T:.2f} s")
    # every 50 Hz tick for each carrier, plus what the streamer sent ahead (lead 0.5 s): measured +17
    assert 0 <= counts.get("SET_POSITION_TARGET_LOCAL_NED", 0) - 5 * 50 * T < 5 * 50 * 0.6
    # 10 Hz positions of the five carriers and the load: measured 3618 against 3612
    assert abs(counts.get("GLOBAL_POSITION_INT", 0) - 6 * 10 * T) < 20
    assert counts.get("HEARTBEAT", 0) > 11 * T  # 1 Hz from five carriers, the load and the streamer to each: measured 716
    # ... while the streamer asked for only its clock on its own link (lockstep): HEARTBEAT,
    # SYSTEM_TIME and LOCAL_POSITION_NED, 12 a second per carrier, besides its acks (48 unmuted)
    heard = s["streamer"]["messages_received"] / (5 * T)
    print(f"the streamer heard {heard:.2f} messages per carrier-second")
    assert 12.0 <= heard < 12.7  # measured 12.51 (the acks over three 19.7 s periods)
    assert (tmp_path / "flight.csv").stat().st_size > 10_000 and (tmp_path / "flight.png").stat().st_size > 10_000


def test_the_realistic_world_flies_over_mavlink_and_the_ground_station_sees_the_estimate(tmp_path, n5_realistic_plan):
    """missions/n5.yaml as shipped (the realistic world: sensors and estimator, model error,
    light turbulence, lines with weight and drag) for one period in lockstep with a ground
    station: the load is held, and what the vehicles report (.tlog LOCAL_POSITION_NED) is each
    autopilot's estimate, which flight.csv keeps beside the truth."""
    plan = n5_realistic_plan
    assert plan.mission.world == "realistic" and plan.orbit.line is not None and plan.feasible
    *carrier_ports, gcs_port = free_ports(6)
    s = fly(plan, FlyOptions(duration_s=plan.orbit.period_s, lockstep=True, gcs=f"udpout:127.0.0.1:{gcs_port}", out=tmp_path,
                             progress=False, endpoints=[f"udpout:127.0.0.1:{p}" for p in carrier_ports]), log=lambda x: None)
    wf = s["whole_flight"]
    print(f"realistic n5 over MAVLink: {s['status']}, load {wf['load_position_error_m']} m {wf['load_attitude_error_deg']} deg, "
          f"tension {s['tension_n']}, {s['real_time_factor']:.2f}x real time")
    assert s["status"] == "ok", s["status_reasons"]
    assert wf["load_position_error_m"]["max"] < 0.15  # measured 0.085 m (its first period: the capture)
    assert wf["load_attitude_error_deg"]["max"] < 3.7  # measured 2.11 deg (RMS 1.05)
    assert s["slack_events"] == 0
    rows = {round(float(r["time_s"]), 3): r for r in csv.DictReader((tmp_path / "flight.csv").open())}
    log = mavutil.mavlink_connection(str(tmp_path / "flight.tlog"))
    matched, est_err = 0, []
    while (m := log.recv_match(type="LOCAL_POSITION_NED")) is not None:
        r = rows.get(round(m.time_boot_ms / 1000.0, 3))
        if m.get_srcSystem() != 1 or r is None:
            continue
        sent = np.array([m.x, m.y, m.z])
        est = np.array([float(r[f"c0_est_{a}_m"]) for a in "ned"])
        truth = np.array([float(r[f"c0_{a}_m"]) for a in "ned"])
        assert np.abs(sent - est).max() < 2e-3  # the estimate, to the CSV's 0.1 mm and float32's digits
        est_err.append(np.linalg.norm(est - truth))
        matched += 1
    print(f"{matched} reported positions matched; estimate off the truth by {np.mean(est_err):.4f} m on average")
    assert matched > 150 and np.mean(est_err) > 0.004  # the truth was not what was sent: 197 matched, 0.0096 m off
    # The load (system 100) as its own node measures it (RTK, 0.02 m vertical, 0.2 deg), stamped
    # with the time its measurement is valid for: what a ground station sees is not the truth.
    log = mavutil.mavlink_connection(str(tmp_path / "flight.tlog"))
    dz, droll = [], []
    while (m := log.recv_match(type=["GLOBAL_POSITION_INT", "ATTITUDE"])) is not None:
        r = rows.get(round(m.time_boot_ms / 1000.0, 3))
        if m.get_srcSystem() != 100 or r is None:
            continue
        if m.get_type() == "GLOBAL_POSITION_INT":
            dz.append(-m.relative_alt / 1000.0 - float(r["load_d_m"]))
        else:
            droll.append(np.degrees(m.roll) - float(r["load_roll_deg"]))
    print(f"load: {len(dz)} positions, {len(droll)} attitudes; off the truth by {np.std(dz):.4f} m (down), {np.std(droll):.3f} deg (roll)")
    assert len(dz) > 150 and len(droll) > 150
    assert 0.013 < np.std(dz) < 0.03 and 0.13 < np.std(droll) < 0.3  # the node's 0.02 m and 0.2 deg: measured 0.0191 m, 0.189 deg


def test_the_paper_mission_flies_over_mavlink_with_ideal_carriers(tmp_path):
    """`fly missions/paper-n5.yaml --carriers ideal --lockstep --duration 31.4`: the paper's own
    setup streamed at 50 Hz over real sockets holds the load within its 2 cm and 1 deg, no slack.
    Five of the mission's ten periods: the largest errors after the first period are reached
    within them (in process, paper-n5 flown 10 periods: 16.1 mm and 0.581 deg)."""
    plan = make_plan(ideal_mission(ROOT / "missions" / "paper-n5.yaml"))
    opts = FlyOptions(duration_s=5 * plan.orbit.period_s, lockstep=True, carriers="ideal", gcs=None, out=tmp_path, progress=False,
                      products=False, endpoints=[f"udpout:127.0.0.1:{p}" for p in free_ports(5)])
    s = fly(plan, opts)
    print(f"paper-n5 over MAVLink, ideal carriers: load {s['load_position_error_m']} m, {s['load_attitude_error_deg']} deg, "
          f"slack {s['slack_events']}, {s['real_time_factor']:.1f}x real time")
    assert s["status"] == "ok" and s["sim_time_s"] >= 5 * plan.orbit.period_s - 0.01
    assert s["load_position_error_m"]["max"] < 0.02  # measured 16.5 mm (the paper's bound: 2 cm)
    assert s["load_attitude_error_deg"]["max"] < 1.0  # measured 0.609 deg (the paper's bound: 1 deg)
    assert s["slack_events"] == 0


def test_lost_link_companion_flies_the_plan_and_is_reported(n5_plan, tmp_path):
    """Carrier 2's radio dies at 4 s: its companion flies the plan on its own within takeover_s
    of the last setpoint it held (the streamer sends 0.5 s ahead), the load does not notice, the
    streamer reports the loss after its 5 s timeout, and the summary says degraded."""
    ports = free_ports(5)
    opts = FlyOptions(duration_s=16.0, lockstep=True, gcs=None, out=tmp_path, progress=False, products=False,
                      endpoints=[f"udpout:127.0.0.1:{p}" for p in ports], link_down={2: 4.0})
    s = fly(n5_plan, opts)
    assert s["status"] == "degraded" and "the failsafe flew: HOLD" in s["status_reasons"]
    assert s["final_modes"] == ["OFFBOARD"] * 5  # the autopilot still takes setpoints: now the companion's
    assert s["final_companion_modes"] == ["LINK", "LINK", "HOLD", "LINK", "LINK"]
    ((sysid, (t_hold, mode)),) = s["failsafe"]["events"]
    assert sysid == 3 and mode == "HOLD" and 4.0 < t_hold <= 4.0 + 0.5 + 0.25 + 0.02  # measured 4.65 s
    (loss,) = s["link_losses"]
    assert loss["carrier"] == 2 and 4.0 + 5.0 <= loss["lost_at_s"] <= 4.0 + 5.0 + 1.0
    print(f"carrier 2 on its companion from {t_hold:.2f} s: load {s['load_position_error_m']} m, {s['load_attitude_error_deg']} deg")
    # the load held (16 s, the first period's capture in it): measured 0.022 m, 0.60 deg
    assert s["load_position_error_m"]["max"] < 0.045 and s["load_attitude_error_deg"]["max"] < 1.2
    assert s["slack_events"] == 0 and s["airspeed_mps"]["min"] > 14.0
    log = mavutil.mavlink_connection(str(tmp_path / "flight.tlog"))
    texts = []
    while (m := log.recv_match(type="STATUSTEXT")) is not None:
        texts.append((m.get_srcSystem(), m.text))
    assert (3, "ground link lost: companion flies the plan") in texts


@pytest.mark.xdist_group("wallclock")  # paced at 3x: its rate and clock bounds need a core free (conftest.py)
def test_wall_clock_stream_keeps_phase(n5_plan, tmp_path):
    """Against the wall clock (3x real time) the stream keeps its rate and its phase: every
    carrier gets the same ticks, none flies on one setpoint near the 0.5 s stale limit, and the
    load is held as in lockstep. Each setpoint carries its tick's time, which the autopilot
    extrapolates to now, so arrival skew between carriers does not move the formation's phase;
    the skew and rate this machine achieves are figures for benchmarks/fly_speed.py, not
    correctness."""
    ports = free_ports(5)
    opts = FlyOptions(duration_s=12.0, speedup=3.0, gcs=None, out=tmp_path, progress=False, products=False,
                      endpoints=[f"udpout:127.0.0.1:{p}" for p in ports])
    s = fly(n5_plan, opts)
    assert s["status"] == "ok"
    print(f"wall clock x3: setpoint rate {s['setpoint_rate_hz']}, longest gap {s['setpoint_gap_ms_max']} ms, "
          f"phase skew {s['phase_skew_ms']} ms, {s['real_time_factor']:.3f}x real time, "
          f"load {s['load_position_error_m']['max']:.3f} m {s['load_attitude_error_deg']['max']:.2f} deg")
    # Setpoints applied per second of simulation: measured 48.6 to 49.9 Hz in nine runs (two ticks
    # arriving within one 60 Hz control step, the later one wins); fewer on a loaded machine.
    assert min(s["setpoint_rate_hz"]["min"], s["setpoint_rate_hz"]["max"]) > 45.0
    # Measured 20 ms in every quiet run (no tick missed) and 100 ms once on a loaded machine (a
    # streamer descheduled for 33 ms skips 4 ticks at 3x). What matters is the autopilot's 0.5 s
    # stale limit, so the bound keeps clear of it; the rate bound above catches a streamer that
    # skips every other tick.
    assert max(s["setpoint_gap_ms_max"]) < 400
    # the same ticks reached every carrier, within one tick of each other (measured max 1.8 to 4.4 ms)
    assert s["phase_skew_ms"]["max"] < 20.0
    # the load as in lockstep: measured 0.221 to 0.223 m, 7.91 to 7.95 deg in three runs
    assert s["load_position_error_m"]["max"] < 0.40 and s["load_attitude_error_deg"]["max"] < 15.0
    # the clock is paced (measured 2.968 to 2.993x)
    assert 2.8 < s["real_time_factor"] < 3.1


def test_bridge_survives_malformed_and_unaddressed_packets():
    sock = UdpSocket(bind=("127.0.0.1", 0))
    carrier = KinematicCarrier(1 / 120)
    carrier.reset(np.zeros(3), np.array([18.0, 0, 0]), np.zeros(3), np.zeros(3))
    b = VehicleBridge(3, carrier, sock, GeodeticOrigin(47.0, 8.0, 400.0), Outlet(None, None))
    peer = new_parser(245, 191)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx.bind(("127.0.0.1", 0))
    addr = ("127.0.0.1", sock.port)

    def send(raw):
        tx.sendto(raw, addr)
        time.sleep(0.01)
        b.poll(0.0)

    M = mavlink2
    sp_ok = peer.set_position_target_local_ned_encode(0, 3, 1, M.MAV_FRAME_LOCAL_NED, 0, 1, 2, -50, 18, 0, 0, 0, 0, 0, 0, 0)
    junk = [b"", b"\xfd", b"\xfd\x10\x00\x00\x00\x01\x01", b"hello", bytes(range(256)) * 3,
            sp_ok.pack(peer)[:-3],  # truncated
            bytes(bytearray(sp_ok.pack(peer))[:10] + b"\x00" * 40),  # bad CRC
            peer.set_position_target_local_ned_encode(0, 4, 1, M.MAV_FRAME_LOCAL_NED, 0, 1, 2, -50, 18, 0, 0, 0, 0, 0, 0, 0).pack(peer),  # other vehicle
            peer.set_position_target_local_ned_encode(0, 3, 1, M.MAV_FRAME_LOCAL_NED, 0, float("nan"), 2, -50, 18, 0, 0, 0, 0, 0, 0, 0).pack(peer),
            peer.command_long_encode(3, 1, 31337, 0, 0, 0, 0, 0, 0, 0, 0).pack(peer),  # unknown command: UNSUPPORTED
            peer.command_long_encode(7, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(peer)]  # not for us
    for raw in junk:
        send(raw)
    assert (b.armed, b.mode, b.queue, b.latest_ms) == (False, MODE_MANUAL, [], -1)
    assert b.stats.malformed >= 5
    # ... and still works: OFFBOARD (PX4's main/sub mode; this peer becomes the controller), arm, a setpoint.
    send(peer.command_long_encode(3, 1, M.MAV_CMD_DO_SET_MODE, 0, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, *px4_main_sub(MODE_OFFBOARD), 0, 0, 0, 0).pack(peer))
    send(peer.command_long_encode(3, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(peer))
    send(sp_ok.pack(peer))
    assert b.armed and b.mode == MODE_OFFBOARD and b.controller == (245, 191) and b.latest_ms == 0 and len(b.queue) == 1
    np.testing.assert_allclose(b.queue[0][0].pos_ned_m, [1, 2, -50])
    acks = []
    rx = new_parser()
    tx.settimeout(0.5)
    try:
        while True:
            data, _ = tx.recvfrom(65535)
            acks += [(m.command, m.result) for m in rx.parse_buffer(data) or [] if m.get_type() == "COMMAND_ACK"]
    except socket.timeout:
        pass
    assert (31337, M.MAV_RESULT_UNSUPPORTED) in acks and (M.MAV_CMD_DO_SET_MODE, M.MAV_RESULT_ACCEPTED) in acks
    tx.close()
    sock.close()


def test_ctrl_c_stops_cleanly_and_keeps_the_logs(n5_plan, tmp_path):
    import os
    import signal

    mf, pf = cli_mission(tmp_path), plan_file(tmp_path, n5_plan)
    p = subprocess.Popen([sys.executable, "-m", "nonstop_mav", "fly", str(mf), "--plan", str(pf), "--lockstep", "--duration", "600",
                          "--gcs", "off", "--json", "--out", str(tmp_path / "out")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, cwd=ROOT, start_new_session=True)
    try:
        t0 = time.time()
        while not (tmp_path / "out" / ".flight.tlog.part").exists() and time.time() - t0 < 60:
            time.sleep(0.2)
        time.sleep(6.0)  # well into the flight
        os.killpg(p.pid, signal.SIGINT)  # what Ctrl-C sends: the whole foreground group
        t_int = time.time()
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130
    assert time.time() - t_int < 10.0
    assert "Traceback" not in err
    s = json.loads(out)
    assert s["status"] == "interrupted" and 0 < s["sim_time_s"] < 600
    for f in ("flight.tlog", "flight.csv", "flight.png", "plan.json"):
        assert (tmp_path / "out" / f).stat().st_size > 0
    assert not (tmp_path / "out" / ".flight.tlog.part").exists()


def test_cli_fly_json(tmp_path, n5_ideal_plan):
    """`fly --json --quiet`: one JSON object on stdout and not a line on stderr (the start's and
    the streamer's lines were printed under --quiet)."""
    mf = cli_mission(tmp_path)
    r = subprocess.run([sys.executable, "-m", "nonstop_mav", "fly", str(mf), "--plan", str(plan_file(tmp_path, n5_ideal_plan)), "--lockstep",
                        "--duration", "10", "--gcs", "off", "--json", "--quiet", "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    s = json.loads(r.stdout)
    for k in ("status", "carriers", "sim_time_s", "wall_time_s", "real_time_factor", "load_position_error_m", "load_attitude_error_deg",
              "airspeed_mps", "bank_deg_max", "tension_n", "slack_events", "setpoints_received", "setpoint_rate_hz", "link_losses"):
        assert k in s
    assert s["status"] == "ok" and s["carriers"] == 5 and {"max", "rms"} <= s["load_position_error_m"].keys()
    for f in ("flight.tlog", "flight.csv", "flight.png", "plan.json"):
        assert (tmp_path / "out" / f).exists()


def test_stream_to_vehicles_that_are_not_there_says_so_while_it_waits_and_ends_non_zero(tmp_path, n5_ideal_plan):
    """`stream` with no vehicle listening: a line every 5 s naming who is missing, then one
    error line, the JSON report and exit 1 (it used to wait 30 s in silence)."""
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "nonstop_mav", "stream", str(cli_mission(tmp_path)), "--plan", str(plan_file(tmp_path, n5_ideal_plan)),
                        "--signing", "off", "--wait", "6"], capture_output=True, text=True, timeout=120, cwd=ROOT)
    waited = time.perf_counter() - t0
    err = r.stderr.strip().splitlines()
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert any(x.startswith("streamer: waiting for 5 of 5 carriers (udpout:127.0.0.1:") for x in err), err
    assert err[-1].startswith("nonstop-mav: error: no heartbeat from udpout:127.0.0.1:") and err[-1].endswith("within 6 s")
    assert json.loads(r.stdout)["status"] == err[-1][len("nonstop-mav: error: "):]
    print(f"stream waited {waited:.1f} s for --wait 6")
    assert 6.0 <= waited < 20.0  # --wait is the wait, not the default 30 s: measured 8.9 s (the start-up and the plan file's read included)


def test_a_lost_load_is_exit_3_saying_when_and_a_short_flights_figures_say_they_are_the_whole_flight(tmp_path, n5_ideal_plan):
    """A safety envelope of 1 mm and 0.02 deg, which the load leaves while the team settles: lost,
    exit 3, the reason saying when (in the first period, which the figures leave out) and the
    whole flight's worst; the 3 s flight, shorter than its 19.7 s period, labels its figures as the
    whole flight's (they read "after the first period" and a lost run's row disagreed with its reason)."""
    mf = cli_mission(tmp_path)
    d = yaml.safe_load(mf.read_text())
    d["flight"]["safety"] = {"load_position_error_max_m": 0.001, "load_attitude_error_max_deg": 0.02}
    mf.write_text(yaml.safe_dump(d))
    r = subprocess.run([sys.executable, "-m", "nonstop_mav", "fly", str(mf), "--plan", str(plan_file(tmp_path, n5_ideal_plan)), "--lockstep",
                        "--duration", "3", "--gcs", "off", "--quiet", "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=300, cwd=ROOT)
    out = r.stdout.splitlines()
    assert r.returncode == 3 and out[0].startswith("flight n5: lost;"), r.stdout + r.stderr
    why = out[1].strip()
    assert why.startswith("the load left its safety envelope at t = ") and "(in the first period, which the flight's figures leave out)" in why
    assert "at worst (flight.safety: 0.001 m, 0.02 deg)" in why
    assert any(x.strip().startswith("load attitude error over the whole flight (shorter than one period") for x in out), out


def test_a_second_flight_on_the_machine_flies_on_free_ports_and_a_named_port_stays_the_missions(tmp_path, n5_ideal_plan):
    """The default ports held by another flight (here one of them by this test): `fly` says so and
    flies on free ports, named in its summary (it was refused: `cannot listen on 127.0.0.1:14601`);
    a port the mission names is the mission's, and taken it is refused in one line."""
    pf = plan_file(tmp_path, n5_ideal_plan)
    held = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        try:
            held.bind(("127.0.0.1", 14603))
        except OSError:
            pass  # held by another flight already: the same case
        r = subprocess.run([sys.executable, "-m", "nonstop_mav", "fly", "missions/n5.yaml", "--world", "ideal", "--plan", str(pf),
                            "--lockstep", "--duration", "2", "--gcs", "off", "--json", "--out", str(tmp_path / "out")],
                           capture_output=True, text=True, timeout=300, cwd=ROOT)
        assert r.returncode == 0, r.stderr
        assert "warning: the default carrier ports 14601-14605 are taken" in r.stderr
        eps = json.loads(r.stdout)["carrier_endpoints"]
        assert len(eps) == 5 and not {int(e.rsplit(":", 1)[1]) for e in eps} & set(range(14601, 14606))
        mf = cli_mission(tmp_path)
        d = yaml.safe_load(mf.read_text())
        d["flight"]["carriers"][2] = "udpout:127.0.0.1:14603"  # held, by this test or another flight
        mf.write_text(yaml.safe_dump(d))
        r = subprocess.run([sys.executable, "-m", "nonstop_mav", "fly", str(mf), "--plan", str(pf), "--lockstep", "--duration", "2",
                            "--gcs", "off", "--out", str(tmp_path / "out2")], capture_output=True, text=True, timeout=300, cwd=ROOT)
        assert r.returncode == 2 and "flight.carriers[2]: cannot listen on 127.0.0.1:14603" in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "out2").exists()  # its plan and key taken back
    finally:
        held.close()


def test_a_plan_that_is_not_flyable_flown_anyway_promises_nothing_and_is_degraded(tmp_path):
    """missions/set/ring8-stiff.yaml (refused: its stiff lines break tension_max) flown for 3 s
    anyway: degraded with the plan's refusal as the reason, exit 1, and no promise said kept (the
    summary read "plan's promise kept")."""
    d = ideal_yaml(ROOT / "missions" / "set" / "ring8-stiff.yaml")
    d.setdefault("flight", {})["carriers"] = [f"udpout:127.0.0.1:{p}" for p in free_ports(8)]
    mf = tmp_path / "r8.yaml"
    mf.write_text(yaml.safe_dump(d))
    r = subprocess.run([sys.executable, "-m", "nonstop_mav", "fly", str(mf), "--lockstep", "--duration", "3", "--gcs", "off", "--json",
                        "--quiet", "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=300, cwd=ROOT)
    s = json.loads(r.stdout)
    assert r.returncode in (1, 3) and s["status"] in ("degraded", "lost"), r.stderr
    assert any(x.startswith("flown from a plan that is not flyable (tension_max on carrier") for x in s["status_reasons"]), s["status_reasons"]
    assert s["plan_check"]["kept"] is None and s["plan_check"]["broken"] == []


def test_a_team_of_sixteen_plans_and_flies(tmp_path):
    """The issue's 16-carrier ring (it used to arm and then never advance): planned flyable
    inside the tracking budget, flown in lockstep over MAVLink, every carrier streamed to,
    the flight keeping its plan's promise."""
    plan = make_plan(ideal_mission(ROOT / "missions" / "set" / "ring16-soft.yaml"))
    assert plan.feasible
    ports = free_ports(16)
    s = fly(plan, FlyOptions(duration_s=plan.orbit.period_s + 6.0, lockstep=True, gcs=None, out=tmp_path, progress=False,
                             products=False, endpoints=[f"udpout:127.0.0.1:{p}" for p in ports]), log=lambda x: None)
    print(f"n16: {s['status']} {s['status_reasons']}, {s['real_time_factor']:.2f}x, load {s['load_position_error_m']} m "
          f"{s['load_attitude_error_deg']} deg, plan check {s['plan_check']['flown']}")
    assert s["status"] == "ok" and s["plan_check"]["kept"] and s["lockstep_waits_given_up"] == []
    assert min(s["setpoints_received"]) >= 50 * (plan.orbit.period_s + 6.0) - 5
    assert s["final_modes"] == ["OFFBOARD"] * 16
