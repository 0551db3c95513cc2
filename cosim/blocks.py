"""Ticks fused into compiled calls, for the paper's law (or, on JSBSim, the hold), whoever watches.

`cosim.bridge.Loop` makes about ten Python calls per controller tick, a microsecond or more each. Between two
block boundaries nothing can change the flight from outside, so the loop hands its ticks to
`FusedFlight.fly` instead, which runs the very same compiled parts in the very same order as the
loop's tick and writes each tick into the recorder's preallocated rows, so the trace is bit for bit the
one the tick-by-tick loop records (tested):
- the controller's part of a tick (the noise, the measurement, the RISE kernel, the clip and screen, the
  telemetry, the recorder's row) is compiled code, `_measured`, the kernel and `_commanded`;
- on the JSBSim stand-in, through JSBSim's compiled channel (`cosim.plants.fdm_native`), a block of calm
  ticks is one compiled call (`_jsbsim_block`): per tick the raw readings into the workspace, the plant's
  telemetry, the controller's part and JSBSim's normalised commands (`_jsbsim_tick`), the four commands
  written, JSBSim's steps; a block of the gust's ticks is that call tick by tick without the steps, which
  the loop's own `_step_plant` takes in the gust's wind. Where the channel is not in use the same calls
  are a tight Python loop (`_Workspace.fly`): the readings packed by name (`JSBSimFDM.raw_sampler`),
  `_jsbsim_tick`, the four writes, the steps. What a tick reads and changes lives in one workspace array
  (`_Workspace`), filled from the loop's state before the block and handed back after it, so the call
  takes few arguments (each costs about 0.1 us at every call);
- on the paper plant whole blocks of ticks are one compiled call (`_fly_block`: the plant's telemetry,
  the controller's part, the plant's steps, tick after tick).

Ticks are fused (`FusedFlight.block_end`) only when all of this holds, else the loop flies tick by tick:
- a block never crosses a tick at which an observer's cadence falls (`cosim.deliveries`, which the loop asks
  besides `block_end`; the observers are handed the block's rows after it, the pacing sleeps after it);
- the controller is the paper's law (`FlightController`), by its compiled kernel: alone, or on JSBSim also
  under the outer loop and the airspeed filter (the hold). The outer loop's update ticks (every
  `OuterLoop.ratio` ticks) are the loop's, tick by tick; a block holds the ticks between two of them, whose
  u_m and du_m/dt come from the outer loop's own `hold_rows` (its `hold_step`s in one compiled call),
  evaluated before the block, and whose airspeed filter is compiled (`_fed_airspeed`, the arithmetic of
  `FlightController.step`);
- no gain change or reposition is pending;
- the block's ticks are calm, all before the gust's first tick or all after it has passed, or on JSBSim all
  the gust's (a block that ends when the gust has passed; the first tick, which sends the calm, is a block
  of its own); on the paper plant the gust's ticks fly one by one;
- the block stays within one block of the noise's draws, and it holds at most `BLOCK_TICKS` ticks (on the
  paper plant a Ctrl-C is seen between blocks, within about a millisecond).

A block (or a tick) stops after a tick that the screen finds suspect (`cosim.tick_ops.clip_and_screen`), with that tick
recorded and its plant steps not taken: the loop then asks `divergence_reason`, as after any tick.
The reference input u_m(t_{k+1}) and its rate of each tick are evaluated before the block
(`cosim.tick_ops.ReferenceRows`, or the outer loop's `hold_rows`).
"""

from __future__ import annotations

import numpy as np

from controller.airspeed_filter import filter_step, ground_speed_mps
from controller.guided import FlightController, FlightState
from controller.outer_loop import V, OuterState
from cosim.aircraft import ALPHA_LIMIT_RAD
from cosim.tick_ops import BLOCK_TICKS, ReferenceRows, copy_into, copy_rows_into, rise_step
from cosim.tick_ops import command as _command
from cosim.tick_ops import measure as _measure
from cosim.compiled import jit, jit_part, numba
from cosim.environment.noise import awgn_rows
from cosim.observer import PLANT_FIELDS, TICK_SLICES, Tick
from cosim.errors import SimulationError
from cosim.plants import fdm_native, paper
from cosim.plants.jsbsim_plant import commands_norm_into, telemetry
from cosim.recorder import Recorder

_TICK_FIELDS = ("t_s", "alpha_rad", "altitude_m", "K", "beta", "phi_norm", "y", "y_ref", "e", "u_cmd", "u_applied")
_RISE_SLOTS = ("y_m", "u_last", "K", "beta", "phi_norm")
"""The starts that the controller's part reads from `at`: these fields of `Tick.data`, then these slots of a RISE
state row."""
_LAT, _LON, _NORTH, _EAST = (TICK_SLICES[name].start for name in ("lat_deg", "lon_deg", "position_ned_m",
                                                                  "position_ned_m"))
_EAST += 1
_Y_MEAS, _AIRSPEED = TICK_SLICES["y_meas"].start, TICK_SLICES["airspeed_mps"].start
_VELOCITY = TICK_SLICES["velocity_ned_mps"].start


class FusedFlight:
    """The fused ticks of one `Loop` (`for_loop` says whether it may have them)."""

    def __init__(self, loop, tick: Tick, recorder: Recorder) -> None:
        self.loop = loop
        self.plant = loop.plant
        self.blocks = isinstance(loop.plant, paper.PaperPlant)
        self.recorder = recorder
        rise = loop.controller.rise
        self.outer = loop.controller.outer
        self.rise = rise
        consts, layout, starts = rise.kernel_arguments()
        at = np.array([TICK_SLICES[name].start for name in _TICK_FIELDS] + [starts[name] for name in _RISE_SLOTS],
                      dtype=np.int64)
        self._tick = tick
        draws, _, power_sum, inv_snr = loop.noise.arrays_at(0)
        limits = np.array([self.plant.u_min, self.plant.u_max])
        self._jsbsim = None if self.blocks else _Workspace(self.plant, loop.controller, loop.state.rise, tick,
                                                           power_sum, inv_snr, limits, at, loop.control_dt_s,
                                                           loop.ratio)
        self._reference = ReferenceRows(rise.reference, rise.dt_s,
                                        None if self._jsbsim is None else self._jsbsim.reference)
        """Per tick of a block u_m and du_m/dt at t_{k+1}."""
        self._control = (tick.data, tick.y_meas.reshape(1, -1), tick.saturated, draws, power_sum, inv_snr,
                         self._reference.rows, consts, layout, limits, at)
        """The arguments of the controller's part that stay one and the same array through the flight."""
        self._draws = draws  # the noise's block of normals, drawn anew in place
        self._plant_block = tick.data[PLANT_FIELDS].reshape(1, -1)
        self._calm_until = loop.gust.first_tick(loop.ratio)

    @staticmethod
    def for_loop(loop, tick: Tick, recorder: Recorder) -> FusedFlight | None:
        """The fused ticks of `loop`, written into `recorder`'s rows, when its settings allow them (module
        docstring), else None."""
        ctrl = loop.controller
        if (numba is None or not isinstance(ctrl, FlightController) or ctrl.rise.implementation != "compiled"
                or (isinstance(loop.plant, paper.PaperPlant)
                    and (ctrl.outer is not None or ctrl.airspeed_filter is not None))):
            return None
        return FusedFlight(loop, tick, recorder)

    def block_end(self, k: int) -> int:
        """The end (exclusive) of the ticks that may be fused from tick `k` on; `k` itself when tick k must
        be flown by the loop."""
        loop = self.loop
        if loop.gains.pending or loop.tasks.pending:
            return k
        end = min(loop.n_ticks, k + BLOCK_TICKS)
        if self.outer is not None:  # the outer loop's updates are the loop's
            if self.outer.updates_at(k):
                return k
            end = min(end, (k // self.outer.ratio + 1) * self.outer.ratio)
        if not loop.gust.finished:
            if k >= self._calm_until:  # the gust's ticks: on JSBSim a block in the gust, to its end at most
                if self.blocks:
                    return k
            elif k == 0 and not self.blocks:
                end = 1  # on JSBSim the first tick sends the calm
            else:
                end = min(end, self._calm_until)
        draws, start, _, _ = loop.noise.arrays_at(k)
        return min(end, start + draws.shape[0])

    def fly(self, k: int, end: int) -> tuple[int, bool]:
        """Fly ticks k .. end - 1 (at most; `block_end`). Returns how many were flown and whether the last was
        suspect (recorded, its plant steps not taken)."""
        loop, rise, plant, tick = self.loop, self.rise, self.plant, self._tick
        rise_state = loop.state.rise
        outer, zs = loop.state.outer, None
        if outer is None:
            self._reference.fill(rise_state.k + 1, end - k)
        else:  # the outer loop's own ticks between its updates (`OuterLoop.hold_rows`)
            _, zs = self.outer.hold_rows(outer, self._jsbsim.reference[:end - k])
        _, draws_start, _, _ = loop.noise.arrays_at(k)  # draws the next block of normals, in place, when due
        rows, saturated_rows, row0 = self.recorder.arrays()
        if not self.blocks:
            work = self._jsbsim
            work.load(rise_state.data, rise.gains_rows(rise_state), row0, draws_start, loop.state.wind_mps)
            loop.show_gust(work.data)  # the gust changes only in the plant's steps
            calm = loop.gust.finished or 0 < k < self._calm_until
            try:
                return work.fly(k, end, rows, saturated_rows, self._draws, None if calm else loop)
            finally:  # after a Ctrl-C too: the ticks recorded so far stay recorded
                flown = work.rows_written
                wind, airspeed = work.airspeed()
                self._end_block(k, rise_state, work.unload(saturated_rows), flown,
                                None if outer is None else self.outer.state_after(outer, zs, flown),
                                None if loop.state.wind_mps is None else wind, airspeed)
        loop.show_gust(tick.data)  # the gust changes only in the plant's steps
        control = (rows, saturated_rows, row0, draws_start, rise_state.data, rise.gains_rows(rise_state),
                   *self._control)
        flown, suspect, data = _fly_block(k, end, loop.ratio, loop.control_dt_s, self._plant_block,
                                          *plant.compiled_arguments(), *control)
        block = rows[row0:row0 + flown]
        block[:, _LAT], block[:, _LON] = plant.frame.geodetic(block[:, _NORTH], block[:, _EAST])
        tick.data[_LAT], tick.data[_LON] = block[-1, _LAT], block[-1, _LON]
        self._end_block(k, rise_state, data, flown, None, None,
                        float(self._tick.y_meas[V]) + loop.controller.airspeed_datum_mps)
        return flown, suspect

    def _end_block(self, k: int, rise_state, data: np.ndarray, flown: int, outer: OuterState | None,
                   wind_mps: float | None, airspeed_mps: float) -> None:
        """The recorder's count, the loop's state and the tick's number after `flown` ticks from tick `k`:
        the outer loop's state, the filter's wind and the airspeed the law was fed after them."""
        loop = self.loop
        self.recorder.wrote(flown)
        if flown:
            loop.state = FlightState(self.rise.state_after(rise_state, data, flown), outer, wind_mps, airspeed_mps)
        self._tick.k = k + flown - 1


class _Workspace:
    """What a block of fused JSBSim ticks reads and changes, in one float array `ws` (module docstring), with
    its layout and the block's two ints in one int array `fi`. `load` fills it from the loop's state before
    a block, `unload` hands it back."""

    _SLOTS = ("raw", "data", "rise", "power_sum", "commands", "reference", "law_y", "airspeed",
              "telemetry", "trim_u_si", "limits", "inv_snr", "dt", "rise_consts", "filter")  # from `telemetry`
    """The slots of `ws`, in order (`_jsbsim_tick` knows them by these positions); from `telemetry` on they
    are fixed. `law_y` (m): the outputs the law is fed; `airspeed`: [the filter's wind, the airspeed the law
    is fed] (m/s); `filter`: [on, the filter's gain per tick, the v output's datum (m/s)]."""

    def __init__(self, plant, controller: FlightController, rise_state, tick: Tick, power_sum, inv_snr, limits, at,
                 control_dt_s: float, ratio: int) -> None:
        rise, airspeed_filter = controller.rise, controller.airspeed_filter
        consts, layout, _ = rise.kernel_arguments()
        self.plant, self.tick, self.power_sum, self._steps = plant, tick, power_sum, range(ratio)
        filtering = (0.0, 0.0) if airspeed_filter is None else (1.0, airspeed_filter.gain)
        fixed = (plant.telemetry_consts, plant.trim.u_si, limits, inv_snr, control_dt_s, consts,
                 (*filtering, controller.airspeed_datum_mps))
        sizes = (plant.raw.size, tick.data.size, rise_state.data.size, power_sum.size, 4, BLOCK_TICKS * 2 * rise.m,
                 rise.m, 2, *(np.size(f) for f in fixed))
        starts = np.cumsum((0, *sizes))
        self.ws = np.zeros(starts[-1])
        # ints: row0, draws_start, the rows written, the slots' starts (and the end), `at`, the kernel's layout
        self.fi = np.concatenate(([0, 0, 0], starts, at, layout)).astype(np.int64)
        self._views = {name: self.ws[starts[i]:starts[i + 1]] for i, name in enumerate(self._SLOTS)}
        for name, value in zip(self._SLOTS[-len(fixed):], fixed):
            self._views[name][:] = np.ravel(value)
        self.data = self._views["data"]
        """The tick's data while a block flies."""
        self._read_raw = plant.fdm.raw_sampler(self._views["raw"])
        found = fdm_native.addresses(plant.fdm.native_wrappers())
        self._handles = None if found is None else np.array(found, dtype=np.uint64)
        """The addresses `_jsbsim_block` takes (None: JSBSim's compiled channel is not in use)."""
        self._ratio = ratio
        self.reference = self._views["reference"].reshape(BLOCK_TICKS, 2, rise.m)
        """Where the block's u_m and du_m/dt at t_{k+1} go, one row per tick."""

    @property
    def rows_written(self) -> int:
        """The ticks of the block recorded so far."""
        return int(self.fi[2])

    def load(self, rise_data: np.ndarray, gains: np.ndarray, row0: int, draws_start: int,
             wind_mps: float | None) -> None:
        """Fill it for a block: `wind_mps` is the airspeed filter's state (None: no filter)."""
        v = self._views
        v["data"][:] = self.tick.data
        v["rise"][:] = rise_data.ravel()
        self._gains = gains
        v["power_sum"][:] = self.power_sum.ravel()
        v["airspeed"][0] = 0.0 if wind_mps is None else wind_mps
        self.fi[0], self.fi[1], self.fi[2] = row0, draws_start, 0

    def airspeed(self) -> tuple[float, float]:
        """(the airspeed filter's wind, the airspeed the law was fed) after the ticks flown (m/s)."""
        wind, fed = self._views["airspeed"].tolist()
        return wind, fed

    def unload(self, saturated_rows: np.ndarray) -> np.ndarray:
        """Hand the block's end back (the tick's data and saturation flags, the noise's power sums); returns
        the RISE state array."""
        v = self._views
        self.tick.data[:] = v["data"]
        if self.rows_written:
            self.tick.saturated[:] = saturated_rows[self.fi[0] + self.rows_written - 1]
        self.power_sum[:] = v["power_sum"].reshape(self.power_sum.shape)
        return v["rise"].reshape(1, -1).copy()

    def fly(self, k0: int, k1: int, rows, saturated_rows, draws, gust_loop=None) -> tuple[int, bool]:
        """Ticks k0 .. k1 - 1 (module docstring); `rows_written` counts the ticks recorded so far. With
        `gust_loop` (the `Loop`) the ticks meet its gust (or send the calm, at tick 0): each shows the gust
        and the loop's `_step_plant` steps it in the wind, and the block stops after the tick whose steps
        saw the gust pass. Returns (ticks flown, the last was suspect: recorded, commanded, its steps not
        taken)."""
        if self._handles is not None:
            return self._fly_native(k0, k1, rows, saturated_rows, draws, gust_loop)
        data, fi, read, commands = self.data, self.fi, self._read_raw, self._views["commands"]
        w0, w1, w2, w3 = self.plant.fdm.command_writers
        run, steps = self.plant.fdm.raw_step, self._steps
        for k in range(k0, k1):
            read()
            if gust_loop is not None:
                gust_loop.show_gust(data)
            suspect = _jsbsim_tick(k, k - k0, self.ws, fi, self._gains, rows, saturated_rows, draws)
            c0, c1, c2, c3 = commands.tolist()
            w0(c0)
            w1(c1)
            w2(c2)
            w3(c3)
            if suspect:
                return k - k0 + 1, True
            if gust_loop is None:
                for _ in steps:
                    if not run():
                        raise SimulationError("JSBSim stopped")
            else:
                gust_loop._step_plant(k, float(data[_AIRSPEED]))
                if gust_loop.gust.finished:
                    return k - k0 + 1, False
        return k1 - k0, False

    def _fly_native(self, k0: int, k1: int, rows, saturated_rows, draws, gust_loop) -> tuple[int, bool]:
        """`fly` through JSBSim's compiled channel (module docstring)."""
        work = (self._ratio, self.ws, self.fi, self._gains, rows, saturated_rows, draws, self._handles)
        if gust_loop is None:
            flown, status = _jsbsim_block(k0, k1, 0, True, *work)
            if status < 0:
                raise SimulationError("JSBSim stopped")
            return flown, status > 0
        for k in range(k0, k1):
            gust_loop.show_gust(self.data)
            _, status = _jsbsim_block(k, k + 1, k - k0, False, *work)
            if status:
                return k - k0 + 1, True
            gust_loop._step_plant(k, float(self.data[_AIRSPEED]))
            if gust_loop.gust.finished:
                return k - k0 + 1, False
        return k1 - k0, False


@jit
def _measured(k, rise, data, y_meas, power_sum, inv_snr, draws, at):
    """The first part of the controller's part of tick k (`cosim.bridge.Loop._tick` after the plant's sample):
    the noise (`draws` the tick's normals), y_ref, y_meas and e into `data` (`Tick.data`; `y_meas` (1, m) is
    the tick's); `rise` the RISE state array at tick k; `at`: the starts of `_TICK_FIELDS` and `_RISE_SLOTS`."""
    m = y_meas.shape[1]
    y_at, y_ref_at, e_at, y_m_at = at[6], at[7], at[8], at[11]
    y_m = rise[0, y_m_at:y_m_at + m].reshape((1, m))  # C-contiguous, as the loop's own calls: compiled once
    noise = awgn_rows(k, y_m, power_sum, inv_snr, draws)
    _measure(data[y_at:y_at + m], y_m[0], noise[0], data[y_ref_at:y_ref_at + m], y_meas[0], data[e_at:e_at + m])


@jit
def _commanded(row, rows, saturated_rows, rise, data, saturated, limits, at):
    """The rest of it, after the law's step (`rise` its new state array): the command clipped and screened, the
    gains shown, the tick recorded in `rows[row]`; `limits`: u_min, u_max. Returns whether the tick is
    suspect. (The law's kernel is called between the two parts by the caller itself: in compiled code each
    call level that links the kernel optimises it once more, seconds of compile on the first flight.)"""
    m = saturated.shape[0]
    alpha_at, altitude_at, k_at, beta_at, phi_norm_at, y_at, u_cmd_at, u_applied_at = (
        at[1], at[2], at[3], at[4], at[5], at[6], at[9], at[10])
    u_at, gain_k_at, gain_beta_at, rise_phi_norm_at = at[12], at[13], at[14], at[15]
    suspect = _command(rise[0, u_at:u_at + m], limits[0], limits[1], data[y_at:y_at + m], data[alpha_at],
                       data[altitude_at], ALPHA_LIMIT_RAD, data[u_cmd_at:u_cmd_at + m],
                       data[u_applied_at:u_applied_at + m], saturated)
    for i in range(m):
        data[k_at + i] = rise[0, gain_k_at + i]
        data[beta_at + i] = rise[0, gain_beta_at + i]
    data[phi_norm_at] = rise[0, rise_phi_norm_at]
    copy_into(rows[row], data)
    copy_into(saturated_rows[row], saturated)
    return suspect


@jit
def _fly_block(k0, k1, ratio, control_dt_s, plant_block, x, u_plant, w_down, plant_consts, aux, y_slots, columns,
               rows, saturated_rows, row0, draws_start, rise, gains, data, *fixed):
    """Ticks k0 .. k1 - 1 of `cosim.bridge.Loop._tick` and `_step_plant` on the paper plant (module
    docstring): per tick the plant's telemetry into `plant_block` (lat/lon left to the caller), the
    controller's part (`_measured`, the law's kernel, `_commanded`; `fixed`: `FusedFlight._control`), the
    input, the plant's steps. Returns (ticks flown, the last was suspect, the RISE state array after them)."""
    y_meas, saturated, draws, power_sum, inv_snr, reference, rise_consts, layout, limits, at = fixed
    u_applied_at = at[10]
    for k in range(k0, k1):
        j = k - k0
        data[at[0]] = k * control_dt_s
        paper._telemetry(x, plant_consts, aux, plant_block, columns)
        _measured(k, rise, data, y_meas, power_sum, inv_snr, draws[k - draws_start], at)
        rise = rise_step(k, rise, gains, y_meas, reference[j, 0:1], reference[j, 1:2], rise_consts, layout)
        suspect = _commanded(row0 + j, rows, saturated_rows, rise, data, saturated, limits, at)
        for i in range(u_plant.shape[1]):
            u_plant[0, i] = data[u_applied_at + i]
        if suspect:
            return j + 1, True, rise
        for _ in range(ratio):
            paper._advance(x, u_plant, w_down, plant_consts, aux, y_slots)
    return k1 - k0, False, rise


@jit
def _jsbsim_block(k0, k1, j0, steps, ratio, ws, fi, gains, rows, saturated_rows, draws, handles):
    """Ticks k0 .. k1 - 1 of a block through JSBSim's compiled channel (module docstring), the j0-th and on of
    the block (`_jsbsim_tick`'s j); `handles` the addresses of `JSBSimFDM.native_wrappers`. Per tick the
    sample's readings into the workspace, `_jsbsim_tick`, the four commands, then with `steps` the tick's
    `ratio` JSBSim steps. Returns (ticks flown, 1 when the last was suspect and its steps not taken, -1 when
    JSBSim stopped, else 0)."""
    w = fi[3:19]
    raw, commands = ws[w[0]:w[1]], ws[w[4]:w[5]]
    instance, command_nodes, sampled_nodes = handles[0], handles[1:5], handles[14:]
    for k in range(k0, k1):
        fdm_native.read_nodes(sampled_nodes, raw)
        suspect = _jsbsim_tick(k, j0 + k - k0, ws, fi, gains, rows, saturated_rows, draws)
        fdm_native.write_nodes(command_nodes, commands)
        if suspect:
            return k - k0 + 1, 1
        if steps and not fdm_native.run_steps(instance, ratio):
            return k - k0 + 1, -1
    return k1 - k0, 0


@jit_part
def _jsbsim_tick(k, j, ws, fi, gains, rows, saturated_rows, draws):
    """Tick k, the j-th of its block, on JSBSim (`_Workspace`: `ws` the floats, `fi` the ints; `gains` the
    law's packed gains, the very array the controller's own compiled step takes, so the kernel compiles
    once): the plant's telemetry from the raw readings, the time, the controller's part (`_measured`, the
    law's kernel, `_commanded`: the saturation flags straight into the recorder's row), JSBSim's four
    normalised commands into their slot, the count of rows written. Returns whether the tick is suspect."""
    w = fi[3:19]
    at = fi[19:35]
    layout = fi[35:]
    m = saturated_rows.shape[1]
    data = ws[w[1]:w[2]]
    rise = ws[w[2]:w[3]].reshape((1, w[3] - w[2]))
    reference = ws[w[5]:w[6]].reshape(((w[6] - w[5]) // (2 * m), 2, m))
    law_y = ws[w[6]:w[7]].reshape((1, m))
    telemetry(ws[w[0]:w[1]], ws[w[8]:w[9]], data)
    data[at[0]] = k * ws[w[12]]
    row = fi[0] + j
    y_meas = data[_Y_MEAS:_Y_MEAS + m].reshape((1, m))
    _measured(k, rise, data, y_meas, ws[w[3]:w[4]].reshape((1, m)), ws[w[11]:w[12]].reshape((1, m)),
              draws[k - fi[1]], at)
    _fed_airspeed(data, y_meas, law_y, ws[w[7]:w[8]], ws[w[14]:w[15]])
    new = rise_step(k, rise, gains, law_y, reference[j, 0:1], reference[j, 1:2], ws[w[13]:w[14]], layout)
    suspect = _commanded(row, rows, saturated_rows, new, data, saturated_rows[row],
                         ws[w[10]:w[11]].reshape((2, m)), at)
    copy_rows_into(rise, new)
    commands_norm_into(data[at[10]:at[10] + m], ws[w[9]:w[10]], ws[w[4]:w[5]])
    fi[2] = j + 1
    return suspect


_filter_step, _ground_speed_mps = jit(filter_step), jit(ground_speed_mps)
"""The airspeed filter's own arithmetic (`controller.airspeed_filter`), compiled for `_fed_airspeed`."""


@jit
def _fed_airspeed(data, y_meas, law_y, airspeed, consts):
    """What the law is fed at the tick (`controller.guided.FlightController.step`, its functions): `law_y`
    (1, m) the measured outputs `y_meas`, and airspeed[1] the pitot's airspeed (y_meas[v] + the datum); with
    the filter on (`consts` = [on, gain, datum]) its estimate instead, from the ground speed of the tick's
    GPS velocity in `data` (`Tick.data`), and airspeed[0], the filter's wind, stepped."""
    for i in range(law_y.shape[1]):
        law_y[0, i] = y_meas[0, i]
    datum = consts[2]
    pitot = y_meas[0, V] + datum
    if consts[0] == 0.0:
        airspeed[1] = pitot
        return
    ground = _ground_speed_mps(data[_VELOCITY], data[_VELOCITY + 1], data[_VELOCITY + 2])
    estimate, airspeed[0] = _filter_step(airspeed[0], pitot, ground, consts[1])
    airspeed[1] = estimate
    law_y[0, V] = estimate - datum
