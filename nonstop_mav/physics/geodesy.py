"""WGS-84 geodesy: local NED at a geodetic origin, the world frame of every part.

Geodetic <-> NED goes through WGS-84 ECEF exactly (no flat-earth approximation), so the
positions the JSBSim boundary and the MAVLink layer exchange agree to millimetres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)


@dataclass(frozen=True)
class GeodeticOrigin:
    """The local NED origin: WGS-84 latitude and longitude (deg), altitude above MSL (m)."""

    lat_deg: float
    lon_deg: float
    alt_m: float


def geodetic_to_ecef(lat_deg, lon_deg, alt_m) -> np.ndarray:
    """WGS-84 geodetic to ECEF (m); broadcasts."""
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    sl, cl = np.sin(lat), np.cos(lat)
    Nr = WGS84_A_M / np.sqrt(1.0 - WGS84_E2 * sl * sl)
    return np.stack([(Nr + alt_m) * cl * np.cos(lon), (Nr + alt_m) * cl * np.sin(lon), (Nr * (1.0 - WGS84_E2) + alt_m) * sl], axis=-1)


def ecef_to_geodetic(xyz) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ECEF (m) to WGS-84 (lat_deg, lon_deg, alt_m), iterated to sub-millimetre."""
    xyz = np.asarray(xyz, float)
    x, y, z = xyz[..., 0], xyz[..., 1], xyz[..., 2]
    lon = np.arctan2(y, x)
    p = np.hypot(x, y)
    lat = np.arctan2(z, p * (1.0 - WGS84_E2))
    for _ in range(6):
        sl = np.sin(lat)
        Nr = WGS84_A_M / np.sqrt(1.0 - WGS84_E2 * sl * sl)
        alt = p / np.cos(lat) - Nr
        lat = np.arctan2(z, p * (1.0 - WGS84_E2 * Nr / (Nr + alt)))
    sl = np.sin(lat)
    Nr = WGS84_A_M / np.sqrt(1.0 - WGS84_E2 * sl * sl)
    alt = p / np.cos(lat) - Nr
    return np.degrees(lat), np.degrees(lon), alt


def _R_ecef_from_ned(lat_deg: float, lon_deg: float) -> np.ndarray:
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    return np.array([[-sl * co, -so, -cl * co], [-sl * so, co, -cl * so], [cl, 0.0, -sl]])


def ned_to_geodetic(origin: GeodeticOrigin, pos_ned_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local NED position (m) at origin to (lat_deg, lon_deg, alt_m above MSL)."""
    R = _R_ecef_from_ned(origin.lat_deg, origin.lon_deg)
    xyz = geodetic_to_ecef(origin.lat_deg, origin.lon_deg, origin.alt_m) + np.asarray(pos_ned_m, float) @ R.T
    return ecef_to_geodetic(xyz)


def geodetic_to_ned(origin: GeodeticOrigin, lat_deg, lon_deg, alt_m) -> np.ndarray:
    """(lat_deg, lon_deg, alt_m above MSL) to local NED position (m) at origin."""
    R = _R_ecef_from_ned(origin.lat_deg, origin.lon_deg)
    d = geodetic_to_ecef(lat_deg, lon_deg, alt_m) - geodetic_to_ecef(origin.lat_deg, origin.lon_deg, origin.alt_m)
    return d @ R


def ecef_to_ned_transform(origin: GeodeticOrigin) -> tuple[np.ndarray, np.ndarray]:
    """(origin_ecef_m, R_ned_from_ecef): pos_ned_m = R_ned_from_ecef @ (xyz_ecef_m - origin_ecef_m).

    Exact (a rigid transform), so a simulator that reports ECEF can be read in local NED with
    one matrix product per step.
    """
    return geodetic_to_ecef(origin.lat_deg, origin.lon_deg, origin.alt_m), _R_ecef_from_ned(origin.lat_deg, origin.lon_deg).T
