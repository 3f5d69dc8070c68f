"""Pictures of a swarm's state in the style of the paper's Fig. 6: the BS, the landmarks
(green once visited), each UAV with its link range, the network's links coloured by their
capacity under the env's link model, and a red edge on every UAV cut off from the BS. In the
air (``env.dims=3``) the top view writes each UAV's altitude beside it and :func:`draw_side`
shows the swarm from the side (distance from the BS against altitude).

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


def _network(position: np.ndarray, link: LinkModel):
    """``(nodes [N, D], adj [N, N], capacity [N, N] Mbit/s, connected [N])`` of UAVs at
    ``position [n, D]`` (node 0 the BS at the origin, on the ground)."""
    pos = torch.as_tensor(np.asarray(position, dtype=np.float32))
    nodes_t = node_positions(pos)
    node_dist = pairwise_distance(nodes_t, nodes_t)
    adj = link.adjacency(node_dist, nodes_t)
    capacity = link.quality(node_dist, adj, nodes_t).capacity.numpy() / 1e6  # Mbit/s
    connected = np.concatenate([[True], connected_to_bs(adj).numpy()])
    return nodes_t.numpy(), adj.numpy(), capacity, connected


def _draw_links(ax, points: np.ndarray, adj: np.ndarray, capacity: np.ndarray, link) -> None:
    """Every link between ``points [N, 2]`` (the view's coordinates), coloured by capacity."""
    import matplotlib.pyplot as plt

    colors, top = plt.get_cmap(CAPACITY_CMAP), capacity_scale(link)
    for i, j in zip(*np.nonzero(np.triu(adj, k=1)), strict=True):
        ax.plot(*points[[i, j]].T, color=colors(min(capacity[i, j] / top, 1.0)), lw=1.6, zorder=1)


def _draw_uavs(ax, points: np.ndarray, connected: np.ndarray, sizes) -> None:
    """The UAVs at ``points [n, 2]`` (a red edge on those cut off from the BS)."""
    for k, p in enumerate(points):
        ax.scatter(
            *p,
            s=sizes[k],
            color=f"C{k % 10}",
            edgecolors="k" if connected[k + 1] else "red",
            linewidths=0.8 if connected[k + 1] else 2.0,
            zorder=3,
        )


def _draw_landmarks(ax, points: np.ndarray, visited: np.ndarray) -> None:
    ax.scatter(*points[visited].T, marker="*", s=160, color="tab:green", zorder=2, label="visited")
    ax.scatter(
        *points[~visited].T, marker="*", s=160, color="tab:red", zorder=2, label="not visited"
    )


def draw_state(
    ax,
    position: np.ndarray,
    landmark_position: np.ndarray,
    landmark_visited: np.ndarray,
    link: LinkModel,
    limit: float,
    title: str = "",
) -> None:
    """Draw one state on ``ax``, seen from above.

    Args:
        ax: a matplotlib axis.
        position: ``[n, D]`` UAV positions (the BS at the origin); in the air (``D = 3``)
            each UAV's marker grows with its altitude, which is written beside it.
        landmark_position: ``[m, 2]``; landmark_visited: ``[m]`` bool.
        link: the env's link model (which UAVs are linked, each link's capacity, the range).
        limit: the half-width of the landmark area (the view spans it, plus 1).
        title: the axis title.
    """
    import matplotlib.pyplot as plt

    pos = np.asarray(position, dtype=np.float32)
    landmarks = np.asarray(landmark_position)[:, :2]
    visited = np.asarray(landmark_visited, dtype=bool)
    nodes, adj, capacity, connected = _network(pos, link)
    _draw_links(ax, nodes[:, :2], adj, capacity, link)
    reach = link.range
    ax.add_patch(plt.Circle((0, 0), reach, color="k", fill=False, ls="--", lw=0.6, zorder=0))
    in_air = pos.shape[-1] == 3
    for k, p in enumerate(pos):
        ax.add_patch(plt.Circle(p[:2], reach, color=f"C{k % 10}", alpha=0.07, zorder=0))
        if in_air:
            ax.annotate(f"{p[2]:.1f}", p[:2], xytext=(4, 4), textcoords="offset points",
                        fontsize=6, zorder=4)  # fmt: skip
    sizes = 40 + 40 * pos[:, 2] if in_air else [40] * len(pos)
    _draw_uavs(ax, pos[:, :2], connected, sizes)
    ax.scatter(0, 0, marker="s", s=80, color="k", zorder=2.5, label="BS")
    _draw_landmarks(ax, landmarks, visited)
    span = limit + 1.0
    ax.set(xlim=(-span, span), ylim=(-span, span), aspect="equal", title=title)
    ax.grid(alpha=0.2)


def draw_side(
    ax,
    position: np.ndarray,
    landmark_position: np.ndarray,
    landmark_visited: np.ndarray,
    link: LinkModel,
    limit: float,
    z_max: float,
    title: str = "",
) -> None:
    """Draw one state in the air on ``ax`` seen from the side: each node's horizontal
    distance from the BS against its altitude (the landmarks on the ground), the links
    coloured by capacity as in :func:`draw_state`.

    Args:
        position: ``[n, 3]``; landmark_position: ``[m, 2]``; landmark_visited: ``[m]``;
        link, limit: as :func:`draw_state`; z_max: the top of the altitude band.
    """
    pos = np.asarray(position, dtype=np.float32)
    nodes, adj, capacity, connected = _network(pos, link)
    side = np.stack([np.hypot(nodes[:, 0], nodes[:, 1]), nodes[:, 2]], axis=-1)  # [N, 2]
    _draw_links(ax, side, adj, capacity, link)
    _draw_uavs(ax, side[1:], connected, [40] * len(pos))
    ax.scatter(0, 0, marker="s", s=80, color="k", zorder=2.5, label="BS")
    landmarks = np.asarray(landmark_position)[:, :2]
    ground = np.stack([np.hypot(landmarks[:, 0], landmarks[:, 1]), np.zeros(len(landmarks))], -1)
    _draw_landmarks(ax, ground, np.asarray(landmark_visited, dtype=bool))
    ax.axhline(z_max, color="0.6", ls=":", lw=0.8)
    ax.set(xlim=(-0.5, limit * 2**0.5 + 0.5), ylim=(-0.2, z_max + 0.3), title=title,
           xlabel="distance from the BS", ylabel="altitude")  # fmt: skip
    ax.grid(alpha=0.2)


def render_frame(
    position: np.ndarray,
    landmark_position: np.ndarray,
    landmark_visited: np.ndarray,
    link: LinkModel,
    limit: float,
    title: str = "",
    size: int = 400,
    z_max: float | None = None,
) -> np.ndarray:
    """:func:`draw_state` as a ``[size, size, 3]`` ``uint8`` RGB array (matplotlib's Agg
    canvas, no window); in the air (``position [n, 3]``) the top view above
    :func:`draw_side` (``z_max``: the top of the altitude band; None: the highest UAV)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    dpi = 100
    fig = Figure(figsize=(size / dpi, size / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    position = np.asarray(position)
    if position.shape[-1] == 3:
        top = fig.add_axes((0.12, 0.36, 0.84, 0.58))
        draw_state(top, position, landmark_position, landmark_visited, link, limit, title)
        side = fig.add_axes((0.12, 0.07, 0.84, 0.2))
        high = float(position[:, 2].max()) if z_max is None else z_max
        draw_side(side, position, landmark_position, landmark_visited, link, limit, max(high, 1.0))
    else:
        ax = fig.add_axes((0.08, 0.06, 0.9, 0.88))
        draw_state(ax, position, landmark_position, landmark_visited, link, limit, title)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
