"""The realistic world as a mission describes it, and the plan that flies in it: sensors, model
error, turbulence and lines with weight and drag by default, the laboratory world on request,
bad keys named, and a plan whose hooks sit where real lines end."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from nonstop_mav.carriers.factory import make_carriers
from nonstop_mav.carriers.jsbsim_aircraft import JSBSimAircraft
from nonstop_mav.errors import InputError
from nonstop_mav.flight.fly import FlyOptions, flight_dialect
from nonstop_mav.mission import in_world, load_mission, parse_mission
from nonstop_mav.paper.periodic import TWO_PI
from nonstop_mav.planner.lines import SAMPLES, line_states
from nonstop_mav.planner.plan import make_plan
from nonstop_mav.planner.report import format_table, summary
from nonstop_mav.sim.fleet import LocalFleet
from nonstop_mav.sim.load import LoadSim
from nonstop_mav.sim.loop import planned_start, simulate
from nonstop_mav.sim.metrics import flight_metrics
from nonstop_mav.sim.rigid import LoadParams

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def n5(n5_realistic_plan):
    return n5_realistic_plan.mission, n5_realistic_plan


def test_the_default_world_is_the_realistic_one_and_ideal_strips_it(n5):
    m, _ = n5
    assert m.world == "realistic"
    assert m.sensors is not None and m.sensors.load_cell is not None and m.sensors.gnss.horizontal_sigma_m < 0.05  # RTK
    assert m.model_error is not None and m.model_error.mass_sigma_frac > 0
    assert m.air.turbulence is not None and (m.air.turbulence.severity, m.air.turbulence.field) == ("wind", "one")
    assert m.load.drag_area_m2 > 0.0  # the load feels the air
    assert m.cables.line is not None and m.cables.elastic is not None
    ideal = in_world(m, "ideal")
    assert ideal.world == "ideal" and ideal.sensors is None and ideal.model_error is None
    assert ideal.air.turbulence is None and ideal.air.gust is None and ideal.cables.line is None
    assert ideal.source["world"] == "ideal"  # a plan made in it embeds the world it was made for


def _with(m, **changes):
    d = copy.deepcopy(m.source)
    for path, v in changes.items():
        node = d
        *head, last = path.split("__")
        for k in head:
            if not isinstance(node.get(k), dict):
                node[k] = {}  # a preset name (sensors: rtk) becomes its mapping of overrides
            node = node[k]
        node[last] = v
    return d


@pytest.mark.parametrize("changes, needle", [
    ({"sensors": "perfect"}, "sensors: must be one of rtk, gnss, ideal"),
    ({"sensors__gnss__rate_hz": -1}, "sensors.gnss.rate_hz: must be > 0"),
    ({"sensors__gnss__rate_hz": 0}, "sensors.gnss.rate_hz: must be > 0"),
    ({"sensors__gnss__latency_s": 1e5}, "sensors.gnss.latency_s: must be <= 1.0"),
    ({"sensors__gnss": None}, "sensors.gnss: must be a mapping, got nothing (it cannot be switched off)"),
    ({"sensors__preset": ["gnss"]}, "sensors.preset: must be one of rtk, gnss"),
    ({"model_error__mass_sigma_frac": 5}, "model_error.mass_sigma_frac: must be <= 0.333"),
    ({"model_error__mass_sigma_frac": None}, "model_error.mass_sigma_frac: must be given, got nothing"),
    ({"cables__elastic__stiffness_length_n": 0}, "cables.elastic.stiffness_length_n: must be > 0"),
    ({"cables__line__mass_kg_per_m": 0}, "cables.line.mass_kg_per_m: must be > 0"),
    ({"cables__line__cd_normal": 1e6}, "cables.line.cd_normal: must be <= 3.0"),
    ({"cables__line__axial_stiffness_n": "1e6"}, "write 1.0e+6"),
    ({"air__turbulence__wind_at_20ft_mps": 1e6}, "air.turbulence.wind_at_20ft_mps: must be <= 30.0"),
    ({"sensors__imu__gyro_noise": 1}, "sensors.imu.gyro_noise: unknown key"),
    ({"model_error__mass_sigma_frac": "big"}, "model_error.mass_sigma_frac: must be a number"),
    ({"air__turbulence__severity": "extreme"}, "air.turbulence: turbulence severity 'extreme'"),
    ({"air__gust": {"start_s": 10}}, "air.gust.rise_s: missing"),
    ({"air__gust": {"start_s": 10, "rise_s": 1, "hold_s": 1, "fall_s": 1, "velocity_ned_mps": [0, 30, 0]}},
     "air.gust.velocity_ned_mps: a 30.0 m/s gust"),
    ({"cables__stiffness_n_per_m": 500}, "cables.stiffness_n_per_m: no elastic length gives 500 N/m on a 50 m cable"),
    ({"cables__line__diameter_m": 0}, "cables.line.diameter_m: must be > 0"),
    ({"world": "real"}, "world: must be one of realistic, ideal"),
    ({"load_control": "maybe"}, "load_control: must be on or off, got 'maybe'"),
    ({"load_control": 1}, "load_control: must be on or off, got 1"),  # 1 == True in Python, not on in the file
    ({"load_sensors__rate_hz": 0}, "load_sensors.rate_hz: must be > 0"),
    ({"load_sensors__link_loss_frac": 1.0}, "load_sensors.link_loss_frac: must be < 1.0, got 1.0"),  # 0.9 flies: the loop fades
    ({"load_sensors__gyro": 1}, "load_sensors.gyro: unknown key"),
    ({"world": "ideal", "load_sensors__link_loss_frac": 1.0}, "load_sensors.link_loss_frac: must be < 1.0"),  # checked, then set aside
    ({"world": "ideal", "sensors__gnss__rate_hz": 0}, "sensors.gnss.rate_hz: must be > 0"),
])
def test_a_bad_world_key_is_named_in_one_line(n5, changes, needle):
    with pytest.raises(InputError) as e:
        parse_mission(_with(n5[0], **changes))
    assert any(needle in line for line in e.value.lines), e.value.lines


def test_a_load_sensor_too_slow_for_the_load_controller_is_refused_when_the_loop_is_on(n5):
    m = parse_mission(_with(n5[0], load_sensors__rate_hz=0.4))
    flight_dialect(m, FlyOptions(load_control="off"))  # open loop: the load's sensor is only logged
    with pytest.raises(InputError, match=r"load_sensors.rate_hz: the load controller fades a measurement older than 2 s, so it needs 0.5 Hz"):
        flight_dialect(m, FlyOptions(load_control="on"))


def test_the_plan_reports_the_lines_pull_and_their_cost(n5):
    m, plan = n5
    sm = summary(plan)
    ln = sm["lines"]
    assert plan.feasible and ln is not None
    # the hook end carries the load end's pull plus the line's weight and drag: never less
    assert sm["hook_tension_n"]["max"] > sm["tension_n"]["max"] and sm["hook_tension_n"]["min"] > sm["tension_n"]["min"]
    # The drag's cost against the closed form of a straight spoke swept at the carrier's speed,
    # 0.5 rho d Cn V^2 L / 3, on each carrier's own line and mean airspeed: the thrust pays for
    # the part of the drag along the flight path. Measured: 1.13 N of thrust, 1.51 N of spoke drag.
    lm = plan.orbit.line.lines
    V = 0.5 * (np.array([c["airspeed_mps"]["min"] for c in sm["carriers"]]) + np.array([c["airspeed_mps"]["max"] for c in sm["carriers"]]))
    spoke = 0.5 * lm.density_kgpm3 * lm.line.diameter_m * lm.line.cd_normal * V**2 * lm.rest_length_m / 3.0
    ratio = ln["extra_thrust_n"]["mean"] / spoke.mean()
    print(f"extra thrust {ln['extra_thrust_n']['mean']:.3f} N against {spoke.mean():.3f} N of spoke drag ({ratio:.2f})")
    assert 0.55 < ratio < 0.95  # measured 0.75
    # the air the lines are planned in is the air JSBSim flies the carriers in, at the load's height
    ac = JSBSimAircraft(m.aircraft.model, m.origin)
    ac.set_state(m.load.position_ned_m, (18.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    rho_jsbsim = ac.read().qbar_pa / (0.5 * ac.read().airspeed_mps ** 2)
    assert lm.density_kgpm3 == pytest.approx(rho_jsbsim, rel=3e-5)  # measured 1.2e-5 apart (ISA closed form against JSBSim)
    # series stiffness of line and elastic is the mission's, cable by cable
    np.testing.assert_allclose(lm.series_stiffness_n_per_m(), m.cables.stiffness_n_per_m, rtol=1e-12)
    assert "under weight and drag the hooks sit up to" in format_table(plan)


def _fly_perfectly(m, orbit, lines, duration_s):
    fleet = LocalFleet(make_carriers("kinematic", m.n, model=m.aircraft.model, origin=m.origin, dt_s=1.0 / 60.0), orbit)
    sim = LoadSim(LoadParams.of(m.load), orbit.b_frd_m, orbit.cables, fleet.dt_s, orbit.wind_ned_mps, lines=lines)
    return flight_metrics(simulate(fleet, sim, planned_start(orbit), duration_s, targets=orbit), orbit, skip_s=0.0)


def _shaped_and_straight(m, plan):
    """One period of perfect carriers on the simulator's chains: on the plan, and on the same
    load-end forces with the hooks where straight lines would end."""
    o = plan.orbit
    shaped = _fly_perfectly(m, o, o.line.lines, o.period_s)
    straight = _fly_perfectly(m, dataclasses.replace(o, line=None), o.line.lines, o.period_s)
    print(f"shaped: {shaped['load_position_error_m']} m {shaped['load_attitude_error_deg']} deg; "
          f"straight: {straight['load_position_error_m']} m {straight['load_attitude_error_deg']} deg")
    return shaped, straight


def test_perfect_carriers_hold_the_load_on_real_lines_only_with_the_shaped_plan(n5):
    """Kinematic carriers (exactly on their plan) on the simulator's lumped-mass lines: the plan
    that moved every hook to where its loaded line ends keeps the load near still; the same
    load-end forces flown on straight-line hooks drag the load far off."""
    shaped, straight = _shaped_and_straight(*n5)
    assert shaped["load_position_error_m"]["rms"] < 0.04  # measured 0.0216
    assert shaped["load_attitude_error_deg"]["rms"] < 1.4  # measured 0.70
    assert straight["load_position_error_m"]["rms"] > 0.2  # measured 0.396
    assert straight["load_attitude_error_deg"]["rms"] > 6.0  # measured 11.76
    assert shaped["slack_events"] == 0


def test_the_shaped_hooks_are_the_lines_own_fixed_point_between_the_samples(n5):
    """Newton's solve of the line shape (planner.lines): the quasi-static line under the shaped
    orbit's own hook motion, solved half-way between the phases the series was fitted at, ends
    where the plan puts the hook (the relaxed iteration it replaced stalled 0.2 m off on n5)."""
    _, plan = n5
    o = plan.orbit
    s = TWO_PI * (np.arange(SAMPLES) + 0.5) / SAMPLES
    qs, straight = line_states(o, o.line.lines, s)
    gap = float(np.abs(qs.hook_offset_ned_m - straight - o.line.offset(s)).max())
    offset = float(np.abs(o.line.offset(s)).max())
    print(f"gap {gap:.2e} m on offsets up to {offset:.1f} m; residual at the samples {o.line.residual_m:.2e} m")
    assert offset > 8.0  # measured 11.1 m in the light breeze: the lines' shape is not a detail
    assert gap < 2e-3 and o.line.residual_m < 2.2e-3  # measured 9.7e-4 and 1.1e-3 m (calm air: 5.7e-5 m both)


@pytest.fixture(scope="module")
def n10_wind():
    src = copy.deepcopy(load_mission(ROOT / "missions" / "n10.yaml").source)
    src["wind"] = {"ned_mps": [-5.0, 0.0, 0.0]}  # 5 m/s from the north
    m = parse_mission(src)
    return m, make_plan(m)


def test_in_wind_the_lines_in_the_loop_make_the_plan_flyable_and_it_holds_the_load(n10_wind):
    """In a 5 m/s wind the straight-line search's orbit, shaped for the real lines, breaks the
    excess-thrust limit; the rounds with the lines' effect in the margins make it flyable. Perfect
    carriers flying it on the simulator's chains in that wind keep the load near still; the same
    load-end forces on straight-line hooks do not."""
    m, plan = n10_wind
    rounds = plan.info["line_rounds"]
    print(rounds, plan.report.worst)
    assert rounds and rounds[0]["margin"] < 0  # measured -0.041: the straight-line search alone is not flyable
    assert plan.feasible and plan.report.worst[3] > 0.04  # measured +0.079 of its limit after 2 rounds
    assert f"designed with the lines in the loop ({len(rounds)} rounds" in format_table(plan)
    shaped, straight = _shaped_and_straight(m, plan)
    assert shaped["load_position_error_m"]["rms"] < 0.09  # measured 0.047
    assert shaped["load_attitude_error_deg"]["rms"] < 2.0  # measured 0.99
    assert straight["load_attitude_error_deg"]["rms"] > 5.0  # measured 7.5
    assert shaped["slack_events"] == 0
