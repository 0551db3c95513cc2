"""The JSBSim stand-in as a bridge `Plant`: paper-unit perturbations in, SI outputs out.

The command sent to JSBSim is `trim.u_si + paper_to_si(u_paper)`; the limits `u_min`/`u_max` are the
adapter's absolute limits minus the trim, in paper units. Outputs `y = [q, V - V_trim, p, r]` are read at
the controller rate; all unit conversion to JSBSim's feet and knots stays in `cosim.plants.fdm`.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.geodesy import LocalFrame
from cosim.observer import PLANT_FIELDS, Tick
from cosim.plants.fdm import JSBSimFDM, controls_norm
from cosim.units import paper_to_si, si_to_paper


class JSBSimPlant:
    """Mass, inertia and CG dispersions are applied before the trim (the dispersed aircraft is trimmed); the
    start perturbation `x0` and the steady wind right after it (see `JSBSimFDM.restart`). Nominal values
    leave JSBSim untouched."""

    name = "jsbsim"

    def __init__(self, aircraft: str, fdm_rate_hz: float, airspeed_mps: float, altitude_m: float,
                 turbulence: str | None = None, seed: int = 0, *, x0=(0.0,) * 8, wind_ne_mps=(0.0, 0.0),
                 mass_scale: float = 1.0, inertia_scale: float = 1.0, cg_offset_m=(0.0, 0.0, 0.0)):
        self.fdm = JSBSimFDM(aircraft, fdm_rate_hz)
        if (mass_scale, inertia_scale) != (1.0, 1.0):
            self.fdm.set_mass_properties(mass_scale, inertia_scale)
        if any(cg_offset_m):
            self.fdm.set_cg_offset_m(cg_offset_m)
        self.trim = self.fdm.trim(airspeed_mps, altitude_m)
        if any(x0) or any(wind_ne_mps):
            self.fdm.restart(self.trim, x0, wind_ne_mps)
        self.fdm.set_turbulence(turbulence, seed)
        self.dt_s = self.fdm.dt_s
        self.u_min = si_to_paper(self.fdm.U_MIN_SI - self.trim.u_si)
        self.u_max = si_to_paper(self.fdm.U_MAX_SI - self.trim.u_si)
        self._sample = s = self.fdm.sample_si()
        # home: the ground point below the start
        self.home_lat_deg, self.home_lon_deg, self.home_alt_m = s.lat_deg, s.lon_deg, self.fdm.ground_elevation_m()
        self.frame = LocalFrame(s.lat_deg, s.lon_deg)
        self._thrust_max_n = float(self.fdm.U_MAX_SI[1])
        self.step = self.fdm.step

    def commands_norm(self, u_paper: np.ndarray) -> np.ndarray:
        """JSBSim's normalised commands for the perturbation `u_paper` ((4,) or (N, 4)) from this trim."""
        return controls_norm(self.trim.u_si + paper_to_si(u_paper))

    def set_input(self, u_paper: np.ndarray) -> None:
        self.fdm.set_commands_norm(self.commands_norm(u_paper).tolist())

    def set_wind_ned_mps(self, wind_ned_mps: np.ndarray) -> None:
        self.fdm.set_wind_ned_mps(wind_ned_mps)

    def outputs(self) -> np.ndarray:
        s = self._sample
        return np.array([s.q_rps, s.airspeed_mps - self.trim.airspeed_mps, s.p_rps, s.r_rps])

    def sample(self, tick: Tick) -> None:
        """Write the outputs and telemetry into the plant's block of `tick.data` (`PLANT_FIELDS` order)."""
        s = self._sample = self.fdm.sample_si()
        north, east, down = self.frame.ned(s.lat_deg, s.lon_deg, s.altitude_m)
        tick.data[PLANT_FIELDS] = (
            s.q_rps, s.airspeed_mps - self.trim.airspeed_mps, s.p_rps, s.r_rps, *s[:21],
            s.thrust_n / self._thrust_max_n, math.hypot(s.v_north_mps, s.v_east_mps), -s.v_down_mps,
            north, east, down)
