"""Typed Hydra schemas: one dataclass per config group, mirroring the constructors.

``conf/`` holds the YAML presets; these dataclasses are registered in Hydra's ConfigStore
(``base_config``) so that a typo (``env.l_wav=4``) or a wrong type (``env.l_wave=abc``)
fails at composition with Hydra's message naming the key. Values are range-checked again by
the constructors they feed (``UavSwarmEnv``, the algorithm's networks and loss).

The ``algo`` group's schemas are the algorithms' own config dataclasses
(``uav_marl.algorithms``), the ``model`` group's the networks' (``uav_marl.algorithms.models``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from uav_marl.algorithms import (
    ALGORITHMS,
    MODELS,
    AlgorithmConfig,
    MATConfig,
    algorithm_config,
    model_config,
)
from uav_marl.netsim.options import NetsimOptions
from uav_marl.planning import PlannerConfig


@dataclass
class LinkConfig:
    """Keyword arguments of a link model (``uav_marl.envs.links``; ``env/link=<name>``, its
    keys ``env.link.<key>=``): the radio budget every model shares. ``l_wave`` is the env's."""

    name: str = "unit_disc"
    tx_power_dbm: float = 20.0
    frequency_hz: float = 2.4e9
    bandwidth_hz: float = 20e6
    noise_figure_db: float = 7.0
    path_loss_exponent: float = 2.5
    metres_per_unit: float = 100.0
    reference_distance_m: float = 1.0


@dataclass
class UnitDiscConfig(LinkConfig):
    """``UnitDisc``: the paper's rule (linked iff closer than ``l_wave``)."""


@dataclass
class SinrConfig(LinkConfig):
    """``Sinr``: path loss, noise and interference; linked iff the SINR reaches a threshold."""

    name: str = "sinr"
    activity: float = 0.1
    carrier_sense: float = 1.0
    threshold_db: Optional[float] = None  # None: derived, the range without interference is l_wave


@dataclass
class AirToGroundConfig(LinkConfig):
    """``AirToGround``: free space between UAVs, Al-Hourani's air-to-ground loss to the ground
    (for ``env.dims=3``); the budget derived so that the UAV-UAV range is ``l_wave``."""

    name: str = "a2g"
    path_loss_exponent: float = 2.0  # free space: the only value a2g takes
    environment: str = "urban"  # suburban | urban | dense_urban | highrise
    activity: float = 0.0  # > 0: sinr's expected interference on top (Sinr's keys)
    carrier_sense: float = 1.0
    threshold_db: Optional[float] = None  # None: derived, the UAV-UAV range is l_wave


# The link models' schemas by name (the names of uav_marl.envs.links.LINK_MODELS).
LINK_CONFIGS = {"unit_disc": UnitDiscConfig, "sinr": SinrConfig, "a2g": AirToGroundConfig}


@dataclass
class EnvConfig:
    """Keyword arguments of ``UavSwarmEnv`` (``num_envs``, ``device``, ``seed`` come from
    ``collector`` and ``experiment``)."""

    n_uavs: int = 6
    n_landmarks: int = 2
    l_wave: float = 5.0
    # The link model (its schema: LINK_CONFIGS[link.name], chosen by the env/link group);
    # the paper's unit disc when built in Python.
    link: Any = MISSING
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
    w_capacity: float = 0.0
    capacity_rate: float = 1e8
    w_visit: float = 0.0
    w_delivery: float = 0.0
    delivery_rate: float = 0.0
    shared_reward: bool = False
    agent_id: bool = True
    time_feature: bool = False
    relay_slot_feature: bool = False
    dims: int = 2  # 3: in the air (altitude in [z_min, z_max], 7 actions; docs/three_d.md)
    z_min: float = 0.0
    z_max: float = 3.0
    normalize_observations: bool = False
    check_actions: bool = True


def _default_link(env: EnvConfig) -> None:
    """A config built in Python (not composed by Hydra, whose env group picks the link) gets
    the paper's unit disc."""
    if env.link is MISSING:
        env.link = UnitDiscConfig()


@dataclass
class CollectorConfig:
    """Rollout size per iteration: ``num_envs * steps_per_env`` frames."""

    num_envs: int = 256
    steps_per_env: int = 100
    # Start the training envs out of phase (UavSwarmEnv.stagger_starts: env i's first episode
    # begins at step i * max_steps // num_envs), so that a rollout shorter than an episode
    # holds every phase of it. False: every env starts at step 0 (the paper's).
    stagger: bool = False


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
    # 0 (auto): the cores this process may use (CPU affinity, cgroup quota), a multirun job's
    # share of them, less those other processes keep busy at the start; said in train.log
    # and reused by a resume (uav_marl.training.threads). N >= 1 pins it.
    torch_threads: int = 0
    checkpoint_every: int = 25
    eval_episodes: int = 8
    eval_seed: int = 12345
    # Every eval_every iterations a greedy evaluation on the eval seeds, logged under eval/
    # (the learning curves of uav-marl-report); 0: only the final one.
    eval_every: int = 0
    # Stop the run once a greedy evaluation of eval_every reaches this score (then the final
    # evaluation as usual): what a time-to-score search needs, no budget spent past the
    # level it measures. null: run every iteration. Needs eval_every > 0.
    stop_at_score: Optional[float] = None
    # Stop the run once its training time (time/elapsed_s: collection, updates and any warm
    # start; not the periodic evaluations) reaches this many seconds, then the final
    # checkpoint and evaluation as at the last iteration: a wall-clock budget (issue 19's 60
    # minutes: 3600) that a resumed run keeps counting from its checkpoint. null: no limit.
    time_budget_s: Optional[float] = None
    # A checkpoint (file or run directory) whose policy starts this new run (a fine-tuning):
    # its actor's weights, and its critic's where they fit; the optimizer, the iteration and
    # the budget start fresh. Of another swarm size only where the policy is size-free
    # (model.encoder=entity, model.slot_head none|pointer). One that was taught only starts a
    # run that is taught too. null: networks as initialised.
    init_policy: Optional[str] = None
    figures: bool = True
    gif: bool = True
    progress: bool = True
    # What uav-marl-train returns to a sweeper: a figure of the final greedy evaluation
    # (uav_marl.training.validate.OBJECTIVES); table2/*: under the paper's reward weights.
    objective: str = "table2/score"


@dataclass
class WarmStartConfig:
    """A warm start from a scripted teacher before the first PPO iteration
    (``uav_marl.training.teaching``; ``warm_start=relay``). ``teacher: null``
    (``warm_start=none``, the default) runs none. A run that used a teacher says so in its
    checkpoint, its ``eval_metrics.json`` and its report rows."""

    teacher: Optional[str] = None  # a scripted policy of uav_marl.training.teaching.TEACHERS
    # Keyword arguments of the teacher, e.g. {spacing: 0.98} for RelayPolicy's chain spacing
    # (the score's reference stays the default relay).
    teacher_kwargs: dict[str, Any] = field(default_factory=dict)
    teacher_frames: int = 102_400  # frames of the teacher's own rollouts (the first fit)
    rounds: int = 8  # DAgger rounds: roll out the student, the teacher labels its states, fit
    round_frames: int = 12_800  # frames of student rollouts per round
    critic_rounds: int = 2  # rounds at the end that fit the critic to the final student too
    steps: int = 300  # gradient steps of each fit (the first and every round)
    minibatch: int = 2048  # frames per gradient step
    lr: float = 7e-4
    critic_coeff: float = 1.0  # weight of the critic's squared error (normalised values)
    eval_episodes: int = 32  # greedy score of the student before PPO, on the eval seeds
    # A slot head (model.slot_head) fitted alone before the clone on states of fresh layouts
    # (training.teaching.fresh_states, a new layout for every state): slot_steps Adam steps at
    # slot_lr of slot_batch states each (0: none; the head then learns in the fits only).
    slot_steps: int = 0
    slot_batch: int = 256
    slot_lr: float = 3e-3
    # ... and states of fresh layouts in the head's term of every fit step (clone and rounds),
    # this many beside the minibatch's own (0: the labels' states only).
    slot_fit_fresh: int = 0
    # MAT's decoder inputs while it is fitted to the teacher: "teacher" (teacher forcing on
    # the teacher's earlier actions) or "student" (its own greedy earlier actions, the
    # inputs it acts on). Also the teacher term's in PPO. No effect on an MLP actor.
    clone_inputs: str = "teacher"
    # teacher=planner (expert iteration, training.teaching.expert_iteration): the seed of the
    # training layouts it plans (null: experiment.seed + 7919, the warm start's own stream;
    # never experiment.eval_seed), and the CEM iterations that improve the student's own
    # episodes each round (planner.init=policy; the first plans use planner.* as they are).
    layout_seed: Optional[int] = None
    round_iterations: int = 10
    round_confidence: float = 0.8  # planner.init_confidence of the rounds' improvement
    # teacher=planner: also score_best (against the yardstick of the eval episodes, planned
    # once and cached) in every round's evaluation.
    yardstick: bool = False


@dataclass
class CurriculumConfig:
    """Landmarks drawn within a range that grows to the task's ``env.limit``
    (``uav_marl.training.curriculum``; ``curriculum=linear``); the observation scale stays
    ``env.limit`` throughout. ``name: null`` (``curriculum=none``, the default): none."""

    name: Optional[str] = None  # linear | coverage | greedy
    start: float = 0.3  # the landmark range at the start, a fraction of env.limit
    # linear: the range reaches env.limit after this many iterations
    iterations: int = 500
    # coverage: the range grows by `step` (a fraction of env.limit) after every iteration
    # whose training episodes reach this mean coverage; greedy: after every greedy
    # evaluation at the current range whose `metric` reaches it
    threshold: float = 0.8
    step: float = 0.1
    # greedy: a greedy evaluation of `episodes` episodes at the current range every `every`
    # iterations, on its own seed (never experiment.eval_seed: the held-out seeds stay held
    # out), judged by `metric`: score (0 hovering, 1 the relay, both at that range) or a
    # report column (coverage_final, connected_rate, ...). Its seconds count as training.
    every: int = 10
    episodes: int = 32
    seed: int = 777
    metric: str = "coverage_final"


@dataclass
class Config:
    env: EnvConfig = field(default_factory=EnvConfig)
    # The algorithm (its schema: uav_marl.algorithms.ALGORITHMS[algo.name]) and the network
    # it builds (uav_marl.algorithms.MODELS[model.name]); MAT's when built in Python.
    algo: AlgorithmConfig = MISSING
    model: Any = MISSING
    collector: CollectorConfig = field(default_factory=CollectorConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)
    warm_start: WarmStartConfig = field(default_factory=WarmStartConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    # The planner's keys (conf/planner/cem.yaml), read by warm_start=planner.
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    # A checkpoint file, a run directory, or "auto": the newest unfinished run with the same
    # experiment name and overrides (uav_marl.training.resume.auto_resume).
    resume: Optional[str] = None
    compile: bool = False  # torch.compile the env step and MAT's teacher-forced pass

    def __post_init__(self):
        if self.algo is MISSING:
            self.algo = MATConfig()
        if self.model is MISSING:
            self.model = algorithm_config(self.algo.name).model_type()
        _default_link(self.env)


@dataclass
class EvalExperimentConfig:
    """``uav-marl-eval``'s ``experiment.*``: the keys it shares with training."""

    # 0 (auto): as training chooses (uav_marl.training.threads: the usable cores less those
    # other processes keep busy); N >= 1 pins it. Said on the console.
    torch_threads: int = 0


@dataclass
class PolicyChoice:
    """The keys that choose which policy flies the held-out episodes, shared by
    ``uav-marl-eval`` and ``uav-marl-netsim`` (``uav_marl.cli.evaluate.choose_policy``): a
    checkpoint (``checkpoint=``, on its own env plus ``overrides``) or a scripted policy
    (``policy=stay|random|relay|scout|planner``, on ``env`` or on a training preset's env,
    ``preset=``), on fixed seeds."""

    checkpoint: Optional[str] = None
    policy: Optional[str] = None
    env: EnvConfig = field(default_factory=EnvConfig)
    # A training preset (conf/experiment/) whose env a scripted policy is evaluated on
    # (preset=quick: the env of uav-marl-train experiment=quick); env.* still changes it.
    preset: Optional[str] = None
    planner: PlannerConfig = field(default_factory=PlannerConfig)  # policy=planner's keys
    overrides: dict[str, Any] = field(default_factory=dict)  # env keys to change
    episodes: int = 16
    seed: int = 12345
    device: str = "auto"
    figures: bool = True
    experiment: EvalExperimentConfig = field(default_factory=EvalExperimentConfig)

    def __post_init__(self):
        _default_link(self.env)


@dataclass
class EvalConfig(PolicyChoice):
    """``uav-marl-eval``: episodes of the policy :class:`PolicyChoice` names, scored."""

    # Also score against the best-known return of each episode (score_best: the best of
    # hovering, the relay and the planner with planner.*; cached, uav_marl.planning.yardstick).
    yardstick: bool = False
    sampled: bool = True  # also evaluate with sampled actions (checkpoints, random)
    gif: bool = True
    # checkpoint=: write eval_metrics.json and the figures beside the run, into
    # <run dir>/evaluations/seed<seed>_episodes<episodes>[_<overrides>] (false: Hydra's
    # outputs/eval/<date>/<time>; where it went is printed either way).
    write_to_run: bool = False


@dataclass
class NetsimConfig(NetsimOptions, PolicyChoice):
    """``uav-marl-netsim``: the episodes of a policy replayed in ns-3 (``uav_marl.netsim``).
    Which policy flies them is :class:`PolicyChoice`'s (``uav-marl-eval``'s choice), or
    ``episodes_file=`` replays the ``episodes.npz`` of an earlier replay without flying; the
    rest (:class:`~uav_marl.netsim.options.NetsimOptions`) is the stack, the traffic and the
    mapping of units and steps to metres and seconds."""

    episodes_file: Optional[str] = None  # an episodes.npz to replay instead of flying a policy
    # ns-3 worker processes (one simulator each); 0: the usable cores (uav_marl.cpus).
    workers: int = 0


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
    """``base_config`` and ``base_eval_config``; every algorithm's schema as
    ``algo/<name>_schema``, every model's as ``model/<name>_schema`` and every link model's as
    ``env/link/<name>_schema`` (the YAMLs of those groups start from them, so a key of another
    algorithm or link model is refused with Hydra's message)."""
    cs = ConfigStore.instance()
    cs.store(name="base_config", node=Config)
    cs.store(name="base_eval_config", node=EvalConfig)
    cs.store(name="base_netsim_config", node=NetsimConfig)
    for name, schema in ALGORITHMS.items():
        cs.store(group="algo", name=f"{name}_schema", node=schema)
    for name, schema in MODELS.items():
        cs.store(group="model", name=f"{name}_schema", node=schema)
    for name, schema in LINK_CONFIGS.items():
        cs.store(group="env/link", name=f"{name}_schema", node=schema)


def structured_config(container: dict) -> DictConfig:
    """``container`` (e.g. a checkpoint's ``config``) merged over the schemas of its algorithm,
    model and link model: keys added since it was written take their defaults (a checkpoint
    from before link models is the unit disc), and a key no schema has is refused."""
    algo = algorithm_config((container.get("algo") or {}).get("name", "mat"))
    model_name = (container.get("model") or {}).get("name")
    model = algo.model_type if model_name is None else model_config(model_name)
    env = EnvConfig(link=link_config((container.get("env") or {}).get("link") or {}))
    base = OmegaConf.structured(Config(env=env, algo=algo(), model=model()))
    return OmegaConf.merge(base, container)


def link_config(link) -> LinkConfig:
    """The schema instance of a link model's config: from its name or a mapping with one."""
    name = link if isinstance(link, str) else link.get("name", "unit_disc")
    if name not in LINK_CONFIGS:
        raise ValueError(f"env.link.name must be one of {sorted(LINK_CONFIGS)}, got {name!r}")
    return LINK_CONFIGS[name]()


def config_from_container(container: dict) -> Config:
    """:func:`structured_config` as a :class:`Config` object."""
    return OmegaConf.to_object(structured_config(container))
