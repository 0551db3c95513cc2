"""The per-component profile of `scripts/bench.py --profile`: where a tick of the single-flight loop goes.

Each component of a built `cosim.bridge.Loop` is wrapped in place by a perf_counter timer; the wrapper's own
cost per call (measured on an empty function) is subtracted. "bridge glue" is the rest of the tick. Case b1
(JSBSim) and c (paper plant), 20 s, the default rates, the gust of `cosim fly --gust`, the recorder only.
"""

from __future__ import annotations

import time
from collections import defaultdict

import cosim.bridge as bridge
from cosim.config import FlightConfig
from cosim.environment.gust import CosineGust
from cosim.flight import build_loop, fly

PROFILE_S = 20.0
COMPONENTS = (
    ("controller.step", "controller step (RISE + regressor)"),
    ("plant.step", "plant steps (2 per tick)"),
    ("plant.sample", "plant sample (outputs, telemetry)"),
    ("recorder.on_tick", "recorder"),
    ("noise.sample", "sensor noise"),
    ("plant.set_input", "set input"),
    ("gust", "gust wind (tracker, set wind)"),
    ("divergence", "divergence check"),
    ("controller.telemetry", "controller telemetry (K, beta, phi)"),
)


def _timed(f, label: str, totals: dict, counts: dict):
    clock = time.perf_counter

    def wrapper(*args):
        t0 = clock()
        out = f(*args)
        totals[label] += clock() - t0
        counts[label] += 1
        return out

    return wrapper


def _wrapper_cost_s() -> float:
    totals, counts = defaultdict(float), defaultdict(int)
    f = _timed(lambda: None, "x", totals, counts)
    n = 200_000
    t0 = time.perf_counter()
    for _ in range(n):
        f()
    return (time.perf_counter() - t0) / n


def profile(plant: str) -> dict[str, float]:
    """us per tick per component of a `PROFILE_S` flight on `plant`, and the total."""
    config = FlightConfig(plant=plant, duration_s=PROFILE_S, gust=CosineGust(), speed=0.0)
    fly(FlightConfig(plant=plant, duration_s=1e-3, gust=CosineGust()))  # compile or load the kernels first
    loop, recorder = build_loop(config, [])
    totals, counts = defaultdict(float), defaultdict(int)
    ctrl, plant_obj, gust = loop.controller, loop.plant, loop.gust
    ctrl.step = _timed(ctrl.step, "controller.step", totals, counts)
    ctrl.telemetry = _timed(ctrl.telemetry, "controller.telemetry", totals, counts)
    plant_obj.step = _timed(plant_obj.step, "plant.step", totals, counts)
    plant_obj.sample = _timed(plant_obj.sample, "plant.sample", totals, counts)
    plant_obj.set_input = _timed(plant_obj.set_input, "plant.set_input", totals, counts)
    plant_obj.set_wind_ned_mps = _timed(plant_obj.set_wind_ned_mps, "gust", totals, counts)
    gust.wind_ned_mps = _timed(gust.wind_ned_mps, "gust", totals, counts)
    loop.noise.sample = _timed(loop.noise.sample, "noise.sample", totals, counts)
    recorder.on_tick = _timed(recorder.on_tick, "recorder.on_tick", totals, counts)
    loop.observers[-1] = recorder
    divergence = bridge._divergence
    bridge._divergence = _timed(divergence, "divergence", totals, counts)
    try:
        wall0 = time.perf_counter()
        outcome = loop.run()
        wall_s = time.perf_counter() - wall0
    finally:
        bridge._divergence = divergence
    ticks = outcome.ticks_done
    overhead = _wrapper_cost_s()
    per_tick = {label: 1e6 * (totals[label] - overhead * counts[label]) / ticks for label, _ in COMPONENTS}
    total = 1e6 * (wall_s - overhead * sum(counts.values())) / ticks
    per_tick["bridge glue"] = total - sum(per_tick.values())
    per_tick["total"] = total
    return per_tick


def print_profile() -> None:
    for plant in ("jsbsim", "paper"):
        rows = profile(plant)
        total = rows["total"]
        print(f"{plant}: us per controller tick (share)")
        for key, label in (*COMPONENTS, ("bridge glue", "bridge glue (the rest)"), ("total", "total")):
            print(f"    {label:<38}{rows[key]:6.1f} ({100 * rows[key] / total:3.0f} %)")
