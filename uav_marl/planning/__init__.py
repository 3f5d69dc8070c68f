"""Planning yardsticks: what the reward allows, measured with the episode's whole state.

- :mod:`~uav_marl.planning.cem`: the cross-entropy method over open-loop sequences of the
  UAVs' categorical actions, every candidate of every episode in one batched env; started
  from a scripted policy's sequence it never does worse than that policy.
- :mod:`~uav_marl.planning.relay_bound`: the relays a minimum spanning tree over the BS and the
  landmarks needs with links shorter than ``L_wave`` (the paper's condition 4: as few UAVs
  flying as the network needs).

A plan knows the landmarks and the env's dynamics, which no policy does: it is a yardstick
of the best return found so far, not a policy to deploy.
"""

from uav_marl.planning.cem import PlannerConfig, PlanResult, plan_episodes, sequence_returns
from uav_marl.planning.policy import PlannerPolicy, SequencePolicy
from uav_marl.planning.relay_bound import minimum_uavs, spanning_tree_relays

__all__ = [
    "PlanResult",
    "PlannerConfig",
    "PlannerPolicy",
    "SequencePolicy",
    "minimum_uavs",
    "plan_episodes",
    "sequence_returns",
    "spanning_tree_relays",
]
