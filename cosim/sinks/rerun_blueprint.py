"""Where the rerun sink logs each signal, how each series is drawn, and how the viewer lays them out.

Entity tree (all series on the `sim_time` timeline, a duration in seconds = `Tick.t_s`):
- `outputs/{q,v,p,r}`: two series each, `[y, y_ref]`.
- `errors`: four series `[e_q, e_v, e_p, e_r]`.
- `inputs/{elevator,thrust,aileron,rudder}`: four series `[applied, commanded, min, max]`, paper input
  units (deg, N, deg, deg), perturbations from trim.
- `adaptation/K`, `adaptation/beta`: four series each, one per output channel; `adaptation/phi_norm`.
- `environment/{gust_mps, alpha_deg, airspeed_mps, altitude_m}` (`gust_mps`: the gust's magnitude).
- `world`: NED frame (x north, y east, z down; `ViewCoordinates.RIGHT_HAND_Z_DOWN`), metres from home.
  `world/aircraft` carries the body-to-NED `Transform3D` (body axes FRD); `world/aircraft/shape` holds
  boxes for fuselage, wing and tail; `world/path` holds the flown path as one line strip per chunk.
- `events`: text log (run start, gain changes, outcome).
"""

from __future__ import annotations

import rerun as rr
import rerun.blueprint as rrb

from cosim.slots import INPUTS, OUTPUTS

TIMELINE = "sim_time"

OUTPUT_LABELS = tuple((s.symbol, s.unit) for s in OUTPUTS)
INPUT_LABELS = tuple((s.symbol, s.unit) for s in INPUTS)
OUTPUT_PATHS = tuple(f"outputs/{name}" for name, _ in OUTPUT_LABELS)
INPUT_PATHS = tuple(f"inputs/{name}" for name, _ in INPUT_LABELS)
ERRORS_PATH = "errors"
GAIN_K_PATH = "adaptation/K"
GAIN_BETA_PATH = "adaptation/beta"
PHI_NORM_PATH = "adaptation/phi_norm"
ENVIRONMENT_PATHS = (
    "environment/gust_mps",
    "environment/alpha_deg",
    "environment/airspeed_mps",
    "environment/altitude_m",
)
"""One plot each, in the column order of the sink's environment buffer."""
ENVIRONMENT_TITLES = ("gust |w| [m/s]", "alpha [deg]", "airspeed [m/s]", "altitude [m]")
WORLD_PATH = "world"
AIRCRAFT_PATH = "world/aircraft"
FLIGHT_PATH_PATH = "world/path"
EVENTS_PATH = "events"

AIRCRAFT_DRAW_SCALE = 4.0
"""The aircraft is drawn this many times its size so that it stays visible along a path of kilometres."""

_BLUE, _ORANGE, _GREY, _RED = (31, 119, 180), (255, 127, 14), (150, 150, 150), (214, 39, 40)
_CHANNEL_COLORS = [_BLUE, _ORANGE, (44, 160, 44), (148, 103, 189)]


def log_static_styles(rec: rr.RecordingStream) -> None:
    """Series names and colours, the world frame convention and the aircraft's shape (all static)."""
    for (name, _), path in zip(OUTPUT_LABELS, OUTPUT_PATHS):
        lines = rr.SeriesLines(names=[name, f"{name}_ref"], colors=[_BLUE, _ORANGE], widths=[2.0, 1.5])
        rec.log(path, lines, static=True)
    channels = [name for name, _ in OUTPUT_LABELS]
    rec.log(ERRORS_PATH, rr.SeriesLines(names=[f"e_{c}" for c in channels], colors=_CHANNEL_COLORS), static=True)
    for (name, _), path in zip(INPUT_LABELS, INPUT_PATHS):
        rec.log(
            path,
            rr.SeriesLines(
                names=[f"{name} applied", f"{name} commanded", "min", "max"],
                colors=[_BLUE, _ORANGE, _RED, _RED],
                widths=[2.0, 1.0, 1.0, 1.0],
            ),
            static=True,
        )
    for path, gain in ((GAIN_K_PATH, "K"), (GAIN_BETA_PATH, "beta")):
        rec.log(path, rr.SeriesLines(names=[f"{gain}_{c}" for c in channels], colors=_CHANNEL_COLORS), static=True)
    rec.log(PHI_NORM_PATH, rr.SeriesLines(names=["|phi_hat|"]), static=True)
    for path, title in zip(ENVIRONMENT_PATHS, ENVIRONMENT_TITLES):
        rec.log(path, rr.SeriesLines(names=[title]), static=True)
    rec.log(WORLD_PATH, rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
    rec.log(f"{AIRCRAFT_PATH}/shape", rr.Transform3D(scale=AIRCRAFT_DRAW_SCALE), static=True)
    # Body axes FRD (x forward, y right wing, z down), metres: fuselage, wing, tailplane, fin.
    rec.log(
        f"{AIRCRAFT_PATH}/shape",
        rr.Boxes3D(
            centers=[[0.0, 0.0, 0.0], [0.4, 0.0, 0.0], [-3.4, 0.0, 0.0], [-3.4, 0.0, -0.7]],
            half_sizes=[[4.0, 0.45, 0.45], [0.8, 5.5, 0.06], [0.4, 1.8, 0.04], [0.4, 0.04, 0.7]],
            colors=[(220, 220, 230), _BLUE, _BLUE, _ORANGE],
            fill_mode="solid",
        ),
        static=True,
    )
    path_style = rr.LineStrips3D.from_fields(colors=[_ORANGE], radii=[rr.Radius.ui_points(1.5)])
    rec.log(FLIGHT_PATH_PATH, path_style, static=True)


def build_blueprint() -> rrb.Blueprint:
    """Tabs of plots on the left (tracking, inputs, gains, environment); the 3D pose and the event log on the right."""
    tracking = rrb.Vertical(
        rrb.Grid(
            *(
                rrb.TimeSeriesView(origin=path, name=f"{name} vs {name}_ref [{unit}]")
                for (name, unit), path in zip(OUTPUT_LABELS, OUTPUT_PATHS)
            )
        ),
        rrb.TimeSeriesView(origin=ERRORS_PATH, name="tracking errors e = y - y_ref"),
        row_shares=[3.0, 1.0],
        name="Tracking",
    )
    inputs = rrb.Grid(
        *(
            rrb.TimeSeriesView(origin=path, name=f"{name} [{unit}] with limits")
            for (name, unit), path in zip(INPUT_LABELS, INPUT_PATHS)
        ),
        name="Inputs",
    )
    adaptation = rrb.Vertical(
        rrb.TimeSeriesView(origin=GAIN_K_PATH, name="K"),
        rrb.TimeSeriesView(origin=GAIN_BETA_PATH, name="beta"),
        rrb.TimeSeriesView(origin=PHI_NORM_PATH, name="|phi_hat|"),
        name="Gains & adaptation",
    )
    environment = rrb.Grid(
        *(rrb.TimeSeriesView(origin=path, name=title) for path, title in zip(ENVIRONMENT_PATHS, ENVIRONMENT_TITLES)),
        name="Environment",
    )
    whole_past = rrb.VisibleTimeRange(
        TIMELINE, start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative()
    )
    pose = rrb.Spatial3DView(origin=WORLD_PATH, name="pose and path (NED)", time_ranges=whole_past)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Tabs(tracking, inputs, adaptation, environment),
            rrb.Vertical(pose, rrb.TextLogView(origin=EVENTS_PATH, name="events"), row_shares=[3.0, 1.0]),
            column_shares=[3.0, 2.0],
        ),
    )
