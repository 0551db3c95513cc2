"""The outer loop (`controller.outer_loop`) against geometry and its own formulas, stepped directly.

Two kinds of oracle, neither another implementation of the loop:
- flights of the loop's design model (an aircraft whose [q, v, p, r] are exactly y_m, `DesignModel` of
  `test_outer_loop.py`, here with a steady wind and any airspeed), judged by geometry: the sense of
  rotation about the loiter centre from the cross product of successive position vectors, the circle's
  radius, the steady bank of a coordinated turn atan(V_g^2 / (g R));
- single updates from made-up navigation readings, judged by the module docstring's formulas for the
  clips, the slews and the conditional integration, written out here from the docstring and the gains.

No excitation (`excitation=None`), so what the loop sees is what it is given; dt = 1 ms and the outer
loop's 50 Hz give `RATIO` = 20 ticks per update of `UPDATE_DT_S` = 0.02 s.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from controller.outer_loop import GRAVITY_MPS2, Navigation, OuterGains, OuterLoop, Task
from cosim.paper_data import C as PAPER_C
from test_outer_loop import REF, DesignModel

GAINS = OuterGains()
DT_S = 1e-3
RATIO = 20
UPDATE_DT_S = RATIO * DT_S
"""1 / (50 Hz), a whole number of 1 ms ticks."""
DATUM_MPS = 25.0
"""The airspeed the reference's v output is counted from (the trim's)."""


class WindyDesignModel(DesignModel):
    """`DesignModel` flying through a steady wind `wind_ne_mps` (north, east): the GPS velocity, and so the
    track, is the air velocity plus the wind; the airspeed is the datum plus y_m's v."""

    def __init__(self, dt_s: float, airspeed_mps: float, wind_ne_mps=(0.0, 0.0)):
        super().__init__(dt_s, airspeed_mps)
        self.wind = np.asarray(wind_ne_mps, dtype=float)

    def nav(self) -> Navigation:
        nav = super().nav()
        return nav._replace(velocity_north_mps=nav.velocity_north_mps + self.wind[0],
                            velocity_east_mps=nav.velocity_east_mps + self.wind[1])

    def airspeed_mps(self) -> float:
        return self.v0 + float((PAPER_C @ self.x_m)[1])


def fly(task: Task, seconds: float, dt: float = 0.02, wind_ne_mps=(0.0, 0.0)) -> dict:
    """The outer loop flying the design model from home, level at 60 m, heading north; times, positions
    (north, east, altitude), attitudes and airspeeds after each tick."""
    plane = WindyDesignModel(dt, DATUM_MPS, wind_ne_mps)
    outer = OuterLoop(REF, dt, DATUM_MPS, GAINS, None)
    state = outer.initial_state(plane.nav(), task)
    u, du = outer.reference_input(state)
    out = {"t": [], "pos": [], "att": [], "airspeed": []}
    for k in range(int(round(seconds / dt))):
        u1, du1, state = outer.step(state, plane.nav(), plane.airspeed_mps())
        plane.step(u, du, u1, du1)
        u, du = u1, du1
        out["t"].append((k + 1) * dt)
        out["pos"].append(plane.pos.copy())
        out["att"].append(plane.att.copy())
        out["airspeed"].append(plane.airspeed_mps())
    return {name: np.array(v) for name, v in out.items()}


def about_centre(out: dict, task: Task) -> tuple[np.ndarray, np.ndarray]:
    """(radius, z of r_k x r_k+1) of the positions about the task's centre, in the (north, east) plane: the
    cross product is positive when the aircraft turns from north towards east about the centre, i.e.
    clockwise seen from above (north up, east right)."""
    r = out["pos"][:, :2] - [task.centre_north_m, task.centre_east_m]
    cross = r[:-1, 0] * r[1:, 1] - r[:-1, 1] * r[1:, 0]
    return np.hypot(r[:, 0], r[:, 1]), cross


# --- loiter: sense, wind, airspeed -----------------------------------------------------------------------

@pytest.mark.parametrize("clockwise", [True, False], ids=["clockwise", "anticlockwise"])
def test_the_loiter_turns_the_way_its_task_says(clockwise):
    """A 200 m circle about a centre 300 m north and 100 m west of home, joined from home. After 60 s (the
    capture takes about 30 s), every tick turns the same way about the centre: the sign of r_k x r_k+1 is
    +1 clockwise and -1 anticlockwise, the angle swept is V T / R in that sense (to 2 %: the radius is held
    within 0.5 m of 200 m, 0.25 %, and the airspeed is the datum), and the bank is to the turn's side."""
    task = Task(manoeuvre="loiter", centre_north_m=300.0, centre_east_m=-100.0, radius_m=200.0,
                clockwise=clockwise)
    out = fly(task, 120.0)
    late = out["t"] > 60.0
    radius, cross = about_centre(out, task)
    sense = 1.0 if clockwise else -1.0
    assert np.all(np.sign(cross[late[1:]]) == sense)
    r = out["pos"][late, :2] - [task.centre_north_m, task.centre_east_m]
    swept = np.sum(np.arctan2(cross[late[1:]][1:], np.sum(r[:-1] * r[1:], axis=1)))
    expected = sense * DATUM_MPS * (out["t"][late][-1] - out["t"][late][0]) / task.radius_m
    assert swept == pytest.approx(expected, rel=0.02)
    assert np.abs(radius[late] - task.radius_m).max() < 0.5
    assert np.all(np.sign(out["att"][late, 0]) == sense)  # right wing down clockwise, left anticlockwise


def test_the_loiter_holds_its_circle_in_a_steady_wind():
    """A 5 m/s wind from the west (a fifth of the airspeed) on the default 200 m circle. The loop flies the
    GPS course, so the circle stays put; what is left is periodic, from two first-order effects:
    - the bank is commanded for the wanted course rate at the ground speed, but the turn it makes is
      course rate x cos(crab) (V_g e^{i chi} = V e^{i psi} + W gives V_g dchi/dt = V dpsi/dt cos(psi - chi)):
      with a crab of at most asin(W / V) = 11.5 deg, at most 2 % of V_g / R <= 0.15 rad/s, 3e-3 rad/s, which
      the course loop (k_chi = 0.8 1/s) takes out with 3.8e-3 rad of course error, and the vector field
      turns a course error e into a radius offset R tan(e) / k_orbit: 0.5 m;
    - the steady bank atan(V_g^2 / (g R)) swings from 11.7 to 24.6 deg once a lap (V_g = 20..30 m/s,
      0.125 rad/s), which the bank follows behind the shaper's 0.2 s of delay: 3.3e-3 rad of bank, a
      course-rate error of g 3.3e-3 / V = 1.3e-3 rad/s, a course error of 1.6e-3 rad and 0.2 m of radius.
    Hence the bound: 1.5 m over the second and third laps, about twice the 0.7 m the two give together (their
    estimates neglect the shaper's lag on the course feed-forward and the loops' coupling). A loop that flew
    the heading instead of the course would be off by R asin(W / V) / k_orbit ~ 27 m."""
    task = Task(manoeuvre="loiter", radius_m=200.0)
    out = fly(task, 180.0, wind_ne_mps=(0.0, 5.0))
    late = out["t"] > 60.0
    radius, cross = about_centre(out, task)
    assert np.all(cross[late[1:]] > 0.0)  # still clockwise
    error = radius[late] - task.radius_m
    print(f"radius error in a 5 m/s wind: {np.abs(error).max():.3f} m peak, mean {error.mean():+.3f} m")
    assert np.abs(error).max() < 1.5
    ground_speed = np.hypot(*np.diff(out["pos"][late, :2], axis=0).T) / 0.02
    assert ground_speed.min() < 21.0 and ground_speed.max() > 29.0  # the wind did act: V_g from 20 to 30 m/s


def test_a_hold_and_a_loiter_at_an_airspeed_other_than_the_trims():
    """The task asks 28 m/s of an aircraft trimmed at 25: the design model's airspeed is the datum plus y_m's
    v, and the shaper makes y_m,hold = F(s) c with F(0) = 1, so the airspeed settles on exactly 28 m/s (to
    1e-6: F's 15 rad/s poles are gone by 30 s; the rest is the propagator's rounding); the hold keeps the
    Task's altitude (60 m, within 0.05 m: no disturbance, only the speed change's transient) and heading
    (north, within 0.05 deg). Looping at 28 m/s, the steady bank is that of a coordinated turn at 28 m/s,
    atan(V^2 / (g R)) = 21.8 deg, not the trim's 17.7 deg (within 0.3 deg, as the loiter's test at trim)."""
    hold = fly(Task(airspeed_mps=28.0, heading_rad=0.0), 30.0)
    assert hold["airspeed"][-1] == pytest.approx(28.0, abs=1e-6)
    end = hold["t"] > 25.0
    assert np.abs(hold["pos"][end, 2] - 60.0).max() < 0.05
    assert np.degrees(np.abs(hold["att"][end, 2]).max()) < 0.05
    loiter = fly(Task(manoeuvre="loiter", airspeed_mps=28.0, radius_m=200.0), 120.0)
    late = loiter["t"] > 70.0
    radius, _ = about_centre(loiter, Task(manoeuvre="loiter"))
    assert np.abs(radius[late] - 200.0).max() < 0.5
    bank = math.atan(28.0 ** 2 / (GRAVITY_MPS2 * 200.0))
    assert abs(np.degrees(np.mean(loiter["att"][late, 0]) - bank)) < 0.3


# --- one update at a time: clips, slews, integral ---------------------------------------------------------

def level(altitude_m: float = 60.0, pitch_rad: float = 0.0, yaw_rad: float = 0.0) -> Navigation:
    """Wings level at `altitude_m`, flying north at the datum."""
    return Navigation(0.0, pitch_rad, yaw_rad, altitude_m, 0.0, 0.0, DATUM_MPS, 0.0, 0.0)


def updates(task: Task, start: Navigation, nav: Navigation, n: int, memory=None) -> list:
    """The outer loop's state right after each of `n` updates, from `start` (tick 0) on, reading `nav`."""
    outer = OuterLoop(REF, DT_S, DATUM_MPS, GAINS, None)
    assert (outer.ratio, outer.update_dt_s) == (RATIO, UPDATE_DT_S)
    state = outer.initial_state(start, task)
    if memory is not None:
        state = dataclasses.replace(state, memory=dataclasses.replace(state.memory, **memory))
    after = []
    for k in range(n * RATIO):
        if outer.updates_at(state.k):
            _, _, state = outer.step(state, nav, DATUM_MPS)
            after.append(state)
        else:
            _, _, state = outer.hold_step(state)
    return after


@pytest.mark.parametrize("offset_m", [-40.0, 40.0], ids=["low", "high"])
def test_a_pitch_command_beyond_its_clip_is_the_clip_and_the_integral_stands_still(offset_m):
    """40 m off the held 60 m: theta_c = theta_0 - k_h e_h - ... is -+2 rad before the clip, so every update
    commands exactly +-theta_max, and the altitude integral, clipped outward (the docstring's conditional
    integration), stays exactly 0; the pitch rate asked is clipped to exactly +-pitch_rate_max (k_theta
    (theta_c - theta) is 1.1 rad/s from -+0.5 rad of pitch), and with wings level q_c is that rate."""
    sense = -math.copysign(1.0, offset_m)  # pitch up when low
    states = updates(Task(), level(), level(60.0 + offset_m, pitch_rad=-0.5 * sense), 30)
    for s in states:
        assert s.memory.guidance.pitch_cmd_rad == sense * GAINS.theta_max_rad
        assert s.memory.altitude_int == 0.0
        assert s.c[0] == sense * GAINS.pitch_rate_max_rps  # q_c: C's slot 0


def test_the_altitude_integral_integrates_unclipped_and_unwinds_when_clipped_inward():
    """0.5 m high (e_h = +0.5 m): the first update also sees a climb of 0.5 m in 0.02 s (25 m/s) and clips
    outward (no integration); from then on theta_c = -k_h e_h - k_hi int e_h, unclipped, with the integral
    up to the update before, and the integral grows by e_h dt = 0.01 m s per update. Started with a wound integral (-1000 m s, theta_raw = +4 rad,
    clipped high while the aircraft is high), it integrates: that brings theta_raw back (unwinding)."""
    states = updates(Task(), level(), level(60.5), 10)
    assert states[0].memory.altitude_int == 0.0
    for n, s in enumerate(states[1:], start=1):
        before, integral = (n - 1) * 0.5 * UPDATE_DT_S, n * 0.5 * UPDATE_DT_S
        assert s.memory.altitude_int == pytest.approx(integral, rel=1e-12)  # rounding of n additions
        assert s.memory.guidance.pitch_cmd_rad == pytest.approx(-GAINS.k_h * 0.5 - GAINS.k_hi * before,
                                                                rel=1e-12)
    wound = updates(Task(), level(), level(60.5), 5, memory={"altitude_int": -1000.0})
    for n, s in enumerate(wound, start=1):
        assert s.memory.guidance.pitch_cmd_rad == GAINS.theta_max_rad
        assert s.memory.altitude_int == pytest.approx(-1000.0 + n * 0.5 * UPDATE_DT_S, rel=0, abs=1e-12)


@pytest.mark.parametrize("target_m", [100.0, 20.0], ids=["climb", "descent"])
def test_the_altitude_command_slews_at_exactly_the_climb_rate_and_stops_on_the_target(target_m):
    """From 60 m to the task's altitude: the command moves by climb_rate_max dt = 0.04 m per update, exactly
    (to the rounding of the sums, 1e-12 m), whatever the aircraft does (here it stays at 60 m); 0.3 m away it
    gets there in 8 updates (7 x 0.04 and 0.02) and stays, never past it."""
    step = GAINS.climb_rate_max_mps * UPDATE_DT_S
    sense = math.copysign(1.0, target_m - 60.0)
    states = updates(Task(altitude_m=target_m), level(), level(), 100)
    for n, s in enumerate(states, start=1):
        assert s.memory.altitude_cmd_m == pytest.approx(60.0 + sense * n * step, abs=1e-12)
    near = 60.0 + sense * 0.3
    states = updates(Task(altitude_m=near), level(), level(), 12)
    commands = [s.memory.altitude_cmd_m for s in states]
    assert commands[6] == pytest.approx(60.0 + sense * 7 * step, abs=1e-12)
    assert commands[7:] == [near] * 5


@pytest.mark.parametrize("yaw_rad", [-math.pi / 2, math.pi / 2], ids=["right", "left"])
def test_the_bank_command_slews_at_exactly_its_rate_to_exactly_its_clip(yaw_rad):
    """Heading 90 deg off the task's north: k_psi (V / g) (pi / 2) = 1.2 rad of bank is asked, beyond
    phi_max = 35 deg, so the command slews by roll_cmd_rate_max dt = 0.3 deg per update and stops at
    exactly +-phi_max (after 117 updates). With the aircraft wings level and level (phi = theta = 0, so
    the body rates are the Euler rates), p_c = dphi_c/dt + k_phi (phi_c - 0) + k_phi_i int phi_c dt, the
    docstring's bank law, and r_c = g tan(0) / V = 0."""
    sense = -math.copysign(1.0, yaw_rad)  # bank right to turn right, from west back to north
    slew = GAINS.roll_cmd_rate_max_rps * UPDATE_DT_S
    states = updates(Task(heading_rad=0.0), level(yaw_rad=yaw_rad), level(yaw_rad=yaw_rad), 150)
    previous = integral = 0.0
    for n, s in enumerate(states, start=1):
        phi_c = s.memory.guidance.roll_cmd_rad
        if n * slew < GAINS.phi_max_rad:
            assert phi_c == pytest.approx(sense * n * slew, abs=1e-12)
        else:
            assert phi_c == sense * GAINS.phi_max_rad
        integral += phi_c * UPDATE_DT_S
        expected_p = (phi_c - previous) / UPDATE_DT_S + GAINS.k_phi * phi_c + GAINS.k_phi_i * integral
        assert s.c[2] == pytest.approx(expected_p, rel=1e-12, abs=1e-12)  # p_c: C's slot 2
        assert s.c[3] == 0.0  # r_c
        previous = phi_c
    assert n * slew > GAINS.phi_max_rad  # the clip was reached


def test_the_airspeed_command_is_the_tasks_airspeed_counted_from_the_datum():
    """v_c = V_c - V_datum (the reference's v output is counted from the datum), whatever the aircraft flies."""
    for airspeed in (18.0, 25.0, 31.5):
        (state,) = updates(Task(airspeed_mps=airspeed), level(), level(), 1)
        assert state.c[1] == airspeed - DATUM_MPS
