"""Policy and value networks: MAT and its TensorDict wrappers, MAPPO's MLP, a value head, the
slot heads in front of an actor, in the plane (one of them size-free) and in the air, an entity
encoder (no env
code)."""

import warnings

from uav_marl.modules.air_slot_head import AirSlotHead
from uav_marl.modules.entity_encoder import EntityEncoder, InputChain
from uav_marl.modules.mat_actor import MATActor, MATCritic
from uav_marl.modules.mlp import multi_agent_mlp
from uav_marl.modules.mlp_core import DecentralisedMLPCore
from uav_marl.modules.pointer_slot_head import POINTER, SLOT_HEADS, PointerSlotHead
from uav_marl.modules.slot_head import SLOT_KINDS, SlotHead, find_slot_head
from uav_marl.modules.transformer import MultiAgentTransformer
from uav_marl.modules.value_head import DenormalisedValue, SeparateCritic

__all__ = [
    "AirSlotHead",
    "DecentralisedMLPCore",
    "DenormalisedValue",
    "EntityEncoder",
    "InputChain",
    "MATActor",
    "MATCritic",
    "MultiAgentTransformer",
    "POINTER",
    "PointerSlotHead",
    "SLOT_HEADS",
    "SLOT_KINDS",
    "SeparateCritic",
    "SlotHead",
    "find_slot_head",
    "multi_agent_mlp",
]


def __getattr__(name: str):
    """``uav_marl.modules.RandomAgentOrder``, where it lived before it became MAT's env
    transform in :mod:`uav_marl.algorithms` (still importable, with a DeprecationWarning)."""
    if name == "RandomAgentOrder":
        warnings.warn(
            "uav_marl.modules.RandomAgentOrder moved to uav_marl.algorithms.RandomAgentOrder",
            DeprecationWarning,
            stacklevel=2,
        )
        from uav_marl.algorithms.agent_order import RandomAgentOrder

        return RandomAgentOrder
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
