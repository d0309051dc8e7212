"""Lines with weight and drag in the plan: where each hook really sits, and what it pulls.

A straight massless line puts carrier i's hook at attachment + (L0 + T / k) q_i and pulls the
carrier with -T q_i. A real line sags under its weight and trails behind the carrier under its
drag (the dynamic pressure grows with the square of the distance from the still load), so the
hook sits elsewhere and the carrier feels the load end's force plus the line's weight and drag.
with_line_shape keeps the plan's load-end forces (they are what balances the wrench) and moves
the hooks to where the quasi-static line under those forces ends, along the whole orbit:

    the hook offsets o(s), a periodic series of HARMONICS harmonics (the orbit stays smooth,
    its derivatives exact) -> the hooks' velocities and accelerations on the moved orbit -> the
    quasi-static line of every carrier at SAMPLES phases -> where it ends, which must be o(s).

The offset changes the hook's velocity and so the drag that made it: o = F(v + w o', a + ...).
Plain substitution diverges here (about 2 m of offset per m/s of hook speed, times h times the
orbit rate for harmonic h, is above 1 from the second harmonic on n5 and from the first in
wind), so the series is solved by Newton's method: each hook's end depends on its own velocity
and acceleration at that phase, whose local Jacobians (finite differences, six line solves) carry
through the series' time derivatives into one least-squares system per carrier. From straight
hooks it meets the harmonics' truncation in two or three steps: 6e-5 m on n5's 12 m offsets,
0.03 m on its 37 m offsets in a 5 m/s wind (LineShape.residual_m reports it, the largest gap at
the samples). Measured with perfect (kinematic) carriers on the simulator's chains, one period
(tests/test_world.py): n5's load 0.009 m / 0.23 deg RMS on the shaped plan against 0.37 m /
12.8 deg on straight-line hooks; n10 in a 5 m/s wind 0.047 m / 0.99 deg against 0.59 m / 7.5 deg.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..paper.periodic import TWO_PI, TrigSeries
from ..physics.line import LineModel, quasi_static_line
from .kinematics import LineShape, Orbit

SAMPLES = 64  # phases the line is solved at; the fit below has no aliasing up to SAMPLES / 2
HARMONICS = 8  # of the fitted offset and hook force
TOL_M = 1e-4  # of the offsets' consistency; the harmonics' truncation stops it sooner
JACOBIAN_STEP = 1e-3  # m/s and m/s^2, of the finite differences


def fit_series(values: np.ndarray, harmonics: int = HARMONICS) -> TrigSeries:
    """The trigonometric series of `harmonics` harmonics through values (S, ...) sampled at the
    S uniform phases 2 pi k / S (least squares, exact for S > 2 harmonics: discrete Fourier)."""
    S = values.shape[0]
    s = TWO_PI * np.arange(S) / S
    h = np.arange(1, harmonics + 1)
    c, sn = np.cos(np.outer(h, s)), np.sin(np.outer(h, s))  # (H, S)
    flat = values.reshape(S, -1)
    rows = [flat.mean(axis=0)]
    for k in range(harmonics):
        rows.append((2.0 / S) * (c[k] @ flat))
        rows.append((2.0 / S) * (sn[k] @ flat))
    return TrigSeries(np.stack(rows).reshape((2 * harmonics + 1,) + values.shape[1:]))


def _line_inputs(orbit: Orbit, s: np.ndarray):
    """What the quasi-static lines of `orbit` (as it stands) depend on at phases s: the cable
    forces ON the load, the hooks' velocities and accelerations ((S, n, 3), NED) and the straight
    line's hook offsets from the attachments there."""
    kin = orbit.at_phase(s)
    u_ned = kin.tension_n[..., None] * (kin.q_frd @ orbit.R_ned_from_frd.T)
    offset_now = 0.0 if orbit.line is None else orbit.line.offset(s)
    straight = kin.pos_ned_m - offset_now - orbit.attachment_ned_m()
    return u_ned, kin.vel_ned_mps, kin.acc_ned_mps2, straight


def _solve_lines(orbit: Orbit, lines: LineModel, u_ned, hook_vel, hook_acc):
    # each piece moving with the chord's rigid motion about the still attachment, with its inertia:
    # this meets the simulator's settled chain to millimetres (the plain spoke misses by 0.6 m);
    # a Newton trial step far off may overflow: its residual is then not finite and it is refused
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return quasi_static_line(u_ned, np.zeros_like(u_ned), hook_vel, orbit.wind_ned_mps, lines.rest_length_m,
                                 lines.line, lines.elastic, lines.elastic_length_m, lines.density_kgpm3,
                                 velocity="chord", attach_acc_ned_mps2=np.zeros_like(u_ned), hook_acc_ned_mps2=hook_acc)


def line_states(orbit: Orbit, lines: LineModel, s: np.ndarray):
    """The quasi-static line of every carrier at phases s on `orbit` as it stands, and the
    straight line's hook offsets from the attachments there ((S, n, 3), NED)."""
    u_ned, vel, acc, straight = _line_inputs(orbit, s)
    return _solve_lines(orbit, lines, u_ned, vel, acc), straight


def _shaped(orbit: Orbit, lines: LineModel, coef: np.ndarray, hook_force=None, residual_m=float("nan")) -> Orbit:
    force = TrigSeries(np.zeros_like(coef)) if hook_force is None else hook_force
    return dataclasses.replace(orbit, line=LineShape(TrigSeries(coef), force, lines, residual_m))


def with_line_shape(orbit: Orbit, lines: LineModel, max_iterations: int = 8) -> Orbit:
    """`orbit` with every hook where its line under weight and drag ends (see the module
    docstring); the load-end forces, lengths and time law are unchanged."""
    s = TWO_PI * np.arange(SAMPLES) / SAMPLES
    nb = 2 * HARMONICS + 1
    basis = [TrigSeries(np.eye(nb))(s, d) for d in range(3)]  # d-th phase derivatives, (S, nb)
    w, dw = orbit.time_law.rate(s)[:, None], orbit.time_law.rate_deriv(s)[:, None]
    # a change dc of the offsets' series moves the hooks' velocity by w dc' and acceleration by
    # w^2 dc'' + w dw dc' (d/dt = w d/ds)
    b_vel, b_acc = w * basis[1], w * w * basis[2] + w * dw * basis[1]

    def evaluate(coef):
        u_ned, vel, acc, straight = _line_inputs(_shaped(orbit, lines, coef), s)
        qs = _solve_lines(orbit, lines, u_ned, vel, acc)
        r = qs.hook_offset_ned_m - straight - TrigSeries(coef)(s)  # (S, n, 3): the line's offset minus the plan's
        return float(np.abs(r).max()), r, qs, (u_ned, vel, acc)

    def newton_step(r, qs, u_ned, vel, acc):
        # each hook's offset depends on its own velocity and acceleration at that phase (the load-end
        # force is the plan's): the local Jacobians by differences (6 line solves), then through the
        # series' time derivatives one least-squares system per carrier
        jac_v, jac_a = np.zeros(r.shape + (3,)), np.zeros(r.shape + (3,))
        for j in range(3):
            d = np.zeros(3)
            d[j] = JACOBIAN_STEP
            jac_v[..., j] = _solve_lines(orbit, lines, u_ned, vel + d, acc).hook_offset_ned_m - qs.hook_offset_ned_m
            jac_a[..., j] = _solve_lines(orbit, lines, u_ned, vel, acc + d).hook_offset_ned_m - qs.hook_offset_ned_m
        jac_v, jac_a = jac_v / JACOBIAN_STEP, jac_a / JACOBIAN_STEP
        step = np.empty((nb, orbit.n, 3))
        for i in range(orbit.n):
            M = (np.einsum("saj,sk->sakj", jac_v[:, i], b_vel) + np.einsum("saj,sk->sakj", jac_a[:, i], b_acc)
                 - np.einsum("aj,sk->sakj", np.eye(3), basis[0]))
            step[:, i] = np.linalg.lstsq(M.reshape(SAMPLES * 3, nb * 3), -r[:, i].ravel(), rcond=None)[0].reshape(nb, 3)
        return step

    coef = np.zeros((nb, orbit.n, 3))
    residual, r, qs, inputs = evaluate(coef)
    if not np.isfinite(residual):
        raise ValueError("the lines' quasi-static shape has no finite solution on this orbit (a tension reaches zero)")
    for _ in range(max_iterations):
        if residual < TOL_M:
            break
        step = newton_step(r, qs, *inputs)
        for frac in (1.0, 0.5, 0.25, 0.125):  # backtracking; a step that gains under 1 % means the
            trial = evaluate(coef + frac * step)  # truncated harmonics are all that is left
            if np.isfinite(trial[0]) and trial[0] < 0.99 * residual:
                break
        else:
            break
        coef = coef + frac * step
        residual, r, qs, inputs = trial
    return _shaped(orbit, lines, coef, fit_series(qs.hook_force_ned_n), residual)


def with_line_offsets(orbit: Orbit, lines: LineModel, offset_coef: np.ndarray) -> Orbit:
    """`orbit` with its hooks moved by the given offsets' series (with_line_shape's solution, as a
    plan file keeps it): the lines solved once at the fit's phases for the hook forces and the
    residual, where with_line_shape solves them some fifteen times. The same coefficients give
    the same orbit as with_line_shape did, bit for bit."""
    coef = np.asarray(offset_coef, float)
    s = TWO_PI * np.arange(SAMPLES) / SAMPLES
    u_ned, vel, acc, straight = _line_inputs(_shaped(orbit, lines, coef), s)
    qs = _solve_lines(orbit, lines, u_ned, vel, acc)
    residual = float(np.abs(qs.hook_offset_ned_m - straight - TrigSeries(coef)(s)).max())
    return _shaped(orbit, lines, coef, fit_series(qs.hook_force_ned_n), residual)


class PlannedPull:
    """pull(t) -> every carrier's planned line pull at time t, (n, 3) NED, N: the force ON each
    carrier the plan expects (a loaded line's from its shape, a straight one's -T q). What a
    companion holding the plan tells its autopilot: the direction of a load cell's reading
    (a loaded line pulls along its tangent, up to 20 degrees off the chord to the load on the
    shipped missions' lines), and the whole force where no load cell is fitted. The last time's
    answer is kept, so the team's carriers asking at one instant cost one evaluation."""

    def __init__(self, orbit: Orbit):
        self.orbit = orbit
        self._t: float | None = None
        self._f = np.zeros((orbit.n, 3))

    def __call__(self, t_s: float) -> np.ndarray:
        if t_s != self._t:  # an Orbit's, or a route's (planner.route), pull_ned_n
            self._f, self._t = self.orbit.pull_ned_n(t_s), t_s
        return self._f

    def of(self, i: int):
        """Carrier i's planned pull, t -> (3,) NED, N."""
        return lambda t_s: self(t_s)[i]
