"""nonstop-mav: cooperative fixed-wing UAV teams holding a cable-suspended load still."""

__version__ = "0.1.0"
