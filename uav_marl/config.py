"""Typed Hydra schemas: one dataclass per config group, mirroring the constructors.

``conf/`` holds the YAML presets; these dataclasses are registered in Hydra's ConfigStore
(``base_config``) so that a typo (``env.l_wav=4``) or a wrong type (``env.l_wave=abc``)
fails at composition with Hydra's message naming the key. Values are range-checked again by
the constructors they feed (``UavSwarmEnv``, ``MultiAgentTransformer``, ``MATPPOLoss``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from hydra.core.config_store import ConfigStore


@dataclass
class EnvConfig:
    """Keyword arguments of ``UavSwarmEnv`` (``num_envs``, ``device``, ``seed`` come from
    ``collector`` and ``experiment``)."""

    n_uavs: int = 6
    n_landmarks: int = 2
    l_wave: float = 5.0
    limit: float = 13.0
    accel: float = 0.5
    velocity_decay: float = 0.75
    dt: float = 0.1
    max_steps: int = 100
    bs_radius: float = 0.5
    visit_radius: float = 0.5
    w_landmark: float = 1.0
    w_separation: float = 1.0
    w_connectivity: Optional[float] = None
    w_base: Optional[float] = None
    shared_reward: bool = False
    agent_id: bool = True
    normalize_observations: bool = False
    check_actions: bool = True


@dataclass
class ModelConfig:
    """``MultiAgentTransformer`` sizes and the decoding order."""

    name: str = "mat"
    n_embd: int = 64
    n_head: int = 1
    n_block: int = 1
    random_order: bool = False  # a fresh random decoding order per episode


@dataclass
class AlgoConfig:
    """``MATPPOLoss`` arguments plus the optimiser and update schedule."""

    name: str = "ppo"
    clip_epsilon: float = 0.05
    entropy_coeff: float = 0.01
    critic_coeff: float = 1.0
    huber_delta: float = 10.0
    clip_value_loss: bool = True
    gamma: float = 0.99
    lmbda: float = 0.95
    value_norm: bool = True
    # Decay of the value normaliser's running mean / mean-square per update (one per
    # iteration): a time constant of 1 / (1 - beta) = 10 iterations tracks a return that
    # changes as the policy learns (the authors' 0.99999 averages over the whole run).
    value_norm_beta: float = 0.9
    normalize_advantage: bool = True
    lr: float = 7e-4
    adam_eps: float = 1e-5
    max_grad_norm: float = 10.0
    epochs: int = 10
    minibatches: int = 1
    # Gradient accumulation chunk (0: whole minibatch at once; None: 1600 on CPU, 0 on GPU).
    chunk_frames: Optional[int] = None
    gradient_workers: int = 0  # threads differentiating chunks (0: one per CPU thread; 1 on GPU)


@dataclass
class CollectorConfig:
    """Rollout size per iteration: ``num_envs * steps_per_env`` frames."""

    num_envs: int = 256
    steps_per_env: int = 100


@dataclass
class LoggerConfig:
    """TorchRL logger backend: ``csv`` (offline), ``tensorboard`` or ``wandb``."""

    backend: str = "csv"
    project: str = "uav-marl"
    wandb_mode: str = "offline"


@dataclass
class ExperimentConfig:
    """Length of the run, seeds, device, checkpoints, evaluation and outputs."""

    name: str = "quick"
    iterations: int = 5000
    seed: int = 0
    device: str = "auto"  # "auto" picks cuda when present
    # 0: torch's default, or in a multirun whose jobs share the machine, cores per job
    # (uav_marl.train.threads_per_job)
    torch_threads: int = 0
    checkpoint_every: int = 25
    eval_episodes: int = 8
    eval_seed: int = 12345
    # Every eval_every iterations a greedy evaluation on the eval seeds, logged under eval/
    # (the learning curves of uav-marl-report); 0: only the final one.
    eval_every: int = 0
    figures: bool = True
    gif: bool = True
    progress: bool = True
    # What uav-marl-train returns to a sweeper: a figure of the final greedy evaluation
    # (uav_marl.train.OBJECTIVES); table2/*: under the paper's reward weights.
    objective: str = "table2/score"


@dataclass
class Config:
    env: EnvConfig = field(default_factory=EnvConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    algo: AlgoConfig = field(default_factory=AlgoConfig)
    collector: CollectorConfig = field(default_factory=CollectorConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)
    resume: Optional[str] = None  # a checkpoint file or a run directory
    compile: bool = False  # torch.compile the env step and MAT's teacher-forced pass


@dataclass
class EvalConfig:
    """``uav-marl-eval``: episodes of a checkpoint (``checkpoint=``, on its own env plus
    ``overrides``) or of a scripted policy (``policy=stay|random|relay``, on ``env``) on
    fixed seeds."""

    checkpoint: Optional[str] = None
    policy: Optional[str] = None
    env: EnvConfig = field(default_factory=EnvConfig)
    sampled: bool = True  # also evaluate with sampled actions (checkpoints, random)
    episodes: int = 16
    seed: int = 12345
    device: str = "auto"
    figures: bool = True
    gif: bool = True
    overrides: dict[str, Any] = field(default_factory=dict)  # env keys to change


def find_conf_dir() -> str:
    """``conf/`` of a source checkout (or editable install), else the copy a wheel installs
    inside the package (``uav_marl/conf``)."""
    here = Path(__file__).resolve().parent
    for candidate in (here.parent / "conf", here / "conf"):
        if (candidate / "config.yaml").is_file():
            return str(candidate)
    raise FileNotFoundError(f"no conf/ with config.yaml next to or inside {here}")


CONF_DIR = find_conf_dir()


def register_configs() -> None:
    cs = ConfigStore.instance()
    cs.store(name="base_config", node=Config)
    cs.store(name="base_eval_config", node=EvalConfig)
