"""A per-episode random decoding order for MAT, as a TorchRL env transform (MAT asks for it
through :meth:`~uav_marl.algorithms.MATConfig.env_transforms`).

MAT decodes agents one after another; its paper says any order works. ``RandomAgentOrder``
draws a permutation ``[*B, n]`` at every (partial) reset and carries it through the
episode, so that ``MATActor(order_key=...)`` decodes in that order and un-permutes its
outputs. The permutation is part of the collected data, so PPO's teacher-forced pass uses
the same order as the rollout.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data import Bounded, Composite
from torchrl.envs.transforms import Transform

from uav_marl.checks import check_range


class RandomAgentOrder(Transform):
    """Write a fresh random agent permutation at each reset under ``order_key``.

    Args:
        n_agents: number of agents n.
        order_key: where the permutation ``[*B, n]`` (long) is written.
        seed: seed of the transform's own generator (None: from torch's global RNG).
    """

    rng_key = "agent_order"  # where a checkpoint keeps its generator's state

    def __init__(
        self,
        n_agents: int,
        *,
        order_key: NestedKey = "agent_order",
        seed: int | None = None,
    ):
        super().__init__(in_keys=[], out_keys=[order_key])
        self.n_agents = check_range("n_agents", n_agents, 1, integer=True)
        self.order_key = order_key
        self._seed = seed
        self._rng: torch.Generator | None = None

    def _generator(self, device: torch.device) -> torch.Generator:
        if self._rng is None or self._rng.device != device:
            self._rng = torch.Generator(device=device)
            seed = self._seed if self._seed is not None else int(torch.randint(0, 2**62, ()))
            self._rng.manual_seed(seed)
        return self._rng

    def get_rng_state(self) -> torch.Tensor | None:
        """The state of the transform's own generator (None before its first draw): what a
        checkpoint saves so that a resumed run draws the orders the run would have drawn."""
        return None if self._rng is None else self._rng.get_state()

    def set_rng_state(self, state: torch.Tensor, device: torch.device | str = "cpu") -> None:
        """Restore a state from :meth:`get_rng_state` (the generator lives on ``device``)."""
        self._generator(torch.device(device)).set_state(state)

    def _draw(self, batch: torch.Size, device: torch.device) -> torch.Tensor:
        noise = torch.rand(*batch, self.n_agents, generator=self._generator(device), device=device)
        return noise.argsort(dim=-1)

    def _reset(
        self, tensordict: TensorDictBase | None, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        batch, device = tensordict_reset.batch_size, tensordict_reset.device or torch.device("cpu")
        order = self._draw(batch, device)
        reset = None if tensordict is None else tensordict.get("_reset", None)
        previous = None if tensordict is None else tensordict.get(self.order_key, None)
        if reset is not None and previous is not None:
            keep = ~reset.reshape(*batch, 1)
            order = torch.where(keep, previous, order)
        tensordict_reset.set(self.order_key, order)
        return tensordict_reset

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        next_tensordict.set(self.order_key, tensordict.get(self.order_key))
        return next_tensordict

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        batch = observation_spec.shape
        observation_spec[self.order_key] = Bounded(
            0,
            self.n_agents - 1,
            shape=(*batch, self.n_agents),
            dtype=torch.long,
            device=observation_spec.device,
        )
        return observation_spec
