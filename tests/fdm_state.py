"""Test helpers: read a `JSBSimFDM` as the paper's perturbation state, and as SI vectors."""

import numpy as np


def paper_state(fdm, trim) -> np.ndarray:
    """`[v, alpha, q, theta, beta, p, r, phi]` perturbation from `trim` (m/s, rad, rad/s, rad, rad, rad/s, ...)."""
    s = fdm.sample_si()
    return np.array([s.airspeed_mps - trim.airspeed_mps, s.alpha_rad - trim.alpha_rad, s.q_rps,
                     s.pitch_rad - trim.theta_rad, s.beta_rad, s.p_rps, s.r_rps, s.roll_rad])


def velocity_ned_mps(s) -> np.ndarray:
    return np.array([s.v_north_mps, s.v_east_mps, s.v_down_mps])


def accel_body_mps2(s) -> np.ndarray:
    return np.array([s.accel_x_mps2, s.accel_y_mps2, s.accel_z_mps2])


def wind_ned_mps(s) -> np.ndarray:
    return np.array([s.wind_north_mps, s.wind_east_mps, s.wind_down_mps])
