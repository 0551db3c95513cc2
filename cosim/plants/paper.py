"""The paper's own linear Osprey plant, Eqs. (39)-(42): `x_dot = A x + f(x, t) + B u`.

State `x = [v, alpha, q, theta, beta, p, r, phi]` (perturbations from trim; m/s, rad, rad/s, rad, rad,
rad/s, rad/s, rad). Input `u_paper = [elevator_deg, thrust_n, aileron_deg, rudder_deg]`.
`f = [-9.81 sin(theta), 0, 0, 0, 0.39 sin(phi), 0, 0, 0] + [g; 0]`, where the gust term
`g = (w_down / V0) * [-11.1, 7.2, 37.4, 0]` (Eq. 42 with the 1-cos speed `w_down` supplied by the
bridge, which owns the distance flown). Only the vertical wind component acts: the paper's model has no
other gust channel.

B_lon is missing from the paper; it is taken from the JSBSim stand-in's linearisation
(`aircraft/osprey/linear_model.json`). The paper's plant has no actuator limits.

Integration: classical RK4 at the plant step with the input and wind held over the step (zero-order
hold). The plant is smooth between steps, so RK4's local error O(dt^5) is negligible at 1 kHz against the
fastest eigenvalue (|lambda| ~ 13 /s: |lambda dt|^5 / 120 ~ 3e-12).

Kinematics for telemetry (position, heading, altitude, specific force) are integrated alongside with
small-angle formulas; they are outputs only and never feed back into `x`. Scalar sines and cosines use
`math` (the C library's, as numpy's float64 sin/cos are; a numpy call per scalar costs ~1 us).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import block_diag

from cosim import paper_data
from cosim.geodesy import geodetic_from_ned
from cosim.observer import Tick

class PaperPlant:
    """The paper's linear plant. `B_lon` (4x2, per deg elevator and per N thrust) comes from the stand-in."""

    name = "paper"

    def __init__(self, B_lon: np.ndarray, dt_s: float, home_deg: tuple[float, float], x0: np.ndarray | None = None,
                 trim_alpha_rad: float = 0.0, trim_theta_rad: float = 0.0):
        self.dt_s = dt_s
        self.A = paper_data.A
        self.B = block_diag(np.asarray(B_lon, dtype=float), paper_data.B_LAT)
        self.x = np.zeros(8) if x0 is None else np.array(x0, dtype=float)
        self.u_min = np.full(4, -np.inf)
        self.u_max = np.full(4, np.inf)
        self._trim_airspeed_mps = paper_data.V0_MPS
        self.trim_alpha_rad = trim_alpha_rad
        self.trim_theta_rad = trim_theta_rad
        self.home_lat_deg, self.home_lon_deg = home_deg
        self.home_alt_m = 0.0  # home is the ground below the start: flat, at sea level
        self._bu = np.zeros(8)
        self._wind_ned_mps = np.zeros(3)
        self._gust = np.zeros(8)
        self._xdot = np.zeros(8)
        self.position_ned_m = np.array([0.0, 0.0, -paper_data.ALTITUDE_M])
        self.yaw_rad = 0.0

    def set_input(self, u_paper: np.ndarray) -> None:
        self._bu = self.B @ u_paper

    def set_wind_ned_mps(self, wind_ned_mps: np.ndarray) -> None:
        self._wind_ned_mps = wind_ned_mps
        self._gust[:4] = (float(wind_ned_mps[2]) / paper_data.V0_MPS) * paper_data.GUST_VECTOR

    def _rhs(self, x: np.ndarray) -> np.ndarray:
        dx = self.A @ x + self._bu + self._gust
        dx[0] -= paper_data.GRAVITY_MPS2 * math.sin(x[3])
        dx[4] += paper_data.F_LAT_BANK_GAIN * math.sin(x[7])
        return dx

    def step(self) -> None:
        h, x = self.dt_s, self.x
        k1 = self._rhs(x)
        k2 = self._rhs(x + 0.5 * h * k1)
        k3 = self._rhs(x + 0.5 * h * k2)
        k4 = self._rhs(x + h * k3)
        self._xdot = k1
        self._integrate_kinematics()
        self.x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def _integrate_kinematics(self) -> None:
        v, alpha, q, theta, _, _, r, phi = self.x.tolist()
        self.position_ned_m += self.dt_s * self._velocity_ned_mps(v, alpha, theta)
        pitch = self.trim_theta_rad + theta
        self.yaw_rad += self.dt_s * (q * math.sin(phi) + r * math.cos(phi)) / math.cos(pitch)

    def _velocity_ned_mps(self, v: float, alpha: float, theta: float) -> np.ndarray:
        """NED velocity (m/s) from the state slots v, alpha, theta (plain floats)."""
        gamma = (self.trim_theta_rad + theta) - (self.trim_alpha_rad + alpha)
        speed = self._trim_airspeed_mps + v
        horizontal = speed * math.cos(gamma)
        return np.array([horizontal * math.cos(self.yaw_rad), horizontal * math.sin(self.yaw_rad),
                         -speed * math.sin(gamma)])

    def outputs(self) -> np.ndarray:
        return paper_data.C @ self.x

    def sample(self, tick: Tick) -> None:
        v, alpha, q, theta, beta, p, r, phi = self.x.tolist()
        g = paper_data.GRAVITY_MPS2
        pitch = self.trim_theta_rad + theta
        speed = self._trim_airspeed_mps + v
        tick.alpha_rad = self.trim_alpha_rad + alpha
        tick.beta_rad = beta
        tick.airspeed_mps = speed
        tick.roll_rad, tick.pitch_rad, tick.yaw_rad = phi, pitch, self.yaw_rad
        tick.rates_body_rps[:] = (p, q, r)
        vel = self._velocity_ned_mps(v, alpha, theta)
        tick.velocity_ned_mps[:] = vel
        tick.wind_ned_mps[:] = self._wind_ned_mps
        tick.groundspeed_mps = float(np.hypot(vel[0], vel[1]))
        tick.climb_rate_mps = -vel[2]
        tick.position_ned_m[:] = self.position_ned_m
        tick.altitude_m = -self.position_ned_m[2]
        tick.lat_deg, tick.lon_deg = geodetic_from_ned(self.home_lat_deg, self.home_lon_deg,
                                                       self.position_ned_m[0], self.position_ned_m[1])
        xd = self._xdot
        tick.accel_body_mps2[:] = (xd[0] + g * math.sin(pitch),
                                   speed * (xd[4] + r) - g * math.cos(pitch) * math.sin(phi),
                                   speed * (xd[1] - q) - g * math.cos(pitch) * math.cos(phi))
        tick.throttle_frac = 0.0  # the paper plant has no throttle, only a thrust perturbation
