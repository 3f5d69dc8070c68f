"""Train MAT with PPO on the UAV swarm: ``uav-marl-train`` / ``python -m uav_marl.train``.

Hydra app over ``conf/`` (groups ``env``, ``model``, ``algo``, ``collector``, ``logger``,
``experiment``), e.g. ``uav-marl-train experiment=paper env.n_uavs=8 env.w_connectivity=20``
or a sweep ``uav-marl-train -m env.l_wave=4,5,6``. Reads top to bottom: build env, policy,
loss, collector; per iteration collect, GAE, PPO epochs over minibatches, log, checkpoint;
at the end evaluate and draw the figures. Everything lands in the Hydra run directory:

- ``logs/``: TorchRL logger output (CSV by default: ``logs/scalars/<name>.csv``);
- ``checkpoints/checkpoint.pt``: written atomically every ``checkpoint_every`` iterations,
  at the end and on Ctrl-C; ``resume=<run_dir or file>`` continues it (same run directory);
- ``fig4_episode_reward.png``, ``fig5_individual_rewards.png``, ``fig6_snapshots.png``,
  ``episode.gif``, ``eval_metrics.json``.
"""

from __future__ import annotations

import importlib.util
import logging
import os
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
from torchrl.record.loggers import get_logger
from tqdm.auto import tqdm

from uav_marl.builders import make_env, make_loss, make_policy, resolve_device
from uav_marl.checkpoint import (
    CHECKPOINT_NAME,
    load_checkpoint,
    resolve_checkpoint,
    save_checkpoint,
)
from uav_marl.config import CONF_DIR, AlgoConfig, Config, register_configs
from uav_marl.evaluate import (
    episode_metrics,
    normalised_score,
    reference_metrics,
    run_episodes,
    write_evaluation,
)
from uav_marl.objectives import ChunkedGradient, default_chunk_frames, default_workers

LOGGER_BACKENDS = ("csv", "tensorboard", "wandb")
# What uav-marl-train returns to a sweeper (experiment.objective): figures of the final
# greedy evaluation; table2/* are measured with the paper's reward weights whatever the run's.
OBJECTIVES = (
    "table2/score",
    "table2/coverage_final",
    "table2/team_return_mean",
    "score",
    "coverage_final",
    "team_return_mean",
    "episode_reward_mean",
)
log = logging.getLogger("uav_marl.train")


def validate(cfg: Config) -> None:
    """Range checks for the keys no constructor sees (the others are checked where used)."""

    def at_least(name: str, value, minimum: int) -> None:
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")

    at_least("collector.num_envs", cfg.collector.num_envs, 1)
    at_least("collector.steps_per_env", cfg.collector.steps_per_env, 1)
    at_least("experiment.iterations", cfg.experiment.iterations, 1)
    at_least("experiment.checkpoint_every", cfg.experiment.checkpoint_every, 1)
    at_least("experiment.eval_episodes", cfg.experiment.eval_episodes, 0)
    at_least("experiment.eval_every", cfg.experiment.eval_every, 0)
    if cfg.experiment.eval_every and not cfg.experiment.eval_episodes:
        raise ValueError(
            "experiment.eval_every needs experiment.eval_episodes >= 1 (the episodes of each "
            f"evaluation), got eval_episodes=0 with eval_every={cfg.experiment.eval_every}"
        )
    at_least("experiment.torch_threads", cfg.experiment.torch_threads, 0)
    at_least("algo.epochs", cfg.algo.epochs, 1)
    at_least("algo.minibatches", cfg.algo.minibatches, 1)
    chunk = cfg.algo.chunk_frames
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 0):
        raise ValueError(
            f"algo.chunk_frames must be null (the device's default) or an integer >= 0, "
            f"got {chunk!r}"
        )
    at_least("algo.gradient_workers", cfg.algo.gradient_workers, 0)
    frames = cfg.collector.num_envs * cfg.collector.steps_per_env
    if frames % cfg.algo.minibatches:
        raise ValueError(
            f"algo.minibatches ({cfg.algo.minibatches}) must divide the frames per iteration "
            f"(collector.num_envs * collector.steps_per_env = {frames})"
        )
    for name, value in (
        ("algo.lr", cfg.algo.lr),
        ("algo.adam_eps", cfg.algo.adam_eps),
        ("algo.max_grad_norm", cfg.algo.max_grad_norm),
    ):
        if not value > 0:
            raise ValueError(f"{name} must be > 0, got {value!r}")
    if cfg.experiment.objective not in OBJECTIVES:
        raise ValueError(
            f"experiment.objective must be one of {OBJECTIVES}, got {cfg.experiment.objective!r}"
        )
    if cfg.logger.backend not in LOGGER_BACKENDS:
        raise ValueError(
            f"logger.backend must be one of {LOGGER_BACKENDS}, got {cfg.logger.backend!r}"
        )


def make_loggers(cfg: Config, run_dir: Path) -> list:
    """TorchRL loggers writing under ``run_dir/logs``: always CSV (the figures read it), plus
    TensorBoard or Weights & Biases when ``logger.backend`` asks for one."""
    loggers = [get_logger("csv", logger_name=str(run_dir), experiment_name="logs")]
    backend = cfg.logger.backend
    if backend == "csv":
        return loggers
    if importlib.util.find_spec(backend) is None:  # the package is named like the backend
        raise ValueError(
            f"logger.backend={backend} needs the {backend} package: "
            f"pip install 'uav-marl[{backend}]'"
        )
    kwargs = {}
    if backend == "wandb":
        offline = cfg.logger.wandb_mode != "online"
        kwargs = {"wandb_kwargs": {"project": cfg.logger.project, "offline": offline}}
    loggers.append(
        get_logger(backend, logger_name=str(run_dir / "logs"), experiment_name=backend, **kwargs)
    )
    return loggers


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


def check_resumable(cfg: Config, checkpoint: dict) -> None:
    """The network of a checkpoint only fits the same swarm, observation and model sizes."""
    # Keys added after the checkpoint was written take their defaults (its behaviour).
    saved = OmegaConf.to_container(
        OmegaConf.merge(OmegaConf.structured(Config), checkpoint["config"])
    )
    keys = [("env", k) for k in ("n_uavs", "n_landmarks", "agent_id", "normalize_observations")]
    keys += [("model", k) for k in ("n_embd", "n_head", "n_block", "random_order")]
    keys += [("algo", "value_norm")]
    now = {(group, key): getattr(getattr(cfg, group), key) for group, key in keys}
    changed = [
        f"{group}.{key}: {saved[group][key]!r} in the checkpoint, {now[group, key]!r} now"
        for group, key in keys
        if saved[group][key] != now[group, key]
    ]
    if changed:
        raise ValueError("cannot resume with a different network: " + "; ".join(changed))


def rng_state(env) -> dict:
    state = {"torch": torch.get_rng_state(), "env": env.base_env.rng.get_state()}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def restore_rng_state(env, state: dict) -> None:
    torch.set_rng_state(state["torch"])
    env.base_env.rng.set_state(state["env"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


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


def gradient_settings(algo: AlgoConfig, device) -> tuple[int, int]:
    """``(chunk_frames, workers)`` on ``device``: ``algo.chunk_frames`` (None:
    :func:`default_chunk_frames`) and ``algo.gradient_workers`` (0: :func:`default_workers`)."""
    chunk_frames = default_chunk_frames(device) if algo.chunk_frames is None else algo.chunk_frames
    return chunk_frames, algo.gradient_workers or default_workers(device)


def make_gradient(loss, optimizer, algo: AlgoConfig, device) -> ChunkedGradient:
    """The minibatch gradient of the PPO loss with :func:`gradient_settings`."""
    chunk_frames, workers = gradient_settings(algo, device)
    return ChunkedGradient(
        loss,
        [p for group in optimizer.param_groups for p in group["params"]],
        loss_keys=LOSS_TERMS,
        stat_keys=LOSS_STATS,
        chunk_frames=chunk_frames,
        workers=workers,
    )


def ppo_update(
    data, loss, gradient: ChunkedGradient, optimizer, buffer, algo: AlgoConfig
) -> dict[str, float]:
    """One iteration's update: GAE, value-norm update, ``epochs`` x ``minibatches`` PPO steps.

    Each step's gradient is the whole minibatch's, computed by ``gradient`` chunk by chunk
    (see :class:`~uav_marl.objectives.ChunkedGradient`), then clipped to ``max_grad_norm``.

    Args:
        data: the rollout ``[num_envs, steps_per_env]``.
        gradient: from :func:`make_gradient`.
        buffer: an on-policy buffer sampling ``frames / minibatches`` without replacement.

    Returns:
        The loss terms and the gradient norm, averaged over the steps.
    """
    loss.compute_advantage(data, normalize=algo.normalize_advantage)
    loss.update_value_norm(data)
    buffer.empty()
    buffer.extend(data.select(*loss.training_keys).reshape(-1))
    stats: dict[str, list[torch.Tensor]] = {}
    for _ in range(algo.epochs):
        for _ in range(algo.minibatches):
            step_stats = gradient(buffer.sample())
            grad_norm = torch.nn.utils.clip_grad_norm_(gradient.params, algo.max_grad_norm)
            optimizer.step()
            step_stats["grad_norm"] = grad_norm.detach()
            for key, value in step_stats.items():
                stats.setdefault(key, []).append(value)
    return {k: float(torch.stack(v).mean()) for k, v in stats.items()}


def make_buffer(frames_per_batch: int, minibatches: int, device) -> TensorDictReplayBuffer:
    """On-policy buffer: one iteration's frames, sampled in minibatches without replacement."""
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(frames_per_batch, device=device),
        sampler=SamplerWithoutReplacement(),
        batch_size=frames_per_batch // minibatches,
    )


def train(cfg: Config, run_dir: Path) -> dict:
    """Run (or resume) one training run; returns the final evaluation metrics."""
    validate(cfg)
    device = resolve_device(cfg.experiment.device)
    if cfg.experiment.torch_threads:
        torch.set_num_threads(cfg.experiment.torch_threads)
    checkpoint = None
    if cfg.resume:
        path = resolve_checkpoint(cfg.resume)
        checkpoint = load_checkpoint(path, map_location=device)
        check_resumable(cfg, checkpoint)
        run_dir = path.parent.parent if path.parent.name == "checkpoints" else path.parent
        log.info("resuming %s at iteration %d", run_dir, checkpoint["iteration"])
    run_dir.mkdir(parents=True, exist_ok=True)
    print(f"run directory: {run_dir}")
    torch.manual_seed(cfg.experiment.seed)

    # --- env, policy, loss, optimiser
    env = make_env(
        cfg.env,
        cfg.model,
        num_envs=cfg.collector.num_envs,
        device=device,
        seed=cfg.experiment.seed,
        compile=cfg.compile,
    )
    obs_dim, n_uavs = env.base_env.obs_dim, env.base_env.n_uavs
    actor, critic = make_policy(
        cfg.model,
        obs_dim=obs_dim,
        n_agents=n_uavs,
        value_norm=cfg.algo.value_norm,
        value_norm_beta=cfg.algo.value_norm_beta,
        device=device,
        compile=cfg.compile,
    )
    loss = make_loss(cfg.algo, actor, critic)
    optimizer = torch.optim.Adam(
        actor.transformer.parameters(), lr=cfg.algo.lr, eps=cfg.algo.adam_eps
    )
    start = 0
    if checkpoint is not None:
        actor.transformer.load_state_dict(checkpoint["transformer"])
        if critic.value_norm is not None:
            critic.value_norm.load_state_dict(checkpoint["value_norm"])
        optimizer.load_state_dict(checkpoint["optimizer"])
        restore_rng_state(env, checkpoint["rng"])
        start = checkpoint["iteration"]

    def save(iteration: int) -> Path:
        return save_checkpoint(
            run_dir / "checkpoints" / CHECKPOINT_NAME,
            {
                "iteration": iteration,
                "transformer": actor.transformer.state_dict(),
                "value_norm": None if critic.value_norm is None else critic.value_norm.state_dict(),
                "optimizer": optimizer.state_dict(),
                "rng": rng_state(env),
                "config": OmegaConf.to_container(OmegaConf.structured(cfg)),
                "obs_dim": obs_dim,
            },
        )

    # --- collector and on-policy buffer
    frames_per_batch = cfg.collector.num_envs * cfg.collector.steps_per_env
    remaining = cfg.experiment.iterations - start
    if remaining <= 0:
        raise ValueError(
            f"experiment.iterations ({cfg.experiment.iterations}) must exceed the checkpoint's "
            f"iteration ({start}) to resume; pass a larger experiment.iterations"
        )
    collector = Collector(
        env,
        actor,
        frames_per_batch=frames_per_batch,
        total_frames=frames_per_batch * remaining,
        device=device,
        auto_register_policy_transforms=False,
    )
    buffer = make_buffer(frames_per_batch, cfg.algo.minibatches, device)
    gradient = make_gradient(loss, optimizer, cfg.algo, device)
    if cfg.compile and device.type == "cpu" and gradient.workers > 1:
        log.warning(
            "compile=true on a CPU: inductor's CPU kernels hold the GIL, so the %d gradient "
            "workers take turns on them (2-core CPU: ~1,900 vs ~2,500 frames/s eager; README, "
            "'Benchmarks'). Keep compile=false on CPUs.",
            gradient.workers,
        )
    loggers = make_loggers(cfg, run_dir)
    references = reference_returns(cfg, device) if cfg.experiment.eval_every else {}
    if start == 0:
        for logger in loggers:
            logger.log_hparams(flat_hparams(cfg))
    progress = tqdm(
        total=cfg.experiment.iterations,
        initial=start,
        unit="it",
        disable=not cfg.experiment.progress,
        dynamic_ncols=True,
    )

    # --- the loop
    iteration = start
    try:
        t_start = time.perf_counter()
        for data in collector:
            t_collected = time.perf_counter()
            train_stats = ppo_update(data, loss, gradient, optimizer, buffer, cfg.algo)
            collector.update_policy_weights_()
            iteration += 1
            t_done = time.perf_counter()

            # --- log
            rollout = episode_metrics(data)
            metrics = {f"train/{k}": v for k, v in rollout.items() if not isinstance(v, list)}
            per_uav = rollout.get("episode_reward_per_uav", [])
            metrics.update({f"train/uav_{i}/episode_reward": r for i, r in enumerate(per_uav)})
            metrics.update({f"loss/{k}": v for k, v in train_stats.items()})
            metrics.update(
                {
                    "time/fps": frames_per_batch / (t_done - t_start),
                    "time/collect_fps": frames_per_batch / (t_collected - t_start),
                    "time/update_s": t_done - t_collected,
                    "time/frames": iteration * frames_per_batch,
                }
            )
            for logger in loggers:
                logger.log_metrics(metrics, step=iteration)
            reward = metrics.get("train/episode_reward_mean", float("nan"))
            progress.set_postfix(fps=f"{metrics['time/fps']:.0f}", reward=f"{reward:.1f}")
            progress.update()
            log.info(
                "iter %d reward %.2f connected %.2f coverage %.2f fps %.0f",
                iteration,
                reward,
                metrics["train/connected_rate"],
                metrics.get("train/coverage_final", float("nan")),
                metrics["time/fps"],
            )
            if cfg.experiment.eval_every and iteration % cfg.experiment.eval_every == 0:
                curve_point = periodic_evaluation(actor, cfg, device, references)
                for logger in loggers:
                    logger.log_metrics(curve_point, step=iteration)
            if iteration % cfg.experiment.checkpoint_every == 0:
                save(iteration)
            t_start = time.perf_counter()
    except KeyboardInterrupt:
        path = save(iteration)
        log.warning("interrupted: saved iteration %d to %s (resume=%s)", iteration, path, run_dir)
        raise
    finally:
        progress.close()
        gradient.close()
        collector.shutdown()
    save(iteration)

    # --- evaluation and figures
    results = {"iteration": iteration}
    if cfg.experiment.eval_episodes:
        results.update(
            write_evaluation(
                actor,
                cfg,
                run_dir,
                episodes=cfg.experiment.eval_episodes,
                seed=cfg.experiment.eval_seed,
                device=device,
                figures=cfg.experiment.figures,
                gif=cfg.experiment.gif,
            )
        )
        for logger in loggers:
            logger.log_metrics(
                {f"eval/{k}": v for k, v in results.items() if isinstance(v, float)},
                step=iteration,
            )
    if cfg.experiment.figures:
        from uav_marl import plotting

        plotting.plot_episode_reward(run_dir, run_dir / "fig4_episode_reward.png")
        plotting.plot_individual_rewards(run_dir, n_uavs, run_dir / "fig5_individual_rewards.png")
        plotting.plot_training_metrics(run_dir, run_dir / "training_metrics.png")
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
    results = train(cfg, run_dir)
    objective = float(results.get(cfg.experiment.objective, float("nan")))
    if objective != objective:
        log.warning(
            "experiment.objective %s is NaN (no evaluation, or a score where the scripted relay "
            "does not beat hovering): a sweeper will count this run as failed",
            cfg.experiment.objective,
        )
    return objective


if __name__ == "__main__":
    main()
