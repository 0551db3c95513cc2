"""One flight: build the plant, controller, disturbances and recorder from a `FlightConfig`, and fly it.

The controller is built from what the paper lets it know: C, the reference model, the gains, the
controller period, and the sign matrix D of the SDU decomposition of a *nominal* C B. The nominal B is the
JSBSim stand-in's linearisation (`aircraft/osprey/linear_model.json`); the controller never sees the
plant it flies.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from controller import RiseController, paper_reference_model, sdu_decompose
from cosim import paper_data
from cosim.aircraft import LinearModel, load_linear_model, start_point
from cosim.bridge import Loop
from cosim.config import FlightConfig
from cosim.environment.gust import GustTracker
from cosim.environment.noise import SensorNoise
from cosim.gains import ControllerGains, gain_ranges, nominal_input_gain
from cosim.observer import Observer, Outcome
from cosim.plants.base import Plant
from cosim.plants.paper import PaperPlant
from cosim.recorder import Recorder, Recording


@dataclass(frozen=True)
class FlightResult:
    recording: Recording
    outcome: Outcome
    wall_s: float
    config: FlightConfig


def build_plant(config: FlightConfig, model: LinearModel) -> Plant:
    """The plant `config.plant` names, trimmed (JSBSim) or at its initial perturbation (paper, whose B_lon
    and trim come from the stand-in's linear `model`)."""
    if config.plant == "paper":
        return PaperPlant(model.B[:4, :2], dt_s=config.fdm_dt_s, home_deg=start_point(config.aircraft),
                          x0=np.array(config.x0),
                          trim_alpha_rad=model.trim.alpha_rad, trim_theta_rad=model.trim.theta_rad)
    from cosim.plants.jsbsim_plant import JSBSimPlant

    return JSBSimPlant(config.aircraft, config.fdm_rate_hz, paper_data.V0_MPS, paper_data.ALTITUDE_M,
                       turbulence=config.turbulence, seed=config.seed)


def nominal_sign_matrix(model: LinearModel) -> np.ndarray:
    """D of the SDU decomposition of the nominal C B: the only plant knowledge the controller gets."""
    return sdu_decompose(paper_data.C @ model.B)[1]


def build_controller(config: FlightConfig, model: LinearModel) -> RiseController:
    """The control law `config` names, told only C, the reference model and D of the nominal `model`."""
    return RiseController(C=paper_data.C, D=nominal_sign_matrix(model), reference=paper_reference_model(paper_data.C),
                          dt_s=config.control_dt_s, adaptive=config.adaptive)


def controller_gains(config: FlightConfig, model: LinearModel) -> ControllerGains:
    """`config.gains` as the table a ground station sets, with the ranges of the nominal `model`."""
    return ControllerGains(config.gains, gain_ranges(config.control_dt_s, nominal_input_gain(paper_data.C @ model.B)))


def build_loop(config: FlightConfig, observers: Sequence[Observer]) -> tuple[Loop, Recorder]:
    """The loop of one flight, with a `Recorder` appended to the observers."""
    model = load_linear_model(config.aircraft)
    plant = build_plant(config, model)
    controller = build_controller(config, model)
    state = controller.initial_state(plant.outputs(), config.gains)
    recorder = Recorder()
    loop = Loop(plant=plant, controller=controller, state=state, gains=controller_gains(config, model),
                noise=SensorNoise(config.snr_array(), config.seed),
                gust=GustTracker(config.gust, plant.dt_s),
                control_dt_s=config.control_dt_s, ratio=config.ratio,
                n_ticks=config.n_ticks, observers=[*observers, recorder], speed=config.speed)
    return loop, recorder


def fly(config: FlightConfig, observers: Sequence[Observer] = (),
        progress: Callable[[int], None] | None = None) -> FlightResult:
    """Fly `config` to the end (or to a divergence or Ctrl-C) and return the recording."""
    loop, recorder = build_loop(config, observers)
    wall0 = time.perf_counter()
    outcome = loop.run(progress)
    return FlightResult(recorder.recording, outcome, time.perf_counter() - wall0, config)
