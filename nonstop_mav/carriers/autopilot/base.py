"""The interface between a carrier and its flight controller, and a template for writing one.

A controller is handed targets (SET_POSITION_TARGET semantics, any field may be missing) and,
at its control rate, a Measurement; it answers with normalised surface and throttle Commands.
The JSBSim carrier takes any Controller through its controller factory, so another autopilot
plugs in without editing the carrier:

    class MyController(Controller):
        def __init__(self, airframe, figures): ...
        @property
        def mode(self): return "OFFBOARD"
        def set_setpoint(self, time_s, pos_ned_m=None, vel_ned_mps=None, acc_ned_mps2=None, arrival_time_s=None): ...
        def update(self, meas): return Commands(aileron, elevator, rudder, throttle)

    JSBSimCarrier(controller_factory=MyController)

Conventions: NED, body FRD, SI. Commands are JSBSim-style normalised: aileron > 0 rolls right,
elevator > 0 is trailing edge down (nose down), rudder > 0 yaws right, throttle in [0, 1].
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple


class Measurement(NamedTuple):
    """The controller's inputs (an estimator's output on a real aircraft; truth in simulation).

    hook_pos_ned_m, hook_vel_ned_mps: the tow hook; vel_ned_mps: CG over ground; rpy_rad,
    pqr_rps: attitude (3-2-1) and body rates (FRD); airspeed_mps (true), qbar_pa (dynamic
    pressure, what the pitot measures), alpha_rad, beta_rad; wind_ned_mps: wind estimate;
    hook_force_ned_n: the cable force on the carrier (load cell); accel_ned_mps2: the CG's
    acceleration over ground as the accelerometer measures it (its specific force turned to NED,
    plus gravity; None: not measured, and a controller must do without).
    """

    time_s: float
    hook_pos_ned_m: tuple[float, float, float]
    hook_vel_ned_mps: tuple[float, float, float]
    vel_ned_mps: tuple[float, float, float]
    rpy_rad: tuple[float, float, float]
    pqr_rps: tuple[float, float, float]
    airspeed_mps: float
    qbar_pa: float
    alpha_rad: float
    beta_rad: float
    wind_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    hook_force_ned_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_ned_mps2: tuple[float, float, float] | None = None


class Commands(NamedTuple):
    """Normalised surface and throttle commands (JSBSim conventions, see module docstring)."""

    aileron: float
    elevator: float
    rudder: float
    throttle: float


class Controller(ABC):
    """A carrier's flight controller (see the module docstring)."""

    @property
    @abstractmethod
    def mode(self) -> str:
        """The flight mode: "OFFBOARD" while it follows targets, "LOITER" after losing them, ..."""

    @abstractmethod
    def set_setpoint(self, time_s: float, pos_ned_m=None, vel_ned_mps=None, acc_ned_mps2=None,
                     arrival_time_s: float | None = None) -> None:
        """A new target valid at time_s; any field may be None (MAVLink type_mask).
        arrival_time_s: when it was received (defaults to time_s)."""

    def set_attitude_target(self, time_s: float, roll_rad: float, pitch_rad: float, throttle: float,
                            arrival_time_s: float | None = None) -> None:
        """An attitude target (rad, 3-2-1 Euler; throttle 0..1), for controllers that take one
        (ArduPlane GUIDED's SET_ATTITUDE_TARGET); default: not supported."""
        raise NotImplementedError(f"{type(self).__name__} takes no attitude targets")

    @abstractmethod
    def update(self, meas: Measurement) -> Commands:
        """One control step: the commands for the measured state."""

    def preload(self, commands: Commands, meas: Measurement) -> None:
        """Start from a trimmed state: make the next update(meas) return `commands` (default:
        nothing to set)."""

    @property
    def target_pos_ned_m(self) -> tuple[float, float, float] | None:
        """The position the last update tracked (for logs; None if not known)."""
        return None
