"""Two parts of the outer loop against oracles of their own, fast enough for the unit tier:

- the excitation's swing (`ExcitationSwing`) against scipy: the reference model driven by a sine from rest
  (`scipy.signal.lsim`), its q, p, r integrated once and theta_x twice (`cumulative_trapezoid`), their
  means over whole periods taken out, after the transients; at 2 rad/s with an offset on every channel's
  path, so that omega and 1/omega, and the offset's mean, differ;
- the loiter's vector field (`OuterLoop._loiter_bank`, one update's bank before its clip) against the
  module docstring's formula with d chi_c/dt taken by central differences of chi_c along the flight
  (not the loop's analytic derivative).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid
from scipy.signal import lsim

from controller import paper_reference_model
from controller.outer_loop import GRAVITY_MPS2, ExcitationSwing, Navigation, OuterGains, OuterLoop, Task, wrap_pi
from controller.reference import SineExcitation
from cosim.paper_data import C as PAPER_C

REF = paper_reference_model(PAPER_C)
AIRSPEED_MPS = 25.0
EXCITATION = SineExcitation(offset=(0.1, 0.3, -0.05, 0.0), amplitude=(0.2, 0.1, 0.15, 0.25), omega_rps=2.0)
SAMPLES_PER_PERIOD = 3000
"""pi / 3000 s steps: whole periods are whole numbers of samples, so a sampled mean over them is exact."""


def _swing_by_simulation() -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(t, [theta_x, phi_x, psi_x, h_x] over three periods after 30 s, as rows, mean of v over them)."""
    dt_s = 2.0 * math.pi / EXCITATION.omega_rps / SAMPLES_PER_PERIOD
    t = np.arange(int(40.0 / dt_s)) * dt_s
    u = np.asarray(EXCITATION.offset) + np.outer(np.sin(EXCITATION.omega_rps * t), EXCITATION.amplitude)
    _, y, _ = lsim((REF.A_m, REF.B_m, REF.C, np.zeros((4, 4))), u, t)
    start = int(30.0 / dt_s)  # the slowest mode decays as e^-0.8t: e^-24 by then
    window = slice(start, start + 3 * SAMPLES_PER_PERIOD)
    t_w, y_w = t[window], y[window]

    def zero_mean_integral(x):
        x = x - x.mean(axis=0)
        s = cumulative_trapezoid(x, t_w, axis=0, initial=0.0)
        return s - s.mean(axis=0)

    angles = zero_mean_integral(y_w[:, [0, 2, 3]])  # theta, phi, psi from q, p, r
    h = AIRSPEED_MPS * zero_mean_integral(angles[:, :1])
    return t_w, np.hstack([angles, h]), y_w[:, 1].mean()


def test_the_swing_is_the_reference_models_response_integrated():
    """The trapezoid's amplitude error at 3000 samples a period is (w dt)^2 / 12 = 4e-7 per integration, the
    transients' e^-24; the swings agree to 1e-5 of each one's peak."""
    t, expected, v_mean = _swing_by_simulation()
    swing = ExcitationSwing(REF, EXCITATION, AIRSPEED_MPS)
    got = np.array([swing.at(float(ti)) for ti in t[::50]])
    peaks = np.abs(expected).max(axis=0)
    assert np.all(peaks > 1e-3)
    assert np.all(np.abs(got - expected[::50]).max(axis=0) <= 1e-5 * peaks), np.abs(got - expected[::50]).max(0)
    np.testing.assert_allclose(swing.amplitudes, peaks, rtol=1e-4)  # sampled peaks: 3000 a period, 5e-7
    assert swing.v_offset_mps == pytest.approx(v_mean, rel=1e-9, abs=1e-12)
    assert abs(v_mean) > 1e-3


def test_while_the_excitation_fades_in_the_swing_is_the_periodic_one_times_the_fade():
    """`at` and `v_offset_at` while fading in: w(t) = (1 - cos(pi t / T)) / 2 times the full swing, 1 from T."""
    fade_s = 2.0 * math.pi
    faded = ExcitationSwing(REF, SineExcitation(EXCITATION.offset, EXCITATION.amplitude, 2.0, fade_s),
                            AIRSPEED_MPS)
    full = ExcitationSwing(REF, EXCITATION, AIRSPEED_MPS)
    for t_s in (0.0, 0.7, 3.0, 5.5, fade_s, 9.0):
        w = 0.5 * (1.0 - math.cos(math.pi * t_s / fade_s)) if t_s < fade_s else 1.0
        np.testing.assert_allclose(faded.at(t_s), w * np.array(full.at(t_s)), rtol=1e-12, atol=1e-15)
        assert faded.v_offset_at(t_s) == pytest.approx(w * full.v_offset_mps, rel=1e-12, abs=1e-15)


GAINS = OuterGains()
CENTRE_NE_M = (100.0, -50.0)
RADIUS_M = 200.0


def _course_cmd(north_m: float, east_m: float, lam: float) -> float:
    """chi_c of the module docstring at a position: gamma + lambda (pi/2 + atan(k_orbit (d - R) / R))."""
    dn, de = north_m - CENTRE_NE_M[0], east_m - CENTRE_NE_M[1]
    d = math.hypot(dn, de)
    return math.atan2(de, dn) + lam * (0.5 * math.pi + math.atan(GAINS.k_orbit * (d - RADIUS_M) / RADIUS_M))


@pytest.mark.parametrize("clockwise, north_m, east_m, course_rad, speed_mps", [
    (True, 300.0, 120.0, 0.7, 22.0),      # outside the circle (k (d - R) / R = 0.47)
    (False, 180.0, -20.0, -2.0, 27.0),    # inside it
    (True, 300.0, 120.0, 0.7, 5.0),       # ground speed below half the datum: counted as half the datum
    (False, 100.3, -49.6, 1.2, 22.0),     # 0.5 m from the centre
], ids=["outside", "inside-anticlockwise", "slow", "near-centre"])
def test_the_loiter_bank_is_the_vector_fields_turn_rate(clockwise, north_m, east_m, course_rad, speed_mps):
    """phi = atan(V_g (d chi_c/dt + k_chi wrap(chi_c - chi)) / g), V_g = max(ground speed, datum / 2), d chi_c/dt
    by central differences over +-h along the ground velocity (h V_g at most 2e-4 m, against a field that
    varies over 0.5 m or more: an error below 1e-6 of the rate); to 1e-6 rad."""
    lam = 1.0 if clockwise else -1.0
    vn, ve = speed_mps * math.cos(course_rad), speed_mps * math.sin(course_rad)
    h = 1e-5
    chi_rate = (_course_cmd(north_m + vn * h, east_m + ve * h, lam)
                - _course_cmd(north_m - vn * h, east_m - ve * h, lam)) / (2.0 * h)
    chi_c = _course_cmd(north_m, east_m, lam)
    ground_speed = max(speed_mps, 0.5 * AIRSPEED_MPS)
    chi_rate *= ground_speed / speed_mps  # the loop flies the field at V_g along the GPS course
    phi = math.atan(ground_speed * (chi_rate + GAINS.k_chi * wrap_pi(chi_c - course_rad)) / GRAVITY_MPS2)

    outer = OuterLoop(REF, 1e-3, AIRSPEED_MPS, GAINS, None)
    task = Task("loiter", centre_north_m=CENTRE_NE_M[0], centre_east_m=CENTRE_NE_M[1], radius_m=RADIUS_M,
                clockwise=clockwise)
    nav = Navigation(0.0, 0.0, course_rad, 60.0, north_m, east_m, vn, ve, 0.0)
    phi_raw, course_c, bearing, distance = outer._loiter_bank(task, nav)
    assert phi_raw == pytest.approx(phi, abs=1e-6)
    assert course_c == pytest.approx(chi_c, abs=1e-12)
    dn, de = CENTRE_NE_M[0] - north_m, CENTRE_NE_M[1] - east_m
    assert (bearing, distance) == (pytest.approx(math.atan2(de, dn), abs=1e-12), pytest.approx(math.hypot(dn, de)))
