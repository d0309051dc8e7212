"""Carriers behind one interface (base.Carrier): the paper's ideal point mass and JSBSim aircraft."""

from .base import Carrier, CarrierState, Setpoint

__all__ = ["Carrier", "CarrierState", "Setpoint"]
