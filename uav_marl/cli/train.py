"""``uav-marl-train`` / ``python -m uav_marl.cli.train``: train an algorithm on the UAV swarm.

Hydra app over ``conf/`` (groups ``env``, ``algo``, ``model``, ``collector``, ``logger``,
``experiment``, ``warm_start``, ``curriculum``, ``search``), e.g. ``uav-marl-train
experiment=paper env.n_uavs=8 env.w_connectivity=20``, ``uav-marl-train algo=mappo`` (``mat``,
the default, ``mappo``, ``ippo``: ``uav_marl.algorithms``) or a sweep ``uav-marl-train -m
env.l_wave=4,5,6``. This module is the entry point only: a multirun job's share of the cores,
a requeued or ``resume=auto`` run, then :func:`uav_marl.training.train`.
"""

from __future__ import annotations

import logging
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from uav_marl.analysis.time_to_score import OBJECTIVES as TIME_OBJECTIVES
from uav_marl.config import CONF_DIR, Config, register_configs
from uav_marl.cpus import usable_cores
from uav_marl.training.checkpoint import resolve_checkpoint, run_dir_of
from uav_marl.training.loop import train
from uav_marl.training.resume import auto_resume, log_into, requeued_checkpoint
from uav_marl.training.threads import launcher_share

log = logging.getLogger("uav_marl.train")

register_configs()


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def main(dict_cfg: DictConfig) -> float:
    """Hydra entry point; returns ``experiment.objective`` of the final evaluation (what a
    sweeper such as Optuna maximises; NaN without an evaluation)."""
    cfg: Config = OmegaConf.to_object(dict_cfg)
    hydra_cfg = HydraConfig.get()
    share = None
    if hydra_cfg.mode == RunMode.MULTIRUN:  # jobs that share the machine share its cores
        share = launcher_share(hydra_cfg.launcher, usable_cores())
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
    results = train(cfg, run_dir, thread_share=share)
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
