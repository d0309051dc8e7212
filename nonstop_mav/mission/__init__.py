"""Mission files (YAML): parsing and validation into a frozen Mission.

Every problem in a file is reported as one line naming the key path and the reason
(`load.mass_kg: must be > 0, got -2`); all of them are collected before raising one
InputError, so a user fixes a file in one pass.

config: the dataclasses and the defaults; reader: walking the YAML tree and collecting the
problems; bodies (load, cables, aircraft), world (world, wind, sensors, model error, air) and
operation (design, flight, route): each section's parser; parse: load_mission, parse_mission.
"""

from .config import (BANK_DEG_PER_SIGMA, DEFAULT_ELASTIC, DEFAULT_LINE, DEFAULT_TURBULENCE, GUST_SIGMAS, LOAD_DRAG_AREA_2KG_M2,
                     MAX_TEAM, METHODS, REST_LENGTHS, SENSOR_PRESETS, STALL_MARGIN, UPDRAFT_SIGMAS, WORLDS, AircraftConfig,
                     AirspeedLimit, CableConfig, DesignConfig, FailsafeSpec, FlightConfig, LoadConfig, Mission, RouteConfig, RouteLeg, SafetySpec,
                     TrackingBudget, air_sigma_u_mps, air_sigmas_mps, default_drag_area_m2, planning_height_m)
from .parse import in_world, load_mission, parse_mission, planning_source

__all__ = ["BANK_DEG_PER_SIGMA", "DEFAULT_ELASTIC", "DEFAULT_LINE", "DEFAULT_TURBULENCE", "GUST_SIGMAS", "LOAD_DRAG_AREA_2KG_M2",
           "MAX_TEAM", "METHODS", "REST_LENGTHS", "SENSOR_PRESETS", "STALL_MARGIN", "UPDRAFT_SIGMAS", "WORLDS", "AircraftConfig", "AirspeedLimit",
           "CableConfig", "DesignConfig", "FailsafeSpec", "FlightConfig", "LoadConfig", "Mission", "RouteConfig", "RouteLeg",
           "SafetySpec", "TrackingBudget", "air_sigma_u_mps", "air_sigmas_mps", "default_drag_area_m2", "in_world", "load_mission", "parse_mission",
           "planning_height_m", "planning_source"]
