"""The outer loop in the rerun recording (issue 10): commanded against actual bank, pitch, altitude, airspeed
and heading, and the loiter circle with its centre in the 3D view; none of it in the paper's manoeuvre."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rerun.chunk import RrdReader

from cosim.config import FlightConfig
from cosim.flight import fly
from cosim.observer import GUIDANCE_SLOTS
from cosim.sinks import rerun_blueprint as layout
from cosim.sinks.rerun_sink import RerunSink
from cosim.sinks.rerun_target import RerunTarget
from test_rerun_sink import logged_pairs

G = GUIDANCE_SLOTS


def _recorded(tmp_path, **settings):
    rrd = tmp_path / "flight.rrd"
    sink = RerunSink(RerunTarget("save", path=rrd))
    result = fly(FlightConfig(**settings), [sink])
    sink.close()
    return rrd, result.recording


def _entities(rrd) -> set[str]:
    return {chunk.entity_path for chunk in RrdReader(rrd).stream()}


@pytest.mark.slow
def test_the_outer_loop_tab_and_the_loiter_circle_are_in_the_file(tmp_path):
    rrd, rec = _recorded(tmp_path, duration_s=3.0, manoeuvre="loiter")
    g, att = rec["guidance"], rec["attitude_rad"]
    bank, altitude = logged_pairs(rrd, "outer/bank_deg"), logged_pairs(rrd, "outer/altitude_m")
    airspeed, heading = logged_pairs(rrd, "outer/airspeed_mps"), logged_pairs(rrd, "outer/heading_deg")
    assert len(bank) == len(rec)  # every tick
    for k in (0, 1234, len(rec) - 1):
        t_ns = round(rec["t_s"][k] * 1e9)
        # float64 scalars: exact up to the degree conversion's rounding (1e-12 relative)
        np.testing.assert_allclose(bank[t_ns], np.degrees([g[k, G["roll_cmd_rad"]], att[k, 0]]), rtol=1e-12,
                                   atol=1e-12)
        np.testing.assert_allclose(altitude[t_ns], [g[k, G["altitude_cmd_m"]], rec["altitude_m"][k]], rtol=1e-12)
        np.testing.assert_allclose(airspeed[t_ns], [g[k, G["airspeed_cmd_mps"]], rec["airspeed_mps"][k]],
                                   rtol=1e-12)
        # the heading drawn continuous: the yaw up to whole turns (JSBSim starts at 2 pi)
        assert abs((heading[t_ns][1] - math.degrees(att[k, 2]) + 180.0) % 360.0 - 180.0) < 1e-9
    assert max(abs(v[0]) for v in bank.values()) > 20.0  # the loiter banks (towards 17.7 deg, 35 deg at most)
    circles = [chunk for chunk in RrdReader(rrd).stream()
               if chunk.entity_path == f"/{layout.LOITER_CIRCLE_PATH}" and not chunk.is_static]
    assert circles
    points = np.array(circles[-1].to_record_batch().column("LineStrips3D:strips").to_pylist()[-1][0])
    # 200 m about home at the commanded 60 m (z down): float32 positions, 1e-4 m
    np.testing.assert_allclose(np.hypot(points[:, 0], points[:, 1]), 200.0, atol=1e-3)
    np.testing.assert_allclose(points[:, 2], -60.0, atol=1e-3)
    assert f"/{layout.LOITER_CENTRE_PATH}" in _entities(rrd)


def test_the_paper_manoeuvre_logs_no_outer_loop(tmp_path):
    rrd, _ = _recorded(tmp_path, duration_s=0.6, manoeuvre="paper")
    logged = [c.entity_path for c in RrdReader(rrd).stream() if not c.is_static]  # styles are static
    assert "/outputs/q" in logged  # the flight is there ...
    assert not [e for e in logged if e.startswith("/outer/") or e.startswith("/world/loiter")]  # ... no outer loop
