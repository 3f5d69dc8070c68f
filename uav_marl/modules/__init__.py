"""Policy and value networks: MAT and its TensorDict wrappers (no env code)."""

from uav_marl.modules.agent_order import RandomAgentOrder
from uav_marl.modules.mat_actor import MATActor, MATCritic
from uav_marl.modules.transformer import MultiAgentTransformer

__all__ = ["MATActor", "MATCritic", "MultiAgentTransformer", "RandomAgentOrder"]
