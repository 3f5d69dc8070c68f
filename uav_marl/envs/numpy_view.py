"""A :class:`UavSwarmEnv` driven with NumPy actions and read back as NumPy arrays: the one core
that the gymnasium and PettingZoo front doors are thin views of (no second implementation).

Every call is one batched tensor step (or reset) of the wrapped env; the arrays are views of
its outputs converted once.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import torch
from tensordict import TensorDict

from uav_marl.envs.dynamics import N_ACTIONS
from uav_marl.envs.swarm import UavSwarmEnv

RESET_OPTIONS = ("landmark_position",)


@dataclass
class SwarmArrays:
    """One step's (or reset's) outputs, ``B = num_envs``, ``n = n_uavs``.

    ``observation`` ``[B, n, obs_dim]`` float32; ``reward`` ``[B, n]`` float32 (zeros after a
    reset); ``terms`` the unweighted reward terms ``{k: [B, n]}``; ``terminated`` /
    ``truncated`` ``[B]`` bool; ``coverage`` ``[B]``, ``connected`` ``[B]`` bool,
    ``n_flying`` ``[B]``.
    """

    observation: np.ndarray
    reward: np.ndarray
    terms: dict[str, np.ndarray]
    terminated: np.ndarray
    truncated: np.ndarray
    coverage: np.ndarray
    connected: np.ndarray
    n_flying: np.ndarray

    def team_info(self) -> dict[str, np.ndarray]:
        """``{term: [B]}`` team means of the reward terms plus ``coverage``, ``connected``,
        ``n_flying``: the ``info`` of the joint (gymnasium) views."""
        info = {k: v.mean(-1) for k, v in self.terms.items()}
        info.update(coverage=self.coverage, connected=self.connected, n_flying=self.n_flying)
        return info


class NumpySwarm:
    """``UavSwarmEnv(num_envs=num_envs, **env_kwargs)`` on the CPU, stepped with NumPy.

    Args:
        num_envs: batch size B.
        env_kwargs: keyword arguments of :class:`UavSwarmEnv` (``num_envs`` and ``device``
            are this class's; ``seed`` seeds it, or ``reset(seed=)`` later).
    """

    def __init__(self, num_envs: int, env_kwargs: dict):
        reserved = sorted({"num_envs", "device", "one_hot_actions"} & set(env_kwargs))
        if reserved:
            raise ValueError(
                f"{', '.join(reserved)} cannot be set here: the view owns them "
                "(num_envs: 1 for the single-env views, make_vec's num_envs for the vector one)"
            )
        self.env = UavSwarmEnv(num_envs=num_envs, device="cpu", **env_kwargs)
        self.num_envs, self.n_uavs, self.obs_dim = num_envs, self.env.n_uavs, self.env.obs_dim

    def reset(
        self,
        *,
        seed: int | None = None,
        landmark_position=None,
        mask: np.ndarray | None = None,
    ) -> SwarmArrays:
        """Reset every env (seeding the env's generator first if ``seed`` is given), with the
        landmarks ``[B, m, 2]`` or ``[m, 2]`` if given, or only the envs where ``mask [B]`` is
        true (the others keep their state)."""
        if seed is not None:
            if not isinstance(seed, int | np.integer) or isinstance(seed, bool):
                raise ValueError(f"seed must be an int or None, got {seed!r}")
            self.env.set_seed(int(seed))
        if landmark_position is not None:
            td = self.env.reset_with_landmarks(np.asarray(landmark_position, dtype=np.float32))
        elif mask is not None:
            state = TensorDict(
                {"_reset": torch.as_tensor(mask, dtype=torch.bool).reshape(self.num_envs, 1)},
                batch_size=[self.num_envs],
            )
            td = self.env.reset(state)
        else:
            td = self.env.reset()
        return self._arrays(td, reward=None)

    def step(self, action) -> SwarmArrays:
        """One step of every env with ``action`` ``[B, n]`` integers in ``0..4``."""
        action = np.asarray(action)
        shape = (self.num_envs, self.n_uavs)
        if action.shape != shape or not np.issubdtype(action.dtype, np.integer):
            raise ValueError(
                f"action must be integers of shape {shape} (one of 0..{N_ACTIONS - 1} per UAV), "
                f"got {action.dtype} of shape {action.shape}"
            )
        if action.min() < 0 or action.max() >= N_ACTIONS:
            raise ValueError(
                f"action must be in 0..{N_ACTIONS - 1}, got {sorted(set(action.flat))}"
            )
        td = TensorDict(
            {("agents", "action"): torch.as_tensor(action, dtype=torch.long)},
            batch_size=[self.num_envs],
        )
        nxt = self.env.step(td)["next"]
        return self._arrays(nxt, reward=nxt["agents", "reward"])

    def _arrays(self, td, reward) -> SwarmArrays:
        agents = td["agents"]
        b, n = self.num_envs, self.n_uavs
        return SwarmArrays(
            observation=agents["observation"].numpy(),
            reward=np.zeros((b, n), np.float32) if reward is None else reward[..., 0].numpy(),
            terms={
                k: agents["reward_terms", k][..., 0].numpy() for k in self.env.reward_term_names
            },
            terminated=td["terminated"][:, 0].numpy(),
            truncated=td["truncated"][:, 0].numpy(),
            coverage=td["coverage"].numpy(),
            connected=td["connected"].numpy(),
            n_flying=td["n_flying"].numpy(),
        )


def landmark_option(options: dict | None):
    """The ``landmark_position`` of a gymnasium / PettingZoo ``reset(options=)``, or None.
    Other options are ignored with a warning naming the ones there are (PettingZoo's API test
    passes arbitrary options and expects them accepted)."""
    options = dict(options or {})
    unknown = sorted(set(options) - set(RESET_OPTIONS))
    if unknown:
        warnings.warn(
            f"ignoring unknown reset option(s) {unknown}; the options are {list(RESET_OPTIONS)}",
            stacklevel=3,
        )
    return options.get("landmark_position")
