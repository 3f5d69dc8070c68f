"""Train an algorithm on the UAV swarm: ``uav-marl-train`` / ``python -m uav_marl.train``.

Hydra app over ``conf/`` (groups ``env``, ``algo``, ``model``, ``collector``, ``logger``,
``experiment``), e.g. ``uav-marl-train experiment=paper env.n_uavs=8 env.w_connectivity=20``,
``uav-marl-train algo=mappo`` (``mat``, the default, ``mappo``, ``ippo``:
``uav_marl.algorithms``) or a sweep ``uav-marl-train -m env.l_wave=4,5,6``. :func:`train`
reads top to bottom and is the same for every algorithm: build env, loss (policy and critic
inside), optimiser, collector; per iteration collect, :func:`ppo_update` (advantage, epochs x
minibatches of loss -> gradient -> clip -> step), log, checkpoint; at the end evaluate and draw
the figures. Everything lands in the Hydra run directory:

- ``logs/``: TorchRL logger output (CSV by default: ``logs/scalars/<name>.csv``);
- ``checkpoints/checkpoint.pt``: a :class:`~uav_marl.checkpoint.TrainingState`, written
  atomically every ``checkpoint_every`` iterations, at the end and on Ctrl-C;
  ``resume=<run_dir or file>`` continues it (same run directory);
- ``fig4_episode_reward.png``, ``fig5_individual_rewards.png``, ``fig6_snapshots.png``,
  ``episode.gif``, ``eval_metrics.json``.
"""

from __future__ import annotations

import atexit
import hashlib
import importlib.util
import json
import logging
import os
import re
import shutil
import signal
import sys
import threading
import time
import warnings
from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, SamplerWithoutReplacement, TensorDictReplayBuffer
from torchrl.record.loggers import TensorboardLogger, get_logger
from tqdm.auto import tqdm

from uav_marl.algorithms import AlgorithmConfig
from uav_marl.builders import make_env, make_loss, resolve_device
from uav_marl.checkpoint import (
    CHECKPOINT_NAME,
    TrainingState,
    check_resumable,
    find_unfinished_run,
    load_checkpoint,
    resolve_checkpoint,
    run_dir_of,
    write_atomically,
)
from uav_marl.checks import check_range
from uav_marl.config import CONF_DIR, Config, register_configs
from uav_marl.curriculum import Curriculum
from uav_marl.evaluate import (
    episode_metrics,
    normalised_score,
    reference_metrics,
    run_episodes,
    teaching_record,
    write_evaluation,
)
from uav_marl.objectives import (
    ChunkedGradient,
    TeacherRegularisedLoss,
    default_chunk_frames,
    default_workers,
)
from uav_marl.time_to_score import OBJECTIVES as TIME_OBJECTIVES
from uav_marl.time_to_score import censored, time_to_score
from uav_marl.warm_start import (
    TeacherLabels,
    check_warm_start,
    summary_scalars,
    teacher_coeff_at,
    warm_start,
)

LOGGER_BACKENDS = ("csv", "tensorboard", "wandb")
# What uav-marl-train returns to a sweeper (experiment.objective): figures of the final
# greedy evaluation; table2/* are measured with the paper's reward weights whatever the run's;
# <seconds|frames>_to_score_<0.5|1.0>: the run's time-to-score (lower is better,
# uav_marl.time_to_score).
OBJECTIVES = (
    "table2/score",
    "table2/coverage_final",
    "table2/team_return_mean",
    "score",
    "coverage_final",
    "team_return_mean",
    "episode_reward_mean",
    *TIME_OBJECTIVES,
)
log = logging.getLogger("uav_marl.train")


def validate(cfg: Config) -> None:
    """Range checks for the keys no constructor sees (the others are checked where used)."""
    for name, value, minimum in (
        ("collector.num_envs", cfg.collector.num_envs, 1),
        ("collector.steps_per_env", cfg.collector.steps_per_env, 1),
        ("experiment.iterations", cfg.experiment.iterations, 1),
        ("experiment.checkpoint_every", cfg.experiment.checkpoint_every, 1),
        ("experiment.eval_episodes", cfg.experiment.eval_episodes, 0),
        ("experiment.eval_every", cfg.experiment.eval_every, 0),
        ("experiment.torch_threads", cfg.experiment.torch_threads, 0),
        ("algo.epochs", cfg.algo.epochs, 1),
        ("algo.minibatches", cfg.algo.minibatches, 1),
        ("algo.gradient_workers", cfg.algo.gradient_workers, 0),
    ):
        check_range(name, value, minimum, integer=True)
    if cfg.experiment.eval_every and not cfg.experiment.eval_episodes:
        raise ValueError(
            "experiment.eval_every needs experiment.eval_episodes >= 1 (the episodes of each "
            f"evaluation), got eval_episodes=0 with eval_every={cfg.experiment.eval_every}"
        )
    chunk = cfg.algo.chunk_frames
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 0):
        raise ValueError(
            f"algo.chunk_frames must be null (the device's default) or an integer >= 0, "
            f"got {chunk!r}"
        )
    frames = cfg.collector.num_envs * cfg.collector.steps_per_env
    if frames % cfg.algo.minibatches:
        raise ValueError(
            f"algo.minibatches ({cfg.algo.minibatches}) must divide the frames per iteration "
            f"(collector.num_envs * collector.steps_per_env = {frames})"
        )
    for name in ("lr", "adam_eps", "max_grad_norm"):
        check_range(f"algo.{name}", getattr(cfg.algo, name), 0, low_open=True)
    if cfg.experiment.objective not in OBJECTIVES:
        raise ValueError(
            f"experiment.objective must be one of {OBJECTIVES}, got {cfg.experiment.objective!r}"
        )
    check_warm_start(cfg)
    Curriculum.check(cfg.curriculum)
    if cfg.logger.backend not in LOGGER_BACKENDS:
        raise ValueError(
            f"logger.backend must be one of {LOGGER_BACKENDS}, got {cfg.logger.backend!r}"
        )


def make_loggers(cfg: Config, run_dir: Path, resumed_at: int | None = None) -> list:
    """TorchRL loggers writing under ``run_dir/logs``: always CSV (the figures read it), plus
    TensorBoard or Weights & Biases when ``logger.backend`` asks for one.

    ``resumed_at``: the checkpoint's iteration when the run resumes. Whatever a killed process
    logged after it is dropped, so every iteration appears once: CSV rows with a later step
    are deleted (:func:`drop_rows_after`), TensorBoard purges its later events
    (``purge_step``), and W&B continues the same run (its id derives from the run directory).
    """
    if resumed_at is not None:
        for csv_file in (run_dir / "logs").rglob("*.csv"):
            drop_rows_after(csv_file, resumed_at)
    loggers = [get_logger("csv", logger_name=str(run_dir), experiment_name="logs")]
    backend = cfg.logger.backend
    if backend == "csv":
        return loggers
    if importlib.util.find_spec(backend) is None:  # the package is named like the backend
        raise ValueError(
            f"logger.backend={backend} needs the {backend} package: "
            f"pip install 'uav-marl[{backend}]'"
        )
    if backend == "tensorboard":
        purge = None if resumed_at is None else resumed_at + 1
        loggers.append(PurgingTensorboardLogger("tensorboard", str(run_dir / "logs"), purge))
        return loggers
    run_id = "uav-marl-" + hashlib.sha1(str(run_dir.resolve()).encode()).hexdigest()[:16]
    offline = cfg.logger.wandb_mode != "online"
    kwargs = {"project": cfg.logger.project, "offline": offline, "id": run_id}
    loggers.append(
        get_logger(
            "wandb", logger_name=str(run_dir / "logs"), experiment_name="wandb", wandb_kwargs=kwargs
        )
    )
    return loggers


def drop_rows_after(csv_file: Path, iteration: int) -> None:
    """Keep the ``step,value`` rows of a TorchRL CSV log up to ``iteration`` (and no line cut
    short by a kill), rewritten atomically."""
    kept = []
    for line in csv_file.read_text().splitlines():
        step, _, value = line.partition(",")
        if step.isdigit() and value and int(step) <= iteration:
            kept.append(line + "\n")
    write_atomically(csv_file, lambda f: f.write("".join(kept).encode()))


class PurgingTensorboardLogger(TensorboardLogger):
    """TorchRL's ``TensorboardLogger`` with the ``purge_step`` of ``SummaryWriter``: on resume,
    events at and after it (written by the process that was killed) are hidden, and the step
    axis continues."""

    def __init__(self, exp_name: str, log_dir: str, purge_step: int | None = None):
        self.purge_step = purge_step
        super().__init__(exp_name=exp_name, log_dir=log_dir)

    def _create_experiment(self):
        from torch.utils.tensorboard import SummaryWriter

        log_dir = os.path.join(self.log_dir, self.exp_name)
        return SummaryWriter(log_dir=log_dir, purge_step=self.purge_step)


def flat_hparams(cfg: Config) -> dict[str, int | float | str | bool]:
    """The config as ``{"env.l_wave": 5.0, ...}`` (TensorBoard takes scalars only)."""
    flat: dict[str, int | float | str | bool] = {}

    def walk(prefix: str, node: dict) -> None:
        for key, value in node.items():
            if isinstance(value, dict):
                walk(f"{prefix}{key}.", value)
            else:
                flat[prefix + key] = (
                    value if isinstance(value, int | float | str | bool) else str(value)
                )

    walk("", OmegaConf.to_container(OmegaConf.structured(cfg)))
    return flat


def reference_returns(cfg: Config, device) -> dict[str, float]:
    """Team returns of the scripted references on the evaluation seeds (the score's 0 and 1),
    computed once for :func:`periodic_evaluation`."""
    with torch.random.fork_rng(devices=[]):
        refs = reference_metrics(
            cfg, episodes=cfg.experiment.eval_episodes, seed=cfg.experiment.eval_seed, device=device
        )
    return {name: ref["team_return_mean"] for name, ref in refs.items()}


def periodic_evaluation(actor, cfg: Config, device, references: dict[str, float]) -> dict:
    """``eval/*`` of a greedy evaluation on the fixed evaluation seeds during training (the
    learning curves of ``uav-marl-report``): team return, score, coverage, connectivity and
    flying UAVs. The training's random generators are left as they were."""
    with torch.random.fork_rng(devices=[]), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a NaN score is explained in the final evaluation
        metrics, _ = run_episodes(
            actor,
            cfg,
            episodes=cfg.experiment.eval_episodes,
            seed=cfg.experiment.eval_seed,
            device=device,
        )
        score = normalised_score(
            metrics["team_return_mean"], references["stay"], references["relay"]
        )
    keys = ("team_return_mean", "coverage_final", "connected_rate", "n_flying_mean")
    return {"eval/score": score, **{f"eval/{k}": metrics[k] for k in keys}}


LOSS_TERMS = ("loss_objective", "loss_critic", "loss_entropy")
LOSS_STATS = ("entropy", "clip_fraction", "kl_approx", "value_clip_fraction", "explained_variance")


def gradient_settings(algo: AlgorithmConfig, device) -> tuple[int, int]:
    """``(chunk_frames, workers)`` on ``device``: ``algo.chunk_frames`` (None:
    :func:`default_chunk_frames`) and ``algo.gradient_workers`` (0: :func:`default_workers`)."""
    chunk_frames = default_chunk_frames(device) if algo.chunk_frames is None else algo.chunk_frames
    return chunk_frames, algo.gradient_workers or default_workers(device)


def make_gradient(loss, algo: AlgorithmConfig, device, objective=None) -> ChunkedGradient:
    """The minibatch gradient of ``loss`` over ``loss.parameters()``. With ``chunk_frames=0``
    and one worker it is ``sum(loss terms).backward()`` in one pass; otherwise the same
    gradient, chunk by chunk on worker threads (:class:`~uav_marl.objectives.ChunkedGradient`,
    :func:`gradient_settings`). ``objective``: a callable around ``loss`` to differentiate
    instead, e.g. a :class:`~uav_marl.objectives.TeacherRegularisedLoss` (its
    ``loss_teacher`` joins the terms)."""
    chunk_frames, workers = gradient_settings(algo, device)
    taught = isinstance(objective, TeacherRegularisedLoss)
    return ChunkedGradient(
        loss if objective is None else objective,
        list(loss.parameters()),
        loss_keys=(*LOSS_TERMS, "loss_teacher") if taught else LOSS_TERMS,
        stat_keys=(*LOSS_STATS, "teacher_agreement") if taught else LOSS_STATS,
        chunk_frames=chunk_frames,
        workers=workers,
    )


def warn_if_compiled_on_cpu(compile: bool, gradient: ChunkedGradient, device) -> None:
    """``compile=true`` on a CPU with several gradient workers: inductor's CPU kernels hold the
    GIL, so the workers take turns on them and training is slower than eager
    (``benchmarks/README.md``)."""
    if compile and torch.device(device).type == "cpu" and gradient.workers > 1:
        log.warning(
            "compile=true on a CPU: inductor's CPU kernels hold the GIL, so the %d gradient "
            "workers take turns on them and training runs slower than eager "
            "(benchmarks/README.md). Keep compile=false on CPUs.",
            gradient.workers,
        )


def make_buffer(frames_per_batch: int, minibatches: int, device) -> TensorDictReplayBuffer:
    """On-policy buffer: one iteration's frames, sampled in minibatches without replacement."""
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(frames_per_batch, device=device),
        sampler=SamplerWithoutReplacement(),
        batch_size=frames_per_batch // minibatches,
    )


def ppo_update(
    data,
    loss,
    gradient: ChunkedGradient,
    optimizer,
    buffer,
    algo: AlgorithmConfig,
    extra_keys: tuple = (),
) -> dict[str, float]:
    """One iteration's update, the same for every algorithm: advantage (GAE) and the value
    normaliser's update on the rollout ``[num_envs, steps_per_env]``, then ``epochs`` x
    ``minibatches`` steps of loss -> gradient (:func:`make_gradient`) -> clip to
    ``max_grad_norm`` -> optimiser step. Returns the loss terms and the gradient norm,
    averaged over the steps. ``extra_keys``: rollout entries the gradient's objective reads
    besides the loss's ``training_keys`` (the teacher's actions)."""
    loss.compute_advantage(data, normalize=algo.normalize_advantage)
    loss.update_value_norm(data)
    buffer.empty()
    buffer.extend(data.select(*loss.training_keys, *extra_keys).reshape(-1))
    stats: dict[str, list[torch.Tensor]] = {}
    for epoch in range(algo.epochs):
        for minibatch in range(algo.minibatches):
            where = f"epoch {epoch + 1}, minibatch {minibatch + 1}"
            try:
                step = gradient(buffer.sample())
            except (RuntimeError, ValueError) as err:  # e.g. a distribution of NaN logits
                if mentions_non_finite(err):
                    message = f"{where}: the loss failed on non-finite values ({err})"
                    raise NonFiniteUpdate(message) from err
                raise
            step["grad_norm"] = torch.nn.utils.clip_grad_norm_(gradient.params, algo.max_grad_norm)
            check_finite({k: step[k] for k in (*LOSS_TERMS, "grad_norm")}, where)
            before = [p.detach().clone() for p in gradient.params]
            optimizer.step()
            if not all(bool(torch.isfinite(p).all()) for p in gradient.params):
                with torch.no_grad():  # undo the step: no non-finite parameter is kept
                    for param, old in zip(gradient.params, before, strict=True):
                        param.copy_(old)
                raise NonFiniteUpdate(f"{where}: the optimiser step made a parameter non-finite")
            for key, value in step.items():
                stats.setdefault(key, []).append(value.detach())
    return {k: float(torch.stack(v).mean()) for k, v in stats.items()}


class NonFiniteUpdate(RuntimeError):
    """A NaN or Inf in the loss, the gradient or the parameters: training stops before the
    update is applied (``uav-marl-train`` exits with a non-zero status)."""


def mentions_non_finite(err: Exception) -> bool:
    """Whether a torch error says it met NaN or Inf (a categorical of NaN logits: "invalid
    values", "probability tensor contains either `inf`, `nan` ...")."""
    return re.search(r"\b(nan|inf)\b|invalid values", str(err).lower()) is not None


def check_finite(values: dict[str, torch.Tensor], where: str) -> None:
    """Raise :class:`NonFiniteUpdate` naming the first non-finite entry of ``values``."""
    for name, value in values.items():
        if not bool(torch.isfinite(value).all()):
            raise NonFiniteUpdate(f"{where}: {name} is {float(value)}")


class StopAtIterationEnd:
    """SIGINT (Ctrl-C) or SIGTERM (a scheduler's stop) during training: the iteration in progress
    finishes, the loop saves it and exits with status 128 + the signal's number, so a
    checkpoint never holds a half-updated network. A second signal stops at once, without
    saving (the last periodic checkpoint stays). Installed in the main thread only."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.signal: int | None = None
        self._previous: dict[int, object] = {}

    def _handle(self, signum, frame) -> None:
        if self.signal is not None:
            raise KeyboardInterrupt
        self.signal = signum
        log.warning(
            "%s: finishing this iteration, then saving (again to stop at once, unsaved)",
            signal.Signals(signum).name,
        )

    def __enter__(self) -> StopAtIterationEnd:
        if threading.current_thread() is threading.main_thread():
            for signum in self.SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)

    def exit_if_requested(self, iteration: int, run_dir: Path) -> None:
        if self.signal is not None:
            name = signal.Signals(self.signal).name
            log.warning("%s: saved iteration %d (resume=%s)", name, iteration, run_dir)
            print(f"{name}: saved iteration {iteration}; resume={run_dir}", file=sys.stderr)
            raise SystemExit(128 + self.signal)


def iteration_metrics(data, update: dict[str, float], frames: int, times: dict) -> dict:
    """What one iteration logs: ``train/*`` of the rollout's episodes (and per UAV),
    ``loss/*`` of the update, ``time/*`` (``times``: ``collect_s``, ``update_s``,
    ``iteration``, and where given ``elapsed_s`` and ``total_frames``, the run's training
    seconds and env frames so far, its warm start included; and the resident memory)."""
    rollout = episode_metrics(data)
    metrics = {f"train/{k}": v for k, v in rollout.items() if not isinstance(v, list)}
    per_uav = rollout.get("episode_reward_per_uav", [])
    metrics.update({f"train/uav_{i}/episode_reward": r for i, r in enumerate(per_uav)})
    metrics.update({f"loss/{k}": v for k, v in update.items()})
    metrics.update(
        {
            "time/fps": frames / (times["collect_s"] + times["update_s"]),
            "time/collect_fps": frames / times["collect_s"],
            "time/update_s": times["update_s"],
            "time/frames": times["iteration"] * frames,
            "time/rss_mb": resident_memory_mb(),
        }
    )
    metrics.update({f"time/{k}": times[k] for k in ("elapsed_s", "total_frames") if k in times})
    return metrics


def resident_memory_mb() -> float:
    """This process's resident memory now, in MB (``/proc/self/statm``; NaN where there is no
    ``/proc``): logged every iteration as ``time/rss_mb``, so a leak shows as a slope."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
    except (OSError, ValueError, IndexError):
        return float("nan")
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


class RunLog:
    """Where a run reports: the TorchRL loggers (:func:`make_loggers`), the progress bar, one
    ``train.log`` line per iteration, and the greedy evaluations every
    ``experiment.eval_every`` iterations (``eval/*``)."""

    def __init__(self, cfg: Config, run_dir: Path, start: int, device):
        self.cfg, self.device = cfg, device
        self.loggers = make_loggers(cfg, run_dir, resumed_at=start if cfg.resume else None)
        self.references = reference_returns(cfg, device) if cfg.experiment.eval_every else {}
        if start == 0:
            for logger in self.loggers:
                logger.log_hparams(flat_hparams(cfg))
        self.progress = tqdm(
            total=cfg.experiment.iterations,
            initial=start,
            unit="it",
            disable=not cfg.experiment.progress,
            dynamic_ncols=True,
        )

    def write(self, metrics: dict, iteration: int) -> None:
        for logger in self.loggers:
            logger.log_metrics(metrics, step=iteration)

    def iteration(self, metrics: dict, iteration: int, policy) -> None:
        self.write(metrics, iteration)
        reward = metrics.get("train/episode_reward_mean", float("nan"))
        self.progress.set_postfix(fps=f"{metrics['time/fps']:.0f}", reward=f"{reward:.1f}")
        self.progress.update()
        log.info(
            "iter %d reward %.2f connected %.2f coverage %.2f fps %.0f",
            iteration,
            reward,
            metrics["train/connected_rate"],
            metrics.get("train/coverage_final", float("nan")),
            metrics["time/fps"],
        )
        every = self.cfg.experiment.eval_every
        if every and iteration % every == 0:
            self.write(
                periodic_evaluation(policy, self.cfg, self.device, self.references), iteration
            )

    def close(self) -> None:
        self.progress.close()


def resume_point(cfg: Config, run_dir: Path, device) -> tuple[dict | None, Path]:
    """``(checkpoint, run_dir)``: with ``resume``, the checkpoint (checked to fit ``cfg``) and
    the run directory it belongs to; else ``(None, run_dir)``."""
    if not cfg.resume:
        return None, run_dir
    path = resolve_checkpoint(cfg.resume)
    checkpoint = load_checkpoint(path, map_location=device)
    check_resumable(cfg, checkpoint, source=f"checkpoint {str(path)!r}")
    if not cfg.experiment.iterations > checkpoint["iteration"]:
        raise ValueError(
            f"experiment.iterations ({cfg.experiment.iterations}) must exceed the checkpoint's "
            f"iteration ({checkpoint['iteration']}) to resume; pass a larger experiment.iterations"
        )
    log.info("resuming %s at iteration %d", run_dir_of(path), checkpoint["iteration"])
    return checkpoint, run_dir_of(path)


def finish(
    policy,
    cfg: Config,
    run_dir: Path,
    device,
    run_log: RunLog,
    iteration: int,
    taught: dict | None = None,
) -> dict:
    """After the last iteration: the greedy evaluation on the fixed seeds
    (``eval_metrics.json``, logged under ``eval/``) and the figures; returns the metrics.
    ``taught``: the warm start's summary, recorded in ``eval_metrics.json`` beside the teacher
    (:func:`~uav_marl.evaluate.teaching_record`)."""
    results = {"iteration": iteration}
    if cfg.experiment.eval_episodes:
        results.update(
            write_evaluation(
                policy,
                cfg,
                run_dir,
                episodes=cfg.experiment.eval_episodes,
                seed=cfg.experiment.eval_seed,
                device=device,
                figures=cfg.experiment.figures,
                gif=cfg.experiment.gif,
                record=teaching_record(cfg, taught),
            )
        )
        run_log.write(
            {f"eval/{k}": v for k, v in results.items() if isinstance(v, float)}, iteration
        )
        times = time_to_score(run_dir)  # the final evaluation counts too
        results.update(times)
        results.update({f"{k}_censored": censored(times, k) for k in TIME_OBJECTIVES})
        metrics_file = run_dir / "eval_metrics.json"
        recorded = json.loads(metrics_file.read_text())
        metrics_file.write_text(json.dumps({**recorded, "time_to_score": times}, indent=2))
    if cfg.experiment.figures:
        from uav_marl import plotting

        plotting.plot_episode_reward(run_dir, run_dir / "fig4_episode_reward.png")
        plotting.plot_individual_rewards(
            run_dir, cfg.env.n_uavs, run_dir / "fig5_individual_rewards.png"
        )
        plotting.plot_training_metrics(run_dir, run_dir / "training_metrics.png")
    return results


def train(cfg: Config, run_dir: Path) -> dict:
    """Run (or resume) one training run of ``cfg.algo``; returns the final evaluation."""
    validate(cfg)
    device = resolve_device(cfg.experiment.device)
    if cfg.experiment.torch_threads:
        torch.set_num_threads(cfg.experiment.torch_threads)
    checkpoint, run_dir = resume_point(cfg, run_dir, device)
    run_dir.mkdir(parents=True, exist_ok=True)
    print(f"run directory: {run_dir}")
    torch.manual_seed(cfg.experiment.seed)

    # --- build: env, loss (policy and critic inside), optimiser, collector, buffer
    env = make_env(
        cfg.env, cfg.model, num_envs=cfg.collector.num_envs, device=device,
        seed=cfg.experiment.seed, compile=cfg.compile,
    )  # fmt: skip
    loss = make_loss(
        cfg.algo, cfg.model, obs_dim=env.base_env.obs_dim, n_agents=env.base_env.n_uavs,
        device=device, compile=cfg.compile,
    )  # fmt: skip
    taught = None  # the warm start's summary: this run is taught, never pure RL
    if checkpoint is None and cfg.warm_start.teacher is not None:
        taught = warm_start(loss, cfg, device, run_dir)  # before the collector draws
    optimizer = torch.optim.Adam(loss.parameters(), lr=cfg.algo.lr, eps=cfg.algo.adam_eps)
    start = 0 if checkpoint is None else checkpoint["iteration"]
    frames = cfg.collector.num_envs * cfg.collector.steps_per_env
    curriculum = Curriculum(cfg.curriculum, env.base_env)  # before the collector's first reset
    collector = Collector(
        env, loss.actor_network, frames_per_batch=frames,
        total_frames=frames * (cfg.experiment.iterations - start),
        device=device, auto_register_policy_transforms=False,
    )  # fmt: skip
    state = TrainingState(loss, optimizer, env, cfg, collector)
    state.warm_start = taught
    curriculum.register(state)
    if taught is not None:
        state.elapsed_s, state.warm_start_frames = taught["seconds"], taught["frames"]
    if checkpoint is not None:  # after the collector's first reset: it draws from the RNGs
        state.load_state_dict(checkpoint, source=f"checkpoint {cfg.resume!r}")
    checkpoint_file = run_dir / "checkpoints" / CHECKPOINT_NAME
    buffer = make_buffer(frames, cfg.algo.minibatches, device)
    teacher, objective = None, None
    if cfg.algo.teacher_coeff > 0:  # the teacher's cross-entropy on every PPO batch
        teacher = TeacherLabels(cfg.warm_start.teacher, env, **cfg.warm_start.teacher_kwargs)
        objective = TeacherRegularisedLoss(loss, cfg.algo.teacher_coeff)
    gradient = make_gradient(loss, cfg.algo, device, objective)
    warn_if_compiled_on_cpu(cfg.compile, gradient, device)
    run_log = RunLog(cfg, run_dir, state.iteration, device)
    if taught is not None:  # saved at once: a kill from here on does not redo the warm start
        run_log.write(summary_scalars(taught), 0)
        state.save(checkpoint_file)
        log.warning("taught run: warm start from the scripted %s (warm_start.json), saved "
                    "as iteration 0", cfg.warm_start.teacher)  # fmt: skip

    # --- the loop: collect -> update (advantage, epochs x minibatches) -> log -> checkpoint
    try:
        with StopAtIterationEnd() as stop:  # Ctrl-C / SIGTERM: finish the iteration, save, exit
            started = time.perf_counter()
            for data in collector:
                collected = time.perf_counter()
                extra = ()
                if teacher is not None:  # the teacher labels the student's own states
                    objective.coeff = teacher_coeff_at(cfg, state.iteration + 1)
                    teacher(data)
                    extra = (teacher.key,)
                update = ppo_update(data, loss, gradient, optimizer, buffer, cfg.algo, extra)
                collector.update_policy_weights_()
                state.iteration += 1
                times = {
                    "collect_s": collected - started,
                    "update_s": time.perf_counter() - collected,
                }
                state.elapsed_s += times["collect_s"] + times["update_s"]
                times.update(
                    iteration=state.iteration,
                    elapsed_s=state.elapsed_s,
                    total_frames=state.warm_start_frames + state.iteration * frames,
                )
                metrics = iteration_metrics(data, update, frames, times)
                if objective is not None:
                    metrics["loss/teacher_coeff"] = objective.coeff
                metrics.update(curriculum.step(metrics))
                run_log.iteration(metrics, state.iteration, loss.actor_network)
                if state.iteration % cfg.experiment.checkpoint_every == 0 or stop.signal:
                    state.save(checkpoint_file)
                stop.exit_if_requested(state.iteration, run_dir)
                started = time.perf_counter()
            state.save(checkpoint_file)
    except (NonFiniteUpdate, RuntimeError, ValueError) as err:
        if not isinstance(err, NonFiniteUpdate) and not mentions_non_finite(err):
            raise
        last = (
            f"the last good checkpoint is {checkpoint_file} (resume from it with a smaller "
            "algo.lr or a larger algo.max_grad_norm)"
            if checkpoint_file.is_file()
            else "no checkpoint was written before it"
        )
        raise NonFiniteUpdate(
            f"iteration {state.iteration + 1}: {err}. Nothing of it was applied or saved; {last}"
        ) from None
    finally:
        run_log.close()
        gradient.close()
        collector.shutdown()

    results = finish(
        loss.actor_network, cfg, run_dir, device, run_log, state.iteration, state.warm_start
    )
    log.info("done: %s", run_dir)
    print(f"done: {run_dir}")
    return results


def threads_per_job(launcher) -> int | None:
    """Torch threads for one job of a multirun whose jobs share this machine's cores, or None
    (keep torch's default) when one job runs at a time.

    ``launcher`` is the Hydra launcher config: joblib runs ``n_jobs`` jobs at once (-1: one per
    core), so each gets ``cores // n_jobs`` threads; submitit (local or Slurm) gives each job
    ``cpus_per_task`` cores (1 when unset: Slurm's default, and submitit_local starts every job
    at once); Ray reserves ``ray.remote.num_cpus`` per job (Ray's default: 1).
    """
    target = str(launcher.get("_target_", "")) if launcher is not None else ""
    cores = os.cpu_count() or 1
    if target.endswith("JoblibLauncher"):
        n_jobs = launcher.get("n_jobs", -1)
        n_jobs = cores if n_jobs is None or n_jobs < 1 else n_jobs
        return max(1, cores // n_jobs) if n_jobs > 1 else None
    if "submitit_launcher" in target:
        return launcher.get("cpus_per_task") or 1
    if target.endswith("RayLauncher"):
        remote = (launcher.get("ray") or {}).get("remote") or {}
        return int(remote.get("num_cpus") or 1)
    return None


def requeued_checkpoint(launcher, run_dir: Path) -> Path | None:
    """The checkpoint a submitit job (Slurm or local) finds in its own run directory: it was
    preempted and requeued (submitit reruns it in the same directory), so it continues from
    there instead of starting over; None for other launchers or a fresh directory."""
    target = str(launcher.get("_target_", "")) if launcher is not None else ""
    path = run_dir / "checkpoints" / CHECKPOINT_NAME
    return path if "submitit_launcher" in target and path.is_file() else None


def auto_resume(cfg: Config, hydra_cfg, run_dir: Path) -> str | None:
    """``resume=auto``: the checkpoint of the newest unfinished run with this experiment name
    and these overrides (:func:`~uav_marl.checkpoint.find_unfinished_run`), searched in the
    folder that holds the runs (``outputs/`` with the default ``hydra.run.dir``; for a multirun
    job, the folder of the sweeps), or None to start a new run; says which. The run directory
    Hydra made for this call is removed when a run is resumed (it holds nothing else yet)."""
    multirun = hydra_cfg.mode == RunMode.MULTIRUN
    root = run_dir.parents[2 if multirun else 1]
    found = find_unfinished_run(root, cfg.experiment.name, hydra_cfg.job.override_dirname)
    if found is None:
        message = f"resume=auto: no unfinished {cfg.experiment.name} run with these overrides"
        print(f"{message} under {root}: starting a new run in {run_dir}")
        log.warning("%s under %s: starting a new run", message, root)
        return None
    resumed = run_dir_of(found)
    print(f"resume=auto: continuing {resumed}")
    log.warning("resume=auto: continuing %s", resumed)
    if {p.name for p in run_dir.iterdir()} <= {".hydra", "train.log"}:
        atexit.register(shutil.rmtree, run_dir, ignore_errors=True)  # once Hydra is done
    return str(found)


def log_into(resumed: Path, leaving: Path) -> None:
    """Move the log file handlers that write into ``leaving`` (Hydra's new run directory) to
    ``resumed/train.log`` (appended), so a resumed run's log is one file."""
    if resumed.resolve() == leaving.resolve():
        return
    root = logging.getLogger()
    for handler in list(root.handlers):
        path = Path(getattr(handler, "baseFilename", "/"))
        if isinstance(handler, logging.FileHandler) and path.parent == leaving.resolve():
            moved = logging.FileHandler(resumed / "train.log", mode="a")
            moved.setFormatter(handler.formatter)
            moved.setLevel(handler.level)
            root.removeHandler(handler)
            handler.close()
            root.addHandler(moved)


register_configs()


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def main(dict_cfg: DictConfig) -> float:
    """Hydra entry point; returns ``experiment.objective`` of the final evaluation (what a
    sweeper such as Optuna maximises; NaN without an evaluation)."""
    cfg: Config = OmegaConf.to_object(dict_cfg)
    hydra_cfg = HydraConfig.get()
    if cfg.experiment.torch_threads == 0 and hydra_cfg.mode == RunMode.MULTIRUN:
        threads = threads_per_job(hydra_cfg.launcher)
        if threads is not None:
            cfg.experiment.torch_threads = threads
            log.info("multirun: %d torch thread(s) per job (experiment.torch_threads)", threads)
    run_dir = Path(hydra_cfg.runtime.output_dir)
    if cfg.resume is None and hydra_cfg.mode == RunMode.MULTIRUN:
        requeued = requeued_checkpoint(hydra_cfg.launcher, run_dir)
        if requeued is not None:
            log.warning("requeued job: continuing from %s", requeued)
            cfg.resume = str(requeued)
    if cfg.resume == "auto":
        cfg.resume = auto_resume(cfg, hydra_cfg, run_dir)
    if cfg.resume is not None:  # train.log goes on in the resumed run's directory
        log_into(run_dir_of(resolve_checkpoint(cfg.resume)), leaving=run_dir)
    results = train(cfg, run_dir)
    key = cfg.experiment.objective
    if key in TIME_OBJECTIVES:  # never reached: twice the run's budget (lower is better)
        key = f"{key}_censored"
    objective = float(results.get(key, float("nan")))
    if objective != objective:
        log.warning(
            "experiment.objective %s is NaN (no evaluation, or a score where the scripted relay "
            "does not beat hovering): a sweeper will count this run as failed",
            cfg.experiment.objective,
        )
    return objective


if __name__ == "__main__":
    main()
