"""Ticks fused into compiled calls, when only the recorder watches the paper's law.

`cosim.bridge.Loop` makes about ten Python calls per controller tick, a microsecond or more each. When
nothing can change the flight from outside and nothing but the `Recorder` looks at it, the loop hands its
ticks to `FusedFlight.fly` instead, which runs the very same compiled parts in the very same order as the
loop's tick and writes each tick into the recorder's preallocated rows, so the trace is bit for bit the
one the tick-by-tick loop records (tested):
- the controller's part of a tick (the noise, the measurement, the RISE kernel, the clip and screen, the
  telemetry, the recorder's row) is one compiled call, `_control`;
- on the JSBSim stand-in each tick is flown alone: the plant is sampled, set and stepped from Python
  (JSBSim's own calls) around `_control`;
- on the paper plant whole blocks of ticks are one compiled call (`_fly_block`: the plant's telemetry,
  `_control`, the plant's steps, tick after tick).

Ticks are fused (`FusedFlight.block_end`) only when all of this holds, else the loop flies tick by tick:
- the observers are one `Recorder`, the loop is not paced (`speed` 0);
- the controller is the paper's law alone (`FlightController` with no outer loop and no airspeed
  filter), by its compiled kernel;
- no gain change or reposition is pending;
- on the paper plant: the block's ticks are calm, all before the gust's first tick or all after it has
  passed (the gust's ticks fly one by one), the block stays within one block of the noise's draws, and it
  holds at most `BLOCK_TICKS` ticks, so a Ctrl-C is seen within about a millisecond.

A block (or a tick) stops after a tick that the screen finds suspect (`cosim.tick_ops.clip_and_screen`), with that tick
recorded and its plant steps not taken: the loop then asks `divergence_reason`, as after any tick.
The reference input u_m(t_{k+1}) of each tick is evaluated in Python before the block, by the reference
model's own functions.
"""

from __future__ import annotations

import numpy as np

from controller import kernel
from controller.guided import FlightController, FlightState
from cosim.aircraft import ALPHA_LIMIT_RAD
from cosim.tick_ops import command as _command
from cosim.tick_ops import measure as _measure
from cosim.compiled import jit, numba
from cosim.environment.noise import awgn_rows
from cosim.observer import PLANT_FIELDS, TICK_SLICES, Tick
from cosim.plants import paper
from cosim.recorder import Recorder

BLOCK_TICKS = 256
"""The most ticks one compiled call flies (a quarter of a second at 1 kHz)."""
_TICK_FIELDS = ("t_s", "alpha_rad", "altitude_m", "K", "beta", "phi_norm", "y", "y_ref", "e", "u_cmd", "u_applied")
_RISE_SLOTS = ("y_m", "u_last", "K", "beta", "phi_norm")
"""The starts that `_control` reads from `at`: these fields of `Tick.data`, then these slots of a RISE state row."""
_LAT, _LON, _NORTH, _EAST = (TICK_SLICES[name].start for name in ("lat_deg", "lon_deg", "position_ned_m",
                                                                  "position_ned_m"))
_EAST += 1


class FusedFlight:
    """The fused ticks of one `Loop` (`for_loop` says whether it may have them)."""

    def __init__(self, loop, tick: Tick) -> None:
        self.loop = loop
        self.plant = loop.plant
        self.blocks = isinstance(loop.plant, paper.PaperPlant)
        self.recorder: Recorder = loop.observers[0]
        rise = loop.controller.rise
        self.rise = rise
        consts, layout, starts = rise.kernel_arguments()
        at = np.array([TICK_SLICES[name].start for name in _TICK_FIELDS] + [starts[name] for name in _RISE_SLOTS],
                      dtype=np.int64)
        self._tick = tick
        self._reference = np.zeros((BLOCK_TICKS, 2, rise.m))  # per tick u_m and du_m/dt at t_{k+1}
        draws, _, power_sum, inv_snr = loop.noise.arrays_at(0)
        self._control = (tick.data, tick.y_meas.reshape(1, -1), tick.saturated, draws, power_sum, inv_snr,
                         self._reference, consts, layout, np.array([self.plant.u_min, self.plant.u_max]), at)
        """The arguments of `_control` that stay one and the same array through the flight."""
        self._plant_block = tick.data[PLANT_FIELDS].reshape(1, -1)
        self._calm_until = loop.gust.first_tick(loop.ratio)

    @staticmethod
    def for_loop(loop, tick: Tick) -> FusedFlight | None:
        """The fused ticks of `loop` when its settings allow them (module docstring), else None."""
        ctrl = loop.controller
        if (numba is None or loop.speed > 0 or len(loop.observers) != 1 or type(loop.observers[0]) is not Recorder
                or not isinstance(ctrl, FlightController) or ctrl.outer is not None
                or ctrl.airspeed_filter is not None or ctrl.rise.implementation != "compiled"):
            return None
        return FusedFlight(loop, tick)

    def block_end(self, k: int) -> int:
        """The end (exclusive) of the ticks that may be fused from tick `k` on; `k` itself when tick k must
        be flown by the loop."""
        loop = self.loop
        if loop.gains.pending or loop.tasks.pending:
            return k
        if not self.blocks:
            return k + 1
        end = min(loop.n_ticks, k + BLOCK_TICKS)
        if not loop.gust.finished:
            if k >= self._calm_until:
                return k
            end = min(end, self._calm_until)
        draws, start, _, _ = loop.noise.arrays_at(k)
        return min(end, start + draws.shape[0])

    def fly(self, k: int, end: int) -> tuple[int, bool]:
        """Fly ticks k .. end - 1 (at most; `block_end`). Returns how many were flown and whether the last was
        suspect (recorded, its plant steps not taken)."""
        loop, rise, plant, tick = self.loop, self.rise, self.plant, self._tick
        state = loop.state
        rise_state = state.rise
        u_m, u_m_rate, dt_s, reference = rise.reference.u_m, rise.reference.u_m_rate, rise.dt_s, self._reference
        for i in range(end - k):
            t = (rise_state.k + 1 + i) * dt_s
            reference[i] = u_m(t), u_m_rate(t)
        _, draws_start, _, _ = loop.noise.arrays_at(k)  # draws the next block of normals, in place, when due
        loop.show_gust(tick)  # the gust changes only in the plant's steps
        rows, saturated_rows, row0 = self.recorder.arrays()
        control = (rows, saturated_rows, row0, draws_start, rise_state.data, rise.gains_rows(rise_state),
                   *self._control)
        if self.blocks:
            flown, suspect, data = _fly_block(k, end, loop.ratio, loop.control_dt_s, self._plant_block,
                                              *plant.compiled_arguments(), *control)
        else:
            tick.data[self._control[-1][0]] = k * loop.control_dt_s
            plant.sample(tick)
            suspect, data = _control(k, 0, *control)
            flown = 1
        self.recorder.wrote(flown)
        loop.state = FlightState(rise.state_after(rise_state, data, flown), None, None,
                                 float(tick.y_meas[1]) + loop.controller.airspeed_datum_mps)
        tick.k = k + flown - 1
        if self.blocks:
            block = rows[row0:row0 + flown]
            block[:, _LAT], block[:, _LON] = plant.frame.geodetic(block[:, _NORTH], block[:, _EAST])
            tick.data[_LAT], tick.data[_LON] = block[-1, _LAT], block[-1, _LON]
        else:
            plant.set_input(tick.u_applied)
            if not suspect:
                loop._step_plant(k, tick.airspeed_mps)
        return flown, suspect


@jit
def _control(k, j, rows, saturated_rows, row0, draws_start, rise, gains, data, y_meas, saturated, draws, power_sum,
             inv_snr, reference, rise_consts, layout, limits, at):
    """The controller's part of tick k, the j-th of its block (`cosim.bridge.Loop._tick` after the plant's
    sample, the plant's input left to the caller), into `data` (`Tick.data`; `y_meas` (1, m) and
    `saturated` are the tick's) and the recorder's row `row0 + j`. `reference[j]`: u_m and du_m/dt at
    t_{k+1}; `limits`: u_min, u_max; `at`: the starts of `_TICK_FIELDS` and `_RISE_SLOTS`. Returns (the tick
    is suspect, the RISE state array after it)."""
    m = y_meas.shape[1]
    alpha_at, altitude_at, k_at, beta_at, phi_norm_at, y_at, y_ref_at, e_at, u_cmd_at, u_applied_at = (
        at[1], at[2], at[3], at[4], at[5], at[6], at[7], at[8], at[9], at[10])
    y_m_at, u_at, gain_k_at, gain_beta_at, rise_phi_norm_at = at[11], at[12], at[13], at[14], at[15]
    y = data[y_at:y_at + m]
    u_applied = data[u_applied_at:u_applied_at + m]
    y_m = rise[0:1, y_m_at:y_m_at + m]
    noise = awgn_rows(k, y_m, power_sum, inv_snr, draws[k - draws_start])
    _measure(y, y_m[0], noise[0], data[y_ref_at:y_ref_at + m], y_meas[0], data[e_at:e_at + m])
    rise = _rise_step(k, rise, gains, y_meas, reference[j, 0:1], reference[j, 1:2], rise_consts, layout)
    suspect = _command(rise[0, u_at:u_at + m], limits[0], limits[1], y, data[alpha_at], data[altitude_at],
                       ALPHA_LIMIT_RAD, data[u_cmd_at:u_cmd_at + m], u_applied, saturated)
    for i in range(m):
        data[k_at + i] = rise[0, gain_k_at + i]
        data[beta_at + i] = rise[0, gain_beta_at + i]
    data[phi_norm_at] = rise[0, rise_phi_norm_at]
    rows[row0 + j] = data
    saturated_rows[row0 + j] = saturated
    return suspect, rise


@jit
def _fly_block(k0, k1, ratio, control_dt_s, plant_block, x, u_plant, w_down, plant_consts, aux, y_slots, columns,
               rows, saturated_rows, row0, draws_start, rise, gains, data, *fixed):
    """Ticks k0 .. k1 - 1 of `cosim.bridge.Loop._tick` and `_step_plant` on the paper plant (module
    docstring): per tick the plant's telemetry into `plant_block` (lat/lon left to the caller), `_control`
    (its arguments from `rows` on), the input, the plant's steps. Returns (ticks flown, the last was
    suspect, the RISE state array after them)."""
    at = fixed[-1]
    u_applied_at = at[10]
    for k in range(k0, k1):
        j = k - k0
        data[at[0]] = k * control_dt_s
        paper._telemetry(x, plant_consts, aux, plant_block, columns)
        suspect, rise = _control(k, j, rows, saturated_rows, row0, draws_start, rise, gains, data, *fixed)
        for i in range(u_plant.shape[1]):
            u_plant[0, i] = data[u_applied_at + i]
        if suspect:
            return j + 1, True, rise
        for _ in range(ratio):
            paper._advance(x, u_plant, w_down, plant_consts, aux, y_slots)
    return k1 - k0, False, rise


_rise_step = jit(kernel._batched_step)
