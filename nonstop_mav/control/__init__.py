"""Feedback above the carriers' own autopilots: the team's load controller (load.py), which
corrects the planned hooks from the load's measured pose."""
