"""Physics shared by every part: constants, rotations, WGS-84 geodesy, the cable law.

The lowest layer of nonstop_mav: pure functions and small dataclasses on SI quantities, with no
imports from the rest of the package. Everything that needs gravity, a rotation, a geodetic
conversion or a cable tension takes it from here, so each has one definition.
"""
