"""Lines with weight and drag: the quasi-static line against closed forms (the elastic catenary,
uniform cross-flow, the spoke) and its convergence; the lumped-mass chain against the catenary
and the quasi-static line, its convergence in segments, its start without transient, its energy;
the chains in LoadSim: a swung team starting in its steady state, slack counted per segment."""

import math

import numpy as np
import pytest

from nonstop_mav.carriers.base import CarrierState
from nonstop_mav.physics.cable import CableSpec
from nonstop_mav.physics.constants import GRAVITY_MPS2 as G
from nonstop_mav.physics.line import (ElasticSpec, LineModel, LineSpec, drag_per_length_n_per_m, elastic_length_m,
                                      quasi_static_line)
from nonstop_mav.sim.chain import Chain, balanced_start, chain_forces, fastest_chain_rate, integrate_chain
from nonstop_mav.sim.load import LoadSim
from nonstop_mav.sim.rigid import LoadParams, LoadState

RHO = 1.225
DT = 1.0 / 60.0
# The benchmark's line (benchmarks/cable_convergence.py): 0.5 mm UHMWPE braid, a soft elastic
# at the load sized for 5 N/m, the hook swung at 18 m/s on a 70 m circle round the still load.
BRAID = LineSpec(0.5e-3, 970.0 * math.pi * 0.25e-3**2, 7000.0, 2.0, 1.1, 0.01)
CORD = ElasticSpec(20.0, 2.0, 0.007, 3e-3)
L_SWUNG, R_SWUNG, V_SWUNG = 100.0, 70.0, 18.0
LB_SWUNG = float(elastic_length_m(5.0, L_SWUNG, BRAID, CORD))
H_SWUNG = math.sqrt((L_SWUNG + 8.0 / 5.0) ** 2 - R_SWUNG**2)  # the straight cable would carry 8 N
OM_SWUNG = V_SWUNG / R_SWUNG


def catenary(H, V0, w, EA, s):
    """An elastic catenary piece of unstretched length s (weight w per unstretched metre, EA):
    (horizontal advance, rise, vertical tension at its end) from the horizontal tension H and the
    vertical tension V0 (upward) at its start: x' = H / T + H / EA, z' = V / T + V / EA, V = V0 + w s."""
    V1 = V0 + w * s
    dx = H * s / EA + (H / w) * (np.arcsinh(V1 / H) - np.arcsinh(V0 / H))
    dz = (V0 * s + 0.5 * w * s * s) / EA + (H / w) * (np.sqrt(1 + (V1 / H) ** 2) - np.sqrt(1 + (V0 / H) ** 2))
    return dx, dz, V1


def hanging(H, V0, line, cord, Lb, s):
    """Positions (NED, from the load end) and tensions at unstretched arc lengths s of a cord
    (Lb long; weightless: straight) and line hanging in the x-z plane, pulling the load with (H, 0, -V0)."""
    s = np.asarray(s, float)
    if cord.mass_kg_per_m > 0:
        x1, z1, V1 = catenary(H, V0, cord.mass_kg_per_m * G, cord.stiffness_length_n, np.minimum(s, Lb))
    else:
        T0 = math.hypot(H, V0)
        se = np.minimum(s, Lb) * (1 + T0 / cord.stiffness_length_n)
        x1, z1, V1 = se * H / T0, se * V0 / T0, np.full_like(s, V0)
    x2, z2, V2 = catenary(H, V1, line.mass_kg_per_m * G, line.axial_stiffness_n, np.maximum(s - Lb, 0.0))
    return np.stack([x1 + x2, 0 * s, -(z1 + z2)], axis=-1), np.hypot(H, V2)


def swung_ends(phase0=np.zeros(1)):
    """ends(t) of cables whose hooks fly the swung circle (load end still at the origin) and the
    hooks' accelerations at t = 0."""
    def ends(t):
        th = phase0 + OM_SWUNG * t
        c, s, z = np.cos(th), np.sin(th), np.zeros_like(th)
        return np.zeros((len(phase0), 6)), np.stack([R_SWUNG * c, R_SWUNG * s, z - H_SWUNG, -V_SWUNG * s, V_SWUNG * c, z], -1)

    acc = -OM_SWUNG * V_SWUNG * np.stack([np.cos(phase0), np.sin(phase0), np.zeros_like(phase0)], -1)
    return ends, acc


def swung_chain(segments, n=1):
    return Chain.of(LineModel(BRAID, CORD, np.full(n, L_SWUNG), np.full(n, LB_SWUNG), segments))


def points(a, nodes_pv, h):
    return np.concatenate([a[:, None], nodes_pv, h[:, None]], axis=1)


# --- physics.line


@pytest.mark.parametrize("case", ["inextensible", "elastic"])
def test_a_hanging_line_is_the_elastic_catenary(case):
    """No wind, at rest: given the load-end force, the march lands the hook on the closed form."""
    H, V0, L0 = 2.0, -0.5, 100.0  # the line leaves the load downwards: its lowest point is inside the span
    if case == "inextensible":  # the classical catenary, no EA terms in the closed form
        line, cord, Lb = LineSpec(2e-3, 0.003, 1e12), ElasticSpec(2e12, 0.0, 0.0, 0.0), 0.0
        w = line.mass_kg_per_m * G
        V1 = V0 + w * L0
        hook = np.array([(H / w) * (np.arcsinh(V1 / H) - np.arcsinh(V0 / H)), 0.0,
                         -(H / w) * (np.sqrt(1 + (V1 / H) ** 2) - np.sqrt(1 + (V0 / H) ** 2))])
    else:  # 2 mm line that stretches 0.15 % under its 3 N, below 4 m of 7 g/m cord that stretches 10 %
        line, cord, Lb = LineSpec(2e-3, 0.003, 2000.0), ElasticSpec(20.0, 0.0, 0.007, 3e-3), 4.0
        hook, _ = hanging(H, V0, line, cord, Lb, L0)
        V1 = V0 + G * (cord.mass_kg_per_m * Lb + line.mass_kg_per_m * (L0 - Lb))
    q = quasi_static_line(np.array([H, 0.0, -V0]), np.zeros(3), np.zeros(3), np.zeros(3), L0, line, cord, Lb, RHO, 64)
    np.testing.assert_allclose(q.hook_offset_ned_m, hook, rtol=0, atol=5e-8)  # measured 2.7e-8 m, 9.3e-9 m (elastic)
    np.testing.assert_allclose(q.hook_force_ned_n, [-H, 0.0, V1], rtol=1e-12, atol=1e-12)  # the weight is carried up
    assert q.tension_hook_n == pytest.approx(math.hypot(H, V1), rel=1e-12)
    assert q.tension_load_n == pytest.approx(math.hypot(H, V0), rel=1e-15)
    assert q.weight_n == pytest.approx(V1 - V0, rel=1e-12) and np.all(q.drag_n == 0.0)


def test_drag_splits_into_normal_and_tangential_parts():
    """Air meeting the line at 30 deg: normal part 0.5 rho d Cn (V sin)^2, tangential
    0.5 rho pi d Ct (V cos)^2, both opposing the line's motion through the air."""
    line = LineSpec(2e-3, 0.0, 1e4, cd_normal=1.1, cd_tangential=0.01)
    V, a = 12.0, math.radians(30.0)
    t = np.array([0.0, 3.0, 0.0])  # any length
    v_rel = V * np.array([0.0, math.cos(a), math.sin(a)])  # the line's velocity over ground minus the wind
    f = drag_per_length_n_per_m(t, v_rel, line, RHO)
    np.testing.assert_allclose(f[1], -0.5 * RHO * math.pi * 2e-3 * 0.01 * (V * math.cos(a)) ** 2, rtol=1e-13)
    np.testing.assert_allclose(f[2], -0.5 * RHO * 2e-3 * 1.1 * (V * math.sin(a)) ** 2, rtol=1e-13)
    assert f[0] == 0.0
    # vectorised over leading axes, and the flow reversed reverses the force
    f2 = drag_per_length_n_per_m(np.stack([t, t]), np.stack([v_rel, -v_rel]), line, RHO)
    np.testing.assert_allclose(f2, [f, -f], rtol=1e-15)


def test_a_straight_line_in_cross_flow_and_swept_as_a_spoke():
    """Weightless, taut (1e5 N on EA 1e12: straight to 1e-4 rad): total drag 0.5 rho d Cn V^2 L in
    a uniform cross wind, a third of that swept as a spoke at V at its far end in still air."""
    line, cord = LineSpec(2e-3, 0.0, 1e12, 0.0, 1.1, 0.01), ElasticSpec(2e12, 0.0, 0.0, 2e-3)
    L, V, T = 100.0, 10.0, 1e5
    F = np.array([T, 0.0, 0.0])  # the line along +x
    full = 0.5 * RHO * 2e-3 * 1.1 * V**2 * L * (1 + T / 1e12)  # on the stretched length
    wind = quasi_static_line(F, np.zeros(3), np.zeros(3), np.array([0.0, V, 0.0]), L, line, cord, 0.0, RHO, 64)
    # the wind pushes it along +y; the line leans 1.4e-4 rad downwind, so its normal drag has an
    # x part of about full * 6.7e-5 (measured 9.1e-4 N)
    assert wind.drag_n[1] == pytest.approx(full, rel=2e-8) and abs(wind.drag_n[0]) < 2e-3 and wind.drag_n[2] == 0.0  # 9e-9
    spoke = quasi_static_line(F, np.zeros(3), np.array([0.0, V, 0.0]), np.zeros(3), L, line, cord, 0.0, RHO, 64)
    assert spoke.drag_n[1] == pytest.approx(-full / 3, rel=2e-8) and abs(spoke.drag_n[0]) < 2e-4  # measured 1e-9, 1.0e-4 N
    # the line drags its carrier back: the forces on the line, -F at the load, -hook force from
    # the carrier and the drag, balance
    np.testing.assert_allclose(spoke.hook_force_ned_n, -F + spoke.drag_n, rtol=1e-12)
    along = quasi_static_line(F, np.zeros(3), np.zeros(3), np.array([V, 0.0, 0.0]), L, line, cord, 0.0, RHO, 64)
    # skin friction, on the stretched length L (1 + T / EA)
    assert along.drag_n[0] == pytest.approx(0.5 * RHO * math.pi * 2e-3 * 0.01 * V**2 * L * (1 + T / 1e12), rel=1e-12)


def test_the_quasi_static_line_converges_at_fourth_order():
    """The swung line (drag, weight, stretch, two materials), against 1024 steps."""
    ends, _ = swung_ends()
    _, h = ends(0.0)
    F = 10.0 * h[0, :3] / np.linalg.norm(h[0, :3])

    def hook(nodes):
        return quasi_static_line(F, np.zeros(3), h[0, 3:], np.zeros(3), L_SWUNG, BRAID, CORD, LB_SWUNG, RHO, nodes).hook_offset_ned_m

    ref = hook(1024)
    err = {n: np.linalg.norm(hook(n) - ref) for n in (16, 32, 64)}
    assert err[16] / err[32] > 12 and err[32] / err[64] > 12  # measured 15.7, 15.9: RK4's 16
    assert err[64] < 2e-7  # measured 8.7e-8 m on a 100 m line


def test_elastic_length_round_trip_and_its_limits():
    k = np.array([2.0, 5.0, 20.0])
    L0 = np.array([60.0, 100.0, 120.0])
    Lb = elastic_length_m(k, L0, BRAID, CORD)
    m = LineModel(BRAID, CORD, L0, Lb)
    np.testing.assert_allclose(m.series_stiffness_n_per_m(), k, rtol=1e-12)
    np.testing.assert_allclose(((L0 - Lb) / 7000.0 + Lb / 20.0) * k, 1.0, rtol=1e-12)
    with pytest.raises(ValueError, match="strictly between"):
        elastic_length_m(80.0, 100.0, BRAID, CORD)  # stiffer than 100 m of the line alone (70 N/m)
    with pytest.raises(ValueError, match="strictly between"):
        elastic_length_m(0.15, 100.0, BRAID, CORD)  # softer than 100 m of cord (0.2 N/m)
    with pytest.raises(ValueError, match="as stiff as the line"):
        elastic_length_m(5.0, 100.0, BRAID, ElasticSpec(7000.0, 0.0, 0.0, 1e-3))
    with pytest.raises(ValueError):
        LineModel(BRAID, CORD, L0, np.array([1.0, 0.0, 1.0]))


# --- sim.chain


def test_the_chain_at_rest_is_the_catenary():
    """Between fixed ends the balanced chain is still (its own dynamics see no force: the march and
    chain_forces agree), its nodes and end forces approach the catenary's as 1 / S^2, and with a
    heavy cord its end forces still carry exactly the chain's weight."""
    line, H, V0, L0, Lb = LineSpec(2e-3, 0.003, 2000.0, 1.0), 2.0, -0.5, 100.0, 4.0
    cord = ElasticSpec(20.0, 1.0, 0.0, 3e-3)
    hook, T_hook = hanging(H, V0, line, cord, Lb, L0)
    a, h = np.zeros((1, 6)), np.r_[hook, 0.0, 0.0, 0.0][None]
    err = {}
    for S in (8, 16, 32):
        ch = Chain.of(LineModel(line, cord, np.array([L0]), np.array([Lb]), S))
        air = ch.air_mid(np.zeros(3), np.zeros((1, 3)))
        st = balanced_start(ch, a, h, air)
        f = chain_forces(ch, points(a, st.nodes_pv, h), air)
        assert st.converged[0] and np.abs(f.node_acc_mps2).max() < 5e-6  # measured 2.6e-6 m/s^2 (S = 32)
        nodes_s = Lb + (L0 - Lb) / S * np.arange(S)
        ref, _ = hanging(H, V0, line, cord, Lb, nodes_s)
        err[S] = (np.abs(st.nodes_pv[0, :, :3] - ref).max(), np.abs(f.load_force_n[0] - [H, 0, -V0]).max(),
                  abs(np.linalg.norm(f.hook_force_n[0]) - T_hook))
    for k in range(3):
        assert 3.6 < err[8][k] / err[16][k] < 4.4 and 3.6 < err[16][k] / err[32][k] < 4.4  # measured 4.00-4.03
    assert err[32][0] < 0.012 and err[32][2] < 1.4e-3  # measured 6.0e-3 m, 7.1e-4 N
    heavy = Chain.of(LineModel(line, ElasticSpec(20.0, 1.0, 0.007, 3e-3), np.array([L0]), np.array([Lb]), 16))
    air = heavy.air_mid(np.zeros(3), np.zeros((1, 3)))
    f = chain_forces(heavy, points(a, balanced_start(heavy, a, h, air).nodes_pv, h), air)
    weight = G * (0.007 * Lb + 0.003 * (L0 - Lb))
    np.testing.assert_allclose(f.load_force_n[0] + f.hook_force_n[0], [0.0, 0.0, weight], atol=5e-7)  # measured 2.4e-7 N


def test_the_chain_settles_in_cross_flow_on_the_quasi_static_line():
    """A hanging 30 m line, both ends fixed, a 10 m/s wind across it turned on: the chain,
    integrated, blows out and settles where the quasi-static line (from the chain's load-end
    force) puts the hook, with the same hook tension (drag of the chain and of the line agree)."""
    line, cord = LineSpec(1e-3, 0.002, 3000.0, 1.0, 1.1, 0.01), ElasticSpec(20.0, 1.0, 0.004, 2e-3)
    L0, Lb, S = 30.0, 2.0, 8
    ch = Chain.of(LineModel(line, cord, np.array([L0]), np.array([Lb]), S))
    a, h = np.zeros((1, 6)), np.array([[20.0, 0.0, -23.0, 0.0, 0.0, 0.0]])
    still = ch.air_mid(np.zeros(3), np.zeros((1, 3)))
    nodes = balanced_start(ch, a, h, still).nodes_pv
    wind = np.array([0.0, 10.0, 0.0])
    air = ch.air_mid(wind, wind[None])
    sub = math.ceil(DT * fastest_chain_rate(ch, points(a, nodes, h), air))
    nodes = integrate_chain(ch, nodes, lambda t: (a, h), air, 0.0, DT / sub, 240 * sub)  # 4 s
    f = chain_forces(ch, points(a, nodes, h), air)
    assert np.abs(nodes[0, :, 3:]).max() < 0.06  # nearly settled: measured 0.028 m/s (1.25 at 0.5 s)
    q = quasi_static_line(f.load_force_n[0], np.zeros(3), np.zeros(3), wind, L0, line, cord, Lb, RHO, 256)
    assert f.load_force_n[0, 1] > 0.4 * q.drag_n[1]  # blown downwind: measured 1.16 N of the 2.20 N drag
    # the chain's 8 segments against the continuum: measured 0.0071 m (0.63 m at 0.5 s) and 1.4e-4 N
    assert np.linalg.norm(q.hook_offset_ned_m - h[0, :3]) < 0.015
    assert q.tension_hook_n == pytest.approx(np.linalg.norm(f.hook_force_n[0]), abs=5e-4)


def test_the_swung_chain_converges_in_segments():
    """The benchmark's swung line: the tension at either end and the hook a fixed load-end force
    reaches converge as 1 / S^2; the default segment count is within 0.5 % of the converged
    tensions; the quasi-static line with the chord's motion and the hook's acceleration meets the
    chain, the spoke (its default) puts the hook 0.6 m off."""
    ends, acc = swung_ends()
    a, h = ends(0.0)

    def solve(S):
        ch = swung_chain(S)
        air = ch.air_mid(np.zeros(3), np.zeros((1, 3)))
        st = balanced_start(ch, a, h, air, hook_acc_ned_mps2=acc)
        f = chain_forces(ch, points(a, st.nodes_pv, h), air)
        return np.linalg.norm(f.load_force_n[0]), np.linalg.norm(f.hook_force_n[0]), f.load_force_n[0]

    ref = solve(64)
    err = {S: np.array(solve(S)[:2]) / np.array(ref[:2]) - 1 for S in (4, 8, 16)}
    assert np.all(err[4] / err[8] > 3.0) and np.all(err[8] / err[16] > 3.0)  # measured 4.0, 4.2 and 4.2, 4.6
    default = LineModel(BRAID, CORD, np.array([L_SWUNG]), np.array([LB_SWUNG])).segments
    assert np.all(np.abs(np.array(solve(default)[:2]) / np.array(ref[:2]) - 1) < 0.005)  # measured 0.31 %, 0.28 % (8)
    kw = dict(velocity="chord", hook_acc_ned_mps2=acc[0])
    chord = quasi_static_line(ref[2], np.zeros(3), h[0, 3:], np.zeros(3), L_SWUNG, BRAID, CORD, LB_SWUNG, RHO, 128, **kw)
    spoke = quasi_static_line(ref[2], np.zeros(3), h[0, 3:], np.zeros(3), L_SWUNG, BRAID, CORD, LB_SWUNG, RHO, 128)
    assert np.linalg.norm(chord.hook_offset_ned_m - h[0, :3]) < 0.012  # measured 0.0067 m
    assert chord.tension_hook_n == pytest.approx(ref[1], rel=1e-4)  # measured 4.1e-5
    assert 0.3 < np.linalg.norm(spoke.hook_offset_ned_m - h[0, :3]) < 1.2  # measured 0.63 m


def test_the_balanced_start_has_no_transient():
    """Started on its balanced shape the swung chain flies on unchanged; started straight it jerks."""
    ends, acc = swung_ends()
    a, h = ends(0.0)
    ch = swung_chain(8)
    air = ch.air_mid(np.zeros(3), np.zeros((1, 3)))

    def flown(nodes):
        hook_T = []
        sub = math.ceil(DT * fastest_chain_rate(ch, points(a, nodes, h), air))
        integrate_chain(ch, nodes, ends, air, 0.0, DT / sub, 30 * sub,
                        lambda t, f: hook_T.append(np.linalg.norm(f.hook_force_n[0])))
        return np.ptp(hook_T)

    assert flown(balanced_start(ch, a, h, air, hook_acc_ned_mps2=acc).nodes_pv) < 2e-5  # measured 9.8e-6 N in 0.5 s
    assert flown(balanced_start(ch, a, h, air).nodes_pv) < 0.06  # without the hook's acceleration: measured 0.034 N
    assert flown(ch.straight(a, h)) > 50.0  # measured 112 N


def test_the_chain_conserves_energy_without_damping_drag_or_gravity():
    """In LoadSim, hooks fixed, no gravity, no air, no damping: the load's and the nodes' kinetic
    energy plus the segments' strain energy stay constant while the load swings and spins."""
    line, cord = LineSpec(1e-3, 0.005, 400.0, 0.0, 1.1, 0.01), ElasticSpec(20.0, 0.0, 0.01, 3e-3)
    n, S = 3, 4
    ang = 2 * np.pi * np.arange(n) / n
    b = 0.5 * np.stack([np.cos(ang), np.sin(ang), np.zeros(n)], -1)
    hooks = b + np.stack([4 * np.cos(ang), 4 * np.sin(ang), np.full(n, -9.0)], -1)
    L0 = np.linalg.norm(hooks - b, axis=1) - 0.4
    lines = LineModel(line, cord, L0, np.full(n, 1.0), S, density_kgpm3=0.0)
    J = np.diag([0.05, 0.07, 0.1])
    load = LoadParams(1.5, J, gravity_mps2=0.0)
    sim = LoadSim(load, b, CableSpec(L0, 1.0, 0.0), DT, lines=lines)
    states = [CarrierState(0.0, p, np.zeros(3), np.zeros(3), 0.0) for p in hooks]
    sim.start(LoadState(np.zeros(3), np.array([0.3, -0.2, 0.4]), np.array([1.0, 0, 0, 0]), np.array([0.5, -0.4, 0.8])), 0.0, states)
    ch = sim.chain

    def energy():
        y = sim.y
        nodes = y[13:].reshape(n, S, 6)
        kin = 0.5 * load.mass_kg * y[3:6] @ y[3:6] + 0.5 * y[10:13] @ J @ y[10:13] + 0.5 * np.sum(ch.node_mass_kg * np.sum(nodes[..., 3:] ** 2, -1))
        pv = sim._points(y, np.concatenate([hooks, np.zeros((n, 3))], -1), np.empty((n, S + 2, 6)))
        stretch = np.maximum(np.linalg.norm(pv[:, 1:, :3] - pv[:, :-1, :3], axis=-1) - ch.rest_m, 0.0)
        return kin + 0.5 * np.sum(ch.stiff_n_per_m * stretch**2)

    E0 = energy()
    for _ in range(60):
        sim.advance(states)
    # RK4's truncation at h lambda <= 1: measured 5.5e-6 over 1 s (1.8e-8 at four times the substeps)
    assert abs(energy() / E0 - 1) < 1e-5


# --- the chains in LoadSim


def test_a_swung_team_starts_in_its_steady_state():
    """Five swung 100 m lines on a load whose weight their balanced pulls carry: LoadSim starts
    every chain on its steady shape, and for 1 s nothing moves but the orbit. Each hook circles
    its own attachment, so the pulls' yaw torque on the load turns with the orbit (and the lines'
    drag lag, 0.93 N across each pull, adds -2.8 N m): a large yaw inertia keeps the load from
    answering, so what is measured is the chains' start alone."""
    n, S = 5, 8
    phases = 2 * np.pi * np.arange(n) / n
    ends, acc = swung_ends(phases)
    b = 0.6 * np.stack([np.cos(phases), np.sin(phases), np.zeros(n)], -1)
    lines = LineModel(BRAID, CORD, np.full(n, L_SWUNG), np.full(n, LB_SWUNG), S)
    attach = np.concatenate([b, np.zeros((n, 3))], -1)
    ch = Chain.of(lines)
    air = ch.air_mid(np.zeros(3), np.zeros((n, 3)))
    _, h0 = ends(0.0)
    h0 = h0 + attach * [1, 1, 1, 0, 0, 0]  # the hooks' circles are centred on each attachment
    f = chain_forces(ch, points(attach, balanced_start(ch, attach, h0, air, hook_acc_ned_mps2=acc).nodes_pv, h0), air)
    mass = -f.load_force_n[:, 2].sum() / G  # 3.74 kg
    load = LoadParams(mass, np.diag([0.06, 0.06, 1e4]))
    sim = LoadSim(load, b, CableSpec(np.full(n, L_SWUNG), 5.0, 6.0), DT, lines=lines)

    def states(t):
        h = ends(t)[1] + attach * [1, 1, 1, 0, 0, 0]
        return [CarrierState(t, h[i, :3], h[i, 3:], h[i, 3:], V_SWUNG) for i in range(n)]

    rec = sim.start(LoadState(np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3)), 0.0, states(0.0), hook_acc_ned_mps2=acc)
    np.testing.assert_allclose(sim.hook_forces(), f.hook_force_n, rtol=1e-12)
    T0, Th0 = rec.tension_n.copy(), rec.tension_hook_n.copy()
    dT = 0.0
    for k in range(60):
        rec = sim.advance(states((k + 1) * DT))
        dT = max(dT, np.abs(rec.tension_n - T0).max(), np.abs(rec.tension_hook_n - Th0).max())
    assert sim.substeps == 8  # the axial mode at RK4 h * lambda <= CHAIN_H_RATE (17 at 1.0)
    assert dT < 2.5e-4  # measured 1.1e-4 N of 10.3 N in 1 s (1.4e-5 N resolving the axial mode, h lambda 1)
    assert np.linalg.norm(rec.load.pos_ned_m) < 1e-6  # measured 4.5e-7 m
    assert np.all(rec.taut) and sim.events.slack_events == 0


def test_slack_is_counted_when_any_segment_slackens():
    """A load released from below its balance on three lines: it bounces up past the balance and
    its elastics go slack while the lines above them still hang taut from the hooks under their
    own weight. Each cable counts one slack event (any segment slack) though its hook still pulls,
    and one re-tension when the elastic catches the load; while slack the load feels only the
    hanging half of each cord, 0.5 mu_b Lb g."""
    n, S = 3, 4
    ang = 2 * np.pi * np.arange(n) / n
    b = 0.5 * np.stack([np.cos(ang), np.sin(ang), np.zeros(n)], -1)
    hooks = b + np.array([0.0, 0.0, -20.8])  # 1.3 m beyond the rest length: 12 N each on a 1 kg load
    line, cord = LineSpec(1e-3, 0.005, 2000.0, 1.0), ElasticSpec(20.0, 0.2, 0.004, 3e-3)
    lines = LineModel(line, cord, np.full(n, 19.5), np.full(n, 2.0), S)
    sim = LoadSim(LoadParams(1.0, np.eye(3) * 0.05), b, CableSpec(np.full(n, 19.5), 10.0, 1.0), DT, lines=lines)
    states = [CarrierState(0.0, p, np.zeros(3), np.zeros(3), 0.0) for p in hooks]
    rec = sim.start(LoadState(np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3)), 0.0, states)
    assert np.all(rec.taut)
    slack = []
    for _ in range(120):
        rec = sim.advance(states)
        if not rec.taut.any():
            pv = sim._points(sim.y, np.concatenate([hooks, np.zeros((n, 3))], -1), np.empty((n, S + 2, 6)))
            taut_seg = np.linalg.norm(pv[:, 1:, :3] - pv[:, :-1, :3], axis=-1) > sim.chain.rest_m
            slack.append((taut_seg[:, 0].any(), taut_seg[:, -1].all(), rec.tension_n.max()))
    assert len(slack) > 30  # measured 52 steps, one stretch
    assert sum(el for el, _, _ in slack) <= 2 and sum(top for _, top, _ in slack) >= 0.9 * len(slack)  # measured 1, 51 of 52
    hanging_half = 0.5 * cord.mass_kg_per_m * 2.0 * G
    assert all(abs(T / hanging_half - 1) < 0.02 for _, _, T in slack)  # measured within 0.75 % (its half drag)
    ev = sim.events
    assert ev.slack_events == 3 and list(ev.per_cable_slack) == [1, 1, 1] and ev.retension_events == 3


def test_the_air_reaches_the_chains_and_the_load_from_either_source():
    """The same air given as the steady wind, or as load_air and each carrier's wind_ned_mps,
    flies the chains and the load's drag identically; without any wind they fly differently."""
    n = 3
    ang = 2 * np.pi * np.arange(n) / n
    b = 0.5 * np.stack([np.cos(ang), np.sin(ang), np.zeros(n)], -1)
    hooks = b + np.stack([6 * np.cos(ang), 6 * np.sin(ang), np.full(n, -18.0)], -1)
    line, cord = LineSpec(1e-3, 0.005, 2000.0, 1.0), ElasticSpec(20.0, 1.0, 0.004, 3e-3)
    lines = LineModel(line, cord, np.full(n, 19.0), np.full(n, 2.0), 4)
    load = LoadParams(1.0, np.eye(3) * 0.05, drag_area_m2=0.05)
    w = np.array([4.0, -3.0, 0.5])

    def fly(wind, load_air, hook_wind):
        sim = LoadSim(load, b, CableSpec(np.full(n, 19.0), 10.0, 1.0), DT, wind, lines=lines, load_air=load_air)
        states = [CarrierState(0.0, p, np.zeros(3), np.zeros(3), 0.0, wind_ned_mps=hook_wind) for p in hooks]
        sim.start(LoadState(np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3)), 0.0, states)
        for _ in range(30):
            sim.advance(states)
        return sim.y.copy()

    steady = fly(w, None, None)
    np.testing.assert_array_equal(fly(np.zeros(3), lambda t: w, w), steady)
    assert np.abs(fly(np.zeros(3), None, None) - steady).max() > 1e-3


def test_the_compiled_step_is_the_numpy_arithmetic():
    """sim.kernels (numba, the flights' default) and the numpy reference fly the same swung team
    in gusting air (the load's and every carrier's air changing each step, the load's drag on)
    and tilted, spinning load to round-off: the state and the tensions."""
    n, S = 5, 8
    phases = 2 * np.pi * np.arange(n) / n
    ends, acc = swung_ends(phases)
    b = 0.6 * np.stack([np.cos(phases), np.sin(phases), 0.2 * np.sin(2 * phases)], -1)
    lines = LineModel(BRAID, CORD, np.full(n, L_SWUNG), np.full(n, LB_SWUNG), S)
    attach = np.concatenate([b, np.zeros((n, 3))], -1)
    load = LoadParams(3.7, np.array([[0.06, 0.01, 0.0], [0.01, 0.07, 0.0], [0.0, 0.0, 0.1]]), drag_area_m2=0.04)

    def gust(t):
        return np.array([3.0 * np.sin(1.3 * t), 1.0 - np.cos(0.7 * t), 0.4 * np.sin(2.1 * t)])

    def fly(compiled):
        sim = LoadSim(load, b, CableSpec(np.full(n, L_SWUNG), 5.0, 6.0), DT, lines=lines, load_air=gust, compiled=compiled)

        def states(t):
            h = ends(t)[1] + attach * [1, 1, 1, 0, 0, 0]
            return [CarrierState(t, h[i, :3], h[i, 3:], h[i, 3:], V_SWUNG, wind_ned_mps=gust(t) + 0.1 * i) for i in range(n)]

        q = np.array([0.98, 0.1, -0.15, 0.05])
        sim.start(LoadState(np.array([0.0, 0.0, 1.0]), np.array([0.5, 0.0, 0.0]), q / np.linalg.norm(q), np.array([0.2, -0.1, 0.3])),
                  0.0, states(0.0), hook_acc_ned_mps2=acc)
        T = []
        for k in range(60):
            T.append(sim.advance(states((k + 1) * DT)).tension_hook_n)
        return sim.y.copy(), np.array(T)

    (yc, Tc), (yn, Tn) = fly(True), fly(False)
    assert np.abs(yc[:13] - yn[:13]).max() < 5e-14  # measured 1.9e-14
    assert np.abs(yc - yn).max() < 1e-11  # measured 3.8e-12 over every node
    assert np.abs(Tc - Tn).max() < 2e-12 * np.abs(Tn).max()  # measured 8.6e-13 relative
    assert np.abs(yc[:3] - np.array([0.0, 0.0, 1.0])).max() > 0.5  # measured 0.99 m: the load moved, not a start compared
