"""Build the env and the algorithm's loss (policy and critic inside) from the typed configs.

The one place where configs turn into objects (``train``, ``evaluate`` and the benchmarks
use it), so every constructor argument has exactly one config key.
"""

from __future__ import annotations

from dataclasses import asdict

import torch
from omegaconf import MISSING
from torchrl.envs import Compose, EnvBase, RewardSum, TransformedEnv
from torchrl.objectives import LossModule

from uav_marl.algorithms import AlgorithmConfig, algorithm_config
from uav_marl.algorithms.models import ENCODERS
from uav_marl.checks import check_range
from uav_marl.config import EnvConfig
from uav_marl.envs import N_ACTIONS, UavSwarmEnv
from uav_marl.envs.heuristics import (
    HUB_DIRECTIONS,
    RELAY_SPACING,
    air_slot_geometry,
    allocation_fractions,
)
from uav_marl.metrics import EPISODE_REWARD_KEY
from uav_marl.modules import (
    POINTER,
    AirSlotHead,
    EntityEncoder,
    InputChain,
    PointerSlotHead,
    SlotHead,
)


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


def env_keywords(env_cfg: EnvConfig) -> dict:
    """The :class:`UavSwarmEnv` keywords of an env config (the config mirrors the
    constructor; an ``EnvConfig()`` built in Python has no link yet: the paper's unit disc)."""
    env_kwargs = asdict(env_cfg)
    if env_kwargs["link"] is MISSING:
        env_kwargs["link"] = None
    return env_kwargs


def make_env(
    env_cfg: EnvConfig,
    algo_cfg: AlgorithmConfig | None = None,
    model_cfg=None,
    *,
    num_envs: int,
    device: torch.device,
    seed: int,
    compile: bool = False,
) -> EnvBase:
    """``UavSwarmEnv`` with an episode-reward counter, then the transforms the algorithm asks
    for with its model (:meth:`~uav_marl.algorithms.AlgorithmConfig.env_transforms`: MAT's
    random decoding order per episode); no algorithm: the counter alone.

    ``compile`` compiles the transformed env's ``step_and_maybe_reset`` (TorchRL's
    ``compile=`` keyword of every env).
    """
    base = UavSwarmEnv(num_envs=num_envs, device=device, seed=seed, **env_keywords(env_cfg))
    transforms = [RewardSum(in_keys=[("agents", "reward")], out_keys=[EPISODE_REWARD_KEY])]
    if algo_cfg is not None:
        transforms += algo_cfg.env_transforms(model_cfg, n_agents=base.n_uavs, seed=seed)
    return TransformedEnv(base, Compose(*transforms), compile=bool(compile))


def paper_obs_dim(n_agents: int, n_landmarks: int, dims: int, agent_id: bool = True) -> int:
    """The width of the paper's observation of a swarm (own velocity and position, each
    landmark relative and its flag, the others' relative positions and velocities, the one-hot
    id): what comes after it is the env's extras (the time feature, the relay's slot)."""
    d, n = dims, n_agents
    return 2 * d + (d + 1) * n_landmarks + 2 * d * (n - 1) + (n if agent_id else 0)


def make_slot_head(
    model_cfg,
    *,
    obs_dim: int,
    n_agents: int,
    n_landmarks: int | None,
    dims: int,
    device,
    swarm: UavSwarmEnv | None = None,
    relay_spacing: float = RELAY_SPACING,
) -> SlotHead | AirSlotHead | None:
    """The policy's slot head of ``model.slot_head`` (None for ``"none"``): the relay's
    allocation of ``n_agents`` UAVs among ``n_landmarks`` as its classes
    (:func:`~uav_marl.envs.heuristics.allocation_fractions`); in the air (``dims=3``) the air
    relay's tree (:class:`~uav_marl.modules.AirSlotHead`, whose geometry is ``swarm``'s
    relay's at ``relay_spacing``, the teacher's: :func:`~uav_marl.envs.heuristics.
    air_slot_geometry`). ``model_cfg`` None: the algorithm's default model, which has none."""
    if model_cfg is None or model_cfg.slot_head == "none":
        return None
    kind = model_cfg.slot_head
    if n_landmarks is None:
        raise ValueError(f"model.slot_head={kind!r} needs the swarm's n_landmarks to build it")
    check_range("model.slot_cells", model_cfg.slot_cells, 1, integer=True)
    check_range("model.slot_depth", model_cfg.slot_depth, 0, integer=True)
    if dims == 3:
        if kind != "choice" or model_cfg.slot_inputs != "observation":
            raise ValueError(
                "in the air (env.dims=3) the slot head is the air relay's choice: "
                f"model.slot_head must be 'choice' and model.slot_inputs 'observation', got "
                f"{kind!r} and {model_cfg.slot_inputs!r}"
            )
        if swarm is None:
            raise ValueError("a slot head in the air needs the swarm (its relay's geometry)")
        scale = swarm.observation_scale()[0] if swarm.normalize_observations else 1.0
        return AirSlotHead(
            obs_dim, n_agents, n_landmarks, air_slot_geometry(swarm, relay_spacing), scale,
            num_cells=model_cfg.slot_cells, depth=model_cfg.slot_depth,
            n_directions=HUB_DIRECTIONS, device=device,
        )  # fmt: skip
    max_chain = model_cfg.slot_max_chain
    if max_chain is not None:
        check_range("model.slot_max_chain", max_chain, 1, integer=True)
    fractions = allocation_fractions(n_agents if max_chain is None else max_chain)
    if kind == POINTER:
        if model_cfg.slot_inputs != "observation":
            raise ValueError(
                "model.slot_head=pointer reads its own tokens off the observation: "
                f"model.slot_inputs must be 'observation', got {model_cfg.slot_inputs!r}"
            )
        return PointerSlotHead(
            n_agents, n_landmarks, fractions, embed=model_cfg.slot_cells,
            depth=model_cfg.slot_depth, extra=obs_dim - paper_obs_dim(n_agents, n_landmarks, dims),
            dims=dims, device=device,
        )  # fmt: skip
    return SlotHead(
        obs_dim, n_landmarks, fractions, kind=kind,
        num_cells=model_cfg.slot_cells, depth=model_cfg.slot_depth,
        inputs=model_cfg.slot_inputs, n_agents=n_agents, dims=dims,
        device=device,
    )  # fmt: skip


def make_entity_encoder(
    model_cfg,
    *,
    obs_dim: int,
    n_agents: int,
    n_landmarks: int | None,
    dims: int,
    agent_id: bool,
    slot_dims: int,
    device,
) -> EntityEncoder:
    """The actor's :class:`~uav_marl.modules.EntityEncoder` (``model.encoder=entity``) of the
    swarm's observation ``[*B, n_agents, obs_dim]`` (and a slot head's ``slot_dims`` after
    it): the features after the paper's layout and the id go to its self token."""
    if model_cfg.encoder not in ENCODERS:
        raise ValueError(f"model.encoder must be one of {ENCODERS}, got {model_cfg.encoder!r}")
    if n_landmarks is None:
        raise ValueError("model.encoder=entity needs the swarm's n_landmarks to build it")
    check_range("model.entity_embed", model_cfg.entity_embed, 1, integer=True)
    paper = paper_obs_dim(n_agents, n_landmarks, dims, agent_id)
    return EntityEncoder(
        n_agents, n_landmarks, dims, agent_id=agent_id, extra=obs_dim - paper + slot_dims,
        embed=model_cfg.entity_embed, device=device,
    )  # fmt: skip


def make_loss(
    algo_cfg: AlgorithmConfig,
    model_cfg,
    *,
    obs_dim: int,
    n_agents: int,
    device: torch.device,
    compile: bool = False,
    n_actions: int = N_ACTIONS,
    n_landmarks: int | None = None,
    dims: int = 2,
    swarm: UavSwarmEnv | None = None,
    agent_id: bool = True,
    relay_spacing: float = RELAY_SPACING,
) -> LossModule:
    """The algorithm's loss module for the swarm's observations ``[*B, n_agents, obs_dim]``
    and its ``n_actions`` actions (5 in the plane, 7 in the air: the env's ``n_actions``): it
    holds the policy (``loss.actor_network``) and the critic
    (:meth:`~uav_marl.algorithms.AlgorithmConfig.make_loss`). With ``model.slot_head`` the
    policy reads its observation through a :class:`~uav_marl.modules.SlotHead` (which needs
    the swarm's ``n_landmarks`` and ``dims``; in the air the ``swarm`` itself, whose relay's
    geometry it rebuilds slots with, at the teaching relay's ``relay_spacing``). With
    ``model.encoder=entity`` the actor reads it through
    an :class:`~uav_marl.modules.EntityEncoder` (behind the slot head; ``agent_id``: whether
    the observation carries the one-hot id it skips)."""
    if not isinstance(algo_cfg, algorithm_config(algo_cfg.name)):
        raise ValueError(
            f"algo.name={algo_cfg.name!r} does not match its config {type(algo_cfg).__name__}"
        )
    device = torch.device(device)
    slot_head = make_slot_head(
        model_cfg, obs_dim=obs_dim, n_agents=n_agents, n_landmarks=n_landmarks, dims=dims,
        device=device, swarm=swarm, relay_spacing=relay_spacing,
    )  # fmt: skip
    actor_input = slot_head
    if model_cfg is not None and model_cfg.encoder != "flat":
        entity = make_entity_encoder(
            model_cfg, obs_dim=obs_dim, n_agents=n_agents, n_landmarks=n_landmarks, dims=dims,
            agent_id=agent_id, slot_dims=0 if slot_head is None else dims, device=device,
        )  # fmt: skip
        actor_input = entity if slot_head is None else InputChain(slot_head, entity)
    extra = {} if actor_input is None else {"actor_input": actor_input}
    return algo_cfg.make_loss(
        model_cfg,
        obs_dim=obs_dim,
        n_agents=n_agents,
        n_actions=n_actions,
        device=device,
        compile=compile,
        **extra,
    )
