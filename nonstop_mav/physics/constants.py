"""Physical constants (SI)."""

GRAVITY_MPS2 = 9.80665
"""Standard gravity (m/s^2)."""

AIR_DENSITY_SEA_LEVEL_KGPM3 = 1.225
"""ISA air density at sea level (kg/m^3)."""
