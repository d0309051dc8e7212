"""The MAVLink layer: the only place MAVLink units and messages appear.

bridge.py: the simulation side, one MAVLink 2 vehicle per carrier (what it sends: telemetry.py, its
setpoints: setpoints.py, its commands: commands.py); load_link.py: the load's publisher and sensor node;
streamer.py: the planner side, streaming SET_POSITION_TARGET_* to any MAVLink vehicles.
"""
