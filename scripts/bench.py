"""What the co-simulation costs on top of bare JSBSim, measured side by side.

Cases (60 s of simulated time at the default FDM rate, `cosim.config.DEFAULT_FDM_RATE_HZ`):
- `a`  the floor: bare JSBSim (`cosim.plants.fdm.JSBSimFDM`) stepping the stand-in from trim, trim controls held;
- `b1` the `cosim fly --gust` loop (default noise, recorder, no rerun, no MAVLink, speed 0), controller at
  the default controller rate;
- `b2` the same with the controller at the FDM rate (one tick per FDM step, the worst case);
- `c`  the same flight as `b1` on the paper's linear plant (its step = 1 / FDM rate);
- `d1`, `dN` the Monte Carlo of `cosim paper --runs R` (`cosim.studies.paper_tables.run_study`, every table
  row, 30 s per run) with 1 worker and with `os.cpu_count()` workers. R is `--mc-runs`, default 2: with
  R = 8 (56 runs of 30 s) one round alone takes about four minutes on two cores (150 s + 96 s measured),
  too much for this script's five-minute budget; runs/s and the speed-up are per run, so they carry over.

Method: every measurement runs in a fresh subprocess; the cases are interleaved a b1 b2 c a b1 b2 c ...
for `--reps` rounds (default 5; the Monte Carlo pair d1 dN for `--mc-reps` rounds, default 1, because
one round of it takes about a minute) and the median is reported. Timed is only the stepping: imports,
aircraft loading, trim and the loop's construction (`cosim.flight.build_loop`) are excluded. For `d`, the
whole `run_study` call is timed (process-pool start-up included: it is part of what a user waits for).
Peak memory is the growth of the subprocess's peak resident set (`resource` ru_maxrss) from just before
to just after the timed part; for `d` the largest worker's peak RSS is reported too.
FDM steps/s count JSBSim (or paper-plant) steps; the real-time factor is simulated s / wall s. The ratios
b1/a, b2/a, c/a compare wall time per simulated second, so they stay fair when a flight stops early
(the loop stops on divergence; the table says so, and the figures then cover the seconds flown).
The short floor (about half a second) varies most from round to round on a shared machine, so the
ratios of the fastest rounds are given beside the ratios of the medians.

Usage: python scripts/bench.py [--json PATH] [--reps N] [--mc-reps N] [--mc-runs R]

Profile of case b1 (controller 1 kHz, JSBSim 2 kHz, 20 s): cProfile for the ranking, then each
component timed in place by perf_counter wrappers (their 0.12 us per call subtracted; the wrappers' call
overhead still inflates the totals by a few us); us per controller tick (share of the tick):

    component                          before          after
    controller step (RISE + regressor) 33.5 (35 %)     32.7 (43 %)   ~45 numpy calls on 4- to 54-vectors
    JSBSim steps (2 per tick)          11.9 (12 %)     11.3 (15 %)   the floor: 2 x 4-5 us, plus the call
    plant sample (23 properties)       13.7 (14 %)      6.9 (9 %)    plain floats, no FlightSample
    bridge glue (copies into Tick,     14.7 (15 %)     11.9 (15 %)   ~12 small numpy copies / ops
      clip, saturation, gains, loop)
    recorder (17 channels)              4.5 (5 %)       4.2 (5 %)    one row write per channel
    sensor noise                        3.1 (3 %)       3.1 (4 %)
    set input / set wind / gust         6.9 (7 %)       3.1 (4 %)    the wind is sent only when it changes
    divergence check                    6.0 (6 %)       1.1 (1 %)    math.isfinite on lists
    plant outputs                       0.6 (1 %)       0.6 (1 %)
    total                              96.9            76.9

Case c (paper plant): its two RK4 steps per tick went from 41.1 to 32.3 us (scalar sin/cos and the
telemetry kinematics on plain floats); the rest of its tick is the b1 column above.

Outside the JSBSim floor the time is Python call overhead and 0.3-0.8 us per tiny numpy operation.
Bit-for-bit equality rules out reordering the arithmetic or replacing BLAS products (which may fuse
multiply-adds) by Python float sums, so the controller's ~45 numpy calls per tick stay; replacing the
regressor's 0/+-1 products by gathers (fancy indexing) was exact but slower and was dropped.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

SIM_S = 60.0
MC_RUNS_DEFAULT = 2
LOOP_CASES = ("a", "b1", "b2", "c")
MC_CASES = ("d1", "dN")
LABELS = {
    "a": "bare JSBSim, trim controls held",
    "b1": "fly --gust, JSBSim, controller at default rate",
    "b2": "fly --gust, JSBSim, controller at FDM rate",
    "c": "fly --gust, paper plant, controller at default rate",
    "d1": "paper Monte Carlo, 1 worker",
    "dN": f"paper Monte Carlo, {os.cpu_count()} workers",
}


def _peak_rss_mb(who: int = resource.RUSAGE_SELF) -> float:
    return resource.getrusage(who).ru_maxrss / 1024.0  # Linux reports kB


def _bare_jsbsim() -> dict:
    from cosim import paper_data
    from cosim.config import DEFAULT_FDM_RATE_HZ
    from cosim.plants.fdm import JSBSimFDM

    fdm = JSBSimFDM("osprey", DEFAULT_FDM_RATE_HZ)
    fdm.trim(paper_data.V0_MPS, paper_data.ALTITUDE_M)
    n_steps = int(round(SIM_S * DEFAULT_FDM_RATE_HZ))
    step = fdm.step
    rss0 = _peak_rss_mb()
    wall0 = time.perf_counter()
    for _ in range(n_steps):
        step()
    wall_s = time.perf_counter() - wall0
    return {"wall_s": wall_s, "fdm_steps": n_steps, "sim_s": SIM_S, "rss_growth_mb": _peak_rss_mb() - rss0}


def _flight(plant: str, control_rate_hz: float | None) -> dict:
    from cosim.config import DEFAULT_CONTROL_RATE_HZ, DEFAULT_FDM_RATE_HZ, FlightConfig
    from cosim.environment.gust import CosineGust
    from cosim.flight import build_loop

    config = FlightConfig(plant=plant, duration_s=SIM_S, gust=CosineGust(), speed=0.0,
                          control_rate_hz=control_rate_hz or DEFAULT_CONTROL_RATE_HZ,
                          fdm_rate_hz=DEFAULT_FDM_RATE_HZ)
    loop, recorder = build_loop(config, [])
    rss0 = _peak_rss_mb()
    wall0 = time.perf_counter()
    outcome = loop.run()
    wall_s = time.perf_counter() - wall0
    done = outcome.ticks_done
    return {"wall_s": wall_s, "fdm_steps": done * loop.ratio, "ticks": done, "sim_s": done * loop.control_dt_s,
            "rss_growth_mb": _peak_rss_mb() - rss0, "status": outcome.status, "message": outcome.message}


def _monte_carlo(workers: int, runs: int) -> dict:
    from cosim.config import FlightConfig
    from cosim.studies.paper_tables import DURATION_S, run_study

    base = FlightConfig(plant="paper")
    rss0 = _peak_rss_mb()
    wall0 = time.perf_counter()
    study = run_study(base, runs=runs, seed=0, workers=workers)
    wall_s = time.perf_counter() - wall0
    n_runs = len(study["run_wall_s"])
    return {"wall_s": wall_s, "runs": n_runs, "runs_per_row": runs, "workers": workers,
            "sim_s": n_runs * DURATION_S,
            "rss_growth_mb": _peak_rss_mb() - rss0, "worker_peak_rss_mb": _peak_rss_mb(resource.RUSAGE_CHILDREN)}


def run_case(case: str, mc_runs: int) -> dict:
    """One measurement of `case`, in this process."""
    from cosim.config import DEFAULT_FDM_RATE_HZ

    if case == "a":
        return _bare_jsbsim()
    if case == "b1":
        return _flight("jsbsim", None)
    if case == "b2":
        return _flight("jsbsim", DEFAULT_FDM_RATE_HZ)
    if case == "c":
        return _flight("paper", None)
    if case in MC_CASES:
        return _monte_carlo(1 if case == "d1" else (os.cpu_count() or 1), mc_runs)
    raise SystemExit(f"unknown case {case!r}")


def _measure_in_subprocess(case: str, mc_runs: int) -> dict:
    out = subprocess.run([sys.executable, __file__, "--case", case, "--mc-runs", str(mc_runs)], check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _summarise(samples: list[dict]) -> dict:
    wall = statistics.median(s["wall_s"] for s in samples)
    first = samples[0]
    if any(s["sim_s"] != first["sim_s"] for s in samples):
        raise SystemExit("repeated measurements of one case flew different lengths: the loop is not deterministic")
    out = {"reps": len(samples), "wall_s_median": wall, "wall_s_all": [s["wall_s"] for s in samples],
           "sim_s": first["sim_s"], "realtime_factor": first["sim_s"] / wall,
           "wall_s_per_sim_s": wall / first["sim_s"], "wall_s_min": min(s["wall_s"] for s in samples),
           "peak_rss_growth_mb": max(s["rss_growth_mb"] for s in samples)}
    if "status" in first:
        out["status"], out["message"] = first["status"], first["message"]
    if "fdm_steps" in first:
        out["fdm_steps"] = first["fdm_steps"]
        out["fdm_steps_per_s"] = first["fdm_steps"] / wall
        out["us_per_fdm_step"] = 1e6 * wall / first["fdm_steps"]
    if "ticks" in first:
        out["ticks"] = first["ticks"]
        out["us_per_tick"] = 1e6 * wall / first["ticks"]
    if "runs" in first:
        out["runs"] = first["runs"]
        out["runs_per_row"] = first["runs_per_row"]
        out["workers"] = first["workers"]
        out["runs_per_s"] = first["runs"] / wall
        out["worker_peak_rss_mb"] = max(s["worker_peak_rss_mb"] for s in samples)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=None, metavar="PATH", help="write every figure here")
    parser.add_argument("--reps", type=int, default=5, help="rounds of a b1 b2 c (medians over these)")
    parser.add_argument("--mc-reps", type=int, default=1, help="rounds of the Monte Carlo pair d1 dN (0: skip)")
    parser.add_argument("--mc-runs", type=int, default=MC_RUNS_DEFAULT,
                        help="Monte Carlo runs per table row (cosim paper --runs)")
    parser.add_argument("--case", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.case is not None:
        print(json.dumps(run_case(args.case, args.mc_runs)))
        return 0
    if args.reps < 1 or args.mc_reps < 0 or args.mc_runs < 1:
        parser.error("--reps and --mc-runs must be >= 1, --mc-reps >= 0")

    samples: dict[str, list[dict]] = {case: [] for case in (*LOOP_CASES, *MC_CASES)}
    rounds = [LOOP_CASES] * args.reps + [MC_CASES] * args.mc_reps
    for i, cases in enumerate(rounds):
        for case in cases:
            samples[case].append(_measure_in_subprocess(case, args.mc_runs))
        print(f"round {i + 1}/{len(rounds)} done", file=sys.stderr)
    results = {case: _summarise(s) for case, s in samples.items() if s}
    a = results["a"]["wall_s_per_sim_s"]
    ratios = {f"{case}/a": results[case]["wall_s_per_sim_s"] / a for case in ("b1", "b2", "c")}
    a_min = results["a"]["wall_s_min"] / results["a"]["sim_s"]
    ratios.update({f"{case}/a (fastest rounds)": results[case]["wall_s_min"] / results[case]["sim_s"] / a_min
                   for case in ("b1", "b2", "c")})
    if "d1" in results:
        ratios["monte_carlo_speedup"] = results["d1"]["wall_s_median"] / results["dN"]["wall_s_median"]
    report = {"sim_s": SIM_S, "cpu_count": os.cpu_count(), "python": sys.version.split()[0],
              "memory": "growth of peak RSS (ru_maxrss) over the timed part, fresh subprocess per measurement",
              "cases": {case: {"label": LABELS[case], **r} for case, r in results.items()}, "ratios": ratios}
    print(format_table(report))
    if args.json is not None:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


def format_table(report: dict) -> str:
    lines = [f"{'case':<5}{'what':<62}{'reps':>5}{'wall s':>9}{'steps/s':>11}{'runs/s':>8}{'x RT':>8}"
             f"{'us/tick':>9}{'RSS+ MB':>9}"]
    for case, r in report["cases"].items():
        steps = f"{r['fdm_steps_per_s']:>11.0f}" if "fdm_steps_per_s" in r else f"{'':>11}"
        runs = f"{r['runs_per_s']:>8.3f}" if "runs_per_s" in r else f"{'':>8}"
        tick = f"{r['us_per_tick']:>9.1f}" if "us_per_tick" in r else (
            f"{r['us_per_fdm_step']:>9.1f}" if "us_per_fdm_step" in r else f"{'':>9}")
        label = r["label"] + (f", --runs {r['runs_per_row']} ({r['runs']} runs)" if "runs" in r else "")
        lines.append(f"{case:<5}{label:<62}{r['reps']:>5}{r['wall_s_median']:>9.3f}{steps}{runs}"
                     f"{r['realtime_factor']:>8.1f}{tick}{r['peak_rss_growth_mb']:>9.1f}")
    lines.append("(us/tick for case a: us per JSBSim step; RSS+: peak-RSS growth during the timed part)")
    for case, r in report["cases"].items():
        if r.get("status", "completed") != "completed":
            lines.append(f"note: {case} stopped early ({r['message']}); its figures cover {r['sim_s']:.3f} s")
    lines.append("ratios of wall time per simulated second: " + ", ".join(f"{k} = {v:.2f}" for k, v in report["ratios"].items()))
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
