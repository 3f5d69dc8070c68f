"""PettingZoo front door: ``parallel_env(**env_kwargs)``, a ``pettingzoo.ParallelEnv`` view
of one :class:`~uav_marl.envs.UavSwarmEnv` (``num_envs = 1``; the ``[pettingzoo]`` extra).

Agents ``uav_0 .. uav_{n-1}``; each observes ``Box(obs_dim)`` (float32, the layout of
``UavSwarmEnv``) and acts in ``Discrete(5)`` (0 none, 1 +x, 2 -x, 3 +y, 4 -y). Rewards are
per UAV (each its own, or the team's mean with ``shared_reward=True``); ``terminations`` are
always false (the task has no terminal state), ``truncations`` true at ``max_steps``, after
which ``agents`` is empty until the next ``reset``. ``infos[agent]`` holds that UAV's
unweighted reward terms (``landmark``, ``separation``, ``connectivity``, ``base``) and the
swarm's ``coverage``, ``connected`` and ``n_flying``, as plain Python numbers.
``reset(seed=s)`` seeds the env's generator; ``reset(options={"landmark_position": [m, 2]})``
sets the landmarks by hand. ``render_mode="rgb_array"``: ``render()`` returns the swarm's
current state as a Fig. 6-style ``uint8`` frame ``[400, 400, 3]`` (``"human"``: a matplotlib
window). Every
``observation_space(agent)`` / ``action_space(agent)`` call returns the same space object.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from uav_marl.envs.numpy_view import (
    RENDER_FPS,
    RENDER_MODES,
    NumpySwarm,
    SwarmArrays,
    check_render_mode,
    landmark_option,
)


def parallel_env(**env_kwargs) -> UavSwarmParallelEnv:
    """A :class:`UavSwarmParallelEnv` with :class:`~uav_marl.envs.UavSwarmEnv`'s keyword
    arguments (not ``num_envs`` or ``device``)."""
    return UavSwarmParallelEnv(**env_kwargs)


class UavSwarmParallelEnv(ParallelEnv):
    """The PettingZoo parallel view of one swarm (see the module docstring)."""

    metadata = {
        "name": "uav_swarm_v0",
        "render_modes": list(RENDER_MODES),
        "render_fps": RENDER_FPS,
        "is_parallelizable": True,
    }

    def __init__(self, render_mode: str | None = None, **env_kwargs):
        self.render_mode = check_render_mode(render_mode)
        self._swarm = NumpySwarm(1, env_kwargs)
        n, d = self._swarm.n_uavs, self._swarm.obs_dim
        self.possible_agents = [f"uav_{i}" for i in range(n)]
        self.agents: list[str] = []
        observation = spaces.Box(-np.inf, np.inf, shape=(d,), dtype=np.float32)
        action = spaces.Discrete(self._swarm.n_actions)
        self.observation_spaces = dict.fromkeys(self.possible_agents, observation)
        self.action_spaces = dict.fromkeys(self.possible_agents, action)

    @property
    def swarm(self):
        """The wrapped :class:`~uav_marl.envs.UavSwarmEnv`."""
        return self._swarm.env

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self.action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None):
        out = self._swarm.reset(seed=seed, landmark_position=landmark_option(options))
        self.agents = list(self.possible_agents)
        return self._per_agent(out.observation[0]), self._infos(out)

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("the episode is over (every agent truncated): call reset() first")
        missing = [a for a in self.agents if a not in actions]
        unknown = sorted(set(actions) - set(self.possible_agents))
        if missing or unknown:
            raise ValueError(
                f"actions must hold one action for each of {self.agents}; "
                f"missing {missing}, unknown {unknown}"
            )
        joint = np.array([[int(actions[a]) for a in self.possible_agents]])
        out = self._swarm.step(joint)
        truncated, terminated = bool(out.truncated[0]), bool(out.terminated[0])
        observations = self._per_agent(out.observation[0])
        rewards = dict(zip(self.possible_agents, out.reward[0].tolist(), strict=True))
        terminations = dict.fromkeys(self.possible_agents, terminated)
        truncations = dict.fromkeys(self.possible_agents, truncated)
        infos = self._infos(out)
        if truncated or terminated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def _per_agent(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        return dict(zip(self.possible_agents, rows, strict=True))

    def _infos(self, out: SwarmArrays) -> dict[str, dict]:
        swarm = {
            "coverage": float(out.coverage[0]),
            "connected": bool(out.connected[0]),
            "n_flying": int(out.n_flying[0]),
        }
        terms = {k: v[0].tolist() for k, v in out.terms.items()}
        return {
            agent: {**{k: terms[k][i] for k in terms}, **swarm}
            for i, agent in enumerate(self.possible_agents)
        }

    def render(self):
        """``render_mode="rgb_array"``: the current state as a ``uint8`` frame; ``"human"``:
        shown in a matplotlib window (returns None); no render mode: None."""
        if self.render_mode is None:
            return None
        if self.render_mode == "human":
            return self._swarm.show()
        return self._swarm.render()

    def close(self) -> None:
        self._swarm.close()
