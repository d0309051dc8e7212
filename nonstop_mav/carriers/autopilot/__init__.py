"""Flight controllers of the carriers: the interface (base), the airframe model and its
point-mass inversion (airframe), and the project's fixed-wing autopilot (fixed_wing)."""
