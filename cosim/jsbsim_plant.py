"""The JSBSim stand-in as a bridge `Plant`: paper-unit perturbations in, SI outputs out.

The command sent to JSBSim is `trim.u_si + paper_to_si(u_paper)`; the limits `u_min`/`u_max` are the
adapter's absolute limits minus the trim, in paper units. Outputs `y = [q, V - V_trim, p, r]` are read at
the controller rate; all unit conversion to JSBSim's feet and knots stays in `cosim.fdm`.
"""

from __future__ import annotations

import numpy as np

from cosim.fdm import JSBSimFDM
from cosim.geodesy import ned_from_geodetic
from cosim.observer import Tick
from cosim.units import paper_to_si, si_to_paper


class JSBSimPlant:
    name = "jsbsim"

    def __init__(self, aircraft: str, fdm_rate_hz: float, airspeed_mps: float, altitude_m: float,
                 turbulence: str | None = None, seed: int = 0):
        self.fdm = JSBSimFDM(aircraft, fdm_rate_hz)
        self.trim = self.fdm.trim(airspeed_mps, altitude_m)
        self.fdm.set_turbulence(turbulence, seed)
        self.dt_s = self.fdm.dt_s
        self.trim_airspeed_mps = self.trim.airspeed_mps
        self.u_min = si_to_paper(self.fdm.U_MIN_SI - self.trim.u_si)
        self.u_max = si_to_paper(self.fdm.U_MAX_SI - self.trim.u_si)
        self._sample = self.fdm.sample_si()
        self.home_lat_deg, self.home_lon_deg, self.home_alt_m = self._sample[10], self._sample[11], self._sample[9]
        self._thrust_max_n = float(self.fdm.U_MAX_SI[1])

    def set_input(self, u_paper: np.ndarray) -> None:
        self.fdm.set_controls_si(self.trim.u_si + paper_to_si(u_paper))

    def set_wind_ned_mps(self, wind_ned_mps: np.ndarray) -> None:
        self.fdm.set_wind_ned_mps(wind_ned_mps)

    def step(self) -> None:
        self.fdm.step()

    def outputs(self) -> np.ndarray:
        s = self._sample
        return np.array([s[4], s[0] - self.trim_airspeed_mps, s[3], s[5]])

    def sample(self, tick: Tick) -> None:
        s = self._sample = self.fdm.sample_si()
        (tick.airspeed_mps, tick.alpha_rad, tick.beta_rad, p, q, r, tick.roll_rad, tick.pitch_rad, tick.yaw_rad,
         altitude_m, lat_deg, lon_deg, vn, ve, vd) = s[:15]
        tick.rates_body_rps[:] = (p, q, r)
        tick.accel_body_mps2[:] = s[15:18]
        tick.velocity_ned_mps[:] = (vn, ve, vd)
        tick.wind_ned_mps[:] = s[18:21]
        tick.groundspeed_mps = float(np.hypot(vn, ve))
        tick.climb_rate_mps = -vd
        tick.altitude_m, tick.lat_deg, tick.lon_deg = altitude_m, lat_deg, lon_deg
        tick.position_ned_m[:] = ned_from_geodetic(self.home_lat_deg, self.home_lon_deg, lat_deg, lon_deg,
                                                   altitude_m)
        tick.throttle_frac = s[21] / self._thrust_max_n
