"""The episodes a replay replays: a policy's held-out episodes flown in the env
(:func:`fly`), saved as ``episodes.npz`` (:func:`save_episodes`) and read back with every field
checked (:func:`load_episodes`), and the env's own graph figures of the same states
(:func:`graph_figures`) to read beside ns-3's."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from uav_marl.builders import env_keywords
from uav_marl.config import Config
from uav_marl.envs.links import LinkModel, make_link
from uav_marl.envs.network import network_state

FORMAT = "uav-marl-netsim-episodes/1"


@dataclass
class Episodes:
    """A policy's episodes.

    ``uav_position [E, T+1, n, D]`` (env units: the reset, then after each step);
    ``landmark_position [E, m, 2]``; ``env``: the env's config as a dict (its link model, scale,
    dims); ``policy``: what flew them, as a person reads it (taught runs say so);
    ``seed``: the evaluation seed; ``coverage_final [E]`` and ``connected_rate [E]``: the env's
    own figures of each episode."""

    uav_position: torch.Tensor
    landmark_position: torch.Tensor
    env: dict
    policy: str
    seed: int
    coverage_final: list[float]
    connected_rate: list[float]

    @property
    def count(self) -> int:
        return self.uav_position.shape[0]

    @property
    def steps(self) -> int:
        return self.uav_position.shape[1] - 1

    def link(self) -> LinkModel:
        """The env's link model."""
        return make_link(float(self.env["l_wave"]), self.env.get("link"))


def fly(policy, cfg: Config, *, episodes: int, seed: int, device: torch.device, label: str):
    """``episodes`` greedy episodes of ``policy`` on ``cfg.env`` with evaluation seed ``seed``
    (the episodes ``uav-marl-eval`` runs with the same seed) -> :class:`Episodes`."""
    from uav_marl.evaluation import run_episodes

    metrics, episode = run_episodes(
        policy, cfg, episodes=episodes, seed=seed, device=device, all_positions=True
    )
    return Episodes(
        uav_position=episode["positions"].float(),
        landmark_position=torch.tensor(metrics["per_episode/landmark_position"]),
        env=env_keywords(cfg.env),
        policy=label,
        seed=seed,
        coverage_final=list(metrics["per_episode/coverage_final"]),
        connected_rate=list(metrics["per_episode/connected_rate"]),
    )


def save_episodes(episodes: Episodes, path: Path) -> None:
    """``path`` (``.npz``): the arrays and a JSON header (format, env, policy, seed, figures)."""
    header = {
        "format": FORMAT,
        "env": episodes.env,
        "policy": episodes.policy,
        "seed": episodes.seed,
        "coverage_final": episodes.coverage_final,
        "connected_rate": episodes.connected_rate,
    }
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(
        tmp,
        uav_position=episodes.uav_position.numpy(),
        landmark_position=episodes.landmark_position.numpy(),
        header=np.array(json.dumps(header)),
    )
    tmp.replace(path)


def load_episodes(path: str | Path) -> Episodes:
    """The episodes of ``path`` (an ``episodes.npz`` :func:`save_episodes` wrote), or a
    ``ValueError`` naming the file and what is wrong with it."""
    path = Path(path)
    where = f"episodes_file={path}"
    if not path.is_file():
        raise ValueError(f"{where}: no such file (an episodes.npz that uav-marl-netsim wrote)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except Exception as error:  # not a zip, truncated, pickled objects
        raise ValueError(
            f"{where}: not an episodes file ({type(error).__name__}: {error})"
        ) from None
    missing = {"uav_position", "landmark_position", "header"} - set(arrays)
    if missing:
        raise ValueError(f"{where}: not an episodes file (missing {sorted(missing)})")
    try:
        header = json.loads(str(arrays["header"]))
    except json.JSONDecodeError as error:
        raise ValueError(f"{where}: its header is not JSON ({error})") from None
    if header.get("format") != FORMAT:
        raise ValueError(f"{where}: format {header.get('format')!r}, expected {FORMAT!r}")
    uav, landmarks = arrays["uav_position"], arrays["landmark_position"]
    env = header.get("env") or {}
    dims = env.get("dims", 2)
    if uav.ndim != 4 or uav.shape[-1] != dims or uav.shape[1] < 2:
        raise ValueError(
            f"{where}: uav_position must be [episodes, steps + 1 >= 2, n, {dims}] (env.dims="
            f"{dims}), got {list(uav.shape)}"
        )
    if env.get("n_uavs") not in (None, uav.shape[2]):
        raise ValueError(
            f"{where}: {uav.shape[2]} UAVs in uav_position, env.n_uavs={env['n_uavs']}"
        )
    if landmarks.ndim != 3 or landmarks.shape[0] != uav.shape[0] or landmarks.shape[-1] != 2:
        raise ValueError(
            f"{where}: landmark_position must be [{uav.shape[0]}, m, 2], "
            f"got {list(landmarks.shape)}"
        )
    if not (np.isfinite(uav).all() and np.isfinite(landmarks).all()):
        raise ValueError(f"{where}: positions that are not finite numbers")
    for key in ("l_wave", "link"):
        if key not in env:
            raise ValueError(f"{where}: its env has no {key!r}")
    per_episode = {k: header.get(k) or [] for k in ("coverage_final", "connected_rate")}
    for key, values in per_episode.items():
        if len(values) != uav.shape[0]:
            raise ValueError(f"{where}: {len(values)} {key} figures for {uav.shape[0]} episodes")
    return Episodes(
        uav_position=torch.from_numpy(uav).float(),
        landmark_position=torch.from_numpy(landmarks).float(),
        env=env,
        policy=str(header.get("policy", "?")),
        seed=int(header.get("seed", -1)),
        **per_episode,
    )


def graph_figures(episodes: Episodes) -> dict[str, torch.Tensor]:
    """The env's graph metrics of every state after a step, the perfect router's view:
    ``heard [E, T, m]`` (the landmark's nearest UAV within reach of it and linked to the BS:
    ``net/landmark_heard``'s states) and ``route_bps [E, T, m]`` (that UAV's widest path to the
    BS, bit/s)."""
    link = episodes.link()
    steps = episodes.uav_position[:, 1:]  # [E, T, n, D]
    landmarks = episodes.landmark_position.unsqueeze(1).expand(-1, steps.shape[1], -1, -1)
    net = network_state(steps, landmarks, link)
    return {"heard": net["landmark_capacity"] > 0, "route_bps": net["landmark_route"]}
