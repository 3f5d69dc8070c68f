"""Policy and value networks: MAT and its TensorDict wrappers, MAPPO's MLP, a value head (no
env code)."""

from uav_marl.modules.mat_actor import MATActor, MATCritic
from uav_marl.modules.mlp import multi_agent_mlp
from uav_marl.modules.transformer import MultiAgentTransformer
from uav_marl.modules.value_head import DenormalisedValue

__all__ = [
    "DenormalisedValue",
    "MATActor",
    "MATCritic",
    "MultiAgentTransformer",
    "multi_agent_mlp",
]
