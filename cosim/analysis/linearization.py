"""The stand-in's linearisation at trim against the paper's Eq. (40): entry and eigenvalue tolerances, modes.

Slots: `x = [v, alpha, q, theta, beta, p, r, phi]` (m/s, rad, rad/s, rad, rad, rad/s, rad/s, rad, perturbations
from trim), `u = [elevator_deg, thrust_n, aileron_deg, rudder_deg]` (the paper's units, `cosim.units`),
`y = C x = [q, v, p, r]`. The linearisation is JSBSim's own (jsbsim.FGLinearization, via `JSBSimFDM.linearize`);
the model it gives is kept by `cosim.aircraft`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import linear_sum_assignment

from cosim import paper_data
from cosim.aircraft import LinearModel, TrimPoint
from cosim.units import PAPER_PER_SI

if TYPE_CHECKING:
    from cosim.plants.fdm import JSBSimFDM

RELATIVE_TOLERANCE = 0.10   # entries and eigenvalues of magnitude >= LARGE
ABSOLUTE_TOLERANCE = 0.10   # entries smaller than LARGE
EIGEN_ABSOLUTE_TOLERANCE = 0.05
LARGE = 0.5
LON, LAT = slice(0, 4), slice(4, 8)


def linearize_at_trim(fdm: JSBSimFDM, trim: TrimPoint) -> LinearModel:
    """Linearise `fdm`, which must sit at `trim`; B converted to the paper's input units."""
    a_full, b_si = fdm.linearize()
    return LinearModel(A_full=a_full, A_paper_form=a_full - paper_data.gravity_jacobian(),
                       B=b_si / PAPER_PER_SI[None, :], C=paper_data.C.copy(), trim=trim)


def entry_tolerance(paper: np.ndarray) -> np.ndarray:
    """Allowed |error| per entry: 10 % of |paper| where |paper| >= 0.5, else 0.1 absolute."""
    return np.where(np.abs(paper) >= LARGE, RELATIVE_TOLERANCE * np.abs(paper), ABSOLUTE_TOLERANCE)


def eigen_tolerance(paper: np.ndarray) -> np.ndarray:
    """Allowed |error| per eigenvalue: 10 % of |lambda|, or 0.05 absolute for |lambda| < 0.5."""
    return np.where(np.abs(paper) >= LARGE, RELATIVE_TOLERANCE * np.abs(paper), EIGEN_ABSOLUTE_TOLERANCE)


def paper_blocks() -> dict[str, np.ndarray]:
    """The paper's A + df/dx blocks and B_LAT, the form JSBSim's full Jacobian is compared in."""
    full = paper_data.full_jacobian_at_trim()
    return {"A_lon": full[LON, LON], "A_lat": full[LAT, LAT], "B_lat": paper_data.B_LAT}


def standin_blocks(model: LinearModel) -> dict[str, np.ndarray]:
    return {"A_lon": model.A_full[LON, LON], "A_lat": model.A_full[LAT, LAT], "B_lat": model.B[LAT, 2:4],
            "B_lon": model.B[LON, 0:2]}


def matched_eigenvalues(paper_matrix: np.ndarray, ours_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues of both, paired by least total distance; sorted by the paper's magnitude."""
    lp, lo = np.linalg.eigvals(paper_matrix), np.linalg.eigvals(ours_matrix)
    rows, cols = linear_sum_assignment(np.abs(lp[:, None] - lo[None, :]))
    order = np.argsort(-np.abs(lp[rows]))
    return lp[rows][order], lo[cols][order]


def mode_table(a_full: np.ndarray) -> dict[str, dict]:
    """Short period, phugoid, roll, dutch roll, spiral from the lon and lat blocks (identified by size)."""
    modes = {}
    lon = sorted(np.linalg.eigvals(a_full[LON, LON]), key=abs)
    lat = sorted(np.linalg.eigvals(a_full[LAT, LAT]), key=abs)
    modes["phugoid"] = _mode(lon[0:2])
    modes["short_period"] = _mode(lon[2:4])
    lat_complex = [e for e in lat if abs(e.imag) > 1e-9]
    lat_real = sorted((e for e in lat if abs(e.imag) <= 1e-9), key=abs)
    if len(lat_complex) == 2 and len(lat_real) == 2:
        modes["spiral"] = _mode(lat_real[0:1])
        modes["dutch_roll"] = _mode(lat_complex)
        modes["roll"] = _mode(lat_real[1:2])
    return modes


def _mode(eigs: list[complex]) -> dict:
    e = eigs[0]
    if len(eigs) == 2 and abs(e.imag) > 1e-9:
        wn = abs(e)
        return {"eigenvalues": [[x.real, x.imag] for x in eigs], "wn_rps": wn, "damping": -e.real / wn}
    return {"eigenvalues": [[x.real, x.imag] for x in eigs],
            "time_constants_s": [(-1.0 / x.real if x.real != 0 else float("inf")) for x in eigs]}


def compare(model: LinearModel) -> dict:
    """Every entry and eigenvalue against the paper, with pass flags; JSON-ready."""
    paper, ours = paper_blocks(), standin_blocks(model)
    entries = {}
    passed = True
    for key, ref in paper.items():
        err = ours[key] - ref
        ok = np.abs(err) <= entry_tolerance(ref)
        passed &= bool(ok.all())
        entries[key] = {"paper": ref.tolist(), "standin": ours[key].tolist(), "abs_error": np.abs(err).tolist(),
                        "rel_error": (np.abs(err) / np.maximum(np.abs(ref), 1e-12)).tolist(), "ok": ok.tolist()}
    lp, lo = matched_eigenvalues(paper_data.full_jacobian_at_trim(), model.A_full)
    eig_ok = np.abs(lo - lp) <= eigen_tolerance(lp)
    passed &= bool(eig_ok.all())
    coupling = max(np.abs(model.A_full[LON, LAT]).max(), np.abs(model.A_full[LAT, LON]).max())
    return {
        "A_form": "full Jacobian, A + df/dx (gravity included), paper states and SI units",
        "A_lon": ours["A_lon"].tolist(), "A_lat": ours["A_lat"].tolist(),
        "B_lon": ours["B_lon"].tolist(), "B_lat": ours["B_lat"].tolist(),
        "paper": {key: ref.tolist() for key, ref in paper.items()},
        "entries": entries,
        "eigenvalues": {"paper": [[e.real, e.imag] for e in lp], "standin": [[e.real, e.imag] for e in lo],
                        "ok": eig_ok.tolist()},
        "modes": {"paper": mode_table(paper_data.full_jacobian_at_trim()), "standin": mode_table(model.A_full)},
        "lon_lat_coupling_max_abs": float(coupling),
        "tolerance": {"relative": RELATIVE_TOLERANCE, "absolute": ABSOLUTE_TOLERANCE, "large": LARGE,
                      "eigen_absolute": EIGEN_ABSOLUTE_TOLERANCE},
        "pass": passed,
    }


def fit_residuals(model: LinearModel) -> np.ndarray:
    """Entry and eigenvalue errors divided by their tolerances (the vector the coefficient fit minimises)."""
    paper, ours = paper_blocks(), standin_blocks(model)
    parts = [((ours[k] - ref) / entry_tolerance(ref)).ravel() for k, ref in paper.items()]
    lp, lo = matched_eigenvalues(paper_data.full_jacobian_at_trim(), model.A_full)
    parts.append(np.abs(lo - lp) / eigen_tolerance(lp))
    return np.concatenate(parts)
