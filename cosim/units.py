"""Unit conventions shared by every module (the JSBSim adapter `cosim.plants.fdm` alone knows feet and knots).

Inside the project everything is SI (m, s, rad, N). The one exception is the paper's input vector
`u_paper = [elevator_deg, thrust_n, aileron_deg, rudder_deg]`: the paper does not state its input units,
and its B_lat magnitudes (1.5 rad/s^2 of roll acceleration per unit aileron) only make sense per degree,
so the controller's gains (K = 300) are tuned for degrees. The conversion between `u_paper` and the SI
vector `u_si = [elevator_rad, thrust_n, aileron_rad, rudder_rad]` lives here and nowhere else.
"""

import numpy as np

DEG_PER_RAD = 180.0 / np.pi
PAPER_PER_SI = np.array([DEG_PER_RAD, 1.0, DEG_PER_RAD, DEG_PER_RAD])
"""Multiply `u_si` by this to get `u_paper`; divide `u_paper` by it to get `u_si`."""


def paper_to_si(u_paper: np.ndarray) -> np.ndarray:
    """`[deg, N, deg, deg]` -> `[rad, N, rad, rad]`."""
    return u_paper / PAPER_PER_SI


def si_to_paper(u_si: np.ndarray) -> np.ndarray:
    """`[rad, N, rad, rad]` -> `[deg, N, deg, deg]`."""
    return u_si * PAPER_PER_SI
