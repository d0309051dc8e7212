"""The MAVLink layer: the only place MAVLink units and messages appear.

bridge.py: the simulation side, one MAVLink 2 vehicle per carrier (and the load's publisher);
streamer.py: the planner side, streaming SET_POSITION_TARGET_* to any MAVLink vehicles.
"""
