"""A multirun over two keys drawn as heatmaps: one panel per metric, a cell per setting.

``uav-marl-plan -m preset=mission env.w_visit=0,300,1000 env.w_delivery=0,10`` (or any
``uav-marl-train -m`` sweep) varies two keys over a grid; reading its ``sweep_summary.md``
row by row is slow where a picture shows at once which corner of the grid does the job. The
:class:`~uav_marl.analysis.sweep_summary.SweepSummary` callback and ``uav-marl-sweep-summary``
write ``sweep_heatmap.png`` beside the summary whenever the swept keys are exactly two and
numeric (seeds pooled by their mean, as in the summary); any other sweep has the table only.
Where a job's metrics hold the relay's figure of a metric (``relay/<name>``, as planning and
evaluation write it) its mean over the grid is in the panel's title: the reference a setting
is judged against.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uav_marl.analysis.sweep_jobs import is_ignored, job_dirs, job_overrides, override_key

HEATMAP_NAME = "sweep_heatmap.png"
# (metric key in eval_metrics.json, panel title): what a reward-design sweep is judged on.
HEATMAP_METRICS = (
    ("coverage_final", "coverage"),
    ("connected_rate", "connected"),
    ("excess_uavs", "excess UAVs"),
    ("score", "score"),
)
# Shares are coloured on their whole range [0, 1] (0.998 connected is not dark); the other
# metrics on the range of their cells.
FIXED_RANGE = {"coverage_final": (0.0, 1.0), "connected_rate": (0.0, 1.0)}


@dataclass
class SweepGrid:
    """Two swept keys and the mean of each metric per setting.

    ``values[name]`` is ``[len(y_values), len(x_values)]`` (rows: ``y_key``'s values,
    columns: ``x_key``'s, both ascending), NaN where no finished job has that setting;
    ``relay[name]`` the relay's mean figure over every finished job, where logged."""

    x_key: str
    y_key: str
    x_values: list[float]
    y_values: list[float]
    values: dict[str, np.ndarray]
    relay: dict[str, float]


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def sweep_grid(sweep_dir: str | Path, metrics=HEATMAP_METRICS) -> SweepGrid | None:
    """The grid of a multirun whose jobs differ in exactly two numeric keys (seeds, speed and
    output keys and Hydra's own settings aside), else ``None``."""
    jobs = []
    for job in job_dirs(Path(sweep_dir)):
        kept = {}
        for override in job_overrides(job):
            key = override_key(override)
            if is_ignored(key):
                continue
            kept[key] = override.split("=", 1)[1] if "=" in override else ""
        metrics_file = job / "eval_metrics.json"
        finished = json.loads(metrics_file.read_text()) if metrics_file.is_file() else None
        jobs.append((kept, finished))
    keys = sorted({k for kept, _ in jobs for k in kept})
    swept = [k for k in keys if len({kept.get(k) for kept, _ in jobs}) > 1]
    if len(swept) != 2:
        return None
    y_key, x_key = swept
    coords = [(_number(kept.get(x_key, "")), _number(kept.get(y_key, ""))) for kept, _ in jobs]
    if any(x is None or y is None for x, y in coords):
        return None
    x_values = sorted({x for x, _ in coords})
    y_values = sorted({y for _, y in coords})
    sums = {name: np.zeros((len(y_values), len(x_values))) for name, _ in metrics}
    counts = {name: np.zeros((len(y_values), len(x_values))) for name, _ in metrics}
    relay: dict[str, list[float]] = {name: [] for name, _ in metrics}
    for (x, y), (_, finished) in zip(coords, jobs, strict=True):
        if finished is None:
            continue
        i, j = y_values.index(y), x_values.index(x)
        for name, _ in metrics:
            value = float(finished.get(name, math.nan))
            if not math.isnan(value):
                sums[name][i, j] += value
                counts[name][i, j] += 1
            if f"relay/{name}" in finished:
                relay[name].append(float(finished[f"relay/{name}"]))
    with np.errstate(invalid="ignore"):
        values = {name: sums[name] / counts[name] for name, _ in metrics}
    return SweepGrid(
        x_key,
        y_key,
        x_values,
        y_values,
        values,
        {name: float(np.mean(v)) for name, v in relay.items() if v},
    )


def _tick(value: float) -> str:
    return f"{value:g}"


def plot_sweep_heatmap(
    grid: SweepGrid, out: str | Path, metrics=HEATMAP_METRICS, title: str | None = None
) -> Path:
    """One heatmap per metric of ``grid`` (each cell annotated with its value), saved to
    ``out``."""
    import matplotlib.pyplot as plt

    from uav_marl.analysis.plotting import save_figure

    fig, axes = plt.subplots(
        1, len(metrics), figsize=(3.2 * len(metrics) + 0.6, 0.45 * len(grid.y_values) + 2.4)
    )
    for ax, (name, label) in zip(np.atleast_1d(axes), metrics, strict=True):
        values = grid.values[name]
        finite = values[np.isfinite(values)]
        low, high = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        low, high = FIXED_RANGE.get(name, (low, high))
        ax.imshow(values, cmap="viridis", origin="lower", aspect="auto", vmin=low, vmax=high)
        for i in range(values.shape[0]):
            for j in range(values.shape[1]):
                v = values[i, j]
                text = "-" if not np.isfinite(v) else f"{v:.2f}"
                bright = np.isfinite(v) and high > low and (v - low) / (high - low) > 0.6
                ax.text(j, i, text, ha="center", va="center", color="black" if bright else "white")
        ax.set_xticks(range(len(grid.x_values)), [_tick(v) for v in grid.x_values])
        ax.set_yticks(range(len(grid.y_values)), [_tick(v) for v in grid.y_values])
        ax.set_xlabel(grid.x_key)
        ax.set_ylabel(grid.y_key)
        relay = grid.relay.get(name)
        ax.set_title(label if relay is None else f"{label} (relay {relay:.2f})")
    if title:
        fig.suptitle(title)
    return save_figure(fig, out)


def write_heatmap(sweep_dir: str | Path, title: str | None = None) -> Path | None:
    """Write ``<sweep_dir>/sweep_heatmap.png`` when the sweep is a two-key numeric grid;
    returns its path, or ``None`` (nothing written) for any other sweep."""
    grid = sweep_grid(sweep_dir)
    if grid is None:
        return None
    return plot_sweep_heatmap(grid, Path(sweep_dir) / HEATMAP_NAME, title=title)
