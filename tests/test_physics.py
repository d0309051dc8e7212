"""physics/: geodetic <-> local NED round trips and rotation conventions."""

import numpy as np

from nonstop_mav.physics.geodesy import GeodeticOrigin, geodetic_to_ned, ned_to_geodetic
from nonstop_mav.physics.rotations import R_to_euler, euler_to_R


def test_ned_geodetic_round_trip_and_scale():
    o = GeodeticOrigin(47.3977, 8.5456, 488.0)
    p = np.array([[120.0, -45.0, -80.0], [0.0, 0.0, 0.0], [-3000.0, 2500.0, 10.0]])
    lat, lon, alt = ned_to_geodetic(o, p)
    np.testing.assert_allclose(geodetic_to_ned(o, lat, lon, alt), p, atol=1e-6)
    # 100 m north is about 100 / 111_200 deg of latitude at 47 deg; up is altitude.
    lat1, lon1, alt1 = ned_to_geodetic(o, np.array([100.0, 0.0, -50.0]))
    assert abs((lat1 - o.lat_deg) * 111_200 - 100.0) < 0.5
    assert abs(lon1 - o.lon_deg) < 1e-9
    assert abs(alt1 - (o.alt_m + 50.0)) < 1e-3


def test_euler_round_trip_and_axes():
    for ang in [(0.1, -0.2, 2.5), (-1.0, 0.5, -3.0), (0.0, 0.0, np.pi / 2)]:
        R = euler_to_R(*ang)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(R_to_euler(R), ang, atol=1e-12)
    # Yaw 90 deg: the nose (body x) points east.
    np.testing.assert_allclose(euler_to_R(0, 0, np.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    # Positive roll: the right wing (body y) goes down (+z in NED).
    assert (euler_to_R(0.3, 0, 0) @ [0, 1, 0])[2] > 0
