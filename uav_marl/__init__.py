"""uav-marl: a UAV swarm keeping a multi-hop ad hoc network, trained with MAT and PPO."""

__version__ = "0.1.0"
