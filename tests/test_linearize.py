"""Linearisation of the stand-in at trim: the paper's tolerance, dt restored, the checked-in model file fresh."""

import json
import shutil

import numpy as np
import pytest

from cosim import aircraft, paper_data
from cosim.aircraft import load_linear_model, xml_sha256
from cosim.analysis.linearization import compare, linearize_at_trim
from cosim.errors import SimulationError
from cosim.plants.fdm import JSBSimFDM
from fdm_state import paper_state


@pytest.fixture(scope="module")
def fresh():
    fdm = JSBSimFDM("osprey")
    trim = fdm.trim(25.0, 60.0)
    return fdm, trim, linearize_at_trim(fdm, trim)


def test_matches_the_paper_within_its_tolerance(fresh):
    _, _, model = fresh
    result = compare(model)
    for key, entry in result["entries"].items():
        assert np.all(entry["ok"]), key  # 10 % relative for |paper| >= 0.5, else 0.1 absolute
    assert all(result["eigenvalues"]["ok"])  # 10 %, or 0.05 absolute below 0.5
    assert result["lon_lat_coupling_max_abs"] < 0.01  # symmetric aircraft: the blocks decouple
    assert result["pass"]


def test_dt_restored_and_state_kept_after_linearising(fresh):
    fdm, trim, _ = fresh
    assert fdm.jsbsim.get_delta_t() == fdm.dt_s
    np.testing.assert_allclose(paper_state(fdm, trim), 0.0, atol=1e-3)


def test_checked_in_model_is_the_fresh_linearisation(fresh):
    _, trim, model = fresh
    stored = load_linear_model("osprey")
    # Same XML, same JSBSim: the regenerated numbers agree to round-off (1e-6 of the largest entry).
    np.testing.assert_allclose(stored.A_full, model.A_full, atol=1e-6 * np.abs(model.A_full).max())
    np.testing.assert_allclose(stored.B, model.B, atol=1e-6 * np.abs(model.B).max())
    np.testing.assert_allclose(stored.A_full - stored.A_paper_form, paper_data.gravity_jacobian(), atol=1e-12)
    np.testing.assert_allclose(stored.trim.u_si, trim.u_si, atol=1e-6)
    assert stored.C @ np.arange(8.0) == pytest.approx([2.0, 0.0, 5.0, 6.0])  # y = [q, v, p, r]


def test_stale_model_file_is_refused(tmp_path, monkeypatch):
    shutil.copytree(aircraft.AIRCRAFT_DIR / "osprey", tmp_path / "osprey")
    monkeypatch.setattr(aircraft, "AIRCRAFT_DIR", tmp_path)
    load_linear_model("osprey")  # an unchanged copy loads
    aero = tmp_path / "osprey" / "osprey_aero.xml"
    aero.write_text(aero.read_text().replace("<aerodynamics>", "<aerodynamics> "))
    assert xml_sha256("osprey") != json.loads(aircraft.model_path("osprey").read_text())["xml_sha256"]
    with pytest.raises(SimulationError, match="stale"):
        load_linear_model("osprey")


def test_input_gain_signs_for_the_controller():
    cb = load_linear_model("osprey")
    cb = cb.C @ cb.B
    # Rows y = [q, v, p, r], columns u = [elevator_deg, thrust_n, aileron_deg, rudder_deg]: the diagonal carries
    # the control (nose-down elevator, thrust, right aileron, right rudder), and the LDU needs nonzero minors.
    assert np.sign(np.diag(cb)).tolist() == [-1.0, 1.0, 1.0, 1.0]
    minors = [np.linalg.det(cb[:k, :k]) for k in range(1, 5)]
    assert min(abs(m) for m in minors) > 1e-4


SIGN_FLOOR = 0.02
"""Entries of the paper's A and B_lat at least this large must keep their sign: the entry tolerance (0.1
absolute below 0.5) alone would let A_lon[0][2] = 0.08 (dv/dt per q) or B_lat[1][1] = -0.02 flip."""


def _sign_mismatches(model) -> list[str]:
    """Every paper entry with |value| >= SIGN_FLOOR whose sign the model does not share. The paper's side is
    Eq. (40) plus df/dx at trim (Eq. 41: -9.81 at (v, theta), +0.39 at (beta, phi)), from `cosim.paper_data`."""
    full = paper_data.full_jacobian_at_trim()
    blocks = {"A_lon": (full[:4, :4], model.A_full[:4, :4]), "A_lat": (full[4:, 4:], model.A_full[4:, 4:]),
              "B_lat": (paper_data.B_LAT, model.B[4:, 2:])}
    bad = []
    for key, (paper, ours) in blocks.items():
        for i, j in zip(*np.nonzero(np.abs(paper) >= SIGN_FLOOR)):
            if np.sign(ours[i, j]) != np.sign(paper[i, j]):
                bad.append(f"{key}[{i}][{j}]: paper {paper[i, j]:+.3g}, stand-in {ours[i, j]:+.3g}")
    return bad


def test_every_sizeable_paper_entry_keeps_its_sign(fresh):
    """The fresh linearisation and the checked-in model: 26 entries (10 of A_lon, 12 of A_lat, 4 of B_lat),
    no sign differs (the closest: A_lon[0][2], paper 0.08, stand-in 0.033)."""
    _, _, model = fresh
    full = paper_data.full_jacobian_at_trim()
    counted = sum(int((np.abs(b) >= SIGN_FLOOR).sum()) for b in (full[:4, :4], full[4:, 4:], paper_data.B_LAT))
    assert counted == 26
    assert _sign_mismatches(model) == []
    assert _sign_mismatches(load_linear_model("osprey")) == []
