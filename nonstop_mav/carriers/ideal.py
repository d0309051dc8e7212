"""The paper's ideal carrier (section V), a perfect tracker and a fixed anchor, behind the
Carrier interface.

IdealCarrier: a gravity-compensated point mass M driven by the paper's tracking controller,
the cable force left uncompensated (a disturbance the controller rejects):

    M p'' = -f + K1 e + K2 e' + K3 integral(e),    e = p_d - p.

The paper prints "K1 e' + K2 e" but gives the gains' units as K1 = 500 kg/s^2, K2 = 10 kg/s,
K3 = 20 kg/s^3: only K1 on e, K2 on e' and K3 on the integral make N of each term, and only
that reading tracks (the printed one has a 50 s pole and could not hold the load to 2 cm).
"""

from __future__ import annotations

import numpy as np

from .base import Carrier, CarrierState, Setpoint


class IdealCarrier(Carrier):
    """Point mass under the paper's PID-like law, stepped by backward Euler at dt_s.

    The law is stiff (K2 / M = 1000 1/s, K1 / M = 5e4 1/s^2): an explicit step needs
    dt < 2 ms to stay stable, the implicit one is stable at any dt, so dt is set by accuracy.
    """

    def __init__(self, dt_s: float = 5e-4, mass_kg: float = 0.01, k1: float = 500.0, k2: float = 10.0, k3: float = 20.0):
        self.dt_s = dt_s
        self.M, self.k1, self.k2, self.k3 = mass_kg, k1, k2, k3
        self._target = None
        self._state = None

    def reset(self, pos_ned_m, vel_ned_mps, acc_ned_mps2, hook_force_ned_n, time_s: float = 0.0) -> CarrierState:
        self.t = float(time_s)
        self.p = np.array(pos_ned_m, float)
        self.v = np.array(vel_ned_mps, float)
        self.ie = np.zeros(3)
        self._target = Setpoint(time_s, self.p.copy(), self.v.copy(), None)
        self._state = self._make_state()
        return self._state

    def set_setpoint(self, sp: Setpoint | None) -> None:
        if sp is not None:
            self._target = sp

    def step(self, hook_force_ned_n) -> CarrierState:
        sp = self._target
        # A target refers to its own time; move it to now with its velocity (as a streamer
        # between two setpoints would).
        lead = self.t - sp.time_s
        pd = sp.pos_ned_m + (sp.vel_ned_mps * lead if sp.vel_ned_mps is not None else 0.0)
        vd = sp.vel_ned_mps if sp.vel_ned_mps is not None else np.zeros(3)
        h, M = self.dt_s, self.M
        # Backward Euler on (p, v, integral of e) with the cable force held over the step:
        # v' = v + h/M (F + K1 (pd - p - h v') + K2 (vd - v') + K3 (ie + h (pd - p - h v'))).
        e0 = pd - self.p
        rhs = self.v + (h / M) * (np.asarray(hook_force_ned_n, float) + self.k1 * e0 + self.k2 * vd
                                  + self.k3 * (self.ie + h * e0))
        self.v = rhs / (1.0 + (h / M) * (self.k2 + h * self.k1 + h * h * self.k3))
        self.p = self.p + h * self.v
        self.ie = self.ie + h * (pd - self.p)
        self.t += self.dt_s
        self._state = self._make_state()
        return self._state

    @property
    def state(self) -> CarrierState:
        return self._state

    def _make_state(self) -> CarrierState:
        return CarrierState(time_s=self.t, hook_pos_ned_m=self.p.copy(), hook_vel_ned_mps=self.v.copy(),
                            vel_ned_mps=self.v.copy(), airspeed_mps=float(np.linalg.norm(self.v)), mode="OFFBOARD")


class FixedCarrier(Carrier):
    """A hook that never moves (a test anchor)."""

    def __init__(self, dt_s: float = 1e-3):
        self.dt_s = dt_s

    def reset(self, pos_ned_m, vel_ned_mps, acc_ned_mps2, hook_force_ned_n, time_s: float = 0.0) -> CarrierState:
        self.p = np.array(pos_ned_m, float)
        self._state = self._at(float(time_s))
        return self._state

    def set_setpoint(self, sp: Setpoint | None) -> None:
        pass

    def step(self, hook_force_ned_n) -> CarrierState:
        self._state = self._at(self._state.time_s + self.dt_s)
        return self._state

    @property
    def state(self) -> CarrierState:
        return self._state

    def _at(self, t: float) -> CarrierState:
        return CarrierState(time_s=t, hook_pos_ned_m=self.p, hook_vel_ned_mps=np.zeros(3), vel_ned_mps=np.zeros(3),
                            airspeed_mps=0.0, mode="FIXED")


class KinematicCarrier(Carrier):
    """A hook that is exactly where its setpoint says (position extrapolated with velocity and
    acceleration to the current time): a perfect tracker, for isolating cable effects."""

    def __init__(self, dt_s: float = 1e-3):
        self.dt_s = dt_s

    def reset(self, pos_ned_m, vel_ned_mps, acc_ned_mps2, hook_force_ned_n, time_s: float = 0.0) -> CarrierState:
        self._sp = Setpoint(time_s, np.array(pos_ned_m, float), np.array(vel_ned_mps, float), np.array(acc_ned_mps2, float))
        self._state = self._make_state(float(time_s), self._sp.pos_ned_m, self._sp.vel_ned_mps)
        return self._state

    def set_setpoint(self, sp: Setpoint | None) -> None:
        if sp is not None:
            self._sp = sp

    def step(self, hook_force_ned_n) -> CarrierState:
        t = self._state.time_s + self.dt_s
        sp, dt = self._sp, t - self._sp.time_s
        a = sp.acc_ned_mps2 if sp.acc_ned_mps2 is not None else np.zeros(3)
        self._state = self._make_state(t, sp.pos_ned_m + sp.vel_ned_mps * dt + 0.5 * a * dt * dt, sp.vel_ned_mps + a * dt)
        return self._state

    @property
    def state(self) -> CarrierState:
        return self._state

    @staticmethod
    def _make_state(t: float, p: np.ndarray, v: np.ndarray) -> CarrierState:
        return CarrierState(time_s=t, hook_pos_ned_m=p, hook_vel_ned_mps=v, vel_ned_mps=v,
                            airspeed_mps=float(np.linalg.norm(v)), mode="KINEMATIC")
