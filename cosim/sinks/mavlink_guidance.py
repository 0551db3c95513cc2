"""The outer loop over MAVLink: the manoeuvre a ground station sees, and the repositions it may ask for.

- HEARTBEAT `custom_mode` is the manoeuvre's index in `controller.outer_loop.MANOEUVRES` (0 paper,
  1 hold, 2 loiter), with MAV_MODE_FLAG_CUSTOM_MODE_ENABLED in `base_mode`; a STATUSTEXT names the
  manoeuvre on the first tick and again whenever it changes.
- NAV_CONTROLLER_OUTPUT (when an outer loop flies): `nav_roll`, `nav_pitch` the commanded roll and pitch
  (deg), `nav_bearing` the heading (hold) or course (loiter) steered to, `target_bearing` the bearing to
  the loiter centre (deg, 0 in hold), `wp_dist` the distance to it (m), `alt_error` and `aspd_error` the
  commanded minus the actual altitude (m, the excitation's swing taken out) and airspeed (m/s), and
  `xtrack_error` the radius error, range minus radius (m, 0 in hold).
- MAV_CMD_DO_REPOSITION (QGroundControl's "go to location"), as COMMAND_INT or COMMAND_LONG: loiter
  about the point, at the altitude if one is given (param7 / z; NaN keeps the altitude). COMMAND_INT
  takes x, y in 1e-7 deg and the frames GLOBAL / GLOBAL_INT (altitude above mean sea level) and
  GLOBAL_RELATIVE_ALT / GLOBAL_RELATIVE_ALT_INT (above home); COMMAND_LONG takes param5, param6 in deg
  and the altitude above mean sea level (the frame MAV_FRAME_GLOBAL, as it cannot say). The request goes
  to `cosim.tasks.TaskRequests`, which checks it: ACCEPTED when it will be flown, DENIED otherwise
  (another frame, coordinates not finite or out of range, too far, an altitude outside the band, or the
  paper's manoeuvre, which has no outer loop), with a STATUSTEXT saying why. The flight goes on either way.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink2

from controller.outer_loop import MANOEUVRES, Guidance
from cosim.observer import GUIDANCE_SLOTS, Tick
from cosim.sinks.mavlink_commands import Command
from cosim.tasks import TaskRequests

_MANOEUVRE = GUIDANCE_SLOTS["manoeuvre"]
_AMSL_FRAMES = (mavlink2.MAV_FRAME_GLOBAL, mavlink2.MAV_FRAME_GLOBAL_INT)
_RELATIVE_FRAMES = (mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
MODE_FLAGS = mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


def custom_mode(tick: Tick) -> int:
    """HEARTBEAT's custom_mode: the index of the manoeuvre flown."""
    return int(tick.guidance[_MANOEUVRE])


def manoeuvre_text(tick: Tick) -> str:
    """What the STATUSTEXT says of the manoeuvre flown (ASCII)."""
    g = Guidance._make(tick.guidance.tolist())
    name = MANOEUVRES[int(g.manoeuvre)]
    if name == "paper":
        return "manoeuvre: paper (the open-loop u_m of Eq. 43)"
    if name == "hold":
        return (f"manoeuvre: hold {g.altitude_cmd_m:.0f} m, {g.airspeed_cmd_mps:.1f} m/s, wings level, heading "
                f"{math.degrees(g.course_cmd_rad) % 360.0:.0f} deg")
    return (f"manoeuvre: loiter r {g.radius_m:.0f} m about N {g.centre_north_m:.0f} E {g.centre_east_m:.0f} m, "
            f"{g.altitude_cmd_m:.0f} m")


def nav_controller_output(codec, tick: Tick, clamp):
    """The NAV_CONTROLLER_OUTPUT of a tick (module docstring); `clamp(value, lo, hi)` makes wire integers."""
    g = Guidance._make(tick.guidance.tolist())
    return codec.nav_controller_output_encode(
        math.degrees(g.roll_cmd_rad), math.degrees(g.pitch_cmd_rad),
        clamp(math.degrees(g.course_cmd_rad), -180, 180), clamp(math.degrees(g.target_bearing_rad), -180, 180),
        clamp(g.target_distance_m, 0, 65535), -g.altitude_error_m, g.airspeed_cmd_mps - tick.airspeed_mps,
        g.radius_error_m)


def reposition_handler(tasks: TaskRequests, home_alt_m: float, say):
    """A `CommandTable` handler for MAV_CMD_DO_REPOSITION; `say(text)` sends a STATUSTEXT."""

    def handle(command: Command) -> int:
        lat, lon, alt = command.params[4], command.params[5], command.params[6]
        if command.frame is not None:  # COMMAND_INT: 1e-7 deg, the frame names the altitude's datum
            lat, lon = lat * 1e-7, lon * 1e-7
            if command.frame in _RELATIVE_FRAMES:
                alt = alt + home_alt_m
            elif command.frame not in _AMSL_FRAMES:
                say(f"reposition denied: frame {command.frame} (global frames only)")
                return mavlink2.MAV_RESULT_DENIED
        record = tasks.reposition(float(lat), float(lon), float(alt))
        if not record.accepted:
            say(f"reposition denied: {record.reason}")
            return mavlink2.MAV_RESULT_DENIED
        say(f"reposition: loiter about {record.lat_deg:.6f} {record.lon_deg:.6f}")
        return mavlink2.MAV_RESULT_ACCEPTED

    return handle
