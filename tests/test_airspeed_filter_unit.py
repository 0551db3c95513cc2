"""The airspeed filter's parts: its refusals, its start, the ground speed, and the wind estimate against the
exact solution of dw/dt = omega_c (V_pitot - |v_ground| - w) for a constant difference (the module docstring)."""

import math

import pytest

from controller.airspeed_filter import AirspeedFilter, ground_speed_mps


@pytest.mark.parametrize("omega_c_rps, dt_s", [(0.0, 1e-3), (-2.0, 1e-3), (math.inf, 1e-3), (math.nan, 1e-3),
                                                (2.0, 0.0), (2.0, -1e-3), (2.0, math.inf), (2.0, math.nan)])
def test_a_crossover_or_step_that_is_not_finite_and_positive_is_refused_by_name(omega_c_rps, dt_s):
    with pytest.raises(ValueError, match="omega_c_rps and dt_s must be finite and > 0"):
        AirspeedFilter(omega_c_rps, dt_s)


@pytest.mark.parametrize("omega_c_rps, dt_s", [(0.5, 1e-3), (1e-6, 1e-9), (2.0, 0.02)])
def test_small_positive_crossovers_and_steps_are_taken(omega_c_rps, dt_s):
    assert AirspeedFilter(omega_c_rps, dt_s).gain == pytest.approx(1.0 - math.exp(-omega_c_rps * dt_s), rel=1e-9)


def test_the_wind_starts_as_the_difference_of_the_two_sensors():
    assert AirspeedFilter.initial(23.5, 21.0) == 2.5


def test_the_ground_speed_is_the_norm_of_the_ned_velocity():
    assert ground_speed_mps(3.0, -4.0, 12.0) == 13.0
    assert ground_speed_mps(0.0, 0.0, -2.0) == 2.0


def test_the_wind_estimate_follows_the_exact_first_order_response_to_a_constant_difference():
    # pitot 22 m/s, ground 20 m/s, from w = 0: w(t) = 2 (1 - e^{-omega t}) at every tick, V_hat = ground + w before it
    omega, dt = 2.0, 1e-3
    f = AirspeedFilter(omega, dt)
    wind = 0.0
    for k in range(1, 1501):
        estimate, wind = f.step(wind, 22.0, 20.0)
        # 1e-12: k <= 1500 steps of the recursion, each rounding by about 1e-16 of w
        assert wind == pytest.approx(2.0 * -math.expm1(-omega * k * dt), rel=1e-12, abs=1e-15)
    assert estimate == pytest.approx(20.0 + 2.0 * -math.expm1(-omega * 1499 * dt), rel=1e-12)
