"""What `--rerun` names (`parse_rerun_target`, `default_rerun_target`), apart from the sink itself
(`cosim.sinks.rerun_sink`), so that reading and checking the flag loads no rerun (0.6 s): a flight with
`--rerun off` never imports it. Every server binds `LOOPBACK`."""

from __future__ import annotations

import importlib.util
import os
import shutil
import socket
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Literal
from urllib.parse import urlsplit

from cosim.errors import UsageError

LOOPBACK = "127.0.0.1"
DEFAULT_URL = f"rerun+http://{LOOPBACK}:9876/proxy"
DEFAULT_SAVE_PATH = Path("flight.rrd")
DEFAULT_WEB_PORT = 9090
RERUN_HELP = f"spawn | connect[=URL] (default {DEFAULT_URL}) | serve[=PORT] (default {DEFAULT_WEB_PORT}) | save=PATH | off"


@dataclass(frozen=True)
class RerunTarget:
    """Where the recording goes: `kind` is 'spawn', 'connect' (to `url`), 'serve' (web viewer on `port`),
    'save' (to `path`) or 'off'."""

    kind: Literal["spawn", "connect", "serve", "save", "off"]
    url: str = DEFAULT_URL
    path: Path = DEFAULT_SAVE_PATH
    port: int = DEFAULT_WEB_PORT

    @property
    def grpc_port(self) -> int:
        """`serve`: the port of the data server the web page reads from, `port + 1`."""
        return self.port + 1


def parse_rerun_target(text: str) -> RerunTarget:
    """Parse the `--rerun` option: `spawn`, `connect`, `connect=URL`, `serve`, `serve=PORT`, `save=PATH`, `off`."""
    kind, sep, value = text.strip().partition("=")
    if kind in ("spawn", "off", "serve", "connect") and not sep:
        return RerunTarget(kind)
    if kind == "connect":
        parts = urlsplit(value)
        if parts.scheme in ("rerun", "rerun+http", "rerun+https") and parts.hostname and port_of(value) is not None:
            return RerunTarget("connect", url=value)
    if kind == "serve" and value.isdigit() and 1 <= int(value) <= 65534:
        return RerunTarget("serve", port=int(value))
    if kind == "save" and value:
        return RerunTarget("save", path=Path(value))
    raise UsageError(f"--rerun must be one of: {RERUN_HELP}, where URL is rerun+http://HOST:PORT/proxy and PORT "
                     f"1-65534; got {text!r}")


def check_serve_ports(target: RerunTarget) -> None:
    """A `UsageError` unless the web and data ports of a `serve` target are free on 127.0.0.1."""
    for port in (target.port, target.grpc_port):
        with socket.socket() as probe:
            try:
                probe.bind((LOOPBACK, port))
            except OSError as exc:
                raise UsageError(f"--rerun serve={target.port} needs ports {target.port} and {target.grpc_port} "
                                 f"on {LOOPBACK}; {port}: {exc.strerror}") from None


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


def binary_of(viewer: Path) -> Path:
    """The program `viewer` runs: pip's `rerun` on PATH is a Python launcher that starts the bundled binary
    as its own child, which a death signal sent to the launcher would not reach (`cosim.children`); this is
    that binary (of the rerun_cli package beside this interpreter's rerun SDK) when `viewer` is a script and
    the binary exists, else `viewer` itself."""
    try:
        with open(viewer, "rb") as program:
            if program.read(2) != b"#!":
                return viewer
    except OSError:
        return viewer
    spec = importlib.util.find_spec("rerun_cli")
    for folder in (spec.submodule_search_locations or []) if spec is not None else []:
        bundled = Path(folder) / ("rerun.exe" if sys.platform.startswith("win") else "rerun")
        if bundled.is_file() and os.access(bundled, os.X_OK):
            return bundled
    return viewer


def port_of(url: str) -> int | None:
    """The port a rerun URL names (9876, rerun's own, when it names none); None when it is not a number."""
    try:
        return urlsplit(url).port or 9876
    except ValueError:
        return None
