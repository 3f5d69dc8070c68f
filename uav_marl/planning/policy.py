"""The planner as a scripted policy: it plans the episodes it meets, then replays the plans.

``uav-marl-eval policy=planner`` evaluates it like ``stay``, ``random`` and ``relay``. At the
first step of a batch of episodes (a landmark layout it has not planned) it runs
:func:`~uav_marl.planning.cem.plan_episodes` on those layouts with the env's own keys (or
reads the same plan from :mod:`~uav_marl.planning.plan_cache`), then replays the best
sequences step by step. It reads the landmarks from the state, which no
learned policy's observation gives it so exactly, and plans with the env's dynamics: a
yardstick, not a policy to deploy.
"""

from __future__ import annotations

import logging

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from uav_marl.planning.cem import ACTION_KEY, PlannerConfig, PlanResult
from uav_marl.planning.plan_cache import cached_plan, progress_log

log = logging.getLogger("uav_marl.planning")


class PlannerPolicy(TensorDictModuleBase):
    """Open-loop plans of every episode of the batch, replayed.

    Args:
        env: the env it acts in (a ``UavSwarmEnv`` under any transforms), for its batch and
            its device.
        env_kwargs: the ``UavSwarmEnv`` keywords of that env (what the plans are simulated
            with; they must be the env's own for the plans to replay exactly).
        config: the planner's keys.
    """

    def __init__(self, env, env_kwargs: dict, config: PlannerConfig | None = None):
        super().__init__()
        swarm = getattr(env, "base_env", env)
        if swarm.one_hot_actions:
            raise ValueError("policy=planner writes action indices: one_hot_actions=False")
        self.env_kwargs = dict(env_kwargs)
        self.config = config or PlannerConfig()
        self.device = swarm.device
        self.in_keys = ["landmark_position"]
        self.out_keys = [ACTION_KEY]
        self.result: PlanResult | None = None
        self._layout: torch.Tensor | None = None
        self._t = 0

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        layout = tensordict.get("landmark_position")
        steps = self.env_kwargs.get("max_steps", 100)
        fresh = self._layout is None or not torch.equal(layout, self._layout)
        if fresh or self._t >= steps:
            progress = progress_log("planner:", self.config.iterations)
            self.result, cached = cached_plan(
                self.env_kwargs, layout, self.config, device=self.device, progress=progress
            )
            if cached:
                log.warning("planner: the plans of these %d episodes were read from the plan "
                            "cache (uav_marl.planning.plan_cache)", layout.shape[0])  # fmt: skip
            self._layout, self._t = layout.clone(), 0
        tensordict.set(ACTION_KEY, self.result.actions[:, self._t])
        self._t += 1
        return tensordict


class SequencePolicy(TensorDictModuleBase):
    """Replays fixed action sequences ``actions [B, T, n]``: at its ``t``-th call it writes
    ``actions[:, t]`` (call :meth:`restart` before a new episode). What a plan looks like to
    a rollout: the planner teacher replays its plans through the training env this way to
    record the observations the student is fitted on."""

    def __init__(self, actions: torch.Tensor):
        super().__init__()
        self.actions = actions
        self.in_keys = []
        self.out_keys = [ACTION_KEY]
        self._t = 0

    def restart(self) -> None:
        self._t = 0

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if self._t >= self.actions.shape[1]:
            raise IndexError(f"the sequences have {self.actions.shape[1]} steps; restart() first")
        tensordict.set(ACTION_KEY, self.actions[:, self._t].to(tensordict.device))
        self._t += 1
        return tensordict
