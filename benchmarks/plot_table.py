"""Scaling figure from a saved ``run_all`` table.

``python -m benchmarks.run_all | tee table.md`` then
``python -m benchmarks.plot_table table.md --out docs/benchmark_scaling.png``.

Three panels, log-log: the whole training iteration and collection (frames/s) against the
number of UAVs n at the paper's iteration size; env steps/s through TorchRL and of the raw
loop against the number of envs, one colour per n; MAT sampling (KV cache) env-steps/s
against the number of envs, one colour per n. Rows the table lacks are left out.
"""

from __future__ import annotations

import argparse
import re
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402

ROW = re.compile(r"^\|\s*(?P<name>[^|]+?)\s*\|\s*(?P<median>[\d,.]+)\s*\|")
ENVS_N = re.compile(r"(?P<envs>\d+) envs(?: x (?P<steps>\d+) steps)?, n=(?P<n>\d+)")


def read_table(path: str | Path) -> dict[str, float]:
    """``{row name: median}`` of every table row in a saved benchmark output."""
    rows = {}
    for line in Path(path).read_text().splitlines():
        match = ROW.match(line)
        if match and not line.startswith("|---"):
            rows[match["name"]] = float(match["median"].replace(",", ""))
    if not rows:
        raise ValueError(f"{path} holds no benchmark table rows (| name | median | ... |)")
    return rows


def series(rows: dict[str, float], prefix: str, by: str) -> dict[int, list[tuple[int, float]]]:
    """Rows starting with ``prefix`` (and not compiled) as ``{n: [(x, median)]}`` with ``x``
    the env count (``by="envs"``) or ``{0: [(n, median)]}`` (``by="n"``), sorted by x."""
    out: dict[int, list[tuple[int, float]]] = defaultdict(list)
    for name, value in rows.items():
        if not name.startswith(prefix) or "compiled" in name:
            continue
        match = ENVS_N.search(name)
        if match is None:
            continue
        envs, n = int(match["envs"]), int(match["n"])
        if by == "n":
            out[0].append((n, value))
        else:
            out[n].append((envs, value))
    return {k: sorted(v) for k, v in sorted(out.items())}


def _exact_ticks(ax) -> None:
    """A base-2 log x axis ticked at exactly the measured x values (6, 12, ... or 256, ...)."""
    xs = sorted({x for line in ax.get_lines() for x in line.get_xdata()})
    if xs:
        ax.set_xscale("log", base=2)
        ax.set_xticks(xs, [f"{x:g}" for x in xs])
        ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())


def plot(rows: dict[str, float], out: str | Path) -> Path:
    """Draw the three panels into ``out`` (PNG)."""
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    ax = axes[0]
    for prefix, label in (
        ("whole iteration (collect + GAE + PPO), 256 envs x 100 steps", "whole iteration"),
        ("collection, 256 envs x 100 steps", "collection (in the iteration)"),
    ):
        for points in series(rows, prefix.strip(), by="n").values():
            ax.plot(*zip(*points, strict=True), marker="o", label=label)
    ax.set(xlabel="UAVs n", ylabel="frames/s", title="Training, 256 envs x 100 steps, 10 epochs")
    _exact_ticks(ax)
    for column, prefix, title, unit in (
        (1, "env step", "Env step (solid: TorchRL API, dashed: raw tensors)", "env-steps/s"),
        (2, "MAT sampling (KV cache)", "MAT sampling (KV cache)", "env-steps/s"),
    ):
        ax = axes[column]
        kinds = ("env step, TorchRL API", "env step, raw tensors") if column == 1 else (prefix,)
        for style, kind in zip(("-", "--"), kinds, strict=False):
            for i, (n, points) in enumerate(series(rows, kind, by="envs").items()):
                ax.plot(
                    *zip(*points, strict=True),
                    style,
                    marker="o",
                    color=f"C{i}",
                    label=f"n={n}" if style == "-" else None,
                )
        ax.set(xlabel="envs", ylabel=unit, title=title)
        _exact_ticks(ax)
    for ax in axes:
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("table", help="a saved run_all (or single benchmark) output")
    parser.add_argument("--out", default="benchmark_scaling.png")
    args = parser.parse_args(argv)
    print(plot(read_table(args.table), args.out))


if __name__ == "__main__":
    main()
