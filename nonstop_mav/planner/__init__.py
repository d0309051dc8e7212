"""The fixed-wing planner: carrier kinematics (the one source of truth shared by designer, checks,
streamer and simulator), constraints and certified margins, the held load's stiffness and
sensitivity, the design problem and the designer, plans, their report and their file.

Data flows mission -> designer -> Plan -> report / plan file / flight.
"""
