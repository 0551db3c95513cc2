"""`cosim paper`: the paper's Tables 1-3 on its own linear plant, printed beside the paper's values."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from cosim import config as cfg
from cosim.errors import UsageError
from cosim.jsonio import write_json


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--runs", type=int, default=5, help="Monte Carlo runs per table row (5, as the paper)")
    p.add_argument("--seed", type=int, default=0, help="run i uses seed + i for its initial state and noise")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes (default: all cores)")
    p.add_argument("--control-rate-hz", type=float, default=cfg.DEFAULT_CONTROL_RATE_HZ)
    p.add_argument("--fdm-rate-hz", type=float, default=cfg.DEFAULT_FDM_RATE_HZ)
    p.add_argument("--json", type=Path, default=None, metavar="PATH")
    p.add_argument("--plots", type=Path, default=None, metavar="DIR", help="Figures 2-7 of the first run")


def format_tables(study: dict) -> str:
    paper = study["paper"]
    lines = ["Table 1: average maximum steady-state error (last 10 s of 30 s)",
             f"{'output':<12}{'paper':>10}{'ours':>12}{'ours, no noise':>16}"]
    for name, value in study["table1"].items():
        lines.append(f"{name:<12}{paper['table1'][name]:>10.2e}{value:>12.2e}"
                     f"{study['table1_noise_free'][name]:>16.2e}")
    lines += ["", "Table 2: average RMS error", f"{'output':<12}{'paper':>10}{'ours':>12}"]
    for name, value in study["table2"].items():
        lines.append(f"{name:<12}{paper['table2'][name]:>10.3f}{value:>12.2e}")
    lines += ["", "Table 3: mean squared error, K = 100 I, Lambda = 2 I",
              f"{'controller':<12}{'beta':>6}{'paper':>10}{'ours':>12}"]
    for row in study["table3"]:
        lines.append(f"{row['controller']:<12}{row['beta']:>6g}{row['paper_mse']:>10.1e}{row['mse']:>12.2e}")
    for failure in study["failed_runs"]:
        lines.append(f"failed run: {failure}")
    return "\n".join(lines)


def run(args) -> int:
    from tqdm import tqdm

    from cosim.studies.paper_tables import job_count, run_study

    if args.runs < 1:
        raise UsageError(f"--runs must be at least 1, got {args.runs}")
    if args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    base = cfg.FlightConfig(plant="paper", control_rate_hz=args.control_rate_hz, fdm_rate_hz=args.fdm_rate_hz)
    total = job_count(args.runs)
    wall0 = time.perf_counter()
    with tqdm(total=total, unit="run", desc="cosim paper", file=sys.stderr, leave=False) as bar:
        study = run_study(base, args.runs, args.seed, args.workers, progress=bar.update)
    wall_s = time.perf_counter() - wall0
    recording = study.pop("recording")
    study["settings"] = _settings(base, args, wall_s)
    print(format_tables(study))
    print(f"\n{total} runs in {wall_s:.1f} s on {args.workers} worker(s); controller at "
          f"{base.control_rate_hz:g} Hz, plant step {1e3 / base.fdm_rate_hz:g} ms")
    if args.json:
        write_json(args.json, study)
        print(f"tables written to {args.json}")
    if args.plots:
        from cosim.analysis.plots import write_plots

        paths = write_plots(recording, args.plots, title="paper plant, run 0")
        print(f"figures written to {args.plots}/ ({', '.join(p.name for p in paths)})")
    return 1 if study["failed_runs"] else 0


def _settings(base: cfg.FlightConfig, args, wall_s: float) -> dict:
    from cosim.environment.gust import GUST_START_S
    from cosim.slots import STATE_NAMES
    from cosim.studies.paper_tables import DURATION_S, STEADY_WINDOW_S, X0_SPREAD

    return {"runs": args.runs, "seed": args.seed, "workers": args.workers,
            "control_rate_hz": base.control_rate_hz, "plant_step_s": base.fdm_dt_s,
            "duration_s": DURATION_S, "steady_window_s": [DURATION_S - STEADY_WINDOW_S, DURATION_S],
            "gust_start_s": GUST_START_S, "snr_db": list(base.snr_db),
            "initial_spread_half_width": dict(zip(STATE_NAMES, X0_SPREAD.tolist())),
            "integrator": "RK4 with zero-order-hold input", "wall_s": wall_s}
