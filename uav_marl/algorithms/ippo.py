"""IPPO (de Witt et al., 2020): MAPPO's networks with a decentralised critic.

The same shared MLP policy as MAPPO; each UAV's value sees only its own observation
(``MultiAgentMLP`` with ``centralized=False``), trained with TorchRL's ``IPPOLoss``. Its own
settings are MAPPO's (``conf/algo/ippo.yaml``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from uav_marl.algorithms.mappo import MAPPOConfig
from uav_marl.objectives import PerIterationIPPOLoss


@dataclass
class IPPOConfig(MAPPOConfig):
    """``IPPOLoss`` arguments plus the shared update schedule (``algo=ippo``)."""

    name: str = "ippo"

    centralised_critic: ClassVar[bool] = False
    loss_class: ClassVar[type] = PerIterationIPPOLoss
