"""What every algorithm's config has, and what the training loop asks of what it builds.

An algorithm is a config dataclass (a subclass of :class:`AlgorithmConfig`, registered in
``uav_marl.algorithms.ALGORITHMS`` and in Hydra's ConfigStore as ``<name>_schema``) whose
:meth:`~AlgorithmConfig.make_loss` builds a TorchRL ``LossModule``. The loss holds the
policy (``loss.actor_network``, the collector's policy: it acts on the env's TensorDicts,
greedily under TorchRL's deterministic exploration type) and the critic, and has the three
members the loop calls on every algorithm:

- ``compute_advantage(data, normalize)``: GAE on the rollout ``[num_envs, steps]``, writing
  ``advantage`` and ``value_target`` ``[..., n, 1]``;
- ``update_value_norm(data)``: feed the iteration's returns to the value normaliser, once;
- ``training_keys``: the rollout entries the loss reads (what the minibatch buffer keeps).

That contract is the typed :class:`~uav_marl.training.update.PPOLoss`. An algorithm that
needs something of the env (MAT's random decoding order) says so in
:meth:`~AlgorithmConfig.env_transforms`.

The loop optimises ``loss.parameters()`` and checkpoints ``loss.state_dict()``, so every
algorithm is trained, saved and resumed the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Optional

import torch
from torchrl.modules import PopArtValueNorm
from torchrl.objectives import LossModule

from uav_marl.checks import check_range


@dataclass
class AlgorithmConfig:
    """Keys every algorithm has. The update schedule (gamma, lambda, epochs, minibatches,
    value normalisation and its decay, advantage standardisation, optimiser, gradient clip)
    takes MAT's values for every algorithm, so a comparison changes only the algorithm;
    ``clip_epsilon``, ``lr`` and ``entropy_coeff`` are each algorithm's own (its YAML says
    where they come from)."""

    name: str = "mat"
    clip_epsilon: float = 0.05
    entropy_coeff: float = 0.01
    critic_coeff: float = 1.0
    gamma: float = 0.99
    lmbda: float = 0.95
    value_norm: bool = True
    # Decay of the value normaliser's running mean / mean-square per update (one per
    # iteration): a time constant of 1 / (1 - beta) = 10 iterations tracks a return that
    # changes as the policy learns (MAT's authors' 0.99999 averages over the whole run).
    value_norm_beta: float = 0.9
    normalize_advantage: bool = True
    lr: float = 7e-4
    # The learning rate per iteration (uav_marl.training.lr_schedule): "constant" (the MAPPO
    # and MAT code's default), or "linear" from lr at iteration 1 to lr_final at iteration
    # lr_decay_iterations + 1 (null: experiment.iterations), then held (their
    # use_linear_lr_decay, which decays to 0).
    lr_schedule: str = "constant"
    lr_final: float = 0.0
    lr_decay_iterations: Optional[int] = None
    adam_eps: float = 1e-5
    max_grad_norm: float = 10.0
    epochs: int = 10
    minibatches: int = 1
    # Speed only, same update: each minibatch's gradient summed over chunks of at most
    # chunk_frames frames (0: one pass; None: the device's default, see
    # uav_marl.objectives.default_chunk_frames), on gradient_workers threads (0: one per
    # torch CPU thread; 1 on a GPU).
    chunk_frames: Optional[int] = None
    gradient_workers: int = 0
    # A scripted teacher's actions on the PPO batch (the student's own states, labelled by
    # warm_start.teacher): loss_teacher = teacher_coeff * teacher_decay**(iteration - 1) times
    # the policy's cross-entropy to them (uav_marl.objectives.TeacherRegularisedLoss). 0: none,
    # the loss is PPO's alone. A run that uses it is labelled as taught (README, "Teachers").
    teacher_coeff: float = 0.0
    teacher_decay: float = 1.0
    # The teacher term's last PPO iteration: after it its weight is 0, PPO's alone trains
    # (the rollout is still labelled, so loss/teacher_agreement shows how far the policy
    # drifts from the teacher). None: every iteration. The run stays labelled as taught.
    teacher_iterations: Optional[int] = None
    # With a slot head (model.slot_head): the weight of its auxiliary loss on every PPO batch
    # and in the warm start, the head's cross-entropy to the teacher's allocation (choice) or
    # its squared error to the teacher's slot (coordinate); labels from warm_start.teacher at
    # training time only (uav_marl.modules.SlotHead). 0: the head learns nothing after the
    # warm start.
    slot_coeff: float = 1.0
    # ... and states of fresh layouts in that loss beside every PPO minibatch's own, this
    # many (training.teaching.fresh_states; 0: the rollout's states only, whose few dozen
    # layouts the head otherwise fits for the whole update).
    slot_fresh: int = 0

    # The model config class this algorithm builds (its YAML picks it by default).
    model_type: ClassVar[type] = object
    # Keys of this config and of its model whose change makes a checkpoint's network unfit.
    network_keys: ClassVar[tuple[str, ...]] = ("value_norm",)

    def make_loss(
        self,
        model,
        *,
        obs_dim: int,
        n_agents: int,
        n_actions: int,
        device: torch.device,
        compile: bool = False,
        actor_input: torch.nn.Module | None = None,
    ) -> LossModule:
        """The loss module (holding the policy and the critic) for observations
        ``[*B, n_agents, obs_dim]`` and ``n_actions`` discrete actions per agent.

        ``model`` is an instance of :attr:`model_type`; ``compile`` asks the algorithm to
        ``torch.compile`` what it can (``compile=true`` of ``uav-marl-train``);
        ``actor_input``: a module ``[*B, n, obs_dim] -> [*B, n, actor_input.out_dim]`` the
        policy reads its observation through (a :class:`~uav_marl.modules.SlotHead`); the
        critic reads the observation itself."""
        raise NotImplementedError

    def param_groups(self, loss: LossModule) -> list[dict]:
        """The optimiser's parameter groups over ``loss``'s parameters: one group at ``lr``
        by default; an algorithm may give parts of its network a learning rate of their own
        (MAT's ``algo.block_lr_scale``)."""
        return [{"params": list(loss.parameters())}]

    def env_transforms(self, model, *, n_agents: int, seed: int) -> list:
        """TorchRL transforms this algorithm needs on the env it trains and is evaluated on
        (e.g. MAT's per-episode random decoding order), appended after the episode-reward
        counter by :func:`~uav_marl.builders.make_env`. ``seed``: the env's seed. None by
        default."""
        return []

    def check_model(self, model) -> None:
        if not isinstance(model, self.model_type):
            wanted = getattr(self.model_type, "name", self.model_type.__name__)
            raise ValueError(
                f"algo={self.name} builds model={wanted}, got model="
                f"{getattr(model, 'name', type(model).__name__)}: drop the model= override"
            )


def make_value_norm(algo: AlgorithmConfig, device: torch.device) -> PopArtValueNorm | None:
    """TorchRL's ``PopArtValueNorm`` with ``algo.value_norm_beta`` (None without
    ``algo.value_norm``)."""
    check_range("algo.value_norm_beta", algo.value_norm_beta, 0, 1, low_open=True, high_open=True)
    if not algo.value_norm:
        return None
    return PopArtValueNorm(shape=1, beta=algo.value_norm_beta, device=device)
