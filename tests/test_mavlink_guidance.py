"""The outer loop over MAVLink (issue 10): DO_REPOSITION accepted, recorded and flown, or denied while the
flight goes on; the manoeuvre in HEARTBEAT and STATUSTEXT; NAV_CONTROLLER_OUTPUT at 10 Hz of sim time
with the outer loop's commands. One 8 s hold on JSBSim with a ground station on 127.0.0.1."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2

from controller.outer_loop import MANOEUVRES
from cosim.config import FlightConfig
from cosim.flight import fly
from cosim.geodesy import LocalFrame
from cosim.observer import GUIDANCE_SLOTS, Tick
from cosim.sinks.mavlink_guidance import heartbeat
from cosim.sinks.mavlink_sink import MavlinkSink
from cosim.tasks import TaskRequests
from test_mavlink_sink import GroundStation

pytestmark = pytest.mark.slow
"""The tests share one flight of several seconds with a ground station (the `flight` fixture)."""

K_MOVE = 2000
"""The tick (2 s) at which the station asks for the loiter."""


class Station:
    """An observer placed before the sink: the ground station receives on every tick (so that its socket
    never overflows) and calls `ask(gcs)` during tick K_MOVE."""

    def __init__(self, gcs: GroundStation, ask):
        self.gcs, self.ask = gcs, ask

    def on_start(self, run) -> None:
        pass

    def on_tick(self, tick) -> None:
        self.gcs.receive(0.0)
        if tick.k == K_MOVE:
            self.ask(self.gcs)

    def on_end(self, outcome) -> None:
        pass


@pytest.fixture(scope="module")
def flight():
    """8 s of the default hold; at 2 s the station asks, in one burst: a loiter 400 m north of home at 80 m
    above home (COMMAND_INT, relative frame), then four requests that cannot be flown (COMMAND_LONG with a
    NaN latitude, COMMAND_INT at latitude 91 deg, a point 50 km away, an altitude of 1000 m)."""
    station = GroundStation()
    try:
        home = fly(FlightConfig(duration_s=0.001)).recording.run
        frame = LocalFrame(home.home_lat_deg, home.home_lon_deg)
        (lat, lon), (far_lat, far_lon) = frame.geodetic(400.0, 0.0), frame.geodetic(50_000.0, 0.0)

        def ask(gcs: GroundStation) -> None:
            c, rel = gcs.codec, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
            cmd = mavlink2.MAV_CMD_DO_REPOSITION
            gcs.send(c.command_int_encode(1, 1, rel, cmd, 0, 0, -1, 0, 0, math.nan,
                                          round(lat * 1e7), round(lon * 1e7), 80.0))
            gcs.send(c.command_long_encode(1, 1, cmd, 0, -1, 0, 0, math.nan, math.nan, lon, 70.0))
            gcs.send(c.command_int_encode(1, 1, rel, cmd, 0, 0, -1, 0, 0, math.nan, 910_000_000, 0, 70.0))
            gcs.send(c.command_int_encode(1, 1, rel, cmd, 0, 0, -1, 0, 0, math.nan,
                                          round(far_lat * 1e7), round(far_lon * 1e7), 70.0))
            gcs.send(c.command_long_encode(1, 1, cmd, 0, -1, 0, 0, math.nan, lat, lon, 1000.0))

        result = fly(FlightConfig(duration_s=8.0), [Station(station, ask), MavlinkSink(station.url)])
        station.receive(0.0)
        yield result, station, home
    finally:
        station.close()


def test_a_reposition_is_accepted_recorded_and_flown(flight):
    result, station, home = flight
    assert result.outcome.status == "completed"
    acks = [m for m in station.of_type("COMMAND_ACK") if m.command == mavlink2.MAV_CMD_DO_REPOSITION]
    assert [a.result for a in acks] == [mavlink2.MAV_RESULT_ACCEPTED] + [mavlink2.MAV_RESULT_DENIED] * 4
    accepted, *refused = result.outcome.repositions
    assert accepted.accepted and not any(r.accepted for r in refused) and len(refused) == 4
    assert accepted.k == K_MOVE + 1  # asked during tick K_MOVE, flown from the next
    assert accepted.north_m == pytest.approx(400.0, abs=0.01) and accepted.east_m == pytest.approx(0.0, abs=0.01)
    assert accepted.altitude_m == pytest.approx(80.0 + home.home_alt_m)
    g = result.recording["guidance"]
    col = GUIDANCE_SLOTS
    before, after = g[K_MOVE], g[-1]
    assert MANOEUVRES[int(before[col["manoeuvre"]])] == "hold"
    assert MANOEUVRES[int(after[col["manoeuvre"]])] == "loiter"
    assert after[col["centre_north_m"]] == pytest.approx(400.0, abs=0.01) and after[col["radius_m"]] == 200.0
    # the altitude command slews to the new altitude at 2 m/s: 20 m in 10 s, 6 s after the request
    assert after[col["altitude_cmd_m"]] == pytest.approx(60.0 + 2.0 * (8.0 - 2.0 - 0.02), abs=0.1)
    assert result.recording["altitude_m"][-1] > 65.0  # and the aircraft climbs after it


def statustexts(station: GroundStation) -> list[str]:
    """The STATUSTEXTs received, their 50-character chunks joined (a chunk of seq 0 starts a text)."""
    texts: list[str] = []
    for m in station.of_type("STATUSTEXT"):
        if m.chunk_seq == 0:
            texts.append("")
        texts[-1] += m.text
    return texts


def test_each_refusal_says_why(flight):
    _, station, _ = flight
    texts = statustexts(station)
    assert texts[0].startswith("manoeuvre: hold 60 m, 25.0 m/s")
    assert any(t.startswith("reposition: loiter about") for t in texts)
    assert any(t.startswith("manoeuvre: loiter r 200 m about N 400 E 0 m") for t in texts)
    denied = [t for t in texts if t.startswith("reposition denied")]
    assert len(denied) == 4
    assert "finite" in denied[0] and "[-90, 90]" in denied[1] and "beyond 2000 m" in denied[2]
    assert "above home" in denied[3]


def test_heartbeat_names_the_manoeuvre(flight):
    _, station, _ = flight
    # pymavlink's own mode mapping (what MAVProxy shows): ArduPlane's names for a fixed wing
    modes = [mavutil.mode_string_v10(m) for m in station.of_type("HEARTBEAT")]
    # 1 Hz: the hold at 0, 1 and 2 s (asked during tick 2000, the loiter is flown from the next), then the
    # loiter the station asked for
    assert modes == ["CRUISE"] * 3 + ["GUIDED"] * 5
    assert all(m.autopilot == mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA for m in station.of_type("HEARTBEAT"))


@pytest.mark.parametrize("manoeuvre, guided, name", [
    ("paper", False, "ACRO"), ("hold", False, "CRUISE"), ("loiter", False, "LOITER"), ("loiter", True, "GUIDED"),
    ("paper", True, "ACRO"), ("hold", True, "CRUISE"),  # an accepted reposition names only the loiter it flies
])
def test_each_manoeuvre_has_its_arduplane_name_on_the_wire(manoeuvre, guided, name):
    tick = Tick()
    tick.guidance[GUIDANCE_SLOTS["manoeuvre"]] = MANOEUVRES.index(manoeuvre)
    codec = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    (decoded,) = mavlink2.MAVLink(None).parse_buffer(heartbeat(codec, tick, guided).pack(codec))
    assert mavutil.mode_string_v10(decoded) == name
    # QGroundControl names a mode by ArduPilot's table only when the autopilot says ArduPilot
    assert decoded.autopilot == mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert decoded.base_mode & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    table = mavutil.mode_mapping_bynumber(mavlink2.MAV_TYPE_FIXED_WING)
    assert table[decoded.custom_mode] == name


def test_nav_controller_output_carries_the_outer_loop_at_10_hz(flight):
    result, station, _ = flight
    navs = station.of_type("NAV_CONTROLLER_OUTPUT")
    assert len(navs) == 80  # 10 Hz of sim time over 8 s (ticks 0, 100, ..., 7900): >= 5 Hz as asked
    g = result.recording["guidance"]
    col = GUIDANCE_SLOTS
    for j, nav in enumerate(navs):
        row = g[100 * j]
        # float32 on the wire: 1e-5 relative; integer fields rounded to whole degrees and metres
        assert nav.nav_roll == pytest.approx(math.degrees(row[col["roll_cmd_rad"]]), rel=1e-5, abs=1e-5)
        assert nav.nav_pitch == pytest.approx(math.degrees(row[col["pitch_cmd_rad"]]), rel=1e-5, abs=1e-5)
        assert nav.alt_error == pytest.approx(-row[col["altitude_error_m"]], rel=1e-5, abs=1e-5)
        assert nav.wp_dist == round(row[col["target_distance_m"]])
    late = navs[-1]  # in the loiter: heading for the circle 400 m north, flying north from about 200 m
    assert late.wp_dist > 0 and late.xtrack_error == pytest.approx(late.wp_dist - 200.0, abs=1.0)


def test_task_requests_refuse_what_cannot_be_flown():
    from controller.outer_loop import Task

    assert not TaskRequests(None, 45.0, 7.0, 0.0).reposition(45.0, 7.0).accepted  # no outer loop
    assert not TaskRequests(Task(), 45.0, 7.0, 0.0, can_loiter=False).reposition(45.0, 7.0).accepted
    tasks = TaskRequests(Task(), 45.0, 7.0, 0.0)
    for lat, lon, alt in ((math.inf, 7.0, 60.0), (45.0, 181.0, 60.0), (45.0, 7.0, 20.0), (45.0, 7.0, math.inf)):
        assert not tasks.reposition(lat, lon, alt).accepted
    assert tasks.task == Task() and tasks.apply(5) is None  # refusals move nothing ...
    assert len(tasks.changes) == 4 and {r.k for r in tasks.changes} == {5}  # ... and are recorded
    kept = tasks.reposition(45.001, 7.0)  # NaN altitude: keep it
    assert kept.accepted and tasks.apply(6).altitude_m == 60.0 and tasks.task.manoeuvre == "loiter"
    assert tasks.task.centre_north_m == pytest.approx(np.radians(0.001) * 6_371_000.0)
