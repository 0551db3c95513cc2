"""Flat-earth conversion between latitude/longitude and a local NED frame at a home point (m, deg), and
headings in that frame drawn without jumps (`continuous_heading_deg`).

A spherical earth of radius 6 371 km; good to centimetres over the few kilometres of a flight.
"""

import numpy as np

EARTH_RADIUS_M = 6_371_000.0


def ned_from_geodetic(home_lat_deg: float, home_lon_deg: float, lat_deg: float, lon_deg: float,
                      altitude_m: float) -> tuple[float, float, float]:
    """`(north_m, east_m, down_m)` of a point relative to home at sea level (down = -altitude)."""
    north = np.radians(lat_deg - home_lat_deg) * EARTH_RADIUS_M
    east = np.radians(lon_deg - home_lon_deg) * EARTH_RADIUS_M * np.cos(np.radians(home_lat_deg))
    return float(north), float(east), -altitude_m


def geodetic_from_ned(home_lat_deg: float, home_lon_deg: float, north_m: float,
                      east_m: float) -> tuple[float, float]:
    """`(lat_deg, lon_deg)` of a point `north_m`, `east_m` from home."""
    lat = home_lat_deg + np.degrees(north_m / EARTH_RADIUS_M)
    lon = home_lon_deg + np.degrees(east_m / (EARTH_RADIUS_M * np.cos(np.radians(home_lat_deg))))
    return float(lat), float(lon)



def continuous_heading_deg(yaw_rad: np.ndarray, previous_deg: float | None = None) -> np.ndarray:
    """Headings in degrees (0 = north, clockwise) without the jumps at 0/360: unwrapped, and shifted by whole
    turns so that the first lies within 180 deg of `previous_deg` (the last heading of an earlier batch),
    or of 0 when there is none."""
    heading = np.degrees(np.unwrap(np.asarray(yaw_rad, dtype=float)))
    if heading.size == 0:
        return heading
    target = 0.0 if previous_deg is None else previous_deg
    return heading - 360.0 * np.round((heading[0] - target) / 360.0)
