"""Pictures of a swarm's state in the style of the paper's Fig. 6: the BS, the landmarks
(green once visited), each UAV with its link range, the network's links coloured by their
capacity under the env's link model, and a red edge on every UAV cut off from the BS.

:func:`draw_state` draws one state on a matplotlib axis (the evaluation's snapshots and GIF,
:mod:`uav_marl.analysis.plotting`); :func:`render_frame` returns it as an ``uint8`` RGB array
(the gymnasium and PettingZoo ``render()``). matplotlib is imported when a picture is drawn,
never on importing the env.
"""

from __future__ import annotations

import numpy as np
import torch

from uav_marl.envs.graph import connected_to_bs, node_positions, pairwise_distance
from uav_marl.envs.links import LinkModel

CAPACITY_CMAP = "viridis"


def capacity_scale(link: LinkModel) -> float:
    """The top of the capacity colour scale, Mbit/s: a link at a tenth of the range without
    interference."""
    return float(link.capacity_at(torch.tensor(0.1 * link.range))) / 1e6


def draw_state(
    ax,
    position: np.ndarray,
    landmark_position: np.ndarray,
    landmark_visited: np.ndarray,
    link: LinkModel,
    limit: float,
    title: str = "",
) -> None:
    """Draw one state on ``ax``.

    Args:
        ax: a matplotlib axis.
        position: ``[n, 2]`` UAV positions (the BS at the origin).
        landmark_position: ``[m, 2]``; landmark_visited: ``[m]`` bool.
        link: the env's link model (which UAVs are linked, each link's capacity, the range).
        limit: the half-width of the landmark area (the view spans it, plus 1).
        title: the axis title.
    """
    import matplotlib.pyplot as plt

    pos = np.asarray(position, dtype=np.float32)
    landmarks = np.asarray(landmark_position)
    visited = np.asarray(landmark_visited, dtype=bool)
    nodes_t = node_positions(torch.as_tensor(pos))
    node_dist = pairwise_distance(nodes_t, nodes_t)
    adj = link.adjacency(node_dist)
    capacity = link.quality(node_dist, adj).capacity.numpy() / 1e6  # Mbit/s
    connected = np.concatenate([[True], connected_to_bs(adj).numpy()])
    nodes = np.concatenate([np.zeros((1, 2)), pos])
    colors, top = plt.get_cmap(CAPACITY_CMAP), capacity_scale(link)
    for i, j in zip(*np.nonzero(np.triu(adj.numpy(), k=1)), strict=True):
        ax.plot(*nodes[[i, j]].T, color=colors(min(capacity[i, j] / top, 1.0)), lw=1.6, zorder=1)
    reach = link.range
    ax.add_patch(plt.Circle((0, 0), reach, color="k", fill=False, ls="--", lw=0.6, zorder=0))
    for k, p in enumerate(pos):
        color = f"C{k % 10}"
        ax.add_patch(plt.Circle(p, reach, color=color, alpha=0.07, zorder=0))
        ax.scatter(
            *p,
            s=40,
            color=color,
            edgecolors="k" if connected[k + 1] else "red",
            linewidths=0.8 if connected[k + 1] else 2.0,
            zorder=3,
        )
    ax.scatter(0, 0, marker="s", s=80, color="k", zorder=2.5, label="BS")
    ax.scatter(
        *landmarks[visited].T, marker="*", s=160, color="tab:green", zorder=2, label="visited"
    )
    ax.scatter(
        *landmarks[~visited].T, marker="*", s=160, color="tab:red", zorder=2, label="not visited"
    )
    span = limit + 1.0
    ax.set(xlim=(-span, span), ylim=(-span, span), aspect="equal", title=title)
    ax.grid(alpha=0.2)


def render_frame(
    position: np.ndarray,
    landmark_position: np.ndarray,
    landmark_visited: np.ndarray,
    link: LinkModel,
    limit: float,
    title: str = "",
    size: int = 400,
) -> np.ndarray:
    """:func:`draw_state` as a ``[size, size, 3]`` ``uint8`` RGB array (matplotlib's Agg
    canvas, no window)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    dpi = 100
    fig = Figure(figsize=(size / dpi, size / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.08, 0.06, 0.9, 0.88))
    draw_state(ax, position, landmark_position, landmark_visited, link, limit, title)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
