"""``uav-marl-plan``: what an env's reward asks for, before any training.

``uav-marl-plan preset=paper_mpe episodes=16`` plans the held-out episodes with the planner
(:mod:`uav_marl.planning`, ``planner.<key>=...``) and evaluates its best sequences like a
policy (``eval_metrics.json``, the figures): coverage, connectivity, the landmarks' closest
approach, UAVs away and excess UAVs, and the score against hovering and the relay under the
same reward. ``uav-marl-plan -m preset=paper_mpe env.w_base=1,2.5,5 env.w_connectivity=...``
plans every weight setting (any Hydra launcher) and writes ``<sweep dir>/sweep_summary.md``,
one row per setting: reward design judged on the reward's best-known behaviour instead of a
policy trained for hours per setting. A plan knows the landmarks and the dynamics: a yardstick
of what the reward allows, not a deployable policy. Config: ``conf/plan.yaml`` (the
``uav-marl-eval`` keys, ``policy=planner`` fixed).
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig, OmegaConf

from uav_marl.cli.evaluate import evaluate, output_dir
from uav_marl.config import CONF_DIR, EvalConfig, register_configs

register_configs()


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="plan")
def main(dict_cfg: DictConfig) -> dict:
    eval_cfg: EvalConfig = OmegaConf.to_object(dict_cfg)
    if eval_cfg.checkpoint is not None or eval_cfg.policy != "planner":
        raise ValueError(
            "uav-marl-plan plans (policy=planner); evaluate a checkpoint or another policy "
            "with uav-marl-eval checkpoint=... or uav-marl-eval policy=..."
        )
    return evaluate(eval_cfg, output_dir())


if __name__ == "__main__":
    main()
