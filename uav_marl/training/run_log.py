"""Where a run reports: the TorchRL loggers (CSV always, TensorBoard or W&B beside it), one
``train.log`` line and one row of scalars per iteration, the progress bar, and the greedy
evaluations during training (``eval/*``).

On resume, whatever the killed process logged after the checkpoint is dropped, so every
iteration appears once in every log.
"""

from __future__ import annotations

import hashlib
import importlib.util
import logging
import os
import warnings
from pathlib import Path

import torch
from omegaconf import OmegaConf
from torchrl.record.loggers import TensorboardLogger, get_logger
from torchrl.record.loggers.wandb import WandbLogger
from tqdm.auto import tqdm

from uav_marl.config import Config
from uav_marl.cpus import usable_cores
from uav_marl.envs.links import LinkModel
from uav_marl.evaluation import normalised_score, reference_metrics, run_episodes
from uav_marl.metrics import COLUMNS, episode_metrics
from uav_marl.planning.relay_bound import AirSpacing
from uav_marl.training.checkpoint import write_atomically
from uav_marl.training.threads import SpeedWatch

log = logging.getLogger("uav_marl.train")


def make_loggers(cfg: Config, run_dir: Path, resumed_at: int | None = None) -> list:
    """TorchRL loggers writing under ``run_dir/logs``: always CSV (the figures read it), plus
    TensorBoard or Weights & Biases when ``logger.backend`` asks for one.

    ``resumed_at``: the checkpoint's iteration when the run resumes. Whatever a killed process
    logged after it is dropped, so every iteration appears once: CSV rows with a later step
    are deleted (:func:`drop_rows_after`), TensorBoard purges its later events
    (``purge_step``), and W&B continues the same run (its id derives from the run directory;
    ``resume="allow"``), rewound to the checkpoint's step when the killed process had logged
    past it (W&B's ``resume_from="<id>?_step=<k>"``: the later history is replaced).
    """
    dropped = 0
    if resumed_at is not None:
        for csv_file in (run_dir / "logs").rglob("*.csv"):
            dropped += drop_rows_after(csv_file, resumed_at)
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
    if dropped:  # W&B holds iterations after the checkpoint: rewind the run to it
        kwargs.update(resume=None, resume_from=f"{run_id}?_step={resumed_at}")
    loggers.append(IterationWandbLogger("wandb", save_dir=str(run_dir / "logs"), **kwargs))
    return loggers


def drop_rows_after(csv_file: Path, iteration: int) -> int:
    """Keep the ``step,value`` rows of a TorchRL CSV log up to ``iteration`` (and no line cut
    short by a kill), rewritten atomically; returns how many rows were dropped."""
    lines = csv_file.read_text().splitlines()
    kept = []
    for line in lines:
        step, _, value = line.partition(",")
        if step.isdigit() and value and int(step) <= iteration:
            kept.append(line + "\n")
    write_atomically(csv_file, lambda f: f.write("".join(kept).encode()))
    return len(lines) - len(kept)


class IterationWandbLogger(WandbLogger):
    """TorchRL's ``WandbLogger`` whose W&B step axis (``_step``) is the training iteration:
    every ``log_metrics`` call forwards its ``step`` as W&B's global step
    (``override_global_step``), so a resumed run continues the axis where its checkpoint left
    it and can be rewound to it (``resume_from``). (TorchRL imports wandb only when a logger
    is made: the class costs nothing without the extra.)"""

    def log_metrics(self, metrics, step=None, **options):
        return super().log_metrics(metrics, step=step, override_global_step=True)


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
    learning curves of ``uav-marl-report``): the score and the registry's columns
    (:data:`~uav_marl.metrics.COLUMNS`: team return, coverage, connectivity, flying UAVs,
    hops and the landmarks' rate to the BS); then the same episodes with sampled actions,
    their score and coverage under ``eval/sampled/`` (a greedy policy behind its sampled one
    says the policy is still far from deterministic where it matters).
    The training's random generators are left as they were."""
    out = {}
    with torch.random.fork_rng(devices=[]), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a NaN score is explained in the final evaluation
        for greedy, prefix in ((True, "eval/"), (False, "eval/sampled/")):
            metrics, _ = run_episodes(
                actor,
                cfg,
                episodes=cfg.experiment.eval_episodes,
                seed=cfg.experiment.eval_seed,
                device=device,
                greedy=greedy,
            )
            out[f"{prefix}score"] = normalised_score(
                metrics["team_return_mean"], references["stay"], references["relay"]
            )
            names = [m.name for m in COLUMNS] if greedy else ["coverage_final"]
            out.update({f"{prefix}{name}": metrics[name] for name in names})
    return out


def iteration_metrics(
    data,
    update: dict[str, float],
    frames: int,
    times: dict,
    link: LinkModel | None = None,
    tree_spacing: float | AirSpacing | None = None,
) -> dict:
    """What one iteration logs: ``train/*`` of the rollout's episodes (and per UAV; the
    routing metrics ``train/net/*`` with the env's ``link`` model),
    ``loss/*`` of the update, ``time/*`` (``times``: ``collect_s``, ``update_s``,
    ``iteration``, and where given ``elapsed_s`` and ``total_frames``, the run's training
    seconds and env frames so far, its warm start included; and the resident memory;
    ``tree_spacing``: :func:`~uav_marl.metrics.episode_metrics`')."""
    rollout = episode_metrics(data, link, tree_spacing)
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
        self.speed_watch = SpeedWatch(torch.get_num_threads(), usable_cores())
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

    def iteration(self, metrics: dict, iteration: int, policy) -> dict:
        """Log one iteration's ``metrics`` (and its greedy evaluation when one is due);
        returns that evaluation's ``eval/*``, or an empty dict."""
        self.write(metrics, iteration)
        self.speed_watch.observe(metrics["time/fps"])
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
            evaluation = periodic_evaluation(policy, self.cfg, self.device, self.references)
            self.write(evaluation, iteration)
            return evaluation
        return {}

    def close(self) -> None:
        self.progress.close()
