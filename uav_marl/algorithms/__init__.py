"""The algorithms ``uav-marl-train algo=<name>`` trains: a name -> its config dataclass.

Each config (a subclass of :class:`AlgorithmConfig`) builds its loss module, which holds the
policy and the critic (:meth:`AlgorithmConfig.make_loss`); the training loop, the checkpoint
and the evaluation treat every algorithm alike. To add one: a module here with its config
dataclass, an entry below, and ``conf/algo/<name>.yaml`` (README, "Adding an algorithm").
"""

from uav_marl.algorithms.agent_order import RandomAgentOrder
from uav_marl.algorithms.base import AlgorithmConfig
from uav_marl.algorithms.ippo import IPPOConfig
from uav_marl.algorithms.mappo import MAPPOConfig
from uav_marl.algorithms.mat import MATConfig
from uav_marl.algorithms.models import MODELS, MATModelConfig, MLPModelConfig

ALGORITHMS: dict[str, type[AlgorithmConfig]] = {
    "mat": MATConfig,
    "mappo": MAPPOConfig,
    "ippo": IPPOConfig,
}


def algorithm_config(name: str) -> type[AlgorithmConfig]:
    """The config class registered as ``name``."""
    if name not in ALGORITHMS:
        raise ValueError(f"algo.name must be one of {sorted(ALGORITHMS)}, got {name!r}")
    return ALGORITHMS[name]


def model_config(name: str) -> type:
    """The model config class registered as ``name``."""
    if name not in MODELS:
        raise ValueError(f"model.name must be one of {sorted(MODELS)}, got {name!r}")
    return MODELS[name]


__all__ = [
    "ALGORITHMS",
    "MODELS",
    "AlgorithmConfig",
    "IPPOConfig",
    "MAPPOConfig",
    "MATConfig",
    "MATModelConfig",
    "MLPModelConfig",
    "RandomAgentOrder",
    "algorithm_config",
    "model_config",
]
