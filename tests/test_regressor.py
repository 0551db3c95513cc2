"""Eq. (9) holds exactly for the true parameter vector of the module's parametrisation."""

import numpy as np
import pytest

from controller.regressor import Regressor, pack_parameters, regressor_size
from controller.sdu import sdu_decompose
from cosim.paper_data import C as PAPER_C


def true_phi(A, B, C, A_m, B_m):
    """phi for a known plant: Theta = M C [A - A_m, -B_m] with M = S^-1, and U's strictly-upper entries."""
    s, d, u = sdu_decompose(C @ B)
    theta = np.linalg.solve(s, C @ np.hstack((A - A_m, -B_m)))
    return pack_parameters(theta, u), d, u, np.linalg.inv(s)


def test_paper_size_is_54():
    assert regressor_size(8, 4) == 54


@pytest.mark.parametrize("seed", range(5))
def test_eq9_holds_for_true_phi(seed):
    rng = np.random.default_rng(seed)
    n, m = 8, 4
    C = PAPER_C
    A, A_m = rng.normal(size=(n, n)), rng.normal(size=(n, n))
    B, B_m = rng.normal(size=(n, m)), rng.normal(size=(n, m))
    # Keep CB's unpivoted LDU well conditioned (mixed-sign dominant diagonal) so rounding stays small.
    B[[2, 0, 5, 6], :] += np.diag(rng.choice([-1.0, 1.0], size=m) * 4.0)
    phi, D, U, M = true_phi(A, B, C, A_m, B_m)
    reg = Regressor(np.diag(D), n)
    x_m_rate, u_m_rate = rng.normal(size=n), rng.normal(size=m)
    phi_hat = rng.normal(size=reg.p)
    w = np.concatenate((x_m_rate, u_m_rate))
    z = reg.estimate_output(w, phi_hat)
    Y = reg.matrix(w, z)
    assert Y.shape == (m, 54)
    # z is Y phi_hat with Y built from that same z (the last-row-upward solve): equal to rounding.
    np.testing.assert_allclose(Y @ phi_hat, z, rtol=1e-12, atol=1e-12 * np.max(np.abs(z)))
    n_lp = M @ C @ (A @ x_m_rate - A_m @ x_m_rate - B_m @ u_m_rate)
    rhs = n_lp - D @ (U - np.eye(m)) @ D @ z
    # ~1e-12 relative: a handful of 4x12 and 4x4 products of O(1..10) numbers.
    np.testing.assert_allclose(Y @ phi, rhs, rtol=0.0, atol=1e-12 * np.max(np.abs(rhs)))


def test_last_row_has_no_u_columns():
    reg = Regressor(np.array([1.0, -1.0, 1.0, 1.0]), 8)
    rng = np.random.default_rng(3)
    w = rng.normal(size=12)
    Y = reg.matrix(w, rng.normal(size=4))
    np.testing.assert_array_equal(Y[3, 48:], np.zeros(6))
    np.testing.assert_array_equal(Y[3, 36:48], w)
