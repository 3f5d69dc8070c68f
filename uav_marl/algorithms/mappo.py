"""MAPPO (Yu et al., 2022): PPO with a shared MLP policy per UAV and a centralised critic.

Each UAV acts on its own observation with one ``MultiAgentMLP`` (parameters shared across
UAVs; MAPPO's LayerNorms and orthogonal init, :mod:`uav_marl.modules.mlp`) followed by a
categorical over the 5 actions (TorchRL's ``ProbabilisticActor``); the critic is a
``MultiAgentMLP`` with ``centralized=True``: every UAV's value sees every UAV's
observation. The loss is TorchRL's ``MAPPOLoss`` with the value normaliser updated once per
iteration like MAT's (:mod:`uav_marl.objectives.multiagent_ppo`). Defaults: the MAPPO
paper's MPE settings for what is each algorithm's own (``conf/algo/mappo.yaml``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from tensordict.nn import TensorDictModule
from torch import nn
from torch.distributions import Categorical
from torchrl.modules import ProbabilisticActor

from uav_marl.algorithms.base import AlgorithmConfig, make_value_norm
from uav_marl.algorithms.models import SLOT_NETWORK_KEYS, MLPModelConfig
from uav_marl.modules import DenormalisedValue, multi_agent_mlp
from uav_marl.objectives import PerIterationMAPPOLoss

OBSERVATION_KEY = ("agents", "observation")


@dataclass
class MAPPOConfig(AlgorithmConfig):
    """``MAPPOLoss`` arguments plus the shared update schedule (``algo=mappo``)."""

    name: str = "mappo"
    clip_epsilon: float = 0.2
    entropy_coeff: float = 0.01
    lr: float = 7e-4
    # MAPPO's Huber loss with delta 10 on normalised values is quadratic for every error
    # below 10: "l2" (squared error) with half the weight is the same loss there.
    critic_coeff: float = 0.5
    loss_critic_type: str = "l2"
    clip_value_loss: bool = True

    model_type: ClassVar[type] = MLPModelConfig
    network_keys: ClassVar[tuple[str, ...]] = (
        "value_norm",
        "model.num_cells",
        "model.depth",
        "model.activation",
        "model.layer_norm",
        *SLOT_NETWORK_KEYS,
    )
    centralised_critic: ClassVar[bool] = True
    loss_class: ClassVar[type] = PerIterationMAPPOLoss

    def make_loss(
        self, model, *, obs_dim, n_agents, n_actions, device, compile=False, actor_input=None
    ):
        """Actor and critic ``MultiAgentMLP`` in the loss (``compile`` changes nothing: these
        networks are small); with ``actor_input`` the actor reads the observation through it."""
        self.check_model(model)

        def mlp(n_outputs: int, centralised: bool, output_gain: float, width=obs_dim) -> nn.Module:
            return multi_agent_mlp(
                width,
                n_outputs,
                n_agents,
                centralised=centralised,
                depth=model.depth,
                num_cells=model.num_cells,
                activation=model.activation,
                layer_norm=model.layer_norm,
                orthogonal_init=model.orthogonal_init,
                output_gain=output_gain,
                device=device,
            )

        if actor_input is None:
            network = mlp(n_actions, False, 0.01)
        else:
            network = nn.Sequential(actor_input, mlp(n_actions, False, 0.01, actor_input.out_dim))
        logits = TensorDictModule(
            network, in_keys=[OBSERVATION_KEY], out_keys=[("agents", "logits")]
        )
        actor = ProbabilisticActor(
            logits,
            in_keys={"logits": ("agents", "logits")},
            out_keys=[("agents", "action")],
            distribution_class=Categorical,
            return_log_prob=True,
            log_prob_key=("agents", "action_log_prob"),
        )
        norm = make_value_norm(self, device)
        critic = TensorDictModule(
            DenormalisedValue(mlp(1, self.centralised_critic, 1.0), norm),
            in_keys=[OBSERVATION_KEY],
            out_keys=[("agents", "state_value")],
        )
        return self.loss_class(
            actor,
            critic,
            value_norm=norm,
            clip_epsilon=self.clip_epsilon,
            entropy_coeff=self.entropy_coeff,
            critic_coeff=self.critic_coeff,
            loss_critic_type=self.loss_critic_type,
            clip_value=self.clip_value_loss,
            gamma=self.gamma,
            lmbda=self.lmbda,
        )
