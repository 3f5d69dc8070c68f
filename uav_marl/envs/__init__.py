"""The UAV swarm environment, its reward terms, its network graph and the scripted policies
that drive it (no learning code).

Importing this package registers the gymnasium id ``uav_marl/UavSwarm-v0``
(:mod:`uav_marl.envs.gymnasium`); the PettingZoo view is :mod:`uav_marl.envs.pettingzoo`
(the ``[pettingzoo]`` extra), imported only where it is used.
"""

from uav_marl.envs.dynamics import ACTION_DIRECTIONS, N_ACTIONS
from uav_marl.envs.graph import adjacency, connected_to_bs, hop_counts, reachability
from uav_marl.envs.gymnasium import ENV_ID, UavSwarmGymEnv, UavSwarmVectorEnv, register
from uav_marl.envs.heuristics import (
    REFERENCES,
    SCRIPTED_POLICIES,
    RandomPolicy,
    RelayPolicy,
    ScoutPolicy,
    StayPolicy,
)
from uav_marl.envs.rewards import REWARD_TERMS, reward_terms
from uav_marl.envs.swarm import UavSwarmEnv

__all__ = [
    "ACTION_DIRECTIONS",
    "ENV_ID",
    "N_ACTIONS",
    "REFERENCES",
    "REWARD_TERMS",
    "SCRIPTED_POLICIES",
    "RandomPolicy",
    "RelayPolicy",
    "ScoutPolicy",
    "StayPolicy",
    "UavSwarmEnv",
    "UavSwarmGymEnv",
    "UavSwarmVectorEnv",
    "adjacency",
    "connected_to_bs",
    "hop_counts",
    "reachability",
    "reward_terms",
]

register()
