"""The paper's plant against an independent high-accuracy solution, and `cosim paper`'s output shape."""

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim import paper_data
from cosim.cli import main
from cosim.aircraft import load_linear_model
from cosim.plants.paper import PaperPlant


def test_plant_matches_an_adaptive_solver_with_gravity_and_gust():
    B_lon = load_linear_model().B[:4, :2]
    x0 = np.array([0.5, 0.02, 0.05, 0.1, 0.02, 0.05, 0.05, 0.3])
    u = np.array([1.0, 2.0, -0.5, 0.8])  # deg, N, deg, deg
    w_down = 3.0  # a steady downdraft, m/s
    plant = PaperPlant(B_lon, dt_s=1e-3, home_deg=(29.6, -95.2), x0=x0)
    plant.set_input(u)
    plant.set_wind_ned_mps(np.array([0.0, 0.0, w_down]))
    for _ in range(2000):
        plant.step()
    B = np.zeros((8, 4))
    B[:4, :2], B[4:, 2:] = B_lon, paper_data.B_LAT
    gust = np.zeros(8)
    gust[:4] = w_down / paper_data.V0_MPS * paper_data.GUST_VECTOR

    def rhs(_, x):  # Eqs. (39)-(42) written out independently
        f = np.zeros(8)
        f[0], f[4] = -9.81 * np.sin(x[3]), 0.39 * np.sin(x[7])
        return paper_data.A @ x + f + gust + B @ u

    ref = solve_ivp(rhs, (0.0, 2.0), x0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    # the linear part exact, f by ETDRK4 at 1 ms (fourth order in f, |df/dx| <= 9.81 /s): 1e-13 measured against
    # DOP853 at 1e-13; the bound is the one the RK4 integrator before it had to meet, (13 /s dt)^5 / 120 over 2000 steps
    np.testing.assert_allclose(plant.x, ref, rtol=1e-7, atol=1e-9)


@pytest.mark.slow
def test_paper_command_writes_the_tables(tmp_path, capsys):
    out = tmp_path / "out.json"
    assert main(["paper", "--runs", "1", "--workers", "2", "--json", str(out)]) == 0
    study = json.loads(out.read_text())
    names = {"velocity", "pitch_rate", "roll_rate", "yaw_rate"}
    assert set(study["table1"]) == set(study["table2"]) == set(study["table1_noise_free"]) == names
    assert [(r["controller"], r["beta"]) for r in study["table3"]] == [
        ("robust", 20.0), ("adaptive", 20.0), ("adaptive", 10.0), ("adaptive", 5.0), ("adaptive", 1.0)]
    assert {"controller", "beta", "K", "Lambda", "mse"} <= set(study["table3"][0])
    assert {"control_rate_hz", "plant_step_s", "duration_s", "initial_spread_half_width"} <= set(study["settings"])
    # asymptotic tracking: without noise every steady-state error is far below 1e-2 (measured 4-6e-4)
    assert max(study["table1_noise_free"].values()) < 1e-2
    assert "Table 3" in capsys.readouterr().out
