"""The rerun observer of the co-sim loop: live plots and a 3D pose, or a `.rrd` file.

`--rerun` takes `spawn`, `connect[=URL]`, `save=PATH` or `off` (`parse_rerun_target`); without it,
`default_rerun_target` spawns a viewer when a display and a viewer binary exist, else saves `flight.rrd`.

Chunking: `on_tick` only copies the tick into preallocated numpy buffers. When a chunk is full (and at
`on_end`) the buffers go out with one `send_columns` call per entity (`SENDS_PER_CHUNK`, see
`rerun_blueprint`) plus one `log` of the flown path's new segment. A chunk is `LIVE_CHUNK_S` of sim time
in a real-time run (what a viewer shows lags by at most that) and at least `BATCH_CHUNK_TICKS` ticks in
a run as fast as possible (each `send_columns` costs ~0.1 ms, so big chunks keep `on_tick` cheap). The
3D pose is decimated to `POSE_RATE_HZ`.
"""

from __future__ import annotations

import math
import os
import shlex
import shutil
import socket
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Literal
from urllib.parse import urlsplit

import numpy as np
import rerun as rr

from cosim.errors import UsageError
from cosim.observer import Outcome, RunInfo, Tick
from cosim.sinks import rerun_blueprint as layout

DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"
DEFAULT_SAVE_PATH = Path("flight.rrd")
RERUN_HELP = f"spawn | connect[=URL] (default {DEFAULT_URL}) | save=PATH | off"
LIVE_CHUNK_S = 0.25
"""Sim time buffered between two sends in a real-time run [s]."""
BATCH_CHUNK_TICKS = 512
"""Least number of ticks buffered between two sends in a run as fast as possible."""
SENDS_PER_CHUNK = len(layout.OUTPUT_PATHS) + len(layout.INPUT_PATHS) + len(layout.ENVIRONMENT_PATHS) + 5
"""`send_columns` calls per chunk: outputs, inputs, environment, errors, K, beta, |phi_hat|, pose."""
POSE_RATE_HZ = 25.0
"""Rate of the logged 3D pose [Hz]; every tick is kept for the plots."""
CONNECT_TIMEOUT_S = 0.3
"""TCP probe of a viewer's gRPC port before connecting to it [s]."""
GRPC_FLUSH_TIMEOUT_S = 2.0
"""Longest wait at `on_end` for a live viewer to take the last data [s]."""
_OUTCOME_LEVELS = {"completed": rr.TextLogLevel.INFO, "diverged": rr.TextLogLevel.ERROR}


@dataclass(frozen=True)
class RerunTarget:
    """Where the recording goes: `kind` is 'spawn', 'connect' (to `url`), 'save' (to `path`) or 'off'."""

    kind: Literal["spawn", "connect", "save", "off"]
    url: str = DEFAULT_URL
    path: Path = DEFAULT_SAVE_PATH


def parse_rerun_target(text: str) -> RerunTarget:
    """Parse the `--rerun` option: `spawn`, `connect`, `connect=URL`, `save=PATH` or `off`."""
    kind, sep, value = text.strip().partition("=")
    if kind in ("spawn", "off") and not sep:
        return RerunTarget(kind)
    if kind == "connect":
        if not sep:
            return RerunTarget("connect")
        parts = urlsplit(value)
        if parts.scheme in ("rerun", "rerun+http", "rerun+https") and parts.hostname and _port_of(value) is not None:
            return RerunTarget("connect", url=value)
    if kind == "save" and value:
        return RerunTarget("save", path=Path(value))
    raise UsageError(f"--rerun must be one of: {RERUN_HELP}, where URL is rerun+http://HOST:PORT/proxy; got {text!r}")


def default_rerun_target(environ: Mapping[str, str]) -> RerunTarget:
    """Spawn a viewer when `environ` names a display and a viewer binary exists, else save `flight.rrd`."""
    if has_display(environ) and find_viewer() is not None:
        return RerunTarget("spawn")
    return RerunTarget("save")


def has_display(environ: Mapping[str, str]) -> bool:
    """True when `environ` names an X11 or Wayland display a viewer window can open on."""
    return bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


def find_viewer() -> Path | None:
    """The `rerun` viewer binary: on PATH, or next to this Python interpreter (an unactivated venv)."""
    on_path = shutil.which("rerun")
    if on_path:
        return Path(on_path)
    beside = Path(sys.executable).parent / "rerun"
    return beside if beside.is_file() else None


def _port_of(url: str) -> int | None:
    try:
        return urlsplit(url).port or 9876
    except ValueError:
        return None


def _reachable(url: str) -> bool:
    """True when a TCP connection to the URL's host and port opens within `CONNECT_TIMEOUT_S`."""
    try:
        with socket.create_connection((urlsplit(url).hostname, _port_of(url)), timeout=CONNECT_TIMEOUT_S):
            return True
    except OSError:
        return False


def _warn(message: str) -> None:
    print(f"warning: {message}", file=sys.stderr)


def quaternions_xyzw(roll_rad: np.ndarray, pitch_rad: np.ndarray, yaw_rad: np.ndarray) -> np.ndarray:
    """Body(FRD)-to-NED rotation of ZYX Euler angles, as `(n, 4)` quaternions `[x, y, z, w]`."""
    cr, sr = np.cos(roll_rad / 2), np.sin(roll_rad / 2)
    cp, sp = np.cos(pitch_rad / 2), np.sin(pitch_rad / 2)
    cy, sy = np.cos(yaw_rad / 2), np.sin(yaw_rad / 2)
    return np.stack(
        [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ],
        axis=-1,
    )


class _TickBuffer:
    """Preallocated rows of one chunk. Slots follow `cosim.observer`; `inputs[:, :, 2:]` hold the constant limits."""

    def __init__(self, n_rows: int, n_pose_rows: int, u_min: np.ndarray, u_max: np.ndarray) -> None:
        self.n = 0
        self.t_s = np.zeros(n_rows)
        self.outputs = np.zeros((n_rows, 4, 2))  # [channel, (y, y_ref)]
        self.e = np.zeros((n_rows, 4))
        self.inputs = np.zeros((n_rows, 4, 4))  # [input, (applied, commanded, min, max)]
        self.inputs[:, :, 2] = u_min
        self.inputs[:, :, 3] = u_max
        self.K = np.zeros((n_rows, 4))
        self.beta = np.zeros((n_rows, 4))
        self.phi_norm = np.zeros(n_rows)
        self.environment = np.zeros((n_rows, 4))  # [gust_mps, alpha_rad, airspeed_mps, altitude_m]
        self.n_pose = 0
        self.pose_t_s = np.zeros(n_pose_rows)
        self.position_ned_m = np.zeros((n_pose_rows, 3))
        self.rpy_rad = np.zeros((n_pose_rows, 3))  # [roll, pitch, yaw]

    @property
    def full(self) -> bool:
        return self.n == self.t_s.shape[0]


class RerunSink:
    """Observer that streams a run to a rerun viewer or file; a no-op when the target is off or unreachable."""

    def __init__(self, target: RerunTarget, application_id: str = "cosim") -> None:
        self.target = target
        self.application_id = application_id
        self._rec: rr.RecordingStream | None = None
        self._buf: _TickBuffer | None = None
        self._pose_every = 1
        self._control_dt_s = 0.0
        self._last_point: np.ndarray | None = None

    def on_start(self, run: RunInfo) -> None:
        self._control_dt_s = run.control_dt_s
        self._rec = self._open()
        if self._rec is None:
            return
        live_ticks = max(1, round(LIVE_CHUNK_S / run.control_dt_s))
        chunk_ticks = live_ticks if run.realtime else max(live_ticks, BATCH_CHUNK_TICKS)
        self._pose_every = max(1, round(1.0 / (POSE_RATE_HZ * run.control_dt_s)))
        self._buf = _TickBuffer(chunk_ticks, math.ceil(chunk_ticks / self._pose_every), run.u_min, run.u_max)
        self._last_point = None
        layout.log_static_styles(self._rec)
        gains = ", ".join(f"{name}={run.gains.get(name):g}" for name in run.gains.names())
        self._rec.set_time(layout.TIMELINE, duration=0.0)
        self._rec.log(
            layout.EVENTS_PATH,
            rr.TextLog(
                f"start: plant {run.plant}, {run.duration_s:g} s, control dt {run.control_dt_s:g} s, "
                f"fdm dt {run.fdm_dt_s:g} s; gains {gains}",
                level=rr.TextLogLevel.INFO,
            ),
        )

    def on_tick(self, tick: Tick) -> None:
        buf = self._buf
        if buf is None:
            return
        i = buf.n
        buf.t_s[i] = tick.t_s
        buf.outputs[i, :, 0] = tick.y
        buf.outputs[i, :, 1] = tick.y_ref
        buf.e[i] = tick.e
        buf.inputs[i, :, 0] = tick.u_applied
        buf.inputs[i, :, 1] = tick.u_cmd
        buf.K[i] = tick.K
        buf.beta[i] = tick.beta
        buf.phi_norm[i] = tick.phi_norm
        buf.environment[i] = (tick.gust_mps, tick.alpha_rad, tick.airspeed_mps, tick.altitude_m)
        if tick.k % self._pose_every == 0:
            j = buf.n_pose
            buf.pose_t_s[j] = tick.t_s
            buf.position_ned_m[j] = tick.position_ned_m
            buf.rpy_rad[j] = (tick.roll_rad, tick.pitch_rad, tick.yaw_rad)
            buf.n_pose = j + 1
        buf.n = i + 1
        if buf.full:
            self._send_chunk()

    def on_end(self, outcome: Outcome) -> None:
        rec = self._rec
        if rec is None:
            return
        self._send_chunk()
        dt = self._control_dt_s
        if outcome.gain_changes:
            changes = outcome.gain_changes
            rec.send_columns(
                layout.EVENTS_PATH,
                [rr.TimeColumn(layout.TIMELINE, duration=[(c.k + 1) * dt for c in changes])],
                rr.TextLog.columns(
                    text=[
                        f"gain {c.name}: {c.before:g} -> {c.after:g}" +
                        ("" if c.outcome == "accepted" else f" (asked {c.asked:g}: refused)")
                        for c in changes
                    ],
                    level=[rr.TextLogLevel.INFO if c.outcome == "accepted" else rr.TextLogLevel.WARN
                           for c in changes],
                ),
            )
        rec.set_time(layout.TIMELINE, duration=outcome.ticks_done * dt)
        rec.log(
            layout.EVENTS_PATH,
            rr.TextLog(
                f"{outcome.status} after {outcome.ticks_done} ticks: {outcome.message}",
                level=_OUTCOME_LEVELS.get(outcome.status, rr.TextLogLevel.WARN),
            ),
        )
        if self.target.kind == "save":
            rec.flush()
        else:
            rec.flush(timeout_sec=GRPC_FLUSH_TIMEOUT_S)
        rec.disconnect()
        self._rec = None
        self._buf = None
        if self.target.kind == "save":
            print(f"rerun recording saved; open it with: rerun {shlex.quote(str(self.target.path))}", file=sys.stderr)

    def _open(self) -> rr.RecordingStream | None:
        """A recording stream on the target, or None (after one warning) when no viewer can take it."""
        kind = self.target.kind
        if kind == "off":
            return None
        rec = rr.RecordingStream(self.application_id)
        blueprint = layout.build_blueprint()
        if kind == "save":
            rec.save(self.target.path, default_blueprint=blueprint)
            return rec
        url = self.target.url
        if kind == "spawn":
            viewer = find_viewer()
            if viewer is None or not has_display(os.environ):
                why = "no display" if viewer else "no rerun viewer binary found"
                _warn(f"{why}; not logging to rerun (use --rerun save=PATH)")
                return None
            url = DEFAULT_URL
            rr.spawn(port=_port_of(url), connect=False, executable_path=str(viewer), recording=rec)
        if not _reachable(url):
            _warn(f"no rerun viewer reachable at {url}; not logging to rerun")
            return None
        rec.connect_grpc(url, default_blueprint=blueprint)
        return rec

    def _send_chunk(self) -> None:
        """Send the buffered rows, one `send_columns` per entity, and the flown path's new segment."""
        buf, rec = self._buf, self._rec
        if buf is None or rec is None or buf.n == 0:
            return
        n = buf.n
        times = [rr.TimeColumn(layout.TIMELINE, duration=buf.t_s[:n])]
        send = rec.send_columns
        for j, path in enumerate(layout.OUTPUT_PATHS):
            send(path, times, rr.Scalars.columns(scalars=buf.outputs[:n, j]))
        send(layout.ERRORS_PATH, times, rr.Scalars.columns(scalars=buf.e[:n]))
        for j, path in enumerate(layout.INPUT_PATHS):
            send(path, times, rr.Scalars.columns(scalars=buf.inputs[:n, j]))
        send(layout.GAIN_K_PATH, times, rr.Scalars.columns(scalars=buf.K[:n]))
        send(layout.GAIN_BETA_PATH, times, rr.Scalars.columns(scalars=buf.beta[:n]))
        send(layout.PHI_NORM_PATH, times, rr.Scalars.columns(scalars=buf.phi_norm[:n]))
        environment = buf.environment[:n].copy()
        environment[:, 1] = np.degrees(environment[:, 1])
        for j, path in enumerate(layout.ENVIRONMENT_PATHS):
            send(path, times, rr.Scalars.columns(scalars=environment[:, j]))
        m = buf.n_pose
        if m:
            rpy = buf.rpy_rad[:m]
            send(
                layout.AIRCRAFT_PATH,
                [rr.TimeColumn(layout.TIMELINE, duration=buf.pose_t_s[:m])],
                rr.Transform3D.columns(
                    translation=buf.position_ned_m[:m],
                    quaternion=quaternions_xyzw(rpy[:, 0], rpy[:, 1], rpy[:, 2]),
                ),
            )
            points = buf.position_ned_m[:m]
            if self._last_point is not None:
                points = np.vstack([self._last_point, points])
            rec.set_time(layout.TIMELINE, duration=buf.pose_t_s[m - 1])
            rec.log(layout.FLIGHT_PATH_PATH, rr.LineStrips3D([points]))
            self._last_point = buf.position_ned_m[m - 1].copy()
        buf.n = 0
        buf.n_pose = 0
