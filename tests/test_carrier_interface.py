"""Every carrier against the Carrier interface, and a controller of one's own plugged into the
JSBSim carrier without editing it (the template in carriers/autopilot/base.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from nonstop_mav.carriers.autopilot.base import Commands, Controller, Measurement
from nonstop_mav.carriers.base import Carrier, CarrierState, Setpoint
from nonstop_mav.carriers.companion import CompanionCarrier, FailsafeConfig
from nonstop_mav.carriers.ideal import FixedCarrier, IdealCarrier, KinematicCarrier
from nonstop_mav.carriers.jsbsim_carrier import JSBSimCarrier

pytestmark = pytest.mark.usefixtures("sandbox")  # nothing may be written into the cwd

POS = np.array([0.0, 60.0, -100.0])
VEL = np.array([16.0, 0.0, 0.0])
ACC = np.array([0.0, 16.0**2 / 60.0, 0.0])  # a 60 m circle


def all_carrier_classes():
    seen, todo = [], list(Carrier.__subclasses__())
    while todo:
        c = todo.pop()
        seen.append(c)
        todo += c.__subclasses__()
    return sorted(seen, key=lambda c: c.__name__)


def test_the_known_carriers_are_all_found():
    assert {FixedCarrier, IdealCarrier, KinematicCarrier, JSBSimCarrier, CompanionCarrier} <= set(all_carrier_classes())


class StraightLine:
    """A TargetSource of one carrier flying straight through POS at VEL at t = 5 s."""

    n = 1

    def targets(self, t_s):
        t = np.asarray(t_s, float)[:, None, None]
        return POS + VEL * (t - 5.0), np.broadcast_to(VEL, t.shape[:1] + (1, 3)), np.zeros(t.shape[:1] + (1, 3))


# Carriers that wrap another one, and how to build each around an ideal carrier.
WRAPPERS = {CompanionCarrier: lambda: CompanionCarrier(IdealCarrier(), 0, StraightLine(), FailsafeConfig(), 50.0)}


@pytest.mark.parametrize("cls", all_carrier_classes(), ids=lambda c: c.__name__)
def test_every_carrier_keeps_the_interface(cls):
    car = WRAPPERS[cls]() if cls in WRAPPERS else cls()
    assert car.dt_s > 0
    st = car.reset(POS, VEL, ACC, np.array([0.0, -2.0, 3.0]), 5.0)
    assert isinstance(st, CarrierState) and st.time_s == 5.0 and car.state is st
    np.testing.assert_allclose(st.hook_pos_ned_m, POS, atol=1e-6)
    assert not any(f.name == "extra" for f in dataclasses.fields(CarrierState))  # typed fields only
    car.set_setpoint(None)  # nothing arrived: the carrier keeps flying
    car.set_setpoint(Setpoint(5.0, POS, VEL, ACC))
    for k in range(3):
        st = car.step(np.array([0.0, -2.0, 3.0]))
        assert st.time_s == pytest.approx(5.0 + (k + 1) * car.dt_s) and car.state is st
        assert st.hook_pos_ned_m.shape == (3,) and st.hook_vel_ned_mps.shape == (3,) and np.isfinite(st.airspeed_mps)
        assert isinstance(st.mode, str) and len(st.body_rates_frd_rps) == 3


class HoldTrim(Controller):
    """The simplest controller: it holds the trimmed commands it was preloaded with and counts
    its updates (what another autopilot would replace with a control law)."""

    def __init__(self, airframe, figures):
        self.commands = Commands(0.0, 0.0, 0.0, 0.0)
        self.updates = 0
        self.targets = 0

    @property
    def mode(self) -> str:
        return "HOLD"

    def set_setpoint(self, time_s, pos_ned_m=None, vel_ned_mps=None, acc_ned_mps2=None, arrival_time_s=None) -> None:
        self.targets += 1

    def preload(self, commands: Commands, meas: Measurement) -> None:
        self.commands = commands

    def update(self, meas: Measurement) -> Commands:
        self.updates += 1
        return self.commands


def test_a_controller_of_ones_own_flies_the_jsbsim_carrier():
    """Plugged in through the factory: the carrier trims, hands the controller the trim, and
    flies exactly its commands. Held trim in level flight keeps the aircraft level."""
    car = JSBSimCarrier(controller_factory=HoldTrim)
    st0 = car.reset(POS, VEL, np.zeros(3), np.zeros(3), 0.0)
    ctl = car.controller
    assert isinstance(ctl, HoldTrim) and st0.mode == "HOLD" and ctl.targets == 1  # the planned state as first target
    for _ in range(int(2.0 / car.dt_s)):
        st = car.step(np.zeros(3))
    assert ctl.updates == int(2.0 / car.dt_s)
    assert car.aircraft.get("fcs/throttle-cmd-norm") == pytest.approx(ctl.commands.throttle)
    assert car.aircraft.get("fcs/elevator-cmd-norm") == pytest.approx(ctl.commands.elevator)
    # Open loop on the trim: after 2 s (32 m flown) the height has moved 0.15 mm, the track
    # 2.4 mm sideways and the airspeed 0.16 mm/s (measured), so the trim the carrier computed is
    # what the controller flies.
    assert abs(st.hook_pos_ned_m[2] - POS[2]) < 3e-4 and abs(st.hook_pos_ned_m[1] - POS[1]) < 5e-3
    assert abs(st.airspeed_mps - 16.0) < 3e-4
