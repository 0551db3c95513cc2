"""PNG figures of a recorded flight, laid out like the paper's Figures 2-7.

- `outputs.png`: reference (dashed) against actual (solid) for each output `[v, q, p, r]` (Figs. 2-5);
- `errors.png`: the tracking errors (Fig. 6);
- `inputs.png`: the applied inputs against their limits (Fig. 7);
- `environment.png`: gust, alpha, airspeed and altitude (JSBSim flights).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cosim.recorder import Recording  # noqa: E402
from cosim.slots import INPUTS, OUTPUTS  # noqa: E402

PAPER_FIGURE_ORDER = (1, 0, 2, 3)  # the paper shows velocity first


def _grid(title: str):
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    fig.suptitle(title)
    axes[-1].set_xlabel("time [s]")
    return fig, axes


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_plots(recording: Recording, out_dir: Path, title: str = "") -> list[Path]:
    """Write the figures into `out_dir` (created if needed) and return their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    t = recording["t_s"]
    paths = []
    fig, axes = _grid(f"{title}: reference (dashed) and actual (solid) outputs")
    for ax, i in zip(axes, PAPER_FIGURE_ORDER):
        ax.plot(t, recording["y"][:, i], label="actual")
        ax.plot(t, recording["y_ref"][:, i], "--", label="reference")
        ax.set_ylabel(OUTPUTS[i].axis_label)
    axes[0].legend(loc="upper right")
    paths.append(_save(fig, out_dir / "outputs.png"))

    fig, axes = _grid(f"{title}: tracking errors e = y - y_m")
    for ax, i in zip(axes, PAPER_FIGURE_ORDER):
        ax.plot(t, recording["e"][:, i])
        ax.set_ylabel(f"{OUTPUTS[i].label} error")
    paths.append(_save(fig, out_dir / "errors.png"))

    fig, axes = _grid(f"{title}: inputs (perturbations from trim) and limits")
    run = recording.run
    for i, ax in enumerate(axes):
        ax.plot(t, recording["u_applied"][:, i])
        for bound in (run.u_min[i], run.u_max[i]):
            if np.isfinite(bound):
                ax.axhline(bound, color="r", ls=":", lw=1)
        ax.set_ylabel(INPUTS[i].name)
    paths.append(_save(fig, out_dir / "inputs.png"))

    fig, axes = _grid(f"{title}: environment")
    for ax, name, label in zip(axes, ("gust_mps", "alpha_rad", "airspeed_mps", "altitude_m"),
                               ("gust |w| [m/s]", "alpha [rad]", "airspeed [m/s]", "altitude [m]")):
        ax.plot(t, recording[name])
        ax.set_ylabel(label)
    paths.append(_save(fig, out_dir / "environment.png"))
    return paths
