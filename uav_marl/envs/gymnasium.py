"""gymnasium front door: the joint view of the swarm, single and natively batched.

After ``import uav_marl.envs``::

    env = gymnasium.make("uav_marl/UavSwarm-v0", n_uavs=4, accel=5.0)
    vec = gymnasium.make_vec("uav_marl/UavSwarm-v0", num_envs=256, accel=5.0)

Both take :class:`~uav_marl.envs.UavSwarmEnv`'s keyword arguments. The joint view sees the
whole swarm as one agent: observation ``Box(n, obs_dim)`` (float32, the per-UAV observations
stacked), action ``MultiDiscrete([5] * n)``, reward the team's mean reward (the same with or
without ``shared_reward``), ``terminated`` always false (the task has no terminal state),
``truncated`` at ``max_steps``. ``info`` holds the team means of the unweighted reward terms
(``landmark``, ``separation``, ``connectivity``, ``base``) and ``coverage``, ``connected``,
``n_flying``. ``reset(options={"landmark_position": [m, 2]})`` sets the landmarks by hand.

``render_mode="rgb_array"`` (``gymnasium.make(ENV_ID, render_mode="rgb_array")``): ``render()``
returns the current state as a Fig. 6-style ``uint8`` frame ``[400, 400, 3]`` (BS, landmarks,
links coloured by capacity, cut-off UAVs in red), so ``gymnasium.wrappers.RecordVideo`` films
episodes; ``"human"`` shows it in a matplotlib window at every reset and step.
``flat_observation=True`` gives the observation as one vector ``Box(n * obs_dim)`` (the rows
concatenated), the form stable-baselines3's policies and its ``check_env`` expect.

:class:`UavSwarmVectorEnv` is one ``UavSwarmEnv`` with ``num_envs = N``: each ``step`` is one
batched tensor call, no subprocesses or Python loop over envs. Its autoreset mode is
gymnasium's ``NEXT_STEP`` (the default of ``SyncVectorEnv``): the step that ends an episode
returns its last observation with ``truncated`` true; the next ``step`` resets that env,
ignores its action, and returns the first observation of the new episode with reward 0 and
``terminated`` / ``truncated`` false. Seeding differs from ``SyncVectorEnv``: ``reset(seed=s)``
seeds the batch's one generator with ``s`` (the same ``s`` gives the same batch of episodes),
not sub-env ``i`` with ``s + i``.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from uav_marl.envs.numpy_view import (
    RENDER_FPS,
    RENDER_MODES,
    NumpySwarm,
    SwarmArrays,
    check_render_mode,
    landmark_option,
)

ENV_ID = "uav_marl/UavSwarm-v0"


def joint_spaces(swarm: NumpySwarm, flat: bool = False) -> tuple[spaces.Box, spaces.MultiDiscrete]:
    """``(observation_space, action_space)`` of one env of the joint view (``flat``: the
    observation as one vector of ``n * obs_dim``)."""
    n, d = swarm.n_uavs, swarm.obs_dim
    shape = (n * d,) if flat else (n, d)
    observation = spaces.Box(-np.inf, np.inf, shape=shape, dtype=np.float32)
    return observation, spaces.MultiDiscrete([swarm.n_actions] * n)


def _first(info: dict[str, np.ndarray]) -> dict:
    """Plain Python floats / bools of env 0 of a batched info."""
    return {k: v[0].item() for k, v in info.items()}


class UavSwarmGymEnv(gymnasium.Env):
    """The joint view of one swarm (``num_envs = 1``): see the module docstring.

    Args:
        render_mode: ``"rgb_array"`` (``render()`` returns a frame) or None.
        flat_observation: the observation as one vector ``[n * obs_dim]`` instead of
            ``[n, obs_dim]``.
        env_kwargs: keyword arguments of :class:`~uav_marl.envs.UavSwarmEnv` (not
            ``num_envs`` or ``device``).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": RENDER_FPS}

    def __init__(
        self, render_mode: str | None = None, flat_observation: bool = False, **env_kwargs
    ):
        self.render_mode = check_render_mode(render_mode)
        self.flat_observation = bool(flat_observation)
        self._swarm = NumpySwarm(1, env_kwargs)
        self.observation_space, self.action_space = joint_spaces(self._swarm, self.flat_observation)

    @property
    def swarm(self):
        """The wrapped :class:`~uav_marl.envs.UavSwarmEnv`."""
        return self._swarm.env

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        out = self._swarm.reset(seed=seed, landmark_position=landmark_option(options))
        if self.render_mode == "human":
            self._swarm.show()
        return self._observation(out), _first(out.team_info())

    def _observation(self, out: SwarmArrays) -> np.ndarray:
        obs = out.observation[0]
        return obs.reshape(-1) if self.flat_observation else obs

    def render(self):
        """``render_mode="rgb_array"``: the current state as a ``uint8`` frame
        ``[400, 400, 3]``; ``"human"``: shown in a matplotlib window (every reset and step
        draws it; returns None); no render mode: None, with gymnasium's warning."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() without a render_mode: make the env with render_mode='rgb_array'"
            )
            return None
        if self.render_mode == "human":
            return self._swarm.show()
        return self._swarm.render()

    def close(self):
        self._swarm.close()

    def step(self, action):
        out: SwarmArrays = self._swarm.step(np.asarray(action).reshape(1, -1))
        if self.render_mode == "human":
            self._swarm.show()
        return (
            self._observation(out),
            float(out.reward[0].mean()),
            bool(out.terminated[0]),
            bool(out.truncated[0]),
            _first(out.team_info()),
        )


class UavSwarmVectorEnv(VectorEnv):
    """``num_envs`` swarms in one batched :class:`~uav_marl.envs.UavSwarmEnv`, the joint view,
    ``NEXT_STEP`` autoreset (module docstring).

    Args:
        num_envs: number of envs N.
        env_kwargs: keyword arguments of ``UavSwarmEnv`` (not ``num_envs`` or ``device``).
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, **env_kwargs):
        self._swarm = NumpySwarm(num_envs, env_kwargs)
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = joint_spaces(self._swarm)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._autoreset = np.zeros(num_envs, dtype=bool)

    @property
    def swarm(self):
        """The wrapped :class:`~uav_marl.envs.UavSwarmEnv`."""
        return self._swarm.env

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None and not isinstance(seed, int | np.integer):
            raise ValueError(
                f"seed must be one int for the whole batch (it seeds the batch's one "
                f"generator) or None, got {seed!r}"
            )
        super().reset(seed=seed)
        out = self._swarm.reset(seed=seed, landmark_position=landmark_option(options))
        self._autoreset[:] = False
        return out.observation, self._infos(out)

    def step(self, actions):
        out = self._swarm.step(np.asarray(actions))
        restart = self._autoreset
        if restart.any():
            fresh = self._swarm.reset(mask=restart)  # the others keep their stepped state
            out.observation = fresh.observation
            for name in ("terms", "coverage", "connected", "n_flying"):
                setattr(out, name, _where(restart, getattr(fresh, name), getattr(out, name)))
            out.reward = np.where(restart[:, None], 0.0, out.reward).astype(np.float32)
            out.terminated = out.terminated & ~restart
            out.truncated = out.truncated & ~restart
        self._autoreset = out.terminated | out.truncated
        return (
            out.observation,
            out.reward.mean(-1),
            out.terminated,
            out.truncated,
            self._infos(out),
        )

    @staticmethod
    def _infos(out: SwarmArrays) -> dict[str, np.ndarray]:
        """gymnasium's vector info layout: ``info[k]`` ``[N]`` and the mask ``info["_" + k]``."""
        info = out.team_info()
        masks = {f"_{k}": np.ones(len(v), dtype=bool) for k, v in info.items()}
        return {**info, **masks}


def _where(mask: np.ndarray, fresh, stepped):
    if isinstance(fresh, dict):
        return {k: _where(mask, fresh[k], stepped[k]) for k in fresh}
    shape = mask.shape + (1,) * (np.ndim(fresh) - 1)
    return np.where(mask.reshape(shape), fresh, stepped)


def register() -> None:
    """Register :data:`ENV_ID` with gymnasium (idempotent; ``import uav_marl.envs`` calls it)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point="uav_marl.envs.gymnasium:UavSwarmGymEnv",
            vector_entry_point="uav_marl.envs.gymnasium:UavSwarmVectorEnv",
        )
