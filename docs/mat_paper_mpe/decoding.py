"""Why MAT's greedy policy trails its sampled one on the paper's swarm (issue 28): the score of
a checkpoint's policy under sampling at temperatures 1, 0.5 and 0.25 and under argmax
decoding (temperature 0), and the entropy of the policy on the states it visits.

``python docs/mat_paper_mpe/decoding.py NAME=CHECKPOINT [NAME=CHECKPOINT ...] [--episodes 32]``

A temperature ``t`` divides the policy's logits by ``t`` (a forward hook on the module that
writes them: MAT's logit head, called once per agent as the decoder goes, or MAPPO's actor
MLP), so ``t -> 0`` is argmax decoding and every decoding sees the same network. Episodes:
the held-out evaluation seed of the run's config, as ``uav-marl-eval``; the score
normalises by hovering (0) and the relay (1) on the same episodes.
"""

from __future__ import annotations

import argparse

import torch

from uav_marl.evaluation.rollout import run_episodes
from uav_marl.evaluation.score import normalised_score, reference_metrics
from uav_marl.training.checkpoint import load_checkpoint, load_policy

TEMPERATURES = (1.0, 0.5, 0.25)


def logit_module(policy) -> torch.nn.Module:
    """The module whose output is the policy's logits."""
    transformer = getattr(policy, "transformer", None)
    if transformer is not None:
        return transformer.logit_head
    return policy.module[0].module  # MAPPO / IPPO: TensorDictModule(MLP) -> logits


class Temperature:
    """A forward hook dividing the logits by ``t`` and recording their entropy at ``t = 1``."""

    def __init__(self):
        self.t, self.entropies = 1.0, []

    def __call__(self, module, inputs, logits):
        with torch.no_grad():
            self.entropies.append(torch.distributions.Categorical(logits=logits).entropy().mean())
        return logits / self.t


def study(name: str, path: str, episodes: int) -> None:
    policy, cfg = load_policy(load_checkpoint(path), torch.device("cpu"))
    hook = Temperature()
    handle = logit_module(policy).register_forward_hook(hook)
    kwargs = dict(cfg=cfg, episodes=episodes, seed=cfg.experiment.eval_seed, device="cpu")
    refs = reference_metrics(**kwargs)
    stay, relay = refs["stay"]["team_return_mean"], refs["relay"]["team_return_mean"]
    row = []
    for t in TEMPERATURES:
        hook.t, hook.entropies = t, []
        metrics, _ = run_episodes(policy, **kwargs, greedy=False)
        if t == 1.0:
            entropy = float(torch.stack(hook.entropies).mean())
        row.append(
            f"t={t}: {normalised_score(metrics['team_return_mean'], stay, relay):+.2f} "
            f"(cov {metrics['coverage_final']:.2f})"
        )
    hook.t = 1.0
    metrics, _ = run_episodes(policy, **kwargs, greedy=True)
    row.append(
        f"greedy: {normalised_score(metrics['team_return_mean'], stay, relay):+.2f} "
        f"(cov {metrics['coverage_final']:.2f})"
    )
    handle.remove()
    print(f"{name} ({cfg.algo.name}): entropy {entropy:.2f} nats;  " + ";  ".join(row), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="NAME=CHECKPOINT")
    parser.add_argument("--episodes", type=int, default=32)
    args = parser.parse_args()
    torch.set_num_threads(1)
    for spec in args.runs:
        name, _, path = spec.partition("=")
        study(name, path, args.episodes)


if __name__ == "__main__":
    main()
