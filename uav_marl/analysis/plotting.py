"""Figures of a run: the paper's Fig. 4 (episode reward), Fig. 5 (per-UAV rewards) and
Fig. 6 (snapshots of an episode with the ad hoc network), plus an animated GIF.

Only matplotlib (Agg backend) and numpy; inputs are plain arrays, so anything that records
positions can be drawn. Imported by the entry points only, never by the env or modules.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402

from uav_marl.envs import REWARD_TERMS  # noqa: E402
from uav_marl.envs.links import LinkModel, make_link  # noqa: E402
from uav_marl.envs.render import (  # noqa: E402
    CAPACITY_CMAP,
    capacity_scale,
    draw_side,
    draw_state,
)
from uav_marl.envs.rewards import OPTIONAL_TERMS  # noqa: E402
from uav_marl.metrics import METRICS  # noqa: E402

SCALARS = Path("logs") / "scalars"
# The figures a run directory holds, by what they show (named here only).
FIGURES = {
    "episode_reward": "fig4_episode_reward.png",
    "individual_rewards": "fig5_individual_rewards.png",
    "snapshots": "fig6_snapshots.png",
    "training_metrics": "training_metrics.png",
    "expert_iteration": "expert_iteration.png",
    "gif": "episode.gif",
}


def read_scalar(run_dir: str | Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    """``(steps, values)`` of a scalar logged by TorchRL's CSV logger in ``run_dir``."""
    path = Path(run_dir) / SCALARS / f"{name}.csv"
    if not path.is_file():
        raise FileNotFoundError(f"no logged scalar {name!r} at {path}")
    rows = {}
    with open(path) as f:
        for row in csv.reader(f):
            if len(row) == 2:
                rows[int(float(row[0]))] = float(row[1])  # a resumed run may rewrite a step
    steps = np.array(sorted(rows))
    return steps, np.array([rows[s] for s in steps])


def trailing_mean(values: np.ndarray, window: int) -> np.ndarray:
    """The mean of the last ``window`` values at each point ``[T]`` (the first ``window - 1``
    padded with the first value), or ``values`` when they are fewer than ``window``."""
    if window <= 1 or len(values) < window:
        return values
    kernel = np.ones(window) / window
    padded = np.concatenate([np.full(window - 1, values[0]), values])
    return np.convolve(padded, kernel, mode="valid")


REFERENCE_STYLE = {"stay": ("C3", "--", "stay at the BS"), "relay": ("C2", ":", "scripted relay")}


def plot_episode_reward(run_dir: str | Path, out: str | Path) -> Path:
    """Fig. 4: mean episode reward (per UAV, over the episodes of each iteration), with the
    levels of the scripted references (hovering at the BS, the relay) from the run's
    ``eval_metrics.json`` when it has them (the evaluation seeds' episodes)."""
    steps, values = read_scalar(run_dir, "train/episode_reward_mean")
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(steps, values, alpha=0.35, color="C0", label="per iteration")
    ax.plot(steps, trailing_mean(values, max(1, len(values) // 20)), color="C0", label="smoothed")
    evaluation = Path(run_dir) / "eval_metrics.json"
    if evaluation.is_file():
        metrics = json.loads(evaluation.read_text())
        for name, (color, style, label) in REFERENCE_STYLE.items():
            level = metrics.get(f"{name}/episode_reward_mean")
            if level is not None:
                ax.axhline(level, color=color, linestyle=style, label=f"{label} ({level:.0f})")
    ax.set(xlabel="iteration (episode)", ylabel="average episode reward", title="Episode reward")
    ax.grid(alpha=0.3)
    ax.legend()
    return save_figure(fig, out)


def plot_individual_rewards(run_dir: str | Path, n_uavs: int, out: str | Path) -> Path:
    """Fig. 5: each UAV's episode reward."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for i in range(n_uavs):
        steps, values = read_scalar(run_dir, f"train/uav_{i}/episode_reward")
        ax.plot(steps, trailing_mean(values, max(1, len(values) // 20)), label=f"UAV {i + 1}")
    ax.set(xlabel="iteration (episode)", ylabel="episode reward", title="Individual rewards")
    ax.grid(alpha=0.3)
    ax.legend(ncol=2, fontsize="small")
    return save_figure(fig, out)


# The PPO update's own diagnostics (loss/*), drawn in the training metrics and beside a
# lever study's score curves: how far each update moves the policy (KL, clip fractions),
# how random it still is (entropy), how well the critic predicts (explained variance).
PPO_DIAGNOSTICS = {
    "kl_approx": "approximate KL per update",
    "clip_fraction": "ratio clip fraction",
    "value_clip_fraction": "value clip fraction",
    "entropy": "policy entropy (nats per UAV)",
    "explained_variance": "critic explained variance",
    "grad_norm": "gradient norm (before clipping)",
}


def _logged_diagnostics(run_dir: str | Path) -> list[str]:
    return [d for d in PPO_DIAGNOSTICS if (Path(run_dir) / SCALARS / "loss" / f"{d}.csv").is_file()]


def plot_training_metrics(run_dir: str | Path, out: str | Path) -> Path:
    """The reward terms per step, then one panel per metric of the registry with ``panel``
    (connectivity rate, final coverage, flying UAVs), then the PPO diagnostics the run logged
    (:data:`PPO_DIAGNOSTICS`), per iteration."""
    panels = [m for m in METRICS if m.panel]
    diagnostics = _logged_diagnostics(run_dir)
    cols = 2
    rows = -(-(len(panels) + len(diagnostics) + 1) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(10, 3.5 * rows), squeeze=False)
    flat = list(axes.flat)
    for term in (*REWARD_TERMS, *OPTIONAL_TERMS):
        try:
            steps, values = read_scalar(run_dir, f"train/term_per_step/{term}")
        except FileNotFoundError:  # an optional term: logged only with its weight
            continue
        flat[0].plot(steps, values, label=term)
    flat[0].set(title="reward terms (unweighted, per UAV and step)", xlabel="iteration")
    flat[0].legend(fontsize="small")
    for ax, metric in zip(flat[1:], panels, strict=False):
        ax.set(title=metric.label, xlabel="iteration")
        try:
            steps, values = read_scalar(run_dir, f"train/{metric.name}")
        except FileNotFoundError:  # a run logged before the metric existed
            ax.text(0.5, 0.5, "not logged by this run", ha="center", transform=ax.transAxes)
            continue
        ax.plot(steps, values, color="C0")
    for ax, name in zip(flat[len(panels) + 1 :], diagnostics, strict=False):
        steps, values = read_scalar(run_dir, f"loss/{name}")
        ax.plot(steps, values, color="C2")
        ax.set(title=PPO_DIAGNOSTICS[name], xlabel="iteration")
        if name in ("kl_approx", "grad_norm"):
            ax.set_yscale("log")
    for ax in flat[len(panels) + len(diagnostics) + 1 :]:
        ax.axis("off")
    for ax in flat:
        ax.grid(alpha=0.3)
    return save_figure(fig, out)


def plot_lever_study(
    groups: dict[str, Sequence[str | Path]], out: str | Path, *, x: str = "frames"
) -> Path:
    """A study of levers at one budget: per lever (a label and its runs, one per seed) the
    greedy and the sampled score of the periodic evaluations and the PPO diagnostics, against
    env frames (``x="frames"``, from ``time/total_frames``) or iterations. One colour per
    lever, one line per run; the diagnostics smoothed over 10 iterations."""
    names = ["eval/score", "eval/sampled/score"] + [f"loss/{d}" for d in PPO_DIAGNOSTICS]
    titles = ["greedy score (periodic evaluation)", "sampled score"] + list(
        PPO_DIAGNOSTICS.values()
    )
    fig, axes = plt.subplots(4, 2, figsize=(11, 13), squeeze=False)
    # One colour per lever: the default cycle's 10, tab20's beyond that.
    palette = [f"C{i}" for i in range(10)] if len(groups) <= 10 else plt.cm.tab20.colors
    for index, (label, runs) in enumerate(groups.items()):
        colour = palette[index % len(palette)]
        for k, run_dir in enumerate(runs):
            try:
                frame_steps, frames = read_scalar(run_dir, "time/total_frames")
            except FileNotFoundError:
                frame_steps, frames = np.array([]), np.array([])
            for ax, name in zip(axes.flat, names, strict=True):
                try:
                    steps, values = read_scalar(run_dir, name)
                except FileNotFoundError:
                    continue
                if name.startswith("loss/") and len(values) >= 10:
                    values = np.convolve(values, np.ones(10) / 10, mode="valid")
                    steps = steps[9:]
                where = steps
                if x == "frames" and len(frames):
                    where = np.interp(steps, frame_steps, frames) / 1e6
                ax.plot(where, values, color=colour, lw=1.2, alpha=0.85,
                        label=label if k == 0 else None)  # fmt: skip
    for ax, name, title in zip(axes.flat, names, titles, strict=True):
        ax.set(title=title, xlabel="env frames (M)" if x == "frames" else "iteration")
        if name in ("loss/kl_approx", "loss/grad_norm"):
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize="small", ncol=2 if len(groups) > 6 else 1)
    return save_figure(fig, out)


def plot_run(run_dir: str | Path, out_dir: str | Path | None = None) -> list[Path]:
    """Fig. 4, Fig. 5 (when the logs have per-UAV rewards) and the training metrics of a run
    directory's CSV logs, into ``out_dir`` (default: the run directory)."""
    run_dir = Path(run_dir)
    out = Path(out_dir) if out_dir is not None else run_dir
    written = [
        plot_episode_reward(run_dir, out / FIGURES["episode_reward"]),
        plot_training_metrics(run_dir, out / FIGURES["training_metrics"]),
    ]
    n_uavs = len(list((run_dir / SCALARS / "train").glob("uav_*")))
    if n_uavs:
        written.append(
            plot_individual_rewards(run_dir, n_uavs, out / FIGURES["individual_rewards"])
        )
    summary = run_dir / "warm_start.json"
    if summary.is_file() and json.loads(summary.read_text()).get("teacher") == "planner":
        written.append(plot_expert_iteration(summary, out / FIGURES["expert_iteration"]))
    return written


def plot_expert_iteration(summary_file: str | Path, out: str | Path) -> Path:
    """The planner teacher's rounds (``warm_start.json`` of ``warm_start=planner``): the
    student's greedy score on the evaluation seeds (and ``score_best``), the plans' and the
    student's own score on the round's training layouts (the relay's scale), the held-out
    agreement and the share of decisions the plans changed, and the seconds planning and
    fitting per round. Labelled *taught by the planner*."""
    rounds = json.loads(Path(summary_file).read_text())["rounds"]
    x = [r["round"] for r in rounds]

    def series(key):
        return [r.get(key, np.nan) for r in rounds]

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    ax = axes[0]
    ax.plot(x, series("score"), "o-", label="student, greedy (eval seeds)")
    if any("score_best" in r for r in rounds):
        ax.plot(x, series("score_best"), "s-", label="student score_best (eval seeds)")
    ax.plot(x, series("student_score_relay_scale"), "^--", label="student (round's layouts)")
    ax.plot(x, series("plan_score_relay_scale"), "v--", label="plans (round's layouts)")
    ax.axhline(1.0, color="grey", ls=":", lw=1)
    ax.set(xlabel="round", ylabel="score (0 hovering, 1 relay)", title="return")
    ax.legend(fontsize=7)
    ax = axes[1]
    ax.plot(x, series("agreement"), "o-", label="agreement with the plans (held out)")
    ax.plot(x, series("changed"), "s-", label="share of decisions the plans changed")
    ax.set(xlabel="round", ylim=(0, 1), title="imitation")
    ax.legend(fontsize=7)
    ax = axes[2]
    ax.bar(np.asarray(x) - 0.2, series("plan_s"), width=0.4, label="planning")
    ax.bar(np.asarray(x) + 0.2, series("fit_s"), width=0.4, label="fitting")
    ax.set(xlabel="round", ylabel="seconds", title="cost")
    ax.legend(fontsize=7)
    fig.suptitle("Warm start taught by the planner (expert iteration; not pure RL)", fontsize=10)
    return save_figure(fig, out)


def episode_link(episode: dict) -> LinkModel:
    """The link model an episode was flown under (its ``link`` config; the unit disc for an
    episode recorded before link models)."""
    return make_link(float(episode["l_wave"]), episode.get("link"))


def _draw_state(ax, episode: dict, t: int) -> None:
    draw_state(
        ax,
        episode["position"][t],
        episode["landmark_position"],
        episode["landmark_visited"][t],
        episode_link(episode),
        float(episode["limit"]),
        title=f"step {t}",
    )


def _draw_side(ax, episode: dict, t: int) -> None:
    position = np.asarray(episode["position"][t])
    high = episode.get("z_max", float(np.asarray(episode["position"])[..., 2].max()))
    draw_side(
        ax,
        position,
        episode["landmark_position"],
        episode["landmark_visited"][t],
        episode_link(episode),
        float(episode["limit"]),
        max(float(high), 1.0),
    )


def snapshot_steps(max_steps: int, count: int = 4) -> list[int]:
    """Evenly spaced steps ending at the last one: 25, 50, 75, 100 for 100-step episodes."""
    return [round(max_steps * (k + 1) / count) for k in range(count)]


def plot_snapshots(episode: dict, out: str | Path, steps: Sequence[int] | None = None) -> Path:
    """Fig. 6: the swarm at four steps of one episode.

    Args:
        episode: ``position [T+1, n, D]`` (index 0 = after reset), ``landmark_position
            [m, 2]``, ``landmark_visited [T+1, m]``, ``l_wave``, ``limit`` (and ``link``,
            the link model's config: links are coloured by their capacity under it; in the
            air, ``D = 3``, ``z_max``: a row of side views below the top views).
    """
    steps = snapshot_steps(len(episode["position"]) - 1) if steps is None else steps
    in_air = np.asarray(episode["position"]).shape[-1] == 3
    if in_air:  # the top view above the side view
        fig, grid = plt.subplots(
            2, len(steps), figsize=(4 * len(steps) + 1, 6.2), layout="constrained",
            height_ratios=(3, 1.2), squeeze=False,
        )  # fmt: skip
        axes = grid[0]
        for ax, t in zip(grid[1], steps, strict=True):
            _draw_side(ax, episode, t)
    else:
        fig, axes = plt.subplots(
            1, len(steps), figsize=(4 * len(steps) + 1, 4.3), layout="constrained"
        )
    for ax, t in zip(np.atleast_1d(axes), steps, strict=True):
        _draw_state(ax, episode, t)
    np.atleast_1d(axes)[0].legend(loc="lower left", fontsize="x-small")
    axes = grid.ravel() if in_air else axes
    link = episode_link(episode)
    colors = plt.cm.ScalarMappable(
        cmap=CAPACITY_CMAP, norm=plt.Normalize(0.0, capacity_scale(link))
    )
    fig.colorbar(colors, ax=list(np.atleast_1d(axes)), shrink=0.9, label="link capacity, Mbit/s")
    fig.suptitle(
        f"UAVs (red edge: cut off from the BS), link range circles and links ({link.name})"
    )
    return save_figure(fig, out, tight=False)


REACH_CLASSES = ("reached by the first", "reached by another only", "reached by none")


def reach_classes(visited_by: dict[str, np.ndarray]) -> np.ndarray:
    """Each landmark's class ``[episodes, m]`` (index into :data:`REACH_CLASSES`) from every
    policy's visited flags (``name -> [episodes, m]``, the first policy first: 0 where it
    visits, 1 where only another does, 2 where none does)."""
    flags = [np.asarray(v, dtype=bool) for v in visited_by.values()]
    if not flags:
        raise ValueError("visited_by must name at least one policy")
    first, any_ = flags[0], np.logical_or.reduce(flags)
    return np.where(first, 0, np.where(any_, 1, 2))


def plot_reachability(
    landmarks: np.ndarray,
    visited_by: dict[str, np.ndarray],
    out: str | Path,
    *,
    l_wave: float,
    limit: float,
    title: str | None = None,
) -> Path:
    """A reachability map: every landmark of every episode (``landmarks [episodes, m, 2]``)
    where it lies, marked by :func:`reach_classes` of ``visited_by`` (e.g. ``{"planner": ...,
    "relay": ...}`` from ``per_episode/landmark_visited``), with rings every ``l_wave`` around
    the BS (the hops a chain needs)."""
    landmarks = np.asarray(landmarks, dtype=float)
    classes = reach_classes(visited_by)
    names = list(visited_by)
    fig, ax = plt.subplots(figsize=(6.4, 7.0))
    for ring in np.arange(l_wave, np.hypot(limit, limit) + l_wave, l_wave):
        ax.add_patch(plt.Circle((0, 0), ring, fill=False, color="0.85", lw=0.8))
    ax.scatter([0], [0], marker="s", s=70, color="black", label="BS", zorder=3)
    others = " or ".join(names[1:]) or "another"
    labels = (f"reached by {names[0]}", f"reached by {others} only", "reached by none")
    styles = (("o", "tab:green"), ("^", "tab:orange"), ("x", "tab:red"))
    for k, (label, (marker, color)) in enumerate(zip(labels, styles, strict=True)):
        points = landmarks[classes == k]
        ax.scatter(points[:, 0], points[:, 1], marker=marker, color=color, s=28, zorder=2,
                   label=f"{label} ({len(points)} of {classes.size})")  # fmt: skip
    ax.set_xlim(-limit - 0.5, limit + 0.5)
    ax.set_ylim(-limit - 0.5, limit + 0.5)
    ax.set_aspect("equal")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=2, fontsize="small")
    ax.set_title(title or f"landmarks by who reaches them (rings every L_wave = {l_wave:g})",
                 fontsize="medium")  # fmt: skip
    return save_figure(fig, out)


def animate_episode(episode: dict, out: str | Path, fps: int = 10) -> Path:
    """An animated GIF of the whole episode."""
    fig, ax = plt.subplots(figsize=(5, 5))

    def draw(t):
        ax.clear()
        _draw_state(ax, episode, t)

    animation = FuncAnimation(fig, draw, frames=len(episode["position"]), interval=1000 / fps)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    animation.save(out, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return out


def save_figure(fig, out: str | Path, tight: bool = True) -> Path:
    """Write ``fig`` to ``out`` (tight layout unless ``tight=False``, e.g. with a colorbar
    beside several axes; 110 dpi; folders made) and close it."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if tight:
        fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
