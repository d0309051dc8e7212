"""One air for the team and the plan's promise in it (physics/flight_air.py, planner/air_response.py):
the carriers' and the lines' sampling of the flight's field agree, the field's gusts differ
little across n5's carriers where independent fields would give them twice the variance, and
the prediction is linear in the air and says when the load would not stay inside its envelope."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from nonstop_mav.mission import air_sigma_u_mps
from nonstop_mav.physics.air import AirConfig
from nonstop_mav.planner.air_response import CALIBRATION, MARGIN, PEAK_FACTOR, predict
from nonstop_mav.sim.air import flight_air, team_height_m


def _dryden_correlation(sep_ned_m: np.ndarray, length_m: np.ndarray) -> np.ndarray:
    """Each component's correlation (..., 3) of an isotropic Dryden field at separations
    sep_ned_m (..., 3), component c's scale length_m[c]: f = exp(-r/L) along the separation,
    g = (1 - r/2L) exp(-r/L) across it, rho_c = g + (f - g) (r_c / r)^2."""
    r = np.linalg.norm(sep_ned_m, axis=-1, keepdims=True)
    x = r / length_m
    f, g = np.exp(-x), (1.0 - 0.5 * x) * np.exp(-x)
    return g + (f - g) * (sep_ned_m / r) ** 2


def test_the_carriers_and_the_lines_meet_one_air_and_its_gusts_differ_as_the_field_says(n5_realistic_plan):
    """The carriers sample the field point by point (turbulence_at, their hot path), the line
    segments and the load in blocks (velocity_ned_mps): at the hooks the two give the same air.
    Between two of n5's carriers (44-120 m apart on average, L_u 243 m and L_w 77 m at their
    height) the difference of their gusts has the variance 2 sigma^2 (1 - rho(r)) of the
    standard's two-point correlation, well under the 2 sigma^2 independent fields give it."""
    plan = n5_realistic_plan
    m, o = plan.mission, plan.orbit
    fa = flight_air(m.air, m.wind_ned_mps, o, m.seed)
    assert fa.one_field and fa.turbulence.field == "one"
    f = fa.field
    t = np.arange(0.0, 20 * o.period_s, 0.5)
    hooks = o.targets(t)[0]  # (T, n, 3) NED m
    u = np.array([fa.velocity_ned_mps(h, tk) - fa.wind for h, tk in zip(hooks, t)])  # (T, n, 3)
    for k in range(0, len(t), 97):  # the carriers' path, one point at a time
        for i in range(o.n):
            assert np.abs(np.array(fa.turbulence_at(*hooks[k, i], t[k])) - u[k, i]).max() < 1e-12
    # the field's variance over a box far larger than its scales, at the team's height
    rng = np.random.default_rng(1)
    box = np.column_stack([rng.uniform(-3000, 3000, (40000, 2)), np.full(40000, -team_height_m(o))])
    var = f.velocity_ned_mps(box, 0.0).var(axis=0)
    length = np.array(f.spec.length_uvw_m)
    n = o.n
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    flown = np.mean([(u[:, i] - u[:, j]).var(axis=0) / (2.0 * var) for i, j in pairs], axis=0)
    want = np.mean([np.mean(1.0 - _dryden_correlation(hooks[:, i] - hooks[:, j], length), axis=0) for i, j in pairs], axis=0)
    print(f"sigma {np.sqrt(var)} m/s; differential gust variance over 2 sigma^2, (u, v, w): {flown}, closed form {want}")
    # measured 0.359, 0.371, 0.777 against 0.380, 0.379, 0.810 (20 periods: a few scale lengths of air)
    assert np.all(np.abs(flown / want - 1.0) < 0.12)
    assert np.all(flown[:2] < 0.55)  # the team's horizontal gusts mostly common (independent fields: 1)


def test_the_prediction_is_linear_in_the_air_and_says_when_the_load_would_not_hold(n5_realistic_plan):
    """predict(): calm air leaves only the carriers' part; the air's part grows as sigma_u (light
    turbulence named against the day's breeze); the verdict asks for MARGIN inside flight.safety."""
    plan = n5_realistic_plan
    m, o = plan.mission, plan.orbit
    day = predict(m, o)
    calm = predict(dataclasses.replace(m, air=AirConfig(turbulence=None)), o)
    light_air = dataclasses.replace(m.air, turbulence=dataclasses.replace(m.air.turbulence, severity="light"))
    light = predict(dataclasses.replace(m, air=light_air), o)
    print(f"day {day}\ncalm {calm}\nlight {light}")
    assert calm.sigma_u_mps == 0.0 and calm.air_share == 0.0
    assert day.sigma_u_mps == air_sigma_u_mps(m.air, m.wind_ned_mps, day_height(o))
    # the air's part of the attitude: sqrt(total^2 - carriers'^2), in proportion to sigma_u
    air_day = math.sqrt(day.attitude_rms_deg**2 - calm.attitude_rms_deg**2)
    air_light = math.sqrt(light.attitude_rms_deg**2 - calm.attitude_rms_deg**2)
    assert abs(air_light / air_day - light.sigma_u_mps / day.sigma_u_mps) < 1e-9
    assert light.sigma_u_mps > 3 * day.sigma_u_mps  # light is a 15 kt wind's turbulence, the day a 3 m/s breeze's
    assert day.attitude_max_deg == PEAK_FACTOR * day.attitude_rms_deg and day.within
    # the envelope drawn just inside MARGIN times the predicted peak: not within, and said so
    tight = dataclasses.replace(m.flight.safety, load_attitude_error_max_deg=0.99 * MARGIN * day.attitude_max_deg)
    m_tight = dataclasses.replace(m, flight=dataclasses.replace(m.flight, safety=tight))
    verdict = predict(m_tight, o)
    assert not verdict.within and verdict.margin < MARGIN and verdict.attitude_rms_deg == day.attitude_rms_deg
    assert set(CALIBRATION) == {"k_track_att", "k_track_pos", "k_air_att", "k_air_pos"}


def day_height(orbit) -> float:
    """The height predict() takes sigma_u at: the hooks' mean height over the orbit (m)."""
    return float(np.mean(-orbit.at_phase(2 * np.pi * np.arange(32) / 32).pos_ned_m[..., 2]))


def test_a_flight_of_a_plan_not_flyable_in_its_air_is_not_ok(n5_ideal_plan):
    """A plan that keeps its margins but whose load the prediction does not hold inside
    flight.safety with MARGIN (NOT FLYABLE IN THIS AIR), flown anyway: the flight is degraded and
    says why, however still the load stayed (here: the laboratory world, 0.03 m and 0.5 deg)."""
    from nonstop_mav.flight.status import classify
    from nonstop_mav.flight.inprocess import fly_in_process

    plan = n5_ideal_plan
    m, o = plan.mission, plan.orbit
    log = fly_in_process(m, o, 1.5 * o.period_s)
    met = {"slack_events": 0}
    status, reasons = classify(plan, log, met, [], [], {})
    assert plan.holds_in_air and status == "ok", reasons
    # the envelope drawn so that the predicted peak is inside it, but not twice: the same flight
    a = plan.air
    tight = dataclasses.replace(m.flight.safety, load_attitude_error_max_deg=1.5 * a.attitude_max_deg)
    p2 = dataclasses.replace(plan, mission=dataclasses.replace(m, flight=dataclasses.replace(m.flight, safety=tight)))
    assert p2.feasible and not p2.holds_in_air
    status, reasons = classify(p2, log, met, [], [], {})
    print(status, reasons)
    assert status == "degraded" and any("NOT FLYABLE IN THIS AIR" in r for r in reasons)
