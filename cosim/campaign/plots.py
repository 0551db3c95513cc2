"""The campaign's figures (PNG, matplotlib's Agg backend), from the assembled table's columns.

- `hist_<metric>.png`: a histogram per metric (one panel per output or input), the completed flights of
  each controller overlaid;
- `failures.png`: failure against the two inputs that explain it most, each input scored by the information
  gain of failure over its values (up to `BINS` quantile bins for a number, its values for a name); for two
  numbers with at least `MIN_CLASS` flights on each side, the p = 0.5 line of a quadratic logistic fit is
  drawn: the failure boundary;
- `controllers.png` (two controllers or more): their distributions side by side, one box per controller.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

BINS = 6
MIN_CLASS = 10
"""The boundary is fitted only when there are at least this many failed and as many completed flights."""
L2 = 1e-2
"""Ridge weight of the logistic fit on standardised inputs: keeps it finite when the classes separate."""


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _entropy(p: np.ndarray) -> np.ndarray:
    p = np.clip(p, 1e-12, 1 - 1e-12)
    return -(p * np.log2(p) + (1 - p) * np.log2(1 - p))


def information_gain(values: np.ndarray, failed: np.ndarray) -> float:
    """Bits of information a flight's value of one input gives about whether it failed."""
    if values.dtype.kind == "f":
        edges = np.unique(np.quantile(values, np.linspace(0, 1, BINS + 1)))
        groups = np.digitize(values, edges[1:-1])
    else:
        groups = np.unique(values.astype(str), return_inverse=True)[1]
    gain = float(_entropy(np.array([failed.mean()]))[0])
    for g in np.unique(groups):
        member = groups == g
        gain -= member.mean() * float(_entropy(np.array([failed[member].mean()]))[0])
    return gain


def explaining_inputs(columns: dict, inputs: list[str], failed: np.ndarray) -> list[str]:
    """The inputs that vary, most explanatory of failure first."""
    varying = [key for key in inputs if len(np.unique(columns[key].astype(str))) > 1]
    return sorted(varying, key=lambda key: -information_gain(columns[key], failed))


def _axis(values: np.ndarray, rng: np.random.Generator):
    """Plot positions of an input (names at jittered integer positions) and the tick labels, if any."""
    if values.dtype.kind == "f":
        return values, None
    names, codes = np.unique(values.astype(str), return_inverse=True)
    return codes + rng.uniform(-0.2, 0.2, codes.size), list(names)


def _logistic_boundary(ax, x: np.ndarray, y: np.ndarray, failed: np.ndarray) -> None:
    from scipy.optimize import minimize

    mx, sx, my, sy = x.mean(), x.std() or 1.0, y.mean(), y.std() or 1.0

    def features(a, b):
        u, v = (a - mx) / sx, (b - my) / sy
        return np.stack([np.ones_like(u), u, v, u * u, v * v, u * v], axis=-1)

    f, t = features(x, y), failed.astype(float)

    def loss(w):
        z = f @ w
        return np.sum(np.logaddexp(0.0, z) - t * z) + L2 * np.sum(w[1:] ** 2)

    w = minimize(loss, np.zeros(f.shape[1]), method="BFGS").x
    gx, gy = np.meshgrid(np.linspace(x.min(), x.max(), 200), np.linspace(y.min(), y.max(), 200))
    ax.contour(gx, gy, features(gx, gy) @ w, levels=[0.0], colors="k", linewidths=1.5)
    ax.plot([], [], "k-", label="p(fail) = 0.5 (quadratic logistic fit)")


def failure_scatter(columns: dict, x_key: str, y_key: str, path: Path, title: str,
                    group_key: str | None = None) -> Path:
    """Failed (red crosses) and completed (dots: grey, or one colour per value of `group_key`) flights over the
    inputs `x_key`, `y_key`."""
    plt = _plt()
    failed = columns["status"] != "completed"
    rng = np.random.default_rng(0)  # jitter of named inputs only
    (x, x_names), (y, y_names) = _axis(columns[x_key], rng), _axis(columns[y_key], rng)
    fig, ax = plt.subplots(figsize=(7, 5))
    groups = [(None, ~failed)] if group_key is None else [
        (value, ~failed & (columns[group_key] == value)) for value in np.unique(columns[group_key].astype(str))]
    for value, member in groups:
        label = f"completed ({int(member.sum())})" if value is None else f"completed, {value} ({int(member.sum())})"
        ax.scatter(x[member], y[member], s=12, c="0.6" if value is None else None, label=label)
    ax.scatter(x[failed], y[failed], s=60, c="tab:red", marker="x", linewidths=2, label=f"failed ({int(failed.sum())})")
    if x_names is None and y_names is None and min(failed.sum(), (~failed).sum()) >= MIN_CLASS:
        _logistic_boundary(ax, x, y, failed)
    for names, set_ticks in ((x_names, ax.set_xticks), (y_names, ax.set_yticks)):
        if names is not None:
            set_ticks(range(len(names)), names)
    ax.set_xlabel(x_key)
    ax.set_ylabel(y_key)
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_plots(columns: dict, metrics: list[str], inputs: list[str], controllers: list[str], out_dir: Path,
                name: str) -> list[Path]:
    """Every figure of the campaign into `out_dir`; returns their paths."""
    plt = _plt()
    paths = []
    ok = columns["status"] == "completed"
    families: dict[str, list[str]] = {}
    for metric in metrics:
        families.setdefault(metric.partition(".")[0], []).append(metric)
    for family, members in families.items():
        members = [m for m in members if np.isfinite(columns[m][ok]).any()]
        if not members:
            continue
        cols = min(4, len(members))
        grid_rows = -(-len(members) // cols)
        fig, axes = plt.subplots(grid_rows, cols, figsize=(3.6 * cols, 3.0 * grid_rows), squeeze=False)
        for ax in list(axes.flat)[len(members):]:
            ax.axis("off")
        for ax, metric in zip(axes.flat, members):
            for label in controllers:
                values = columns[metric][ok & (columns["controller"] == label)]
                values = values[np.isfinite(values)]
                if values.size:
                    ax.hist(values, bins=20, histtype="step", linewidth=1.4, label=label)
            ax.set_title(metric.partition(".")[2] or metric, fontsize=8)
        axes[0][0].legend(fontsize=7)
        fig.suptitle(f"{name}: {family} (completed flights)", fontsize=10)
        fig.tight_layout()
        paths.append(out_dir / f"hist_{family}.png")
        fig.savefig(paths[-1], dpi=100)
        plt.close(fig)
    failed = ~ok
    ranked = explaining_inputs(columns, inputs, failed)
    if failed.any() and len(ranked) >= 2:
        paths.append(failure_scatter(columns, ranked[0], ranked[1], out_dir / "failures.png",
                                     f"{name}: failure over its two most explanatory inputs"))
    if len(controllers) >= 2:
        paths.append(_side_by_side(plt, columns, metrics, controllers, ok, out_dir / "controllers.png", name))
    return paths


def _side_by_side(plt, columns, metrics, controllers, ok, path: Path, name: str) -> Path:
    shown = [m for m in metrics if m.startswith(("rms_error.", "max_steady_state_error."))] or metrics[:8]
    cols = min(4, len(shown))
    rows = -(-len(shown) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.0 * rows), squeeze=False)
    for ax, metric in zip(axes.flat, shown):
        data = [columns[metric][ok & (columns["controller"] == label)] for label in controllers]
        data = [d[np.isfinite(d)] for d in data]
        if all(d.size for d in data):
            ax.boxplot(data)
            ax.set_xticks(range(1, len(controllers) + 1), controllers)
            if all(d.min() > 0 for d in data):
                ax.set_yscale("log")
        ax.set_title(metric, fontsize=9)
        ax.tick_params(axis="x", labelsize=7, rotation=20)
    for ax in list(axes.flat)[len(shown):]:
        ax.axis("off")
    fig.suptitle(f"{name}: controllers side by side (completed flights)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
