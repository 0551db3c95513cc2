"""The paper's Monte Carlo study (Section 5, Tables 1-3), flown on its own linear plant through the bridge.

Choices the paper leaves open, fixed here:
- Run length 30 s (`DURATION_S`); the steady-state window is the last 10 s (`STEADY_WINDOW_S`, 20-30 s).
- The gust of Eq. (42) starts at t = 10 s in every run; 20 dB noise on the velocity measurement.
- Initial states: run i draws `x0 ~ U(-X0_SPREAD, +X0_SPREAD)` per slot, from `numpy.random.default_rng(seed + i)`,
  slots `[v, alpha, q, theta, beta, p, r, phi]`; the noise of run i is seeded with `seed + i` too.
- Table 1 (average maximum steady-state error) and Table 2 (average RMS error) average, over the runs,
  the per-run max |e| in the window and the per-run RMS of e, per output; the paper's gains (Eq. 44).
  Table 1 is also flown without noise (`table1_noise_free`, same initial states): white noise of fixed
  per-sample variance leaves a floor on the velocity error of about sigma_n sqrt(omega_c dt / 2) standard
  deviation (omega_c = K_v b_vT ~ 43 rad/s, the velocity loop's bandwidth), so it is the noise-free
  table that shows the asymptotic tracking the theorem promises.
- Table 3: the mean squared error, over all four outputs, all ticks and all runs, for the five rows
  (robust beta = 20 I; adaptive beta = 20, 10, 5, 1 I), each with K = 100 I and Lambda = 2 I.
Errors are measured on the true outputs (the controller sees the noisy ones).
Each table row is one fleet (`cosim.fleet.fly_fleet`): its runs fly in lockstep in one process, their
figures computed online; only run 0 of Tables 1-2 keeps its trace (for the figures). With more than one
worker the rows are spread over processes, handed out in table order. A study stopped by Ctrl-C keeps its
finished rows: its tables average those and say so (`partial`, `runs_done`).
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import signal
from typing import Callable

import numpy as np

from controller import RiseGains
from cosim.config import FlightConfig
from cosim.environment.gust import CosineGust
from cosim.fleet import fly_fleet
from cosim.slots import OUTPUT_NAMES

DURATION_S = 30.0
STEADY_WINDOW_S = 10.0
X0_SPREAD = np.array([0.5, 0.02, 0.05, 0.02, 0.02, 0.05, 0.05, 0.02])
"""Half-widths of the uniform initial-state spread: m/s, rad, rad/s, rad, rad, rad/s, rad/s, rad."""
TABLE3_ROWS = (("robust", 20.0), ("adaptive", 20.0), ("adaptive", 10.0), ("adaptive", 5.0), ("adaptive", 1.0))
TABLE3_K, TABLE3_LAMBDA = 100.0, 2.0

PAPER_TABLE1 = {"velocity": 3.2e-4, "pitch_rate": 1e-4, "roll_rate": 3.6e-3, "yaw_rate": 1.6e-3}
PAPER_TABLE2 = {"velocity": 0.830, "pitch_rate": 0.088, "roll_rate": 0.086, "yaw_rate": 0.082}
PAPER_TABLE3 = (7.1e-2, 5.6e-2, 6.1e-2, 6.4e-2, 6.8e-2)


def initial_state(seed: int) -> tuple[float, ...]:
    return tuple(np.random.default_rng(seed).uniform(-X0_SPREAD, X0_SPREAD))


def run_config(base: FlightConfig, run: int, seed: int, controller: str = "rise-adaptive",
               gains: RiseGains | None = None) -> FlightConfig:
    return dataclasses.replace(base, plant="paper", controller=controller, gains=gains or base.gains,
                               x0=initial_state(seed + run), seed=seed + run, gust=CosineGust(),
                               duration_s=DURATION_S, steady_window_s=STEADY_WINDOW_S, speed=0.0)


def table3_gains(beta: float) -> RiseGains:
    base = RiseGains.paper()
    return dataclasses.replace(base, K=(TABLE3_K,) * 4, beta=(beta,) * 4, Lambda=(TABLE3_LAMBDA,) * 4)


def fly_row(configs: list[FlightConfig], trace_first: bool = False) -> list[dict]:
    """Fly one table row as a fleet. Per run: its status, message, per-output max steady-state |e| (`max_ss`,
    NaN without a window), RMS e (`rms`), mean e^2 (`mse`), its share of the row's wall time (`wall_s`; the
    runs of a fleet share it), and for run 0 its trace if asked (`recording`)."""
    result = fly_fleet(configs, traces=[0] if trace_first else ())
    runs = []
    for flight in result.flights:
        s = flight.summary
        runs.append({"status": flight.outcome.status, "message": flight.outcome.message,
                     "wall_s": result.wall_s / len(configs),
                     "max_ss": np.array([np.nan if v is None else v for v in s["max_steady_state_error"].values()]),
                     "rms": np.array(list(s["rms_error"].values())), "mse": s["mse"]})
    if trace_first:
        runs[0]["recording"] = result.flights[0].recording
    return runs


def job_count(runs: int) -> int:
    """Flights in a study of `runs` runs per row: Table 1-2 with noise, Table 1 without, five Table 3 rows."""
    return runs * (2 + len(TABLE3_ROWS))


def study_jobs(base: FlightConfig, runs: int, seed: int) -> list[FlightConfig]:
    """The flights of a study, in table order: Tables 1-2 with noise, Table 1 without, the five Table 3 rows."""
    jobs = [run_config(base, i, seed) for i in range(runs)]
    quiet = dataclasses.replace(base, snr_db=(math.inf,) * 4)
    jobs += [run_config(quiet, i, seed) for i in range(runs)]
    for controller, beta in TABLE3_ROWS:
        name = "rise-adaptive" if controller == "adaptive" else "rise"
        jobs += [run_config(base, i, seed, name, table3_gains(beta)) for i in range(runs)]
    return jobs


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent, which keeps the finished runs (no traceback from each worker)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _fly_row(indexed: tuple[int, list[FlightConfig]]) -> tuple[int, list[dict]]:
    i, row = indexed
    return i, fly_row(row, trace_first=i == 0)


def run_study(base: FlightConfig, runs: int, seed: int, workers: int,
              progress: Callable[[int], None] = lambda n: None) -> dict:
    """All runs of Tables 1-3, one fleet per row, the rows spread over `workers` processes (flown in this
    one when `workers` is 1); results in a JSON-ready dict. `progress(n)` is told each row's n runs as it
    lands.

    Ctrl-C stops the study at once: the workers are terminated, the rows in flight are dropped, and the
    tables are computed from the finished rows and marked `partial` (see `tables`)."""
    jobs = study_jobs(base, runs, seed)
    rows = [jobs[i:i + runs] for i in range(0, len(jobs), runs)]
    results: list[dict | None] = [None] * len(jobs)
    interrupted = False
    pool = None if workers == 1 else multiprocessing.Pool(processes=min(workers, len(rows)), initializer=_ignore_sigint)
    try:
        flown = map(_fly_row, enumerate(rows)) if pool is None else pool.imap_unordered(_fly_row, enumerate(rows))
        for i, row in flown:
            results[i * runs:(i + 1) * runs] = row
            progress(len(row))
        if pool is not None:
            pool.close()
    except KeyboardInterrupt:
        interrupted = True
        if pool is not None:
            pool.terminate()
    finally:
        if pool is not None:
            pool.join()
    return tables(jobs, results, runs, partial=interrupted)


def _mean(rows: list[dict], key: str):
    return np.mean([r[key] for r in rows], axis=0) if rows else None


def _per_output(rows: list[dict], key: str) -> dict:
    """`{output: mean over rows}`, or `{output: None}` when no run finished."""
    return dict(zip(OUTPUT_NAMES, _mean(rows, key).tolist())) if rows else dict.fromkeys(OUTPUT_NAMES)


def tables(jobs: list[FlightConfig], results: list[dict | None], runs: int, partial: bool = False) -> dict:
    """Tables 1-3 from the results of `study_jobs` (None for a run that did not finish). Each entry averages
    the runs that finished, `runs_done` counts them; an entry with none is None."""
    def done(lo: int, hi: int) -> list[dict]:
        return [r for r in results[lo:hi] if r is not None]

    main, noise_free = done(0, runs), done(runs, 2 * runs)
    table3, table3_done = [], []
    for row, (controller, beta) in enumerate(TABLE3_ROWS):
        chunk = done(runs * (row + 2), runs * (row + 3))
        table3_done.append(len(chunk))
        table3.append({"controller": controller, "beta": beta, "K": TABLE3_K, "Lambda": TABLE3_LAMBDA,
                       "mse": float(_mean(chunk, "mse")) if chunk else None, "paper_mse": PAPER_TABLE3[row]})
    failed = [(job, r) for job, r in zip(jobs, results) if r is not None and r["status"] != "completed"]
    return {
        "partial": partial,
        "runs_requested": runs,
        "runs_done": {"table1": len(main), "table1_noise_free": len(noise_free), "table2": len(main),
                      "table3": table3_done},
        "table1": _per_output(main, "max_ss"), "table1_noise_free": _per_output(noise_free, "max_ss"),
        "table2": _per_output(main, "rms"), "table3": table3,
        "paper": {"table1": PAPER_TABLE1, "table2": PAPER_TABLE2, "table3": list(PAPER_TABLE3)},
        "failed_runs": [f"seed {job.seed}, {job.controller}: {r['message']}" for job, r in failed],
        "run_wall_s": [None if r is None else r["wall_s"] for r in results],
        "recording": None if results[0] is None else results[0]["recording"],
    }
