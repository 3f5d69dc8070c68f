"""MAT's PPO diagnostics over its 60-minute runs on the paper's swarm (issue 39 item 2: the
plateau), the greedy and sampled score beside them.

``python docs/mat_paper_mpe/plateau.py [--out docs/mat_paper_mpe]`` reads the six 60-minute
``model=mat_swarm`` runs in ``docs/mat_paper_mpe/runs_60min/{pure,taught}_s{0,1,2}`` (their CSV
logs: ``loss/*`` once per iteration, ``eval/score`` and ``eval/sampled/score`` every 10
iterations) and writes ``plateau.png`` (each diagnostic against frames, a running mean of
:data:`WINDOW` iterations, one line per run) and ``plateau.md`` (each diagnostic's mean over
frame windows, per run). MAPPO's 60-minute runs of issue 19 kept their evaluations only
(``docs/paper_mpe_budget/runs``), so no MAPPO line is drawn: their diagnostics need a MAPPO
run made again (the command is in docs/mat_paper_mpe/README.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from uav_marl.analysis.plotting import read_scalar, save_figure, trailing_mean

ROOT = Path(__file__).resolve().parents[2]
RUNS = ROOT / "docs" / "mat_paper_mpe" / "runs_60min"
FRAMES_PER_ITERATION = 64 * 100
WINDOW = 25  # iterations in each running mean (160k frames)
DIAGNOSTICS = (
    ("loss/entropy", "policy entropy (nats per UAV)"),
    ("loss/kl_approx", "approximate KL per update"),
    ("loss/clip_fraction", "clipped ratio fraction"),
    ("loss/explained_variance", "critic's explained variance"),
    ("loss/loss_critic", "critic loss"),
    ("loss/grad_norm", "gradient norm (before the clip at 10)"),
    ("loss/value_clip_fraction", "clipped value fraction"),
)
# Frame windows of plateau.md, in millions.
WINDOWS = ((0, 1), (2, 3), (4, 5), (6, 7.5))


def run_names() -> list[str]:
    return [f"{kind}_s{seed}" for kind in ("pure", "taught") for seed in range(3)]


def series(run_dir: Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    """``(frames in millions, values)`` of a scalar logged once per iteration (or per
    evaluation), the iteration's PPO frames counted from the run's first iteration."""
    steps, values = read_scalar(run_dir, name)
    return steps * FRAMES_PER_ITERATION / 1e6, values


def running_mean(values: np.ndarray, window: int) -> np.ndarray:
    """The mean of each full window of ``window`` values (``len(values) - window + 1``)."""
    return trailing_mean(values, window)[window - 1 :]


def window_means(run_dir: Path) -> dict[str, list[float]]:
    """``{diagnostic: [mean over each of WINDOWS (NaN where the run stopped first)]}``."""
    out = {}
    for name, _ in (("eval/score", ""), ("eval/sampled/score", ""), *DIAGNOSTICS):
        frames, values = series(run_dir, name)
        means = []
        for low, high in WINDOWS:
            inside = (frames >= low) & (frames < high)
            means.append(float(values[inside].mean()) if inside.any() else float("nan"))
        out[name] = means
    return out


def table() -> str:
    header = " | ".join(f"{low:g}-{high:g}M" for low, high in WINDOWS)
    lines = [f"| run | quantity | {header} |", "|---|---|" + "---:|" * len(WINDOWS)]
    for run in run_names():
        for name, means in window_means(RUNS / run).items():
            cells = " | ".join("-" if np.isnan(m) else f"{m:.3g}" for m in means)
            lines.append(f"| {run} | `{name}` | {cells} |")
    return "\n".join(lines)


def plot(out: Path) -> Path:
    import matplotlib.pyplot as plt

    panels = (("eval/score", "greedy score (sampled: dotted)"), *DIAGNOSTICS)
    fig, axes = plt.subplots(2, 4, figsize=(15, 6.5), sharex=True)
    colours = {"pure": plt.get_cmap("Blues"), "taught": plt.get_cmap("Oranges")}
    for ax, (name, title) in zip(axes.flat, panels, strict=True):
        for run in run_names():
            kind, seed = run.rsplit("_s", 1)
            colour = colours[kind](0.5 + 0.2 * int(seed))
            label = f"{kind} s{seed}" + (" (taught by the relay)" if kind == "taught" else "")
            frames, values = series(RUNS / run, name)
            if name == "eval/score":  # every 10 iterations: a shorter mean
                ax.plot(frames[2:], running_mean(values, 3), color=colour, lw=1.2, label=label)
                sampled_frames, sampled = series(RUNS / run, "eval/sampled/score")
                ax.plot(sampled_frames[2:], running_mean(sampled, 3), color=colour, lw=1,
                        ls=":")  # fmt: skip
            else:
                ax.plot(frames[WINDOW - 1 :], running_mean(values, WINDOW), color=colour, lw=1.2)
        ax.set_title(title, fontsize="medium")
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("PPO frames (millions)")
    axes.flat[0].legend(fontsize="x-small", loc="lower right")
    fig.suptitle(
        "MAT model=mat_swarm on paper_mpe, 60 minutes per run: PPO diagnostics "
        f"(running means of {WINDOW} iterations)",
        fontsize="medium",
    )
    fig.tight_layout()
    return save_figure(fig, out / "plateau.png")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "mat_paper_mpe")
    args = parser.parse_args(argv)
    text = table()
    (args.out / "plateau.md").write_text(
        "# MAT's PPO diagnostics over the hour (issue 39 item 2)\n\n"
        "Written by `python docs/mat_paper_mpe/plateau.py`: the mean of each quantity over\n"
        "PPO-frame windows, per 60-minute run (`runs_60min/`; taught runs learned from the\n"
        "scripted relay: **taught, not pure RL**). Figure: `plateau.png`.\n\n" + text + "\n"
    )
    print(text)
    print(f"wrote {plot(args.out)}")


if __name__ == "__main__":
    main()
