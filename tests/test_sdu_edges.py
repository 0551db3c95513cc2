"""`controller.sdu` at its edges: what it refuses (not square, a zero or relatively tiny pivot, by the minor's
size), integer input, and the empty matrix. The expected factors are checked against the product they must
give and against scipy's LU factorisation, which without a row exchange is the same L and D U0."""

import numpy as np
import pytest
import scipy.linalg

from controller.sdu import MINOR_RTOL, SDUError, ldu_decompose, sdu_decompose


@pytest.mark.parametrize("shape", [(2, 3), (3,), (2, 2, 2)])
def test_a_matrix_that_is_not_square_is_refused_by_its_shape(shape):
    with pytest.raises(ValueError, match=rf"expected a square matrix, got shape \({shape[0]},"):
        ldu_decompose(np.ones(shape))


def test_an_integer_matrix_factors_as_its_float_copy():
    cb = np.array([[6, 2, 1], [2, 5, 1], [1, -1, 4]])
    for got, expected in zip(ldu_decompose(cb), ldu_decompose(cb.astype(float))):
        assert got.dtype == np.float64
        np.testing.assert_array_equal(got, expected)
    # scipy's LU: without a row exchange (diagonally dominant by columns, so none here) it is L, D U0
    perm, lower, upper = scipy.linalg.lu(cb.astype(float))
    np.testing.assert_array_equal(perm, np.eye(3))
    mine_l, d, u0 = ldu_decompose(cb)
    np.testing.assert_allclose(mine_l, lower, rtol=1e-14, atol=1e-15)  # the same eliminations: rounding only
    np.testing.assert_allclose(d[:, None] * u0, upper, rtol=1e-14, atol=1e-15)


def test_the_zero_matrix_is_singular_at_its_first_minor():
    with pytest.raises(SDUError, match=r"leading principal minor 1 \(1x1\) is singular"):
        ldu_decompose(np.zeros((2, 2)))


def test_the_second_minor_is_named_with_its_size():
    with pytest.raises(SDUError, match=r"leading principal minor 2 \(2x2\) is singular or near-singular: pivot"):
        sdu_decompose(np.array([[1.0, 2.0, 0.0], [2.0, 4.0, 1.0], [0.0, 1.0, 1.0]]))


def test_a_pivot_is_tiny_relative_to_the_largest_entry():
    # pivot 2 of [[s, s], [s, s + t s]] is t s: refused below MINOR_RTOL * s, at any scale s
    for scale in (1e-6, 1.0, 1e6):
        ldu_decompose(np.array([[scale, scale], [scale, scale * (1.0 + 100.0 * MINOR_RTOL)]]))
        with pytest.raises(SDUError, match="minor 2"):
            ldu_decompose(np.array([[scale, scale], [scale, scale * (1.0 + 0.01 * MINOR_RTOL)]]))


def test_the_empty_matrix_has_empty_factors():
    lower, d, upper = ldu_decompose(np.zeros((0, 0)))
    assert lower.shape == (0, 0) and d.shape == (0,) and upper.shape == (0, 0)
