"""The rerun sink against a synthetic tick stream: file contents, target parsing, a missing viewer, chunking."""

from __future__ import annotations

import math
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from cosim.errors import UsageError
from cosim.observer import Outcome, RunInfo, Tick
from cosim.sinks import rerun_sink
from cosim.sinks.rerun_blueprint import EVENTS_PATH, OUTPUT_PATHS, TIMELINE
from cosim.sinks.rerun_sink import (
    BATCH_CHUNK_TICKS,
    DEFAULT_URL,
    SENDS_PER_CHUNK,
    RerunSink,
    RerunTarget,
    default_rerun_target,
    parse_rerun_target,
    quaternions_xyzw,
)

DT_S = 0.01


class FakeGains:
    """The two gains a RunInfo needs to be printed; nothing is tuned."""

    def names(self) -> list[str]:
        return ["K_1", "BETA_1"]

    def get(self, name: str) -> float:
        return {"K_1": 300.0, "BETA_1": 2.0}[name]

    def request(self, name: str, value: float) -> float:
        return value


def run_info(n_ticks: int, realtime: bool = False) -> RunInfo:
    return RunInfo(
        plant="paper", duration_s=n_ticks * DT_S, control_dt_s=DT_S, fdm_dt_s=DT_S / 10, n_ticks=n_ticks,
        u_min=np.array([-25.0, -2000.0, -20.0, -30.0]), u_max=np.array([25.0, 2000.0, 20.0, 30.0]),
        gains=FakeGains(), realtime=realtime, home_lat_deg=47.0, home_lon_deg=8.0, home_alt_m=1000.0,
    )


def synthetic_y(k: int) -> np.ndarray:
    """Outputs `[q, v, p, r]` at tick k: distinct sines, so a slot or time mix-up changes the value."""
    t_s = k * DT_S
    return np.array([0.1 * math.sin(t_s), 2.0 * math.cos(0.5 * t_s), 0.3 * math.sin(2.0 * t_s), -0.05 * t_s])


def synthetic_y_ref(k: int) -> np.ndarray:
    return 0.9 * synthetic_y(k) + 0.01


def fly(sink: RerunSink, n_ticks: int, status: str = "completed") -> None:
    """Drive the sink like the loop does, reusing one Tick (a sink that keeps references would log garbage)."""
    sink.on_start(run_info(n_ticks))
    tick = Tick()
    for k in range(n_ticks):
        tick.k, tick.t_s = k, k * DT_S
        tick.y[:] = synthetic_y(k)
        tick.y_ref[:] = synthetic_y_ref(k)
        tick.e[:] = tick.y - tick.y_ref
        tick.u_cmd[:] = (1.0, 10.0, -1.0, 0.5)
        tick.u_applied[:] = tick.u_cmd
        tick.K[:] = 300.0
        tick.beta[:] = 2.0
        tick.phi_norm = 0.01 * k
        tick.airspeed_mps, tick.altitude_m, tick.alpha_rad = 50.0, 1000.0, 0.05
        tick.position_ned_m[:] = (50.0 * tick.t_s, 0.0, -1000.0)
        tick.yaw_rad = 0.1 * tick.t_s
        sink.on_tick(tick)
    sink.on_end(Outcome(status=status, message="synthetic run", ticks_done=n_ticks))


def rerun_cli() -> str:
    found = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
    if not Path(found).is_file():
        pytest.skip("the rerun CLI is not installed")
    return found


def logged_pairs(path: Path, entity: str) -> dict[int, list[float]]:
    """`{sim_time in ns: [y, y_ref]}` of one output entity, read back from the .rrd."""
    values: dict[int, list[float]] = {}
    for chunk in RrdReader(path).stream():
        if chunk.entity_path != f"/{entity}" or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        times = batch.column(TIMELINE).cast("int64").to_pylist()
        for t_ns, pair in zip(times, batch.column("Scalars:scalars").to_pylist()):
            values[t_ns] = pair
    return values


def logged_texts(path: Path) -> list[str]:
    """Every TextLog line of the `events` entity."""
    texts: list[str] = []
    for chunk in RrdReader(path).stream():
        if chunk.entity_path == f"/{EVENTS_PATH}":
            for row in chunk.to_record_batch().column("TextLog:text").to_pylist():
                texts += row
    return texts


def test_saved_file_verifies_and_holds_the_fed_outputs(tmp_path, capsys):
    rrd = tmp_path / "flight.rrd"
    n_ticks = 1300  # not a multiple of the chunk, so the last partial chunk must come out at on_end
    fly(RerunSink(RerunTarget("save", path=rrd)), n_ticks, status="diverged")

    verify = subprocess.run([rerun_cli(), "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=60)
    assert verify.returncode == 0, verify.stdout + verify.stderr
    assert f"rerun {rrd}" in capsys.readouterr().err  # the one command that opens the file

    for slot, entity in enumerate(OUTPUT_PATHS):
        pairs = logged_pairs(rrd, entity)
        assert len(pairs) == n_ticks  # every tick, none lost in the last partial chunk
        for k in (0, 1, 511, 512, 777, n_ticks - 1):
            t_ns = round(k * DT_S * 1e9)
            # Scalars are stored as float64, so the round trip is exact up to float64 rounding.
            np.testing.assert_allclose(pairs[t_ns], [synthetic_y(k)[slot], synthetic_y_ref(k)[slot]], rtol=1e-12)
    assert any(text.startswith("diverged after 1300 ticks: synthetic run") for text in logged_texts(rrd))


def test_parse_rerun_target_accepts_each_form():
    assert parse_rerun_target("spawn") == RerunTarget("spawn")
    assert parse_rerun_target("off") == RerunTarget("off")
    assert parse_rerun_target("connect") == RerunTarget("connect", url=DEFAULT_URL)
    url = "rerun+http://192.168.1.7:9000/proxy"
    assert parse_rerun_target(f"connect={url}") == RerunTarget("connect", url=url)
    assert parse_rerun_target("save=out/run 1.rrd") == RerunTarget("save", path=Path("out/run 1.rrd"))


@pytest.mark.parametrize(
    "text", ["", "spawn=now", "save=", "connect=http://x:1/proxy", "connect=rerun+http://h:x", "rrd"]
)
def test_parse_rerun_target_rejects_bad_text_in_one_line(text):
    with pytest.raises(UsageError) as err:
        parse_rerun_target(text)
    assert "\n" not in str(err.value) and "save=PATH" in str(err.value)


def test_default_target_spawns_only_with_display_and_viewer(monkeypatch):
    monkeypatch.setattr(rerun_sink, "find_viewer", lambda: Path("rerun"))
    assert default_rerun_target({"DISPLAY": ":0"}).kind == "spawn"
    assert default_rerun_target({"WAYLAND_DISPLAY": "wayland-0"}).kind == "spawn"
    assert default_rerun_target({}) == RerunTarget("save", path=Path("flight.rrd"))
    monkeypatch.setattr(rerun_sink, "find_viewer", lambda: None)
    assert default_rerun_target({"DISPLAY": ":0"}) == RerunTarget("save", path=Path("flight.rrd"))


def closed_port() -> int:
    """A loopback port nobody listens on: bound, then released."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_spawn_without_a_display_warns_and_the_sink_does_nothing(capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    spawned = []
    monkeypatch.setattr(rr, "spawn", lambda **kwargs: spawned.append(kwargs))
    fly(RerunSink(parse_rerun_target("spawn")), 100)
    err = capsys.readouterr().err
    assert err.count("warning:") == 1 and "not logging to rerun" in err
    assert spawned == []


def test_unreachable_viewer_warns_once_and_the_sink_does_nothing(capsys, monkeypatch):
    sends = []
    monkeypatch.setattr(rr.RecordingStream, "send_columns", lambda *args, **kwargs: sends.append(args))
    sink = RerunSink(parse_rerun_target(f"connect=rerun+http://127.0.0.1:{closed_port()}/proxy"))
    fly(sink, 600)
    err = capsys.readouterr().err
    assert err.count("warning:") == 1 and "not logging to rerun" in err
    assert sends == []


def test_sends_are_chunked(tmp_path, monkeypatch):
    sends = []
    real_send = rr.RecordingStream.send_columns

    def counting_send(self, *args, **kwargs):
        sends.append(args[0])
        real_send(self, *args, **kwargs)

    monkeypatch.setattr(rr.RecordingStream, "send_columns", counting_send)
    n_ticks = 1000
    fly(RerunSink(RerunTarget("save", path=tmp_path / "chunks.rrd")), n_ticks)
    # 1000 ticks in chunks of BATCH_CHUNK_TICKS = 512 -> 2 chunks of SENDS_PER_CHUNK calls each;
    # one call per scalar per tick would be ~40 000.
    assert 0 < len(sends) <= math.ceil(n_ticks / BATCH_CHUNK_TICKS) * SENDS_PER_CHUNK == 2 * SENDS_PER_CHUNK


def test_quaternion_of_a_pure_yaw_and_a_pure_roll():
    # Exact half-angle values; 1e-15 is float64 rounding.
    yaw = quaternions_xyzw(np.array([0.0]), np.array([0.0]), np.array([math.pi / 2]))
    np.testing.assert_allclose(yaw, [[0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)]], atol=1e-15)
    roll = quaternions_xyzw(np.array([0.3]), np.array([0.0]), np.array([0.0]))
    np.testing.assert_allclose(roll, [[math.sin(0.15), 0.0, 0.0, math.cos(0.15)]], atol=1e-15)
