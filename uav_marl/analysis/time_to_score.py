"""Time-to-score: the env frames and training seconds a run took until its greedy score first
reached a level (0.5: halfway from hovering to the scripted relay; 1.0: as good as the relay).

Read from a run directory's logs: the ``eval/score`` curve (the greedy evaluations every
``experiment.eval_every`` iterations, and the final one), against ``time/total_frames`` and
``time/elapsed_s`` (frames and seconds of training so far, **the warm start included**:
collection and updates, not the evaluations themselves). Runs written before those two were
logged fall back to ``time/frames`` and the sum of ``frames / fps`` per iteration, plus the
warm start's own frames and seconds from ``warm_start.json`` when there is one.

``uav-marl-report`` has them as columns, ``benchmarks/time_to_score.py`` prints them for run
directories, and ``experiment.objective=seconds_to_score_1.0`` (or ``frames_to_score_...``)
makes them what ``uav-marl-train`` returns to a sweeper (lower is better: ``search=time_to_score``
minimises it).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from uav_marl.analysis.plotting import read_scalar

LEVELS = (0.5, 1.0)
# uav-marl-train's objectives (lower is better); a run that never reached the level counts
# as twice its whole budget (see ``censored``).
OBJECTIVES = tuple(f"{kind}_to_score_{level}" for kind in ("seconds", "frames") for level in LEVELS)


def _warm_start(run_dir: Path) -> tuple[float, float]:
    path = run_dir / "warm_start.json"
    if not path.is_file():
        return 0.0, 0.0
    summary = json.loads(path.read_text())
    return float(summary.get("frames", 0)), float(summary.get("seconds", 0.0))


def cost_curves(run_dir: str | Path) -> tuple[dict[int, float], dict[int, float]]:
    """``(frames, seconds)``: per logged iteration, the run's env frames and training seconds
    so far, its warm start included."""
    run_dir = Path(run_dir)
    try:
        steps, frames = read_scalar(run_dir, "time/total_frames")
        _, seconds = read_scalar(run_dir, "time/elapsed_s")
    except FileNotFoundError:  # logs written before these were
        steps, frames = read_scalar(run_dir, "time/frames")
        _, fps = read_scalar(run_dir, "time/fps")
        per_iteration = np.diff(np.concatenate([[0.0], frames])) / fps
        warm_frames, warm_seconds = _warm_start(run_dir)
        frames, seconds = frames + warm_frames, np.cumsum(per_iteration) + warm_seconds
    steps = steps.tolist()
    return dict(zip(steps, frames.tolist(), strict=True)), dict(
        zip(steps, seconds.tolist(), strict=True)
    )


def evaluations(run_dir: str | Path) -> list[tuple[float, float, float]]:
    """``(frames, seconds, score)`` of every greedy evaluation of a run, in order: its warm
    start's (the student before PPO, from ``warm_start.json``) and each ``eval/score``."""
    run_dir = Path(run_dir)
    frames, seconds = cost_curves(run_dir)
    points = []
    path = run_dir / "warm_start.json"
    if path.is_file():
        summary = json.loads(path.read_text())
        if "score" in summary:
            points.append((float(summary["frames"]), float(summary["seconds"]), summary["score"]))
    try:
        steps, scores = read_scalar(run_dir, "eval/score")
    except FileNotFoundError:
        return points
    points += [
        (frames[s], seconds[s], float(v))
        for s, v in zip(steps.tolist(), scores.tolist(), strict=True)
        if s in frames
    ]
    return points


def time_to_score(run_dir: str | Path, levels=LEVELS) -> dict[str, float]:
    """``{"frames_to_score_<level>": ..., "seconds_to_score_<level>": ...}`` for each level:
    the frames and seconds at the first greedy evaluation (:func:`evaluations`: the warm
    start's too) whose score reached it (NaN: never reached), plus ``total_frames`` and
    ``total_seconds`` of the run."""
    frames, seconds = cost_curves(run_dir)
    last = max(frames)
    out = {"total_frames": frames[last], "total_seconds": seconds[last]}
    points = evaluations(run_dir)
    for level in levels:
        first = next(((f, s) for f, s, score in points if score >= level), (math.nan, math.nan))
        out[f"frames_to_score_{level}"], out[f"seconds_to_score_{level}"] = first
    return out


def censored(times: dict[str, float], key: str) -> float:
    """``times[key]`` (one of :data:`OBJECTIVES`), or twice the run's whole budget in that unit
    when the level was never reached: a sweeper minimising it ranks every run that got there
    ahead of every run that did not, and among those that did not, the cheaper first."""
    value = times[key]
    if not math.isnan(value):
        return value
    total = times["total_seconds" if key.startswith("seconds") else "total_frames"]
    return 2.0 * total


def plot_score_against_time(runs: dict[str, str | Path], out: str | Path, levels=LEVELS) -> Path:
    """The greedy score of each run (``{label: run_dir}``) against its training minutes, warm
    start included (a taught run's curve starts where its warm start ended), with the levels
    as horizontal lines: 0 hovering at the BS, 1 the scripted relay."""
    import matplotlib.pyplot as plt

    from uav_marl.analysis.plotting import save_figure

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for label, run_dir in runs.items():
        points = np.array([(s / 60, score) for _, s, score in evaluations(run_dir)])
        if len(points):
            ax.plot(points[:, 0], points[:, 1], marker="." if len(points) < 30 else None,
                    label=label)  # fmt: skip
    for level in (0.0, *levels):
        ax.axhline(level, color="grey", lw=0.8, ls=":" if level else "--")
    ax.set_xlabel("training minutes (warm start included)")
    ax.set_ylabel("greedy score (evaluation seeds)")
    ax.set_title("Score against training time")
    ax.legend()
    ax.grid(alpha=0.3)
    return save_figure(fig, out)
