"""MAVLink 2 telemetry of the simulated aircraft to a ground station, and its gains as MAVLink parameters.

The sink is an `Observer`. Every stream is scheduled on the simulation clock by integer ticks: a stream
of rate `f` goes out on ticks `k` with `k % n == 0`, `n = max(1, round(1 / (f * control_dt_s)))`, so its
rate is `1 / (n * control_dt_s)` of sim time (exactly `f` when `control_dt_s` divides `1/f`), and it is
real time when the loop is paced to real time.

| message             | rate  | content                                                                   |
|---------------------|-------|---------------------------------------------------------------------------|
| HEARTBEAT           | 1 Hz  | MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_GENERIC, MAV_STATE_ACTIVE, armed+auto  |
| SYS_STATUS          | 1 Hz  | gyro, accel, GPS, attitude control present/enabled/healthy; no battery    |
| ATTITUDE            | 50 Hz | roll/pitch/yaw rad, body rates rad/s                                      |
| GLOBAL_POSITION_INT | 10 Hz | JSBSim lat/lon 1e-7 deg, alt mm MSL, relative_alt mm above home, NED cm/s |
| VFR_HUD             | 10 Hz | airspeed, groundspeed m/s, heading deg, throttle %, alt m MSL, climb m/s  |
| NAMED_VALUE_FLOAT   | 10 Hz | tracking errors e = y - y_ref as E_Q, E_V, E_P, E_R (4 messages)          |
| HIGHRES_IMU         | 50 Hz | accel_body_mps2, rates_body_rps, pressure_alt = altitude_m                |

Links are pymavlink device strings (see `parse_mavlink_url`). With `udpout:`/`tcp:` the sink sends to the
ground station's address; with `udpin:`/`tcpin:` it listens, and telemetry goes to whoever has sent to it
(nothing goes out before a ground station speaks). A lost TCP peer is not reconnected.

Time fields: `time_boot_ms = round(t_s * 1000)`, `time_usec = round(t_s * 1e6)` (sim time since the start).
Home is `RunInfo.home_lat_deg/home_lon_deg/home_alt_m`: `relative_alt` is `altitude_m - home_alt_m`.
Integer fields are clamped to their wire range (a NaN goes out as 0), so a diverging run cannot make a
packet fail to encode.

Incoming traffic is read without blocking on every tick, at most `MAX_READS_PER_TICK` reads and
`MAX_MESSAGES_PER_TICK` messages (the rest are dropped and counted in `stats.dropped`):
- PARAM_REQUEST_LIST / PARAM_REQUEST_READ / PARAM_SET: see `cosim.sinks.mavlink_params`.
- COMMAND_LONG / COMMAND_INT: the simulator supports no command; every one addressed to us is answered
  with COMMAND_ACK `MAV_RESULT_UNSUPPORTED`, addressed to its sender (so SET_MESSAGE_INTERVAL,
  REQUEST_MESSAGE, arming, mode changes are all refused).
- FILE_TRANSFER_PROTOCOL (MAVFTP): there is no file system; every request gets a NAK with error
  `UnknownCommand`, so MAVProxy and QGC fall back to the parameter protocol at once.
- MISSION_REQUEST_LIST: answered with MISSION_COUNT 0 (no mission, fence or rally points).
- Anything else (HEARTBEAT, REQUEST_DATA_STREAM, SYSTEM_TIME, ...) is ignored; bytes that do not parse
  are counted in `stats.bad_packets` and dropped. A UDP datagram is parsed on its own: bytes left over
  from a garbled one never swallow the next.

MAVLink 2: the codec is `pymavlink.dialects.v20.common`, named explicitly, so what goes on the wire does
not depend on the environment or on import order. Opening a link also sets `MAVLINK20=1` before
`pymavlink.mavutil` is first imported, because mavutil picks its own (unused here) codec at import from
that variable; the setting stays in this process's environment.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink2

from cosim.errors import SimulationError, UsageError
from cosim.observer import Outcome, RunInfo, Tick
from cosim.sinks.mavlink_params import GainParams, ParamEntry
from cosim.slots import OUTPUT_SYMBOLS

DEFAULT_URL = "udpout:127.0.0.1:14550"

STREAM_RATES_HZ = (
    ("HEARTBEAT", 1.0),
    ("SYS_STATUS", 1.0),
    ("ATTITUDE", 50.0),
    ("GLOBAL_POSITION_INT", 10.0),
    ("VFR_HUD", 10.0),
    ("NAMED_VALUE_FLOAT", 10.0),
    ("HIGHRES_IMU", 50.0),
)
"""(message, nominal rate in Hz of sim time), as in the module docstring's table."""

ERROR_NAMES = tuple(f"E_{symbol.upper()}" for symbol in OUTPUT_SYMBOLS)
"""NAMED_VALUE_FLOAT names of the tracking error slots `e = [q, v, p, r]` (rad/s, m/s, rad/s, rad/s)."""

MAX_READS_PER_TICK = 8
MAX_MESSAGES_PER_TICK = 32
_READ_BYTES = 4096
_DATAGRAM_SCHEMES = ("udpout", "udpin", "udpbcast")
_URL_PATTERN = re.compile(r"^(udpout|udpin|udpbcast|tcp|tcpin):([^:\s]+):(\d{1,5})$")
_FTP_OPCODE_NAK = 129
_FTP_ERROR_UNKNOWN_COMMAND = 7
_FTP_PAYLOAD_BYTES = 251
_SENSORS = (
    mavlink2.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink2.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink2.MAV_SYS_STATUS_SENSOR_GPS
    | mavlink2.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
)
_IMU_FIELDS_ACCEL_GYRO_PRESSURE_ALT = 0b111111 | (1 << 11)


def parse_mavlink_url(text: str) -> str | None:
    """The `--mavlink URL|off` value: None for 'off', else the pymavlink device string `SCHEME:HOST:PORT`."""
    value = text.strip()
    if value == "off":
        return None
    match = _URL_PATTERN.match(value)
    if match is None or not 1 <= int(match.group(3)) <= 65535:
        raise UsageError(
            f"--mavlink must be 'off' or udpout|udpin|udpbcast|tcp|tcpin:HOST:PORT "
            f"(e.g. {DEFAULT_URL}), got {text!r}"
        )
    return value


def period_ticks(rate_hz: float, control_dt_s: float) -> int:
    """Ticks between two messages of a stream of `rate_hz` (at least 1)."""
    return max(1, round(1.0 / (rate_hz * control_dt_s)))


def _int(value: float, lo: int, hi: int) -> int:
    """`value` rounded to an integer wire field in [lo, hi]; NaN -> 0, +-inf -> the bound."""
    if math.isnan(value):
        return 0
    if math.isinf(value):
        return hi if value > 0 else lo
    return min(hi, max(lo, round(value)))


_INT16 = (-(2**15), 2**15 - 1)
_INT32 = (-(2**31), 2**31 - 1)
_UINT32_MAX = 2**32 - 1


@dataclass
class MavlinkStats:
    """Counters of one run: messages sent and received, unparseable packets, messages dropped by the cap."""

    sent: int = 0
    received: int = 0
    bad_packets: int = 0
    dropped: int = 0


def _open_link(url: str, system_id: int, component_id: int):
    """The pymavlink connection for `url` (transport only; this module encodes and parses itself)."""
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil

    try:
        return mavutil.mavlink_connection(
            url, source_system=system_id, source_component=component_id, retries=0
        )
    except (OSError, ValueError) as exc:
        raise SimulationError(f"cannot open MAVLink link {url}: {exc}") from exc


class MavlinkSink:
    """Observer that streams MAVLink 2 telemetry to `url` and serves the gains as parameters."""

    def __init__(self, url: str = DEFAULT_URL, system_id: int = 1, component_id: int = 1):
        parsed = parse_mavlink_url(url)
        if parsed is None:
            raise UsageError("MavlinkSink needs a link, not 'off'")
        if not (1 <= system_id <= 255 and 1 <= component_id <= 255):
            raise UsageError(f"MAVLink system and component ids are 1..255, got {system_id}, {component_id}")
        self.url = parsed
        self.system_id = system_id
        self.component_id = component_id
        self.stats = MavlinkStats()
        self._datagrams = parsed.split(":", 1)[0] in _DATAGRAM_SCHEMES
        self._link = None
        self._tx = None
        self._rx = None
        self._params: GainParams | None = None
        self._streams: tuple = ()
        self._home_alt_m = 0.0

    # --- Observer -------------------------------------------------------------------------------

    def on_start(self, run: RunInfo) -> None:
        self.stats = MavlinkStats()
        self._params = GainParams(run.gains)
        self._home_alt_m = run.home_alt_m
        senders = {
            "HEARTBEAT": self._send_heartbeat,
            "SYS_STATUS": self._send_sys_status,
            "ATTITUDE": self._send_attitude,
            "GLOBAL_POSITION_INT": self._send_global_position_int,
            "VFR_HUD": self._send_vfr_hud,
            "NAMED_VALUE_FLOAT": self._send_named_value_floats,
            "HIGHRES_IMU": self._send_highres_imu,
        }
        self._streams = tuple(
            (period_ticks(rate_hz, run.control_dt_s), senders[name]) for name, rate_hz in STREAM_RATES_HZ
        )
        self._link = _open_link(self.url, self.system_id, self.component_id)
        self._tx = mavlink2.MAVLink(self._link, srcSystem=self.system_id, srcComponent=self.component_id)
        self._rx = self._new_parser()

    def on_tick(self, tick: Tick) -> None:
        self._poll()
        for period, send in self._streams:
            if tick.k % period == 0:
                send(tick)

    def on_end(self, outcome: Outcome) -> None:
        if self._link is not None:
            self._link.close()
        self._link = self._tx = self._rx = None

    # --- telemetry ------------------------------------------------------------------------------

    def _send(self, message) -> None:
        try:
            self._tx.send(message)
        except OSError:
            return
        self.stats.sent += 1

    def _send_heartbeat(self, tick: Tick) -> None:
        self._send(
            self._tx.heartbeat_encode(
                mavlink2.MAV_TYPE_FIXED_WING,
                mavlink2.MAV_AUTOPILOT_GENERIC,
                mavlink2.MAV_MODE_FLAG_SAFETY_ARMED | mavlink2.MAV_MODE_FLAG_AUTO_ENABLED,
                0,
                mavlink2.MAV_STATE_ACTIVE,
            )
        )

    def _send_sys_status(self, tick: Tick) -> None:
        # Battery unknown: voltage UINT16_MAX, current -1, remaining -1.
        self._send(self._tx.sys_status_encode(_SENSORS, _SENSORS, _SENSORS, 0, 65535, -1, -1, 0, 0, 0, 0, 0, 0))

    def _send_attitude(self, tick: Tick) -> None:
        p, q, r = (float(w) for w in tick.rates_body_rps)
        self._send(
            self._tx.attitude_encode(
                _time_boot_ms(tick), tick.roll_rad, tick.pitch_rad, tick.yaw_rad, p, q, r
            )
        )

    def _send_global_position_int(self, tick: Tick) -> None:
        vn, ve, vd = (float(v) * 100.0 for v in tick.velocity_ned_mps)
        self._send(
            self._tx.global_position_int_encode(
                _time_boot_ms(tick),
                _int(tick.lat_deg * 1e7, *_INT32),
                _int(tick.lon_deg * 1e7, *_INT32),
                _int(tick.altitude_m * 1000.0, *_INT32),
                _int((tick.altitude_m - self._home_alt_m) * 1000.0, *_INT32),
                _int(vn, *_INT16),
                _int(ve, *_INT16),
                _int(vd, *_INT16),
                _int(_heading_deg(tick) * 100.0, 0, 36000) % 36000,
            )
        )

    def _send_vfr_hud(self, tick: Tick) -> None:
        self._send(
            self._tx.vfr_hud_encode(
                tick.airspeed_mps,
                tick.groundspeed_mps,
                _int(_heading_deg(tick), 0, 360) % 360,
                _int(tick.throttle_frac * 100.0, 0, 100),
                tick.altitude_m,
                tick.climb_rate_mps,
            )
        )

    def _send_named_value_floats(self, tick: Tick) -> None:
        time_ms = _time_boot_ms(tick)
        for name, value in zip(ERROR_NAMES, tick.e):
            self._send(self._tx.named_value_float_encode(time_ms, name.encode("ascii"), float(value)))

    def _send_highres_imu(self, tick: Tick) -> None:
        ax, ay, az = (float(a) for a in tick.accel_body_mps2)
        p, q, r = (float(w) for w in tick.rates_body_rps)
        self._send(
            self._tx.highres_imu_encode(
                _int(tick.t_s * 1e6, 0, 2**63 - 1),
                ax, ay, az, p, q, r,
                0.0, 0.0, 0.0, 0.0, 0.0,
                tick.altitude_m,
                0.0,
                _IMU_FIELDS_ACCEL_GYRO_PRESSURE_ALT,
            )
        )

    # --- incoming -------------------------------------------------------------------------------

    def _new_parser(self):
        parser = mavlink2.MAVLink(None, srcSystem=self.system_id, srcComponent=self.component_id)
        parser.robust_parsing = True
        return parser

    def _poll(self) -> None:
        budget = MAX_MESSAGES_PER_TICK
        for _ in range(MAX_READS_PER_TICK):
            try:
                data = self._link.recv(_READ_BYTES)
            except OSError:
                return
            if not data:
                return
            for message in self._parse(data):
                if budget == 0:
                    self.stats.dropped += 1
                    continue
                budget -= 1
                self._handle(message)

    def _parse(self, data: bytes) -> list:
        try:
            messages = self._rx.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - third-party parser fed untrusted bytes must never stop a run
            self.stats.bad_packets += 1
            self._rx = self._new_parser()
            return []
        if self._datagrams and self._rx.buf_len() > 0:
            self.stats.bad_packets += 1
            self._rx = self._new_parser()
        good = [m for m in messages if m.get_type() != "BAD_DATA"]
        self.stats.bad_packets += len(messages) - len(good)
        self.stats.received += len(good)
        return good

    def _for_us(self, message) -> bool:
        system = getattr(message, "target_system", 0)
        component = getattr(message, "target_component", 0)
        return system in (0, self.system_id) and component in (0, self.component_id)

    def _handle(self, message) -> None:
        kind = message.get_type()
        if kind == "HEARTBEAT" or not self._for_us(message):
            return
        if kind == "PARAM_REQUEST_LIST":
            for entry in self._params.request_list():
                self._send_param(entry)
        elif kind == "PARAM_REQUEST_READ":
            self._send_param(self._params.request_read(message.param_id, message.param_index))
        elif kind == "PARAM_SET":
            self._send_param(self._params.set(message.param_id, message.param_value))
        elif kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._send(
                self._tx.command_ack_encode(
                    message.command,
                    mavlink2.MAV_RESULT_UNSUPPORTED,
                    target_system=message.get_srcSystem(),
                    target_component=message.get_srcComponent(),
                )
            )
        elif kind == "FILE_TRANSFER_PROTOCOL":
            self._send_ftp_nak(message)
        elif kind == "MISSION_REQUEST_LIST":
            self._send(
                self._tx.mission_count_encode(
                    message.get_srcSystem(), message.get_srcComponent(), 0, message.mission_type
                )
            )

    def _send_param(self, entry: ParamEntry | None) -> None:
        if entry is None:
            return
        self._send(
            self._tx.param_value_encode(
                entry.name.encode("ascii"), entry.value, mavlink2.MAV_PARAM_TYPE_REAL32, entry.count, entry.index
            )
        )

    def _send_ftp_nak(self, message) -> None:
        """NAK `UnknownCommand` for request `(seq, session, opcode)`: header `<HBBBBBBI`, then one data byte."""
        request = bytes(message.payload)
        seq = request[0] | (request[1] << 8)
        session, opcode = request[2], request[3]
        reply = bytearray(_FTP_PAYLOAD_BYTES)
        reply[0:2] = ((seq + 1) & 0xFFFF).to_bytes(2, "little")
        reply[2], reply[3], reply[4], reply[5] = session, _FTP_OPCODE_NAK, 1, opcode
        reply[12] = _FTP_ERROR_UNKNOWN_COMMAND
        self._send(
            self._tx.file_transfer_protocol_encode(
                0, message.get_srcSystem(), message.get_srcComponent(), list(reply)
            )
        )


def _time_boot_ms(tick: Tick) -> int:
    return _int(tick.t_s * 1000.0, 0, _UINT32_MAX)


def _heading_deg(tick: Tick) -> float:
    """Yaw as a compass heading in [0, 360) deg (NaN stays NaN)."""
    return math.degrees(tick.yaw_rad) % 360.0
