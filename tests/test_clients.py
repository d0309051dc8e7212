"""Real third-party clients on a flying team, per flight-stack dialect: MAVSDK-Python (the
4.x wheel with its native library, from the test extra) reading one carrier, and MAVProxy as the
ground station of an ArduPlane team. Both on the ground-station link, the way a field team
watches its aircraft; the carriers sign with the team key, and neither client has it."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mavsdk import Autopilot, ComponentType, Configuration, Mavsdk
from mavsdk.plugins.telemetry import FlightMode, Telemetry

from nonstop_mav.flight.fly import FlyOptions
from nonstop_mav.mission import load_mission
from nonstop_mav.physics.geodesy import geodetic_to_ned
from nonstop_mav.planner.plan import make_plan

from attacks import FlightThread
from harness import free_ports, ideal_yaml
from test_links import MavProxy, team_key_file

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def n5_plan(n5_ideal_plan):
    return n5_ideal_plan


@pytest.fixture(scope="module")
def n5_soft_plan(tmp_path_factory):
    """n5 in the laboratory world on 5 N/m lines (its line until stop 40), for the px4 dialect.
    The px4 dialect's carriers lose n5's load in their first seconds on either line (issue 34;
    `nonstop-mav fly missions/n5.yaml --dialect px4 --world ideal --lockstep` loses it at 3.3 s),
    and on the stiffer line the lost load pulls carrier 1 11.3 deg outside its bank range within
    these 16 s (measured; 3.0-3.4 deg on this line): a fault of the dialect's flying, not of what
    MAVSDK reads, which is what this module tests."""
    d = ideal_yaml(ROOT / "missions" / "n5.yaml")
    d["cables"]["stiffness_n_per_m"] = 5
    mf = tmp_path_factory.mktemp("n5-soft") / "m.yaml"
    mf.write_text(yaml.safe_dump(d))
    return make_plan(load_mission(mf))


def _flight(plan, tmp_path, dialect: str, duration_s: float, gcs_port: int, **kw):
    key_path, passphrase, _ = team_key_file(tmp_path)
    ports = free_ports(plan.orbit.n)
    opts = FlyOptions(duration_s=duration_s, gcs=f"udpout:127.0.0.1:{gcs_port}", out=tmp_path / "out", progress=False, products=False,
                      signing=str(key_path), endpoints=[f"udpout:127.0.0.1:{p}" for p in ports], dialect=dialect, **kw)
    return FlightThread(plan, opts), passphrase


# MAVSDK 4.1's Telemetry.FlightMode is PX4's list: it names PX4's OFFBOARD, and has no name for
# ArduPlane's GUIDED (measured: UNKNOWN while pymavlink and MAVProxy say GUIDED)
@pytest.mark.xdist_group("wallclock")  # real time: MAVSDK reads the flight at its own pace (conftest.py)
@pytest.mark.parametrize("dialect, mode", [("px4", FlightMode.OFFBOARD), ("ardupilot", FlightMode.UNKNOWN)])
def test_mavsdk_reads_a_carriers_position_attitude_mode_and_arming(request, tmp_path, dialect, mode):
    """MAVSDK finds carrier 1 as that stack's autopilot and reads what its telemetry says: in the
    air over the mission's origin, banked in its orbit, armed, in the mode the team flies (as
    MAVSDK names it)."""
    n5_plan = request.getfixturevalue("n5_soft_plan" if dialect == "px4" else "n5_plan")
    port = free_ports(1)[0]
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    assert int(m.add_any_connection(f"udpin://127.0.0.1:{port}")) == 0  # ConnectionResult.SUCCESS
    ft, _ = _flight(n5_plan, tmp_path, dialect, 16.0, port)  # wall clock: MAVSDK sees it at its own pace
    ft.start()
    t_end = time.time() + 60.0
    sysm = None
    while time.time() < t_end and sysm is None:
        sysm = next((s for s in m.get_systems() if s.get_system_id() == 1 and s.has_autopilot()), None)
        time.sleep(0.2)
    assert sysm is not None, "MAVSDK found no carrier 1"
    tel = Telemetry(sysm)
    samples = []
    while ft.is_alive() and len(samples) < 20:
        time.sleep(0.5)
        pos, att = tel.position(), tel.attitude_euler()
        samples.append((tel.flight_mode(), tel.armed(), pos.latitude_deg, pos.longitude_deg, pos.relative_altitude_m, att.roll_deg))
    autopilot = Autopilot(sysm.autopilot_type())
    s = ft.result()
    m.destroy()
    print(f"MAVSDK {dialect}: autopilot {autopilot}, last {samples[-1]}; flight {s['status']}")
    late = samples[len(samples) // 2:]
    assert len(late) >= 5
    assert autopilot == (Autopilot.PX4 if dialect == "px4" else Autopilot.ARDUPILOT)
    assert all(fm == mode and armed for fm, armed, *_ in late)
    # where carrier 1's plan flies it: its hook's box over an orbit, its height and bank range
    o = n5_plan.orbit
    kin = o.at_time(np.linspace(0.0, o.period_s, 400))
    p0 = kin.pos_ned_m[:, 0]
    out_m, out_deg = [], []
    for _, _, lat, lon, rel, roll in late:
        ned = geodetic_to_ned(n5_plan.mission.origin, lat, lon, n5_plan.mission.origin.alt_m + rel)
        out_m.append(max(np.max(np.r_[p0.min(0) - ned, ned - p0.max(0)]), 0.0))
        bank = np.degrees(kin.bank_rad[:, 0])
        out_deg.append(max(bank.min() - roll, roll - bank.max(), 0.0))
    print(f"MAVSDK {dialect}: outside the plan's box by {max(out_m):.2f} m at most, its bank range by {max(out_deg):.2f} deg")
    # measured: px4 0.00 m and 2.97-3.36 deg (its load lost), ardupilot 0.00 m and 2.57 deg (Euler roll
    # against the wind-axis bank)
    assert max(out_m) < 3.0 and max(out_deg) < 4.0


@pytest.mark.xdist_group("wallclock")  # real time: MAVProxy's commands land at their moments of the flight (conftest.py)
def test_mavproxy_names_an_ardupilot_teams_modes_and_its_mode_commands_follow_the_rules(n5_plan, tmp_path):
    """MAVProxy as an ArduPlane team's ground station: every carrier detected, in GUIDED; its own
    `mode MANUAL` (the ArduPilot form, MAV_CMD_DO_SET_MODE with the mode number) is DENIED (a
    ground station may only abort), its `mode LOITER` is the team abort and the whole team
    starts its safe action; the stack's parameters are listed."""
    port = free_ports(1)[0]
    ft, passphrase = _flight(n5_plan, tmp_path, "ardupilot", 36.0, port)
    ft.start()
    ft.streamer_pid()
    gcs = MavProxy(f"udpin:127.0.0.1:{port}", tmp_path, f"signing key {passphrase}; set param_ftp 0")
    time.sleep(8.0)
    for line in ("vehicle 2", "param fetch"):
        gcs.type(line)
        time.sleep(1.0)
    time.sleep(2.0)
    gcs.type("param show GUIDED_TIMEOUT")
    gcs.type("mode MANUAL")
    time.sleep(2.0)
    gcs.type("mode LOITER")
    s = ft.result()
    g = gcs.close()
    print(f"MAVProxy (ardupilot): {s['status']} {s['status_reasons']}; refused {s['refused']}")
    assert "Mode GUIDED" in g and all(f"Detected vehicle {i}:1" in g for i in range(1, 6))
    assert "GUIDED_TIMEOUT   3.0" in g
    assert "DO_SET_MODE: DENIED" in g and "DO_SET_MODE: ACCEPTED" in g and "team safe action: lowering the load" in g
    assert s["refused"]["mode change from another than the controller"] == 1
    # the floor is 8.40 m down: LOW 16.8 s into the lowering (the abort comes about 14 s in),
    # before the flight's end at 36 s
    assert s["final_companion_modes"] == ["LOW"] * 5 and s["slack_events"] == 0
