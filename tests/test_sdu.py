"""SDU factorisation CB = S D U: structure, reconstruction, and the singular-minor error."""

import numpy as np
import pytest

from controller.sdu import SDUError, sdu_decompose


def _random_cases(seed: int, count: int):
    """Square matrices of size 1..6 with mixed-sign, dominant diagonals: nonzero leading minors and small
    element growth without pivoting, so the product must come back to rounding."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        m = int(rng.integers(1, 7))
        signs = rng.choice([-1.0, 1.0], size=m)
        yield rng.normal(size=(m, m)) + np.diag(signs * 2.0 * m)


@pytest.mark.parametrize("cb", list(_random_cases(seed=11, count=60)))
def test_sdu_structure_and_product(cb):
    s, d, u = sdu_decompose(cb)
    m = cb.shape[0]
    # Symmetric to rounding: S is symmetrised explicitly, so exactly.
    np.testing.assert_array_equal(s, s.T)
    assert np.all(np.linalg.eigvalsh(s) > 0.0)
    np.testing.assert_array_equal(d, np.diag(np.diag(d)))
    assert set(np.diag(d)) <= {-1.0, 1.0}
    np.testing.assert_array_equal(np.tril(u, -1), np.zeros((m, m)))
    np.testing.assert_array_equal(np.diag(u), np.ones(m))
    # 1e-12 relative to max|CB|: rounding of a few m x m products with growth bounded by the dominant diagonal.
    np.testing.assert_allclose(s @ d @ u, cb, rtol=0.0, atol=1e-12 * np.max(np.abs(cb)))


def test_sdu_signs_are_signs_of_leading_minor_ratios():
    cb = np.array([[-2.0, 0.5], [1.0, 3.0]])
    # Leading minors: -2 and -6.5; pivots -2 and 3.25, so D = diag(-1, +1).
    _, d, _ = sdu_decompose(cb)
    np.testing.assert_array_equal(d, np.diag([-1.0, 1.0]))


@pytest.mark.parametrize("cb, minor", [
    (np.array([[0.0, 1.0], [1.0, 0.0]]), 1),
    (np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 5.0], [1.0, 1.0, 1.0]]), 2),
    (np.array([[1.0, 2.0], [2.0, 4.0 + 1e-15]]), 2),
])
def test_singular_leading_minor_is_named(cb, minor):
    with pytest.raises(SDUError, match=f"leading principal minor {minor} "):
        sdu_decompose(cb)


def test_sdu_error_is_value_error():
    assert issubclass(SDUError, ValueError)
