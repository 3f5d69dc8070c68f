"""Summarise a Hydra multirun directory: one row per group of jobs that share their overrides
(seeds pooled), with the final greedy evaluation of each, written to ``sweep_summary.md``.

Written at the end of every ``uav-marl-train -m ...`` by the :class:`SweepSummary` callback
(``conf/config.yaml``), whatever the launcher (basic, joblib, submitit, ray) or sweeper
(basic, Optuna); ``uav-marl-sweep-summary <multirun dir>`` (or ``python -m
uav_marl.cli.sweep_summary``) redraws it, e.g. while jobs still run. A job counts once its
``eval_metrics.json`` exists; the others are counted as unfinished. A sweep over two numeric
keys also gets ``sweep_heatmap.png`` (:mod:`uav_marl.analysis.sweep_heatmap`).
"""

from __future__ import annotations

import json
import math
import statistics
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from uav_marl.analysis.sweep_heatmap import write_heatmap
from uav_marl.analysis.sweep_jobs import group_name, job_dirs, job_overrides, override_key
from uav_marl.metrics import COLUMNS as METRIC_COLUMNS

SUMMARY_NAME = "sweep_summary.md"
# The table's columns: the score (under the run's weights and Table II's), then the registry's.
COLUMNS = (
    ("score", "score"),
    ("table2/score", "score, Table II weights"),
    *((m.name, m.header) for m in METRIC_COLUMNS),
)


def _cell(values: list[float]) -> str:
    values = [v for v in values if not math.isnan(v)]
    if not values:
        return "n/a"
    mean = statistics.fmean(values)
    if len(values) == 1:
        return f"{mean:,.2f}"
    return f"{mean:,.2f} ± {statistics.stdev(values):,.2f}"


def summarise(sweep_dir: str | Path) -> str:
    """The Markdown table of :func:`write_summary` (mean ± standard deviation over seeds)."""
    sweep_dir = Path(sweep_dir)
    groups: dict[str, dict] = {}
    for job in job_dirs(sweep_dir):
        overrides = job_overrides(job)
        group = groups.setdefault(group_name(overrides), {"seeds": [], "metrics": [], "open": 0})
        seed = next(
            (o.split("=", 1)[1] for o in overrides if override_key(o) == "experiment.seed"), "0"
        )
        metrics_file = job / "eval_metrics.json"
        if metrics_file.is_file():
            group["seeds"].append(seed)
            group["metrics"].append(json.loads(metrics_file.read_text()))
        else:
            group["open"] += 1
    header = ["overrides", "seeds", *(title for _, title in COLUMNS), "unfinished"]
    lines = [
        f"# Sweep summary: `{sweep_dir}`",
        "",
        "Final evaluation of each job: the greedy policy of a training, the best sequences "
        "of `uav-marl-plan` (mean ± standard deviation over the seeds of a group); `score` is "
        "0 for hovering at the BS and 1 for the scripted relay, under the job's own weights "
        "and under Table II's.",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
    ]
    for name, group in groups.items():
        cells = [
            _cell([float(m.get(key, math.nan)) for m in group["metrics"]]) for key, _ in COLUMNS
        ]
        seeds = ", ".join(group["seeds"]) or "-"
        lines.append(f"| `{name}` | {seeds} | " + " | ".join(cells) + f" | {group['open']} |")
    return "\n".join(lines) + "\n"


def write_summary(sweep_dir: str | Path) -> Path:
    """Write ``<sweep_dir>/sweep_summary.md`` and return its path."""
    path = Path(sweep_dir) / SUMMARY_NAME
    path.write_text(summarise(sweep_dir))
    return path


class SweepSummary(Callback):
    """Hydra callback: :func:`write_summary` of the sweep directory when a multirun ends."""

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        if sweep_dir.is_dir():
            print(f"sweep summary: {write_summary(sweep_dir)}")
            heatmap = write_heatmap(sweep_dir)
            if heatmap is not None:
                print(f"sweep heatmap: {heatmap}")
