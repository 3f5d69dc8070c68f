"""Continuing a run: ``resume=<run_dir or checkpoint>``, ``resume=auto`` (the newest
unfinished run with the same overrides), a submitit job requeued into its own directory,
and one ``train.log`` for a resumed run; the torch threads of a multirun's jobs."""

from __future__ import annotations

import atexit
import logging
import shutil
from pathlib import Path

import yaml
from hydra.types import RunMode

from uav_marl.config import Config
from uav_marl.training.checkpoint import (
    CHECKPOINT_NAME,
    FORMAT_3_GLOBALS,
    check_resumable,
    load_checkpoint,
    read_checkpoint_file,
    resolve_checkpoint,
    run_dir_of,
)

log = logging.getLogger("uav_marl.train")


def spent_time_budget(elapsed_s: float, time_budget_s: float | None) -> bool:
    """Whether a run's training time ``elapsed_s`` reached ``experiment.time_budget_s``
    (None: no budget): the run stops there and is not resumed past it."""
    return time_budget_s is not None and elapsed_s >= time_budget_s


def resume_point(cfg: Config, run_dir: Path, device) -> tuple[dict | None, Path]:
    """``(checkpoint, run_dir)``: with ``resume``, the checkpoint (checked to fit ``cfg``) and
    the run directory it belongs to; else ``(None, run_dir)``."""
    if not cfg.resume:
        return None, run_dir
    path = resolve_checkpoint(cfg.resume)
    checkpoint = load_checkpoint(path, map_location=device)
    check_resumable(cfg, checkpoint, source=f"checkpoint {str(path)!r}")
    budget = cfg.experiment.time_budget_s
    if spent_time_budget(checkpoint.get("elapsed_s", 0.0), budget):
        raise ValueError(
            f"the checkpoint's training time ({checkpoint['elapsed_s']:.0f} s) already reached "
            f"experiment.time_budget_s ({budget}): nothing to resume; pass a larger "
            "experiment.time_budget_s"
        )
    if not cfg.experiment.iterations > checkpoint["iteration"]:
        raise ValueError(
            f"experiment.iterations ({cfg.experiment.iterations}) must exceed the checkpoint's "
            f"iteration ({checkpoint['iteration']}) to resume; pass a larger experiment.iterations"
        )
    log.info("resuming %s at iteration %d", run_dir_of(path), checkpoint["iteration"])
    return checkpoint, run_dir_of(path)


def checkpoint_iteration(file: Path) -> int:
    """The iteration a checkpoint file holds, read without loading its tensors (they are
    memory-mapped, not read: ``resume=auto`` looks at every run of a folder), with the
    restricted unpickler (a format-3 file's TensorDict allowed: it is found, and loading it
    then asks for ``uav-marl-upgrade-checkpoint``)."""
    return checkpoint_progress(file)[0]


def checkpoint_progress(file: Path) -> tuple[int, float, bool]:
    """``(iteration, elapsed_s, stopped_at_score)`` of a checkpoint file, read as
    :func:`checkpoint_iteration` reads it (its training time: 0 for a file from before it was
    recorded; whether the run stopped at ``experiment.stop_at_score``)."""
    checkpoint = read_checkpoint_file(file, allowed=FORMAT_3_GLOBALS, mmap=True)
    if not isinstance(checkpoint, dict) or not isinstance(checkpoint.get("iteration"), int):
        raise ValueError(f"{file} is not a uav-marl checkpoint")
    stopped = checkpoint.get("stopped_at_score") is not None
    return checkpoint["iteration"], float(checkpoint.get("elapsed_s", 0.0)), stopped


def find_unfinished_run(root: Path, experiment_name: str, override_dirname: str) -> Path | None:
    """``resume=auto``: the checkpoint of the newest unfinished run under ``root`` (its
    iteration below its configured ``experiment.iterations``, its training time below its
    ``experiment.time_budget_s``, not stopped at its ``experiment.stop_at_score``) with the
    same experiment name
    and the same overrides (Hydra's ``override_dirname``, which leaves out ``resume`` and the
    speed and output keys; multirun jobs match by it too); None if there is none."""
    found = []
    for hydra_yaml in Path(root).glob("**/.hydra/hydra.yaml"):
        run_dir = hydra_yaml.parent.parent
        file = run_dir / "checkpoints" / CHECKPOINT_NAME
        config_yaml = hydra_yaml.parent / "config.yaml"
        if not file.is_file() or not config_yaml.is_file():
            continue
        try:
            job = yaml.safe_load(hydra_yaml.read_text())["hydra"]["job"]
            config = yaml.safe_load(config_yaml.read_text())
            iteration, elapsed_s, stopped_at_score = checkpoint_progress(file)
        except Exception:  # a half-written or foreign run: not one to continue
            continue
        same = (
            config["experiment"]["name"] == experiment_name
            and job.get("override_dirname", "") == override_dirname
        )
        spent = spent_time_budget(elapsed_s, config["experiment"].get("time_budget_s"))
        finished = iteration >= config["experiment"]["iterations"] or spent or stopped_at_score
        if same and not finished:
            found.append((file.stat().st_mtime, file))
    return max(found)[1] if found else None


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
