"""The relay with its slots matched to the UAVs (``RelayPolicy(assignment="matching")``, issue
49's geometric teacher) beside the index-ordered relay, greedy on the 64 held-out episodes of
``experiment=mission`` (the eval seed), scored on the index-ordered relay's scale.

    python docs/mission_imitation/matching/relay_figures.py   # relay_figures.log
"""

from functools import partial

import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from uav_marl.config import find_conf_dir, register_configs
from uav_marl.envs import RelayPolicy
from uav_marl.evaluation.score import scored_metrics

torch.set_num_threads(1)
register_configs()
with initialize_config_dir(config_dir=find_conf_dir(), version_base="1.3"):
    cfg = OmegaConf.to_object(compose("config", overrides=["experiment=mission"]))
for assignment in ("index", "matching"):
    metrics, _ = scored_metrics(
        partial(RelayPolicy, assignment=assignment), cfg, episodes=64,
        seed=cfg.experiment.eval_seed, device=torch.device("cpu"), sampled=False,
    )  # fmt: skip
    print(
        f"relay, assignment={assignment}: score {metrics['score']:.3f}, team return "
        f"{metrics['team_return_mean']:.0f}, coverage {metrics['coverage_final']:.3f}, "
        f"connected {metrics['connected_rate']:.3f}, UAVs away {metrics['n_flying_mean']:.2f}"
    )
