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

from controller import PAPER_C, RiseController, paper_reference_model, sdu_decompose
from cosim import paper_data
from cosim.bridge import Loop, rate_ratio
from cosim.config import FlightConfig
from cosim.disturbances import GustTracker, SensorNoise
from cosim.gains import ControllerGains
from cosim.linearize import LinearModel, load_linear_model
from cosim.observer import Observer, Outcome
from cosim.paper_plant import PaperPlant
from cosim.plants import Plant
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
        return PaperPlant(model.B[:4, :2], dt_s=1.0 / config.fdm_rate_hz, x0=np.array(config.x0),
                          trim_alpha_rad=model.trim.alpha_rad, trim_theta_rad=model.trim.theta_rad)
    from cosim.jsbsim_plant import JSBSimPlant

    return JSBSimPlant(config.aircraft, config.fdm_rate_hz, paper_data.V0_MPS, paper_data.ALTITUDE_M,
                       turbulence=config.turbulence, seed=config.seed)


def nominal_sign_matrix(model: LinearModel) -> np.ndarray:
    """D of the SDU decomposition of the nominal C B: the only plant knowledge the controller gets."""
    return sdu_decompose(PAPER_C @ model.B)[1]


def build_loop(config: FlightConfig, observers: Sequence[Observer]) -> tuple[Loop, Recorder]:
    """The loop of one flight, with a `Recorder` appended to the observers."""
    config.validate()
    model = load_linear_model(config.aircraft)
    plant = build_plant(config, model)
    controller = RiseController(C=PAPER_C, D=nominal_sign_matrix(model),
                                reference=paper_reference_model(), dt_s=config.control_dt_s,
                                adaptive=config.adaptive)
    state = controller.initial_state(plant.outputs(), config.gains)
    recorder = Recorder()
    loop = Loop(plant=plant, controller=controller, state=state, gains=ControllerGains(config.gains),
                noise=SensorNoise(config.snr_array(), config.n_ticks, config.seed),
                gust=GustTracker(config.gust, plant.dt_s),
                control_dt_s=config.control_dt_s, ratio=rate_ratio(config.control_rate_hz, config.fdm_rate_hz),
                n_ticks=config.n_ticks, observers=[*observers, recorder], speed=config.speed)
    return loop, recorder


def fly(config: FlightConfig, observers: Sequence[Observer] = (),
        progress: Callable[[int], None] | None = None) -> FlightResult:
    """Fly `config` to the end (or to a divergence or Ctrl-C) and return the recording."""
    loop, recorder = build_loop(config, observers)
    wall0 = time.perf_counter()
    outcome = loop.run(progress)
    return FlightResult(recorder.recording, outcome, time.perf_counter() - wall0, config)
