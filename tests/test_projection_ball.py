"""`controller.projection.project_ball` against the nearest point of the ball found by scipy, and at its edges.

The oracle is the definition of the projection (the module docstring): the point of the ball ||x|| <= r
nearest to v, found by a constrained minimisation that knows nothing of the radial formula.
"""

import warnings

import numpy as np
import pytest
from scipy.optimize import minimize

from controller.projection import project_ball

NEAREST_ATOL = 1e-5
"""SLSQP stops at `ftol=1e-10` on the squared distance, so its point is good to about 1e-5 (it may also stop
there on "positive directional derivative", at the optimum within that tolerance, so its flag is not read)."""


def nearest_in_ball(v: np.ndarray, radius: float) -> np.ndarray:
    """argmin ||x - v||^2 subject to ||x||^2 <= radius^2, by SLSQP from the origin."""
    found = minimize(lambda x: np.sum((x - v) ** 2), np.zeros_like(v), jac=lambda x: 2.0 * (x - v),
                     constraints=[{"type": "ineq", "fun": lambda x: radius ** 2 - x @ x, "jac": lambda x: -2.0 * x}],
                     method="SLSQP", options={"ftol": 1e-10, "maxiter": 200})
    assert found.x @ found.x <= radius ** 2 + NEAREST_ATOL, "the minimiser left the ball"
    return found.x


@pytest.mark.parametrize("norm_over_radius", [0.3, 0.999, 1.5, 40.0])
@pytest.mark.parametrize("norm", [0.4, 3.0])
def test_the_projection_is_the_nearest_point_of_the_ball(norm, norm_over_radius):
    # norms below 1 as well as above: a guard that compares the norm with 1 instead of 0 shows there
    v = np.random.default_rng(5).standard_normal(6)
    v *= norm / np.linalg.norm(v)
    radius = norm / norm_over_radius
    np.testing.assert_allclose(project_ball(v, radius), nearest_in_ball(v, radius), atol=NEAREST_ATOL)


def test_a_batch_projects_each_row_onto_its_own_radius():
    rows = np.random.default_rng(6).standard_normal((4, 3)) * np.array([[0.2], [0.9], [2.0], [7.0]])
    radii = np.array([1.0, 0.5, 3.0, 0.1])
    expected = np.array([nearest_in_ball(v, r) for v, r in zip(rows, radii)])
    np.testing.assert_allclose(project_ball(rows, radii), expected, atol=NEAREST_ATOL)


def test_the_zero_estimate_in_a_ball_of_radius_zero_stays_zero_without_a_division_by_zero():
    # the law starts from phi_hat = 0, and a radius of 0 is a valid bound: no 0/0, no warning, float output
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = project_ball(np.zeros((2, 3)), 0.0)
    assert out.dtype == np.float64
    np.testing.assert_array_equal(out, np.zeros((2, 3)))


def test_a_radius_of_zero_takes_any_estimate_to_the_origin():
    np.testing.assert_array_equal(project_ball(np.array([0.3, -4.0]), 0.0), np.zeros(2))
