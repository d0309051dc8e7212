"""Fleets: the carriers of a team behind one interface, however they are hosted.

The simulation loop (sim.loop.simulate) only talks to a Fleet: reset every carrier into its
planned state, then step them all with the cable forces held over the step and get their
states back. LocalFleet flies in-process carriers straight from a TargetSource (the plan);
flight.host.MavlinkFleet puts a MAVLink bridge in front of each carrier and flies whatever
setpoints arrive over UDP.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..carriers.base import Carrier, CarrierState, Setpoint, TargetSource


class Fleet(Protocol):
    """n carriers stepped together at dt_s (s)."""

    dt_s: float

    @property
    def n(self) -> int: ...

    def reset(self, pos_ned_m: np.ndarray, vel_ned_mps: np.ndarray, acc_ned_mps2: np.ndarray,
              hook_force_ned_n: np.ndarray, time_s: float) -> list[CarrierState]:
        """Every carrier at its hook state (n, 3 arrays), flying the given acceleration against
        the given cable force (the force ON the carrier, N, NED)."""
        ...

    def step(self, time_s: float, hook_force_ned_n: np.ndarray) -> list[CarrierState]:
        """Advance every carrier from time_s by dt_s with the cable forces (n, 3) held."""
        ...


class LocalFleet:
    """In-process carriers that get a setpoint from `targets` at the start of every step (or
    none, targets None: they keep what they were reset to)."""

    BLOCK = 256  # steps of targets evaluated at once: the plan is cheap on arrays, dear per call

    def __init__(self, carriers: list[Carrier], targets: TargetSource | None = None):
        dts = {c.dt_s for c in carriers}
        if len(dts) != 1:
            raise ValueError(f"all carriers must share one step, got {sorted(dts)}")
        self.carriers = carriers
        self.dt_s = dts.pop()
        self.targets = targets
        self._block: tuple[float, tuple[np.ndarray, ...]] | None = None

    @property
    def n(self) -> int:
        return len(self.carriers)

    def reset(self, pos_ned_m, vel_ned_mps, acc_ned_mps2, hook_force_ned_n, time_s: float) -> list[CarrierState]:
        self._block = None
        return [c.reset(pos_ned_m[i], vel_ned_mps[i], acc_ned_mps2[i], hook_force_ned_n[i], time_s) for i, c in enumerate(self.carriers)]

    def _targets_at(self, time_s: float):
        """(pos, vel, acc) (n, 3) each at time_s, from a block evaluated on the step grid."""
        if self._block is not None:
            t0, arrays = self._block
            k = int(round((time_s - t0) / self.dt_s))
            if 0 <= k < self.BLOCK and abs(t0 + k * self.dt_s - time_s) < 1e-9:
                return [a[k] for a in arrays]
        arrays = self.targets.targets(time_s + self.dt_s * np.arange(self.BLOCK))
        self._block = (time_s, arrays)
        return [a[0] for a in arrays]

    def step(self, time_s: float, hook_force_ned_n: np.ndarray) -> list[CarrierState]:
        if self.targets is not None:
            pos, vel, acc = self._targets_at(time_s)
            for i, c in enumerate(self.carriers):
                c.set_setpoint(Setpoint(time_s, pos[i], vel[i], acc[i]))
        return [c.step(hook_force_ned_n[i]) for i, c in enumerate(self.carriers)]
