"""The RISE + adaptive model-reference tracking controller of the paper (Sections 3 and 5): numpy, with the
step also compiled for a batch of aircraft (`controller.kernel`, numba).

It knows C, the signs D of CB's SDU factorisation, the reference model and the gains; never A, B or f.
"""

from controller.projection import project_ball
from controller.reference import (
    PAPER_A_M,
    PAPER_B_M,
    PAPER_EXCITATION,
    ReferenceModel,
    ReferencePropagator,
    SineExcitation,
    paper_reference_input,
    paper_reference_input_rate,
    paper_reference_model,
)
from controller.regressor import Regressor, pack_parameters, regressor_size
from controller.rise import RiseController, RiseGains, RiseState, RiseTelemetry
from controller.sdu import SDUError, sdu_decompose

__all__ = [
    "PAPER_A_M", "PAPER_B_M", "PAPER_EXCITATION", "SineExcitation", "ReferenceModel", "ReferencePropagator",
    "paper_reference_input", "paper_reference_input_rate", "paper_reference_model", "Regressor", "pack_parameters",
    "regressor_size",
    "RiseController", "RiseGains", "RiseState", "RiseTelemetry", "SDUError", "sdu_decompose", "project_ball",
]
