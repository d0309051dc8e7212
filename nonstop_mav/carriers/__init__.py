"""Everything that is one carrier: the Carrier interface and its state (base), the ideal,
kinematic and fixed carriers (ideal), aircraft model files and their search path (models, no
JSBSim needed), the JSBSim runtime boundary (jsbsim_aircraft), the JSBSim aircraft flown by a
pluggable controller (jsbsim_carrier, autopilot/) and the factory that builds a team (factory)."""

from .base import AeroState, Carrier, CarrierState, Setpoint, TargetSource

__all__ = ["AeroState", "Carrier", "CarrierState", "Setpoint", "TargetSource"]
