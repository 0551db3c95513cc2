"""The compiled per-tick operations of the loop, shared by the bridge, its fused blocks and the fleet.

Slots: outputs `y`, `y_ref`, `y_meas`, `e` `[q, v, p, r]`; commands `u`, `u_cmd`, `u_applied`, limits `u_min`,
`u_max` `[elevator_deg, thrust_n, aileron_deg, rudder_deg]` (perturbations from trim); `saturated` per input.
Each writes into the arrays it is given and allocates nothing.
"""

from __future__ import annotations

import math

from cosim.compiled import jit


@jit
def measure(y, y_ref, noise, y_ref_out, y_meas_out, e_out):
    """The tick's measurement, output by output: `y_meas = y + noise`, `e = y - y_ref` (and y_ref copied)."""
    for j in range(y.shape[0]):
        y_ref_out[j] = y_ref[j]
        y_meas_out[j] = y[j] + noise[j]
        e_out[j] = y[j] - y_ref[j]


@jit
def clip_and_screen(u, u_min, u_max, y, alpha_rad, altitude_m, alpha_limit_rad, u_applied, saturated):
    """The command at the actuator limits, `np.minimum(np.maximum(u, u_min), u_max)` (NaN kept), into
    `u_applied`, with the saturation flags; True where `divergence_reason` may find a reason (a
    non-finite y or u, |alpha| beyond the limit, altitude below 0), a cheap first look."""
    suspect = not (abs(alpha_rad) <= alpha_limit_rad and altitude_m >= 0.0)
    for j in range(u.shape[0]):
        v = u[j]
        a = v if not v < u_min[j] else u_min[j]
        a = a if not a > u_max[j] else u_max[j]
        u_applied[j] = a
        saturated[j] = a != v
        suspect = suspect or not (math.isfinite(v) and math.isfinite(y[j]))
    return suspect


@jit
def clip_and_screen_rows(u, u_min, u_max, y, alpha_rad, altitude_m, flying, alpha_limit_rad, u_applied, saturated,
                     suspect):
    """`clip_and_screen` for every flight of a fleet (rows); `suspect` only where `flying`. Returns how
    many are suspect."""
    count = 0
    for i in range(u.shape[0]):
        suspect[i] = clip_and_screen(u[i], u_min[i], u_max[i], y[i], alpha_rad[i], altitude_m[i], alpha_limit_rad,
                                     u_applied[i], saturated[i]) and flying[i]
        count += suspect[i]
    return count


@jit
def command(u, u_min, u_max, y, alpha_rad, altitude_m, alpha_limit_rad, u_cmd, u_applied, saturated):
    """`u` copied into `u_cmd`, then `clip_and_screen`."""
    for j in range(u.shape[0]):
        u_cmd[j] = u[j]
    return clip_and_screen(u, u_min, u_max, y, alpha_rad, altitude_m, alpha_limit_rad, u_applied, saturated)
