"""The UAV swarm environment, its reward terms, its network graph and the scripted policies
that drive it (no learning code)."""

from uav_marl.envs.dynamics import ACTION_DIRECTIONS, N_ACTIONS
from uav_marl.envs.graph import adjacency, connected_to_bs, hop_counts, reachability
from uav_marl.envs.heuristics import RandomPolicy, RelayPolicy, StayPolicy
from uav_marl.envs.rewards import REWARD_TERMS, reward_terms
from uav_marl.envs.swarm import UavSwarmEnv

__all__ = [
    "ACTION_DIRECTIONS",
    "N_ACTIONS",
    "REWARD_TERMS",
    "RandomPolicy",
    "RelayPolicy",
    "StayPolicy",
    "UavSwarmEnv",
    "adjacency",
    "connected_to_bs",
    "hop_counts",
    "reachability",
    "reward_terms",
]
