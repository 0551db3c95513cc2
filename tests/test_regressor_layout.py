"""`controller.regressor` against Eq. (9) written out by hand, for a batch of aircraft with signs of both kinds.

The oracle: z = Y phi_hat solves (I + D N D) z = Theta_hat w, with N the strictly upper matrix of phi_hat's U
slots (row-major), solved here by `numpy.linalg.solve`; Y is built entry by entry from the module docstring:
row i holds w in Theta_i's slots (i (n + m) .. i (n + m) + n + m - 1) and -D_i D_j z_j in U_ij's slot.
"""

import numpy as np
import pytest

from controller.regressor import Regressor, pack_parameters, regressor_size

N_STATES, M = 8, 4
P = regressor_size(N_STATES, M)
SIGNS = np.array([1.0, -1.0, -1.0, 1.0])
SOLVE = 1e-12
"""Relative: a 4 x 4 solve against the nilpotent series; both round at about 1e-16 per operation."""


def u_slots(m: int) -> list[tuple[int, int]]:
    return [(i, j) for i in range(m) for j in range(i + 1, m)]


def oracle(w: np.ndarray, phi_hat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(z, Y) for one aircraft, from the module docstring (see above)."""
    n_sig = N_STATES + M
    theta = phi_hat[:M * n_sig].reshape(M, n_sig)
    upper = np.zeros((M, M))
    for q, (i, j) in enumerate(u_slots(M)):
        upper[i, j] = phi_hat[M * n_sig + q]
    d = np.diag(SIGNS)
    z = np.linalg.solve(np.eye(M) + d @ upper @ d, theta @ w)
    y = np.zeros((M, P))
    for i in range(M):
        y[i, i * n_sig:(i + 1) * n_sig] = w
    for q, (i, j) in enumerate(u_slots(M)):
        y[i, M * n_sig + q] = -SIGNS[i] * SIGNS[j] * z[j]
    return z, y


@pytest.fixture
def batch():
    rng = np.random.default_rng(9)
    return rng.standard_normal((3, N_STATES + M)), 0.4 * rng.standard_normal((3, P))


def test_the_size_is_m_n_plus_m_plus_the_strict_upper_triangle():
    assert P == 4 * 12 + 6 == 54
    assert regressor_size(3, 2) == 2 * 5 + 1


def test_estimate_output_and_the_matrix_are_eq_9_for_each_aircraft_of_a_batch(batch):
    w, phi_hat = batch
    reg = Regressor(SIGNS, N_STATES)
    z = reg.estimate_output(w, phi_hat)
    y = reg.matrix(w, z)
    assert z.shape == (3, M) and y.shape == (3, M, P)
    for row in range(3):
        z_expected, y_expected = oracle(w[row], phi_hat[row])
        np.testing.assert_allclose(z[row], z_expected, rtol=SOLVE, atol=SOLVE)
        np.testing.assert_allclose(y[row], y_expected, rtol=SOLVE, atol=SOLVE)
        np.testing.assert_allclose(y[row] @ phi_hat[row], z[row], rtol=SOLVE, atol=SOLVE)  # z = Y phi_hat


def test_one_aircraft_without_batch_axes(batch):
    w, phi_hat = batch
    reg = Regressor(SIGNS, N_STATES)
    z_expected, y_expected = oracle(w[1], phi_hat[1])
    z = reg.estimate_output(w[1], phi_hat[1])
    np.testing.assert_allclose(z, z_expected, rtol=SOLVE, atol=SOLVE)
    np.testing.assert_allclose(reg.matrix(w[1], z), y_expected, rtol=SOLVE, atol=SOLVE)


def test_the_nonzeros_of_y_are_one_per_column_and_expand_back(batch):
    w, phi_hat = batch
    reg = Regressor(SIGNS, N_STATES)
    y = reg.matrix(w, reg.estimate_output(w, phi_hat))
    expected_rows = [i for i in range(M) for _ in range(N_STATES + M)] + [i for i, _ in u_slots(M)]
    assert reg.column_rows.tolist() == expected_rows and reg.column_rows.dtype == np.int64
    columns = reg.columns(y)
    assert columns.shape == (3, P)
    np.testing.assert_array_equal(columns, y[:, expected_rows, np.arange(P)])
    np.testing.assert_array_equal(reg.expand(columns), y)
    np.testing.assert_array_equal(reg.expand(columns[0]), y[0])
    assert not reg.column_rows.flags.writeable


def test_pack_parameters_puts_theta_row_major_then_the_strict_upper_u():
    theta = np.arange(8).reshape(2, 4)  # integers: packed as floats
    u = np.array([[1, 7], [0, 1]])
    phi = pack_parameters(theta, u)
    assert phi.dtype == np.float64
    np.testing.assert_array_equal(phi, [0, 1, 2, 3, 4, 5, 6, 7, 7])
    u3 = np.array([[1.0, 2.0, 3.0], [0.0, 1.0, 4.0], [0.0, 0.0, 1.0]])
    np.testing.assert_array_equal(pack_parameters(np.zeros((3, 1)), u3), [0.0, 0.0, 0.0, 2.0, 3.0, 4.0])
