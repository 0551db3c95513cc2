"""The outer loop over MAVLink: the manoeuvre a ground station sees, and the repositions it may ask for.

- HEARTBEAT: a fixed wing of autopilot MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED in
  `base_mode`, and `custom_mode` the ArduPlane flight mode that flies the manoeuvre (`ARDUPLANE_MODES`), so a
  ground station shows its name; a STATUSTEXT names the manoeuvre on the first tick and again whenever it
  changes.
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
BASE_MODE = (mavlink2.MAV_MODE_FLAG_SAFETY_ARMED | mavlink2.MAV_MODE_FLAG_AUTO_ENABLED
             | mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
ARDUPLANE_MODES = {"paper": 4, "hold": 7, "loiter": 12}
"""HEARTBEAT `custom_mode` of each manoeuvre: ACRO (4), CRUISE (7), LOITER (12), and GUIDED (`ARDUPLANE_GUIDED`)
for a loiter a ground station moved.

Which table: ArduPlane's flight modes, with MAV_AUTOPILOT_ARDUPILOTMEGA in the HEARTBEAT. Its source:
ArduPlane's `Mode::Number` (ArduPlane/mode.h), which pymavlink ships as `mavutil.mode_mapping_apm` and
QGroundControl's ArduPlane plugin names alike. Why: MAVProxy (pymavlink's `mode_string_v10`) names a fixed
wing's `custom_mode` through this table whatever the autopilot (so the old 0, 1, 2 read MANUAL, CIRCLE,
STABILIZE), QGroundControl does once the autopilot is ArduPilot (a generic one gets no name), and its modes
fly what the manoeuvres fly: ACRO the inner rate loop alone (the paper's manoeuvre tracks its excitation on
the rates), CRUISE a hold of heading, altitude and airspeed, LOITER a circle about a point, GUIDED the loiter
about a point a ground station asked for (ArduPlane's answer to MAV_CMD_DO_REPOSITION).

What a ground station may send about modes: nothing changes the manoeuvre but a reposition. SET_MODE is
ignored and MAV_CMD_DO_SET_MODE answered UNSUPPORTED, so no `custom_mode` is ever taken from a ground station;
the ArduPilot autopilot makes MAVProxy and QGroundControl ask for nothing the sink mishandles (parameters over
MAVFTP get a NAK and come over the parameter protocol, AUTOPILOT_VERSION an UNSUPPORTED, REQUEST_DATA_STREAM
is ignored as the streams run anyway; QGroundControl's go-to is MAV_CMD_DO_REPOSITION as COMMAND_INT, and
it falls back to ArduPilot's guided mission item only on an UNSUPPORTED, which a reposition never gets)."""
ARDUPLANE_GUIDED = 15


def manoeuvre_of(tick: Tick) -> str:
    """The name of the manoeuvre flown (`controller.outer_loop.MANOEUVRES`)."""
    return MANOEUVRES[int(tick.guidance[_MANOEUVRE])]


def custom_mode(tick: Tick, guided: bool = False) -> int:
    """HEARTBEAT's custom_mode: the ArduPlane mode of the manoeuvre flown (`ARDUPLANE_MODES`); GUIDED for a
    loiter when `guided` (a ground station's reposition was accepted)."""
    name = manoeuvre_of(tick)
    return ARDUPLANE_GUIDED if guided and name == "loiter" else ARDUPLANE_MODES[name]


def heartbeat(codec, tick: Tick, guided: bool = False):
    """The HEARTBEAT of a tick (module docstring): an armed, active fixed wing in the manoeuvre's mode."""
    return codec.heartbeat_encode(mavlink2.MAV_TYPE_FIXED_WING, mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA, BASE_MODE,
                                  custom_mode(tick, guided), mavlink2.MAV_STATE_ACTIVE)


def manoeuvre_text(tick: Tick) -> str:
    """What the STATUSTEXT says of the manoeuvre flown (ASCII)."""
    g = Guidance._make(tick.guidance.tolist())
    name = manoeuvre_of(tick)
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


def reposition_handler(tasks: TaskRequests, home_alt_m: float, say, accepted=lambda: None):
    """A `CommandTable` handler for MAV_CMD_DO_REPOSITION; `say(text)` sends a STATUSTEXT, `accepted()` is
    called for each request that will be flown."""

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
        accepted()
        say(f"reposition: loiter about {record.lat_deg:.6f} {record.lon_deg:.6f}")
        return mavlink2.MAV_RESULT_ACCEPTED

    return handle
