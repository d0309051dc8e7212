"""Carrier kinematics: the one source of truth shared by designer, checks, streamer and simulator.

A team orbit is the cable forces on the load as a function of the shared phase s,
u_i(s) = T_i(s) q_i(s) (load frame, N), the cable lengths, and a time law s(t). Carrier i's
tow hook sits at

    p_i = p_load + R (b_i + l_i(s) q_i(s)),      l_i(s) = L0_i + T_i(s) / k   (stretched cable)

so that a spring-damper cable with rest length L0_i carries exactly the planned tension (the
paper's own planner ignores the stretch, l_i = L0_i; Orbit.stretch_planned says which). All
derivatives are exact: u is a trigonometric series, the time law is dt/ds = tau(s) > 0, so
v = dp/ds w and a = d2p/ds2 w^2 + dp/ds w dw/ds with w = ds/dt = 1/tau.

From those: airspeed (air-relative, steady wind), flight-path angle, along-track acceleration
and the bank a coordinated turn needs. The bank uses the full force balance of the carrier:
lift (plus thrust minus drag, along the velocity) must supply m (a - g) + T q, the cable
pulling the carrier towards the load with -T q. With no cable this is tan(phi) = a_lat / g.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..paper.periodic import TWO_PI, TrigSeries
from ..physics.cable import CableSpec, stretched_length_m
from ..physics.constants import GRAVITY_MPS2
from ..physics.rotations import cross

DOWN = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True, eq=False)
class TimeLaw:
    """The shared time law: dt/ds = tau(s) > 0 (seconds per radian of phase).

    tau is a scalar TrigSeries; its mean tau_0 sets the period 2 pi tau_0, its harmonics slow
    down or speed up the whole team at some phases. t(0) = 0.
    """

    tau: TrigSeries

    @staticmethod
    def uniform(period_s: float) -> "TimeLaw":
        return TimeLaw(TrigSeries(np.array([period_s / TWO_PI])))

    @property
    def period_s(self) -> float:
        return float(TWO_PI * self.tau.coef[0])

    def rate(self, s: np.ndarray) -> np.ndarray:
        """w = ds/dt (rad/s)."""
        return 1.0 / self.tau(s)

    def rate_deriv(self, s: np.ndarray) -> np.ndarray:
        """dw/ds (1/s), so that dw/dt = w dw/ds."""
        tau = self.tau(s)
        return -self.tau(s, 1) / tau**2

    def time_of_phase(self, s: np.ndarray) -> np.ndarray:
        """t(s) = integral_0^s tau, exact (s unwrapped: s = 2 pi gives one period)."""
        s = np.asarray(s, float)
        c = self.tau.coef
        t = c[0] * s
        for m in range(1, self.tau.harmonics + 1):
            a, b = c[2 * m - 1], c[2 * m]
            t = t + (a * np.sin(m * s) - b * (np.cos(m * s) - 1.0)) / m
        return t

    def phase_of_time(self, t: np.ndarray) -> np.ndarray:
        """s(t), the inverse of time_of_phase (unwrapped), by Newton's method on a monotone map."""
        t = np.asarray(t, float)
        P = self.period_s
        turns = np.floor(t / P)
        tr = t - turns * P
        s = TWO_PI * tr / P
        # Each phase stops on its own step, not on the block's largest: a tick's phase (and so
        # the streamer's setpoint) is then the same bits whichever ticks it is evaluated with.
        # Whole arrays every round (numpy's SIMD loops then see the same lengths as before).
        live = np.ones(s.shape, bool)
        for _ in range(50):
            step = (self.time_of_phase(s) - tr) / self.tau(s)
            s = np.where(live, s - step, s)
            live &= np.abs(step) >= 1e-14
            if not live.any():
                break
        return s + TWO_PI * turns


@dataclass(frozen=True)
class TeamKinematics:
    """Every carrier at phases s: arrays (..., n) or (..., n, 3), SI, NED unless named otherwise.

    tension_n: planned cable tension; q_frd: unit cable direction (load frame, attachment to
    carrier); cable_length_m: stretched length; pos/vel/acc_ned: tow hook over ground;
    air_vel_ned_mps, airspeed_mps: air-relative; bank_rad: positive right wing down;
    flight_path_rad: climb positive (air-relative); along_track_acc_mps2: dV/dt of airspeed;
    thrust_accel_mps2: (thrust - drag) / m the propeller must supply along the air velocity,
    a_t + g sin(gamma) + (T / m) q . v_hat (negative: the aircraft must brake);
    load_factor: lift over weight (g units); hook_tension_n: the tension where the line meets
    the carrier (the load end's tension_n plus the line's weight and drag; equal to it for a
    straight massless line).
    """

    tension_n: np.ndarray
    q_frd: np.ndarray
    cable_length_m: np.ndarray
    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    acc_ned_mps2: np.ndarray
    air_vel_ned_mps: np.ndarray
    airspeed_mps: np.ndarray
    bank_rad: np.ndarray
    flight_path_rad: np.ndarray
    along_track_acc_mps2: np.ndarray
    thrust_accel_mps2: np.ndarray
    load_factor: np.ndarray
    hook_tension_n: np.ndarray


def team_kinematics(
    u: np.ndarray,
    du: np.ndarray,
    ddu: np.ndarray,
    b_frd_m: np.ndarray,
    length_m: np.ndarray,
    stretch_stiffness_n_per_m: float | None,
    rate: np.ndarray,
    rate_deriv: np.ndarray,
    load_pos_ned_m: np.ndarray,
    R_ned_from_frd: np.ndarray,
    wind_ned_mps: np.ndarray,
    carrier_mass_kg: float,
    line_offset: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    hook_force_ned_n: np.ndarray | None = None,
    load_vel_ned_mps: np.ndarray | None = None,
    load_acc_ned_mps2: np.ndarray | None = None,
) -> TeamKinematics:
    """Kinematics from cable forces u (..., n, 3) and their phase derivatives du, ddu.

    length_m: unstretched cable lengths; stretch_stiffness_n_per_m: the stiffness whose stretch
    T / k the hooks are placed at, or None to place them at length_m (the paper's planner).
    rate, rate_deriv: w = ds/dt and dw/ds with shape (...,). Leading axes broadcast, so the
    designer evaluates many candidate orbits in one call.
    line_offset: for lines with weight and drag, where the hook sits off the straight line
    (NED, m) and its first two phase derivatives, each (..., n, 3); hook_force_ned_n: the
    force the line then exerts ON each carrier (..., n, 3). None: straight massless lines.
    load_vel_ned_mps, load_acc_ned_mps2: the load's own motion over ground (..., 1, 3) when it is
    carried (planner.route); None: held still.
    """
    T = np.linalg.norm(u, axis=-1)
    q = u / T[..., None]
    dT = np.sum(q * du, axis=-1)
    ddT = (np.sum(du * du, axis=-1) + np.sum(u * ddu, axis=-1) - dT**2) / T
    dq = (du - q * dT[..., None]) / T[..., None]
    ddq = (ddu - q * ddT[..., None] - 2.0 * dq * dT[..., None]) / T[..., None]

    if stretch_stiffness_n_per_m is None:
        ell, dell, ddell = np.broadcast_to(length_m, T.shape), 0.0, 0.0
    else:
        ell = stretched_length_m(T, length_m, stretch_stiffness_n_per_m)
        dell = dT / stretch_stiffness_n_per_m
        ddell = ddT / stretch_stiffness_n_per_m
    ell_ = np.asarray(ell)[..., None]
    dp_frd = np.asarray(dell)[..., None] * q + ell_ * dq
    ddp_frd = np.asarray(ddell)[..., None] * q + 2.0 * np.asarray(dell)[..., None] * dq + ell_ * ddq

    R = np.asarray(R_ned_from_frd)
    pos = load_pos_ned_m + (b_frd_m + ell_ * q) @ R.T
    w = np.asarray(rate)[..., None, None]
    dw = np.asarray(rate_deriv)[..., None, None]
    vel = (dp_frd @ R.T) * w
    acc = (ddp_frd @ R.T) * w**2 + (dp_frd @ R.T) * (w * dw)
    if line_offset is not None:
        d0, d1, d2 = line_offset
        pos = pos + d0
        vel = vel + d1 * w
        acc = acc + d2 * w**2 + d1 * (w * dw)
    if load_vel_ned_mps is not None:
        vel = vel + load_vel_ned_mps
    if load_acc_ned_mps2 is not None:
        acc = acc + load_acc_ned_mps2

    air = vel - wind_ned_mps
    V = np.linalg.norm(air, axis=-1)
    vhat = air / V[..., None]
    gamma = np.arcsin(np.clip(-vhat[..., 2], -1.0, 1.0))
    along = np.sum(acc * vhat, axis=-1)

    # Specific force the wing must supply (thrust along v aside): a - g - F_hook / m, the
    # straight line pulling the carrier with F_hook = -T q_ned.
    if hook_force_ned_n is None:
        spec = acc - GRAVITY_MPS2 * DOWN + (T / carrier_mass_kg)[..., None] * (q @ R.T)
        T_hook = T
    else:
        spec = acc - GRAVITY_MPS2 * DOWN - hook_force_ned_n / carrier_mass_kg
        T_hook = np.linalg.norm(hook_force_ned_n, axis=-1)
    thrust = np.sum(spec * vhat, axis=-1)  # the along-velocity part of the same force balance
    e_right = cross(DOWN, vhat)
    e_right /= np.linalg.norm(e_right, axis=-1, keepdims=True)
    e_up = cross(e_right, vhat)
    lift_right = np.sum(spec * e_right, axis=-1)
    lift_up = np.sum(spec * e_up, axis=-1)
    bank = np.arctan2(lift_right, lift_up)
    nz = np.hypot(lift_right, lift_up) / GRAVITY_MPS2

    return TeamKinematics(
        tension_n=T, q_frd=q, cable_length_m=np.broadcast_to(ell, T.shape), pos_ned_m=pos, vel_ned_mps=vel,
        acc_ned_mps2=acc, air_vel_ned_mps=air, airspeed_mps=V, bank_rad=bank, flight_path_rad=gamma,
        along_track_acc_mps2=along, thrust_accel_mps2=thrust, load_factor=nz, hook_tension_n=T_hook,
    )


@dataclass(frozen=True, eq=False)
class LineShape:
    """Where lines with weight and drag put each hook, as periodic functions of the phase:
    offset (n, 3) NED, m: the hook's position minus where a straight line of the same load-end
    force and stretch would put it; hook_force (n, 3) NED, N: the force the line exerts ON the
    carrier (the load end's force plus the line's weight and drag); lines: the physical lines
    flown (physics.line.LineModel); residual_m: how far the offsets are from consistent with
    the hook velocities they imply (the largest gap at the fit's phases, m). Built by
    planner.lines.with_line_shape."""

    offset: TrigSeries
    hook_force: TrigSeries
    lines: object
    residual_m: float


@dataclass(frozen=True, eq=False)
class Orbit:
    """A team orbit: everything needed to place every carrier at any time.

    b_frd_m (n, 3): attachments; force: TrigSeries of (n, 3) cable forces on the load in its
    frame (N); length_m (n,): the unstretched cable lengths the plan is built on; cables: the
    physical lines flown (rest lengths, stiffness, damping: the one place the cable stiffness
    of a plan lives); stretch_planned: the hooks sit at length_m + T / k (True, so each line
    carries exactly the planned tension) or at length_m (False: the paper's planner, whose
    lines then stretch and lower the load); time_law: shared s(t); load_pos_ned_m,
    R_ned_from_frd: held load pose; wind_ned_mps: steady wind; carrier_mass_kg: for the bank's
    force balance; line: the lines' own shape under weight and drag (None: straight massless
    lines, the laboratory world).
    """

    b_frd_m: np.ndarray
    force: TrigSeries
    length_m: np.ndarray
    cables: CableSpec
    stretch_planned: bool
    time_law: TimeLaw
    load_pos_ned_m: np.ndarray
    R_ned_from_frd: np.ndarray
    wind_ned_mps: np.ndarray
    carrier_mass_kg: float
    line: LineShape | None = None

    @property
    def n(self) -> int:
        return self.b_frd_m.shape[0]

    @property
    def period_s(self) -> float:
        return self.time_law.period_s

    @property
    def stretch_stiffness_n_per_m(self) -> float | None:
        """The stiffness the hook placement accounts for (None: stretch ignored)."""
        return self.cables.stiffness_n_per_m if self.stretch_planned else None

    def at_phase(self, s: np.ndarray) -> TeamKinematics:
        s = np.asarray(s, float)
        ln = self.line
        offset = None if ln is None else (ln.offset(s), ln.offset(s, 1), ln.offset(s, 2))
        return team_kinematics(
            self.force(s), self.force(s, 1), self.force(s, 2), self.b_frd_m, self.length_m,
            self.stretch_stiffness_n_per_m, self.time_law.rate(s), self.time_law.rate_deriv(s),
            self.load_pos_ned_m, self.R_ned_from_frd, self.wind_ned_mps, self.carrier_mass_kg,
            offset, None if ln is None else ln.hook_force(s),
        )

    def at_time(self, t_s: np.ndarray) -> TeamKinematics:
        return self.at_phase(self.time_law.phase_of_time(t_s))

    def targets(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Hook targets at times t_s (T,): (pos_ned_m, vel_ned_mps, acc_ned_mps2), each (T, n, 3).

        This is the TargetSource the streamer and the in-process fleet fly.
        """
        k = self.at_time(np.asarray(t_s, float))
        return k.pos_ned_m, k.vel_ned_mps, k.acc_ned_mps2

    def pull_at_phase(self, s: np.ndarray) -> np.ndarray:
        """The lines' planned pull ON each carrier at phases s (..., n, 3), NED, N: a loaded line's
        from its shape, a straight massless one's minus the force it puts on the load (-T q)."""
        return self.line.hook_force(s) if self.line is not None else -(self.force(s) @ self.R_ned_from_frd.T)

    def pull_ned_n(self, t_s: float) -> np.ndarray:
        """pull_at_phase at time t_s: (n, 3)."""
        return self.pull_at_phase(self.time_law.phase_of_time(np.array([float(t_s)])))[0]

    def attachment_ned_m(self) -> np.ndarray:
        """World positions (n, 3) of the attachment points with the load at its held pose."""
        return self.load_pos_ned_m + self.b_frd_m @ self.R_ned_from_frd.T


def pairwise_distance(pos_ned_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distances between every pair of carriers: (d (..., P), i (P,), j (P,)) with i < j."""
    n = pos_ned_m.shape[-2]
    i, j = np.triu_indices(n, 1)
    d = np.linalg.norm(pos_ned_m[..., i, :] - pos_ned_m[..., j, :], axis=-1)
    return d, i, j
