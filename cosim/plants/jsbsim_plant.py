"""The JSBSim stand-in as a bridge `Plant`: paper-unit perturbations in, SI outputs out.

The command sent to JSBSim is `trim.u_si + paper_to_si(u_paper)`; the limits `u_min`/`u_max` are the
adapter's absolute limits minus the trim, in paper units. Outputs `y = [q, V - V_trim, p, r]` are read at
the controller rate; all unit conversion to JSBSim's feet and knots stays in `cosim.plants.fdm`.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.geodesy import ned_from_geodetic
from cosim.observer import Tick
from cosim.plants.fdm import JSBSimFDM
from cosim.units import paper_to_si, si_to_paper


class JSBSimPlant:
    name = "jsbsim"

    def __init__(self, aircraft: str, fdm_rate_hz: float, airspeed_mps: float, altitude_m: float,
                 turbulence: str | None = None, seed: int = 0):
        self.fdm = JSBSimFDM(aircraft, fdm_rate_hz)
        self.trim = self.fdm.trim(airspeed_mps, altitude_m)
        self.fdm.set_turbulence(turbulence, seed)
        self.dt_s = self.fdm.dt_s
        self.u_min = si_to_paper(self.fdm.U_MIN_SI - self.trim.u_si)
        self.u_max = si_to_paper(self.fdm.U_MAX_SI - self.trim.u_si)
        self._sample = s = self.fdm.sample_si()
        # home: the ground point below the start
        self.home_lat_deg, self.home_lon_deg, self.home_alt_m = s.lat_deg, s.lon_deg, self.fdm.ground_elevation_m()
        self._thrust_max_n = float(self.fdm.U_MAX_SI[1])

    def set_input(self, u_paper: np.ndarray) -> None:
        self.fdm.set_controls_si(self.trim.u_si + paper_to_si(u_paper))

    def set_wind_ned_mps(self, wind_ned_mps: np.ndarray) -> None:
        self.fdm.set_wind_ned_mps(wind_ned_mps)

    def step(self) -> None:
        self.fdm.step()

    def outputs(self) -> np.ndarray:
        s = self._sample
        return np.array([s.q_rps, s.airspeed_mps - self.trim.airspeed_mps, s.p_rps, s.r_rps])

    def sample(self, tick: Tick) -> None:
        s = self._sample = self.fdm.sample_si()
        tick.airspeed_mps, tick.alpha_rad, tick.beta_rad = s.airspeed_mps, s.alpha_rad, s.beta_rad
        tick.roll_rad, tick.pitch_rad, tick.yaw_rad = s.roll_rad, s.pitch_rad, s.yaw_rad
        tick.rates_body_rps[:] = (s.p_rps, s.q_rps, s.r_rps)
        tick.accel_body_mps2[:] = (s.accel_x_mps2, s.accel_y_mps2, s.accel_z_mps2)
        tick.velocity_ned_mps[:] = (s.v_north_mps, s.v_east_mps, s.v_down_mps)
        tick.wind_ned_mps[:] = (s.wind_north_mps, s.wind_east_mps, s.wind_down_mps)
        tick.groundspeed_mps = math.hypot(s.v_north_mps, s.v_east_mps)
        tick.climb_rate_mps = -s.v_down_mps
        tick.altitude_m, tick.lat_deg, tick.lon_deg = s.altitude_m, s.lat_deg, s.lon_deg
        tick.position_ned_m[:] = ned_from_geodetic(self.home_lat_deg, self.home_lon_deg, s.lat_deg, s.lon_deg,
                                                   s.altitude_m)
        tick.throttle_frac = s.thrust_n / self._thrust_max_n
