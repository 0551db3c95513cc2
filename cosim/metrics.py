"""The figures a flight is judged by, computed from its recording.

- `rms_error`: root mean square of the true tracking error `e = y - y_m` over the whole run, per output.
- `max_steady_state_error`: max |e| over the steady-state window, the last `FlightConfig.window_s` seconds
  of the configured duration (None when the run stopped before the window began).
- `control_effort_rms`: RMS of the applied input perturbation per input (paper units).
- `saturation_pct`: share of ticks at which an input was clipped at its limit.
- `gust_peak_mps`: the largest gust speed seen; `wall_s` and `realtime_factor` (sim time / wall time).
Errors use the true outputs, not the noisy measurements the controller sees.
"""

from __future__ import annotations

import numpy as np

from cosim.config import INPUT_NAMES, OUTPUT_NAMES, FlightConfig
from cosim.recorder import Recording


def steady_state_mask(t_s: np.ndarray, config: FlightConfig) -> np.ndarray:
    """True on the ticks of the steady-state window `[duration - steady_window_s, duration)`."""
    return t_s >= config.duration_s - config.window_s - 0.5 * config.control_dt_s


def _per(names, values) -> dict:
    return {name: (None if v is None else float(v)) for name, v in zip(names, values)}


def summarize(recording: Recording, config: FlightConfig, wall_s: float) -> dict:
    e, t_s = recording["e"], recording["t_s"]
    window = steady_state_mask(t_s, config)
    sim_s = len(recording) * config.control_dt_s
    max_ss = np.max(np.abs(e[window]), axis=0) if window.any() else [None] * 4
    outcome = recording.outcome
    return {
        "status": outcome.status,
        "message": outcome.message,
        "sim_time_s": sim_s,
        "steady_window_s": [config.duration_s - config.window_s, config.duration_s],
        "rms_error": _per(OUTPUT_NAMES, np.sqrt(np.mean(e ** 2, axis=0))),
        "max_steady_state_error": _per(OUTPUT_NAMES, max_ss),
        "control_effort_rms": _per(INPUT_NAMES, np.sqrt(np.mean(recording["u_applied"] ** 2, axis=0))),
        "saturation_pct": _per(INPUT_NAMES, 100.0 * np.mean(recording["saturated"], axis=0)),
        "gust_peak_mps": float(np.max(np.abs(recording["gust_down_mps"]), initial=0.0)),
        "wall_s": wall_s,
        "realtime_factor": sim_s / wall_s if wall_s > 0 else None,
        "gain_changes": [vars(c) for c in outcome.gain_changes],
    }


def format_summary(summary: dict) -> str:
    """A plain-text table of the summary for the terminal."""
    lines = [f"status: {summary['status']}" + (f" ({summary['message']})" if summary["message"] else ""),
             f"{'output':<12}{'RMS error':>12}{'max |e| ss':>12}"]
    for name in OUTPUT_NAMES:
        ss = summary["max_steady_state_error"][name]
        lines.append(f"{name:<12}{summary['rms_error'][name]:>12.3e}{'-' if ss is None else f'{ss:.3e}':>12}")
    lines.append(f"{'input':<14}{'RMS':>10}{'saturated':>11}")
    for name in INPUT_NAMES:
        lines.append(f"{name:<14}{summary['control_effort_rms'][name]:>10.3f}"
                     f"{summary['saturation_pct'][name]:>10.2f}%")
    lo, hi = summary["steady_window_s"]
    rtf = summary["realtime_factor"]
    lines.append(f"steady-state window {lo:g}-{hi:g} s; gust peak {summary['gust_peak_mps']:.2f} m/s; "
                 f"{summary['sim_time_s']:.1f} s simulated in {summary['wall_s']:.2f} s wall "
                 f"(x{rtf:.1f} real time)" if rtf else "")
    return "\n".join(lines)
