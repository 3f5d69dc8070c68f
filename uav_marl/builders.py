"""Build the env, the MAT policy/critic and the loss from the typed configs.

The one place where configs turn into objects (``train``, ``evaluate`` and the benchmarks
use it), so every constructor argument has exactly one config key.
"""

from __future__ import annotations

from dataclasses import asdict

import torch
from torchrl.envs import Compose, EnvBase, RewardSum, TransformedEnv
from torchrl.modules import PopArtValueNorm

from uav_marl.config import AlgoConfig, EnvConfig, ModelConfig
from uav_marl.envs import N_ACTIONS, UavSwarmEnv
from uav_marl.modules import MATActor, MATCritic, MultiAgentTransformer, RandomAgentOrder
from uav_marl.objectives import MATPPOLoss

ORDER_KEY = "agent_order"
EPISODE_REWARD_KEY = ("agents", "episode_reward")


def resolve_device(device: str, name: str = "experiment.device") -> torch.device:
    """``"auto"`` -> cuda when available, else cpu; anything else as given.

    ``name`` is the config key the value came from, for the error message.
    """
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        resolved = torch.device(device)
    except RuntimeError as err:
        raise ValueError(
            f"{name} must be 'auto', 'cpu', 'cuda' or 'cuda:N', got {device!r}"
        ) from err
    if resolved.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"{name}={device!r}, but CUDA is not available here: use 'auto' or 'cpu'")
    return resolved


def make_env(
    env_cfg: EnvConfig,
    model_cfg: ModelConfig,
    *,
    num_envs: int,
    device: torch.device,
    seed: int,
    compile: bool = False,
) -> EnvBase:
    """``UavSwarmEnv`` with an episode-reward counter (and the random decoding order).

    ``compile`` compiles the transformed env's ``step_and_maybe_reset`` (TorchRL's
    ``compile=`` keyword of every env).
    """
    base = UavSwarmEnv(num_envs=num_envs, device=device, seed=seed, **asdict(env_cfg))
    transforms = [RewardSum(in_keys=[("agents", "reward")], out_keys=[EPISODE_REWARD_KEY])]
    if model_cfg.random_order:
        transforms.append(RandomAgentOrder(base.n_uavs, order_key=ORDER_KEY, seed=seed + 1))
    return TransformedEnv(base, Compose(*transforms), compile=bool(compile))


def make_policy(
    model_cfg: ModelConfig,
    *,
    obs_dim: int,
    n_agents: int,
    value_norm: bool,
    device: torch.device,
    value_norm_beta: float = 0.9,
    compile: bool = False,
) -> tuple[MATActor, MATCritic]:
    """MAT actor and critic sharing one transformer (and the value normaliser).

    ``value_norm_beta`` is the decay of the normaliser's running statistics per update, i.e.
    per iteration (``algo.value_norm_beta``).

    ``compile`` compiles the transformer's ``forward``, the teacher-forced pass of every PPO
    step (sampling and the critic's encoder calls stay eager).
    """
    if model_cfg.name != "mat":
        raise ValueError(
            f"model.name must be 'mat' (the only model so far), got {model_cfg.name!r}"
        )
    transformer = MultiAgentTransformer(
        obs_dim,
        N_ACTIONS,
        n_agents,
        n_embd=model_cfg.n_embd,
        n_head=model_cfg.n_head,
        n_block=model_cfg.n_block,
    ).to(device)
    if compile:
        transformer.compile()  # parameters and state_dict keys stay those of the module
    if not 0.0 < value_norm_beta < 1.0:
        raise ValueError(f"algo.value_norm_beta must be in (0, 1), got {value_norm_beta!r}")
    norm = PopArtValueNorm(shape=1, beta=value_norm_beta, device=device) if value_norm else None
    actor = MATActor(transformer, order_key=ORDER_KEY if model_cfg.random_order else None)
    return actor, MATCritic(transformer, value_norm=norm)


def make_loss(algo_cfg: AlgoConfig, actor: MATActor, critic: MATCritic) -> MATPPOLoss:
    if algo_cfg.name != "ppo":
        raise ValueError(f"algo.name must be 'ppo', got {algo_cfg.name!r}")
    return MATPPOLoss(
        actor,
        critic,
        clip_epsilon=algo_cfg.clip_epsilon,
        entropy_coeff=algo_cfg.entropy_coeff,
        critic_coeff=algo_cfg.critic_coeff,
        huber_delta=algo_cfg.huber_delta,
        clip_value_loss=algo_cfg.clip_value_loss,
        gamma=algo_cfg.gamma,
        lmbda=algo_cfg.lmbda,
    )
