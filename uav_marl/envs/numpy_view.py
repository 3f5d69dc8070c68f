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
        self.n_actions = self.env.n_actions
        self._window = self._image = None  # render_mode="human": show()'s matplotlib window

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

    def render(self, index: int = 0, size: int = 400) -> np.ndarray:
        """Env ``index``'s current state as a Fig. 6-style frame, ``[size, size, 3]`` ``uint8``
        (:func:`~uav_marl.envs.render.render_frame`: links coloured by capacity under the env's
        link model, cut-off UAVs with a red edge)."""
        from uav_marl.envs.render import render_frame

        state = self.env.carried_state()
        return render_frame(
            state["pos"][index].numpy(),
            state["landmarks"][index].numpy(),
            state["visited"][index].numpy(),
            self.env.link,
            self.env.limit,
            title=f"step {int(state['step_count'][index])}",
            size=size,
            z_max=self.env.z_max if self.env.dims == 3 else None,
        )

    def show(self, index: int = 0) -> None:
        """``render_mode="human"``: :meth:`render`'s frame in a matplotlib window (one window,
        redrawn at ``RENDER_FPS``); nothing is shown under a non-interactive backend."""
        import matplotlib.pyplot as plt

        frame = self.render(index)
        if self._window is None or not plt.fignum_exists(self._window.number):
            self._window = plt.figure("uav-marl", figsize=(5, 5))
            ax = self._window.add_axes((0, 0, 1, 1))
            ax.axis("off")
            self._image = ax.imshow(frame)
        else:
            self._image.set_data(frame)
        if plt.get_backend().lower() != "agg":
            plt.pause(1 / RENDER_FPS)

    def close(self) -> None:
        """Close :meth:`show`'s window, if one is open."""
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window)
            self._window = None

    def step(self, action) -> SwarmArrays:
        """One step of every env with ``action`` ``[B, n]`` integers in ``0..n_actions - 1``
        (``0..4``, in the air ``0..6``)."""
        action = np.asarray(action)
        shape = (self.num_envs, self.n_uavs)
        if action.shape != shape or not np.issubdtype(action.dtype, np.integer):
            raise ValueError(
                f"action must be integers of shape {shape} "
                f"(one of 0..{self.n_actions - 1} per UAV), "
                f"got {action.dtype} of shape {action.shape}"
            )
        if action.min() < 0 or action.max() >= self.n_actions:
            raise ValueError(
                f"action must be in 0..{self.n_actions - 1}, got {sorted(set(action.flat))}"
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


RENDER_MODES = ("rgb_array", "human")
RENDER_FPS = 10


def check_render_mode(render_mode: str | None) -> str | None:
    """``render_mode`` if the views draw it (None: no rendering), else a ``ValueError``
    naming the modes there are."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(
            f"render_mode must be one of {list(RENDER_MODES)} or None, got {render_mode!r}"
        )
    return render_mode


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
