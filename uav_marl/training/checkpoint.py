"""Resume and checkpoint I/O: the state of a training run, written atomically, read back.

:class:`TrainingState` is what a continuation reads (the loss module's state: policy,
critic and value normaliser; the optimiser; the iteration; the random generators), with
``state_dict()`` / ``load_state_dict()``; :func:`save_checkpoint` writes it atomically and
:func:`load_checkpoint` reads any format main has written.

Every checkpoint carries ``format_version``; :func:`load_checkpoint` upgrades every format main
has written to the current one, so a checkpoint of any earlier version loads, evaluates and
resumes (``tests/data/checkpoints`` holds one of each, with the commit that wrote it).

Format history:

- **1** (no ``format_version`` key): ``iteration``, ``transformer``, ``value_norm``,
  ``optimizer``, ``rng`` (``torch``, ``env``, ``cuda`` on GPU machines), ``config``,
  ``obs_dim``, and until commit 582e469 an unread ``run_dir``. Its ``config`` lacks the keys
  added since; each defaults to the behaviour of the code that wrote it, except
  ``algo.value_norm_beta``, which did not exist: the value normaliser then decayed with
  ``PopArtValueNorm``'s default 0.99999.
- **2**: ``format_version: 2``; ``config`` spells out ``algo.value_norm_beta``.
- **3**: one loop for every algorithm: ``loss`` (the loss module's ``state_dict``: policy,
  critic, value normaliser) replaces ``transformer`` and ``value_norm``; ``config`` has
  ``algo.name`` ``mat`` (was ``ppo``) and the model's ``name``; ``rng`` may hold
  ``agent_order`` (the random decoding order's generator); ``carried`` (the env's swarms and
  the collector's next TensorDict: exact resume) is there for checkpoints written by
  training, absent in upgraded ones (a resume then starts fresh episodes). Since the warm
  start (same format, optional keys): ``warm_start`` (the summary of a warm start from a
  scripted teacher, None for a run without one), ``warm_start_frames`` and ``elapsed_s``
  (the training's seconds so far), ``stateful`` (the curriculum's stage); a file without
  them reads as an untaught run at 0 s.
- **4**: holds only tensors and plain containers (``carried["next"]`` is the collector's
  TensorDict as a nested ``dict`` of tensors), so :func:`load_checkpoint` reads it with
  ``torch.load(..., weights_only=True)``: a checkpoint cannot run code when it is opened.

Safe loading: every file is read with PyTorch's restricted unpickler (``weights_only=True``),
which builds tensors and plain containers and nothing else; a file holding any other object
(a crafted pickle, or a format-3 checkpoint written by training: its carried TensorDict) is
refused with a message naming it. Formats 1 and 2 hold plain data and load as they are; a
format-3 file is converted once, explicitly, with ``uav-marl-upgrade-checkpoint FILE``
(:func:`upgrade_checkpoint_file`), which reads it with the restricted unpickler too, allowing
only TensorDict's own reconstruction (:data:`FORMAT_3_GLOBALS`), never the unsafe one.
"""

from __future__ import annotations

import os
import pickle
import re
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO, Protocol, runtime_checkable

import torch
import torchrl
from omegaconf import OmegaConf
from tensordict import TensorDict, TensorDictBase
from tensordict._reductions import _make_td
from tensordict.nn import TensorDictModuleBase

from uav_marl.builders import env_keywords, make_loss
from uav_marl.checks import check_range
from uav_marl.config import Config, config_from_container, structured_config
from uav_marl.envs import UavSwarmEnv
from uav_marl.envs.dynamics import action_directions
from uav_marl.training.teaching import teacher_spacing

CHECKPOINT_NAME = "checkpoint.pt"
FORMAT_VERSION = 4
# Keys of each format; a file without them is not a uav-marl checkpoint.
REQUIRED_KEYS = {
    1: ("iteration", "transformer", "value_norm", "optimizer", "rng", "config", "obs_dim"),
    2: ("iteration", "transformer", "value_norm", "optimizer", "rng", "config", "obs_dim"),
    3: ("iteration", "loss", "optimizer", "rng", "config", "obs_dim"),
    4: ("iteration", "loss", "optimizer", "rng", "config", "obs_dim"),
}
# The only objects beyond tensors and plain containers that main ever wrote (format 3's
# carried TensorDict): what uav-marl-upgrade-checkpoint lets the restricted unpickler build.
# ``_make_td(cls, state)`` makes an instance of an allowed class and sets its state: data only.
FORMAT_3_GLOBALS = (_make_td, TensorDict)


@runtime_checkable
class CarriesGenerator(Protocol):
    """A part of the training env with a random generator of its own (an env transform such as
    the random decoding order an algorithm asks for): :class:`TrainingState` saves its state
    under ``rng[<rng_key>]`` and restores it, so a resumed run draws what the run would have
    drawn. Nothing else of it is known to the checkpoint."""

    rng_key: str

    def get_rng_state(self) -> torch.Tensor | None: ...

    def set_rng_state(self, state: torch.Tensor, device: torch.device | str = "cpu") -> None: ...


def write_atomically(path: str | Path, write: Callable[[BinaryIO], None]) -> Path:
    """``write(f)`` into a temporary file in ``path``'s folder, flushed to disk, then renamed
    over ``path``: an interrupted write never leaves a truncated file, and the previous one
    survives a failed write."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def save_checkpoint(path: str | Path, state: dict[str, Any]) -> Path:
    """Write ``state`` (a :meth:`TrainingState.state_dict`, stamped with ``format_version``)
    to ``path`` with :func:`write_atomically`, so an interrupted save never leaves a truncated
    checkpoint behind."""
    state = {"format_version": FORMAT_VERSION, **state}
    return write_atomically(path, lambda f: torch.save(state, f))


def resolve_checkpoint(path: str | Path) -> Path:
    """A checkpoint file, or a run directory holding ``checkpoints/checkpoint.pt``."""
    path = Path(path).expanduser()
    candidates = [path, path / "checkpoints" / CHECKPOINT_NAME, path / CHECKPOINT_NAME]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(
        f"no checkpoint at {str(path)!r} (looked for a file, or "
        f"<run_dir>/checkpoints/{CHECKPOINT_NAME})"
    )


def upgrade_checkpoint(checkpoint: dict[str, Any], source: str = "checkpoint") -> dict[str, Any]:
    """``checkpoint`` of any format (see the module's history) in the current format; raises a
    ``ValueError`` naming ``source`` for a file that is not a checkpoint or is newer than this
    code."""
    if not isinstance(checkpoint, dict):
        raise ValueError(f"{source} is not a uav-marl checkpoint: it holds a {type(checkpoint)}")
    version = checkpoint.get("format_version", 1)
    if not isinstance(version, int) or not 1 <= version <= FORMAT_VERSION:
        raise ValueError(
            f"{source} has format_version {version!r}; this uav-marl reads 1..{FORMAT_VERSION} "
            "(a newer version wrote it: upgrade uav-marl)"
        )
    missing = [k for k in REQUIRED_KEYS[version] if k not in checkpoint]
    if missing:
        raise ValueError(f"{source} is not a uav-marl checkpoint: no {', '.join(missing)}")
    checkpoint = dict(checkpoint)
    config = {
        key: dict(value) if isinstance(value, dict) else value
        for key, value in checkpoint["config"].items()
    }
    if version == 1:
        checkpoint.pop("run_dir", None)
        config["algo"].setdefault("value_norm_beta", 0.99999)
    if version <= 3 and isinstance((checkpoint.get("carried") or {}).get("next"), TensorDictBase):
        # Format 3's carried TensorDict (read by uav-marl-upgrade-checkpoint) as plain data.
        carried = checkpoint["carried"]
        checkpoint["carried"] = {**carried, "next": carried["next"].to_dict()}
    if version <= 2:  # MAT alone, its transformer and value normaliser saved apart
        config["algo"]["name"] = "mat"
        config["model"] = {**config.get("model", {}), "name": "mat"}
        transformer = checkpoint.pop("transformer")
        value_norm = checkpoint.pop("value_norm") or {}
        checkpoint["loss"] = {
            **{f"actor_network.transformer.{k}": v for k, v in transformer.items()},
            **{f"critic_network.transformer.{k}": v for k, v in transformer.items()},
            **{f"critic_network.value_norm.{k}": v for k, v in value_norm.items()},
        }
    checkpoint["config"] = config
    checkpoint["format_version"] = FORMAT_VERSION
    return checkpoint


def load_loss_state(loss: torch.nn.Module, state: dict[str, torch.Tensor], source: str) -> None:
    """Load a checkpoint's ``loss`` state into ``loss``. The loss's own hyperparameter buffers
    (``entropy_coeff``, ``clip_epsilon``, ...: set from the config) may be absent, as in an
    upgraded format-1/2 checkpoint; every network and value-normaliser entry must be there."""
    try:
        result = loss.load_state_dict(state, strict=False)
    except RuntimeError as err:  # a tensor of another shape: another swarm or model size
        raise ValueError(f"{source} does not fit this algorithm's networks: {err}") from err
    networks = [k for k in result.missing_keys if "network" in k or "value_norm" in k]
    if networks or result.unexpected_keys:
        raise ValueError(
            f"{source} does not fit this algorithm's networks: missing {networks[:5]}, "
            f"unexpected {result.unexpected_keys[:5]}"
        )


def read_checkpoint_file(
    file: str | Path,
    map_location: str | torch.device = "cpu",
    allowed: tuple = (),
    mmap: bool = False,
) -> Any:
    """``torch.load`` with the restricted unpickler (``weights_only=True``): tensors and plain
    containers, plus the ``allowed`` globals, and nothing else. A file holding anything else
    is refused with a ``ValueError`` naming it (its objects are never built, so a crafted
    pickle runs no code); one that cannot be read at all (truncated, not a torch file) too."""
    file = Path(file)
    try:
        with torch.serialization.safe_globals(list(allowed)):
            return torch.load(file, map_location=map_location, weights_only=True, mmap=mmap)
    except pickle.UnpicklingError as err:
        found = re.search(r"GLOBAL ([\w.]+)", str(err))
        reason = (
            f"it asks for {found.group(1)}"
            if found
            else "an object the restricted unpickler refuses"
        )
        raise ValueError(
            f"refusing to load checkpoint {str(file)!r}: it holds objects other than tensors and "
            f"plain containers ({reason}), and unpickling those could run code. A checkpoint "
            "that uav-marl's training wrote before format 4 (its collector state is a "
            f"TensorDict) is converted once with `uav-marl-upgrade-checkpoint {file}`; do not "
            "load a file from elsewhere unless you trust where it came from."
        ) from None
    except Exception as err:  # truncated, not a torch file
        raise ValueError(
            f"cannot read checkpoint {str(file)!r}: {type(err).__name__}: {err}"
        ) from err


def load_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """Load a checkpoint written by :func:`save_checkpoint` (file or run directory) safely
    (:func:`read_checkpoint_file`), in the current format whatever format wrote it
    (:func:`upgrade_checkpoint`; a format-3 file written by training must be converted first,
    :func:`upgrade_checkpoint_file`)."""
    file = resolve_checkpoint(path)
    checkpoint = read_checkpoint_file(file, map_location)
    return upgrade_checkpoint(checkpoint, source=f"checkpoint {str(file)!r}")


def upgrade_checkpoint_file(path: str | Path, out: str | Path | None = None) -> Path:
    """Rewrite a checkpoint of any format main has written in the current, safe one
    (``uav-marl-upgrade-checkpoint``). It is read with the restricted unpickler, allowing only
    :data:`FORMAT_3_GLOBALS` (a crafted file is refused as by :func:`load_checkpoint`), and
    written atomically to ``out`` (default: in place, the original kept as ``<file>.bak``).

    Returns:
        The file written.
    """
    file = resolve_checkpoint(path)
    checkpoint = read_checkpoint_file(file, allowed=FORMAT_3_GLOBALS)
    checkpoint = upgrade_checkpoint(checkpoint, source=f"checkpoint {str(file)!r}")
    target = file if out is None else Path(out)
    if out is None:
        backup = file.with_name(file.name + ".bak")
        backup.write_bytes(file.read_bytes())
    return save_checkpoint(target, checkpoint)


def load_policy(
    checkpoint: dict,
    device: torch.device,
    n_uavs: int | None = None,
    n_landmarks: int | None = None,
) -> tuple[TensorDictModuleBase, Config]:
    """The policy of a checkpoint (any algorithm; ``loss.actor_network``, in eval mode: it acts
    on the env's TensorDicts, greedily under TorchRL's deterministic exploration type) and the
    run's training config. ``checkpoint`` is what :func:`load_checkpoint` returns (one of an
    earlier format is upgraded here too).

    ``n_uavs``, ``n_landmarks``: run the same weights on a swarm of another size (the config
    returned says it: ``env.n_uavs``, ``env.n_landmarks``); only a policy with no weight tied to
    them can (:func:`check_size_free`), and only its actor is loaded (a centralised critic
    reads every UAV)."""
    checkpoint = upgrade_checkpoint(checkpoint)
    cfg = config_from_container(checkpoint["config"])
    obs_dim = checkpoint["obs_dim"]
    resized = resize_swarm(cfg, n_uavs, n_landmarks)
    swarm = None  # a slot head in the air rebuilds slots with the swarm's relay's geometry
    if resized or (cfg.env.dims == 3 and cfg.model.slot_head != "none"):
        swarm = UavSwarmEnv(num_envs=1, device="cpu", seed=0, **env_keywords(cfg.env))
        obs_dim = swarm.obs_dim
    loss = build_loss(cfg, obs_dim, device, swarm)
    if resized:
        load_actor_state(loss, checkpoint["loss"], "checkpoint")
    else:
        load_loss_state(loss, checkpoint["loss"], "checkpoint")
    policy = loss.actor_network
    policy.eval()
    return policy, cfg


def build_loss(cfg: Config, obs_dim: int, device, swarm: UavSwarmEnv | None = None):
    """The loss module (policy and critic) a run of ``cfg`` builds for observations of
    ``obs_dim`` features, without its env (``swarm``: the one an air slot head reads)."""
    return make_loss(
        cfg.algo,
        cfg.model,
        obs_dim=obs_dim,
        n_agents=cfg.env.n_uavs,
        device=device,
        n_actions=len(action_directions(cfg.env.dims)),
        n_landmarks=cfg.env.n_landmarks,
        dims=cfg.env.dims,
        swarm=swarm,
        agent_id=cfg.env.agent_id,
        relay_spacing=teacher_spacing(cfg),
    )


def check_size_free(cfg: Config, source: str = "checkpoint") -> None:
    """A policy runs on a swarm of another size only where no weight of its actor is tied to
    ``n`` or ``m``: it reads the observation through the entity encoder (``model.encoder=
    entity``), with no slot head or the pointer head of a fixed longest chain
    (``model.slot_head=pointer``, ``model.slot_max_chain`` set). A ``ValueError`` naming
    ``source`` and the keys otherwise."""
    model = cfg.model
    why = []
    if model.encoder != "entity":
        why.append(f"model.encoder={model.encoder} (the flat observation's width is n's and m's)")
    if model.slot_head not in ("none", "pointer"):
        why.append(f"model.slot_head={model.slot_head} (its classes and inputs are m's and n's)")
    elif model.slot_head == "pointer" and model.slot_max_chain is None:
        why.append("model.slot_max_chain=null (the pointer head's fractions follow n)")
    if why:
        raise ValueError(
            f"{source}'s policy is tied to its swarm (n={cfg.env.n_uavs}, m="
            f"{cfg.env.n_landmarks}): {'; '.join(why)}. A policy that runs on another swarm "
            "reads the observation through model.encoder=entity, with model.slot_head=none or "
            "model.slot_head=pointer and model.slot_max_chain set"
        )


def resize_swarm(cfg: Config, n_uavs: int | None, n_landmarks: int | None) -> bool:
    """Set ``cfg.env``'s swarm to ``n_uavs`` UAVs and ``n_landmarks`` landmarks (None: as it
    is); whether that changed it (then the policy must be size-free: :func:`check_size_free`)."""
    size = (cfg.env.n_uavs, cfg.env.n_landmarks)
    new = (
        size[0] if n_uavs is None else int(n_uavs),
        size[1] if n_landmarks is None else int(n_landmarks),
    )
    if new == size:
        return False
    check_range("n_uavs", new[0], 1, integer=True)
    check_range("n_landmarks", new[1], 1, integer=True)
    check_size_free(cfg)
    cfg.env.n_uavs, cfg.env.n_landmarks = new
    return True


def start_from_policy(loss: torch.nn.Module, cfg: Config, source: str) -> dict[str, Any]:
    """``experiment.init_policy``: load the policy of the checkpoint at ``source`` (a file or
    a run directory) into a new run's ``loss`` (its critic too where it fits); returns what
    was loaded, for ``train.log``. Another swarm size needs a size-free policy
    (:func:`check_size_free`); one that learned from a teacher (or observed the relay's slots)
    starts only a run that does too, so that the new run's label says it."""
    checkpoint = upgrade_checkpoint(load_checkpoint(source), source)
    saved = config_from_container(checkpoint["config"])
    taught = saved.warm_start.teacher is not None
    if taught and cfg.warm_start.teacher is None:
        raise ValueError(
            f"experiment.init_policy={source!r} was taught by the {saved.warm_start.teacher}: a "
            "run that starts from it is taught too, so it needs warm_start.teacher set (e.g. "
            "warm_start=relay warm_start.teacher_frames=0 warm_start.rounds=0 for PPO with the "
            "teacher's terms), never a pure-RL label"
        )
    if saved.env.relay_slot_feature != cfg.env.relay_slot_feature:
        raise ValueError(
            f"experiment.init_policy={source!r} has env.relay_slot_feature="
            f"{saved.env.relay_slot_feature}, this run {cfg.env.relay_slot_feature}: choose one"
        )
    if (saved.env.n_uavs, saved.env.n_landmarks) != (cfg.env.n_uavs, cfg.env.n_landmarks):
        check_size_free(saved, f"experiment.init_policy={source!r}")
    critic = load_actor_state(loss, checkpoint["loss"], f"experiment.init_policy={source!r}", True)
    return {
        "source": str(source),
        "iteration": checkpoint["iteration"],
        "swarm": (saved.env.n_uavs, saved.env.n_landmarks),
        "critic": critic,
        "teacher": saved.warm_start.teacher,
    }


def load_actor_state(
    loss: torch.nn.Module, state: dict[str, torch.Tensor], source: str, critic: bool = False
) -> bool:
    """Load the policy's entries (``actor_network.*``) of a checkpoint's ``loss`` state into
    ``loss``, every one of them; with ``critic`` the critic's too where all of them fit (same
    shapes), else the critic stays as built. Returns whether the critic was loaded."""
    actor = {k: v for k, v in state.items() if k.startswith("actor_network.")}
    try:
        result = loss.load_state_dict(actor, strict=False)
    except RuntimeError as err:
        raise ValueError(f"{source}'s policy does not fit this policy's networks: {err}") from err
    missing = [k for k in result.missing_keys if k.startswith("actor_network.")]
    if missing or result.unexpected_keys:
        raise ValueError(
            f"{source}'s policy does not fit this policy's networks: missing {missing[:5]}, "
            f"unexpected {result.unexpected_keys[:5]}"
        )
    if not critic:
        return False
    own = loss.state_dict()
    rest = {k: v for k, v in state.items() if k.startswith("critic_network.")}
    mine = {k for k in own if k.startswith("critic_network.")}
    if set(rest) != mine or any(own[k].shape != v.shape for k, v in rest.items()):
        return False
    loss.load_state_dict(rest, strict=False)
    return True


def check_resumable(cfg: Config, checkpoint: dict[str, Any], source: str = "checkpoint") -> None:
    """A checkpoint's networks only fit the same algorithm, swarm, observation and model sizes
    (its algorithm's ``network_keys``): a ``ValueError`` naming ``source`` lists every key that
    differs."""
    saved, now = structured_config(checkpoint["config"]), OmegaConf.structured(cfg)
    if saved.algo.name != cfg.algo.name:
        raise ValueError(
            f"cannot resume {source}, a run of algo={saved.algo.name}, with algo={cfg.algo.name}"
        )
    keys = [f"env.{k}" for k in ("n_uavs", "n_landmarks", "agent_id", "normalize_observations")]
    keys += [k if k.startswith("model.") else f"algo.{k}" for k in cfg.algo.network_keys]
    # A slot head's or an entity encoder's sizes shape no network while it is off on both sides.
    off = {"model.slot_head": ("none", "model.slot_"), "model.encoder": ("flat", "model.entity_")}
    for switch, (none, sizes) in off.items():
        if OmegaConf.select(saved, switch, default=none) == none == OmegaConf.select(now, switch):
            keys = [k for k in keys if not k.startswith(sizes)]
    changed = [
        f"{key}: {OmegaConf.select(saved, key)!r} in the checkpoint, "
        f"{OmegaConf.select(now, key)!r} now"
        for key in keys
        if OmegaConf.select(saved, key) != OmegaConf.select(now, key)
    ]
    if changed:
        raise ValueError(f"cannot resume {source} with a different network: " + "; ".join(changed))


def collector_carrier(collector) -> TensorDictBase | None:
    """The TensorDict a TorchRL ``Collector`` steps next (what exact resume saves), or None
    without a collector or once it is shut down.

    TorchRL 0.14.1 keeps it in the private ``Collector._carrier`` (made by ``_make_carrier``,
    deleted by ``shutdown``), with no public accessor; this is the one place that reads it. A
    TorchRL that renamed it fails here with a ``RuntimeError`` naming its version, not with a
    resume that silently starts fresh episodes.
    """
    if collector is None:
        return None
    carrier = getattr(collector, "_carrier", None)
    if carrier is not None:
        return carrier
    if not hasattr(type(collector), "_make_carrier"):
        raise RuntimeError(
            f"{type(collector).__name__} (torchrl {torchrl.__version__}) has no _carrier / "
            "_make_carrier: uav-marl reads the TensorDict a collector steps next from there "
            "(torchrl 0.14.1) to resume a run exactly; install torchrl 0.14.x, or tell us at "
            "the issue tracker which attribute holds it now"
        )
    return None  # shut down: TorchRL deleted it


def run_dir_of(checkpoint_file: Path) -> Path:
    """The run directory a checkpoint file belongs to (``<run>/checkpoints/checkpoint.pt``)."""
    folder = checkpoint_file.parent
    return folder.parent if folder.name == "checkpoints" else folder


class TrainingState:
    """Everything a continuation of a run reads, as one object.

    ``state_dict()`` holds the loss module's state (policy, critic, value normaliser: every
    algorithm alike), the optimiser's, the iteration, the config, the observation width, the
    random generators (torch's, the env's, and those of the env transforms that carry one,
    :class:`CarriesGenerator`, e.g. MAT's random decoding order)
    and, with a ``collector``, the carried state: the env's swarms between two steps and the
    TensorDict the collector steps next (even when episodes end on an iteration boundary, the
    next episode's landmarks are already drawn there). ``load_state_dict()`` puts them back, so
    a run resumed from iteration k draws from iteration k + 1 on what the uninterrupted run
    draws (bit for bit on a CPU).

    Args:
        loss: the algorithm's loss module.
        optimizer: over ``loss.parameters()``.
        env: the training env (``TransformedEnv`` over ``UavSwarmEnv``).
        cfg: the run's config (saved, and checked against on resume).
        collector: the training collector (its next TensorDict is saved), or None.
        iteration: iterations done.
    """

    def __init__(self, loss, optimizer, env, cfg: Config, collector=None, iteration: int = 0):
        self.loss, self.optimizer, self.env, self.cfg = loss, optimizer, env, cfg
        self.collector = collector
        self.iteration = iteration
        # How the run was taught and what it cost: the warm start's summary (None: none),
        # its env frames, and the training's seconds so far (warm start included).
        self.warm_start: dict | None = None
        self.warm_start_frames = 0
        self.elapsed_s = 0.0
        # The greedy score at which the run stopped at experiment.stop_at_score (None: it
        # did not, or it was resumed since): resume=auto does not continue such a run.
        self.stopped_at_score: float | None = None
        # Further parts of a run with a state of their own (``state_dict`` /
        # ``load_state_dict``), saved under ``stateful`` by name: the curriculum.
        self.stateful: dict[str, Any] = {}

    def _generators(self) -> list[CarriesGenerator]:
        """The env transforms with a generator of their own."""
        return [t for t in getattr(self.env, "transform", []) if isinstance(t, CarriesGenerator)]

    def state_dict(self) -> dict[str, Any]:
        rng = {"torch": torch.get_rng_state(), "env": self.env.base_env.rng.get_state()}
        for part in self._generators():
            if part.get_rng_state() is not None:
                rng[part.rng_key] = part.get_rng_state()
        if torch.cuda.is_available():
            rng["cuda"] = torch.cuda.get_rng_state_all()
        state = {  # save_checkpoint stamps the format_version
            "iteration": self.iteration,
            "loss": self.loss.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "rng": rng,
            "config": OmegaConf.to_container(OmegaConf.structured(self.cfg)),
            "obs_dim": self.env.base_env.obs_dim,
            "warm_start": self.warm_start,
            "warm_start_frames": self.warm_start_frames,
            "elapsed_s": self.elapsed_s,
            "stopped_at_score": self.stopped_at_score,
            "stateful": {name: part.state_dict() for name, part in self.stateful.items()},
        }
        carrier = collector_carrier(self.collector)
        if carrier is not None:  # plain data: a nested dict of tensors (format 4)
            carried = {"env": self.env.base_env.carried_state(), "next": carrier.to_dict()}
            state["carried"] = carried
        return state

    def load_state_dict(self, state: dict[str, Any], source: str = "checkpoint") -> None:
        """Restore a :meth:`state_dict`; call it after the collector is built (building it
        resets the env, which draws from the generators restored here)."""
        load_loss_state(self.loss, state["loss"], source)
        # The moments come from the checkpoint, the hyperparameters (lr, eps) from this run's
        # config: a run resumed with another algo.lr uses it.
        settings = [
            {k: v for k, v in g.items() if k != "params"} for g in self.optimizer.param_groups
        ]
        saved_groups = len(state["optimizer"]["param_groups"])
        if saved_groups != len(settings):
            raise ValueError(
                f"{source}: its optimiser has {saved_groups} parameter group(s), this run's "
                f"{len(settings)}: resume with the algo.block_lr_scale it was trained with "
                "(1 gives one group, any other value two)"
            )
        self.optimizer.load_state_dict(state["optimizer"])
        for group, own in zip(self.optimizer.param_groups, settings, strict=True):
            group.update(own)
        carried = state.get("carried")
        carrier = collector_carrier(self.collector)
        if carried is not None and carrier is not None:
            self.env.base_env.load_carried_state(carried["env"])
            carrier.update(carried["next"])
        rng = state["rng"]
        self.env.base_env.rng.set_state(rng["env"])
        for part in self._generators():
            if part.rng_key in rng:
                part.set_rng_state(rng[part.rng_key], self.env.device)
        if "cuda" in rng and torch.cuda.is_available():
            torch.cuda.set_rng_state_all(rng["cuda"])
        torch.set_rng_state(rng["torch"])
        self.iteration = state["iteration"]
        self.warm_start = state.get("warm_start")
        self.warm_start_frames = state.get("warm_start_frames", 0)
        self.elapsed_s = state.get("elapsed_s", 0.0)
        self.stopped_at_score = state.get("stopped_at_score")
        for name, saved in state.get("stateful", {}).items():
            if name in self.stateful:
                self.stateful[name].load_state_dict(saved)

    def save(self, path: str | Path) -> Path:
        return save_checkpoint(path, self.state_dict())
