"""Flat-earth conversion between latitude/longitude and a local NED frame at a home point (m, deg).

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
