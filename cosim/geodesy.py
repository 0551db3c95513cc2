"""Flat-earth conversion between latitude/longitude and a local NED frame at a home point (m, deg), and
headings in that frame drawn without jumps (`continuous_heading_deg`).

A spherical earth of radius 6 371 km; good to centimetres over the few kilometres of a flight.
`LocalFrame` holds a home point's factors, so a conversion per tick is a few float operations.
"""

import math

import numpy as np

from cosim.compiled import jit

EARTH_RADIUS_M = 6_371_000.0
RAD_PER_DEG = math.pi / 180.0
DEG_PER_RAD = 180.0 / math.pi


class LocalFrame:
    """The NED frame at `home_lat_deg`, `home_lon_deg` (sea level)."""

    def __init__(self, home_lat_deg: float, home_lon_deg: float) -> None:
        self.home_lat_deg, self.home_lon_deg = float(home_lat_deg), float(home_lon_deg)
        self._cos_home = math.cos(self.home_lat_deg * RAD_PER_DEG)

    @property
    def cos_home(self) -> float:
        """cos(home latitude), the east scale that `local_ned` takes."""
        return self._cos_home

    def ned(self, lat_deg: float, lon_deg: float, altitude_m: float) -> tuple[float, float, float]:
        """`(north_m, east_m, down_m)` of a point (down = -altitude)."""
        return local_ned(lat_deg, lon_deg, altitude_m, self.home_lat_deg, self.home_lon_deg, self._cos_home)

    def geodetic(self, north_m: float, east_m: float) -> tuple[float, float]:
        """`(lat_deg, lon_deg)` of a point `north_m`, `east_m` from home."""
        return (self.home_lat_deg + north_m / EARTH_RADIUS_M * DEG_PER_RAD,
                self.home_lon_deg + east_m / (EARTH_RADIUS_M * self._cos_home) * DEG_PER_RAD)


@jit
def local_ned(lat_deg, lon_deg, altitude_m, home_lat_deg, home_lon_deg, cos_home):
    """`LocalFrame.ned` as a compiled function of the frame's numbers (for the plants' compiled telemetry)."""
    north = (lat_deg - home_lat_deg) * RAD_PER_DEG * EARTH_RADIUS_M
    east = (lon_deg - home_lon_deg) * RAD_PER_DEG * EARTH_RADIUS_M * cos_home
    return north, east, -altitude_m


def continuous_heading_deg(yaw_rad: np.ndarray, previous_deg: float | None = None) -> np.ndarray:
    """Headings in degrees (0 = north, clockwise) without the jumps at 0/360: unwrapped, and shifted by whole
    turns so that the first lies within 180 deg of `previous_deg` (the last heading of an earlier batch),
    or of 0 when there is none."""
    heading = np.degrees(np.unwrap(np.asarray(yaw_rad, dtype=float)))
    if heading.size == 0:
        return heading
    target = 0.0 if previous_deg is None else previous_deg
    return heading - 360.0 * np.round((heading[0] - target) / 360.0)
