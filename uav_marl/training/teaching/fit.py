"""The fitting step every teacher shares: rollouts of whole episodes, the gradient steps on a
teacher's labels and on the critic's targets (:class:`Fit`), the critic's explained variance,
and the student's greedy score on the evaluation seeds. A teacher module
(:mod:`~uav_marl.training.teaching.dagger`, :mod:`~uav_marl.training.teaching.expert_iteration`)
decides *what* the labels are; this module fits them."""

from __future__ import annotations

from collections.abc import Callable

import torch
from tensordict import TensorDictBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from uav_marl.config import Config, WarmStartConfig
from uav_marl.evaluation.score import normalised_score, scored_metrics
from uav_marl.modules import find_slot_head
from uav_marl.objectives import greedy_agreement, slot_head_loss, teacher_log_likelihood

SUMMARY_FILE = "warm_start.json"
# The warm start's own stream of layouts: experiment.seed + this, apart from the training env's.
LAYOUT_SEED_OFFSET = 7919


def rollout(env, policy, steps: int, frames: int, greedy: bool) -> TensorDictBase:
    """``ceil(frames / (num_envs * steps))`` rollouts of whole episodes, ``[R * num_envs, T]``."""
    per = env.batch_size.numel() * steps
    mode = ExplorationType.DETERMINISTIC if greedy else ExplorationType.RANDOM
    parts = []
    with torch.no_grad(), set_exploration_type(mode):
        for _ in range(-(-frames // per)):
            parts.append(env.rollout(steps, policy, break_when_any_done=False))
    return torch.cat(parts, 0)


class Fit:
    """Gradient steps on the teacher's labels (all data so far) and on the critic's targets
    (the latest student rollout), with their own Adam. A policy with a slot head also fits
    the head to the teacher's allocation in the labels, weighted ``slot_coeff``."""

    def __init__(
        self,
        loss,
        ws: WarmStartConfig,
        max_grad_norm: float,
        slot_coeff: float = 1.0,
        fresh: Callable[[int], TensorDictBase] | None = None,
    ):
        self.loss, self.ws, self.max_grad_norm = loss, ws, max_grad_norm
        self.params = list(loss.parameters())
        self.optimizer = torch.optim.Adam(self.params, lr=ws.lr)
        self.steps = 0
        self.slot_head = find_slot_head(loss.actor_network)
        self.slot_coeff = slot_coeff
        # States of fresh layouts for the head's term of every step (ws.slot_fit_fresh of
        # them, from ``fresh(count)``), beside the labels' own.
        self.fresh = fresh if ws.slot_fit_fresh else None

    def critic_error(self, batch: TensorDictBase) -> torch.Tensor:
        """Mean squared error of the critic in the value normaliser's space (per agent)."""
        critic = self.loss.critic_network
        keys = self.loss.tensor_keys
        value = critic(batch.select(*critic.in_keys).clone(False)).get(keys.value)
        target = batch.get(keys.value_target)
        norm = self.loss.value_norm
        if norm is not None:
            value, target = norm.normalize(value), norm.normalize(target)
        return (value - target).pow(2).mean()

    def __call__(self, labels: TensorDictBase, critic_data: TensorDictBase | None) -> dict:
        actor = self.loss.actor_network
        stats = {"loss": [], "loss_critic": []}
        if self.slot_head is not None:
            stats.update(loss_slot=[], slot_accuracy=[])
        for _ in range(self.ws.steps):
            batch = labels[torch.randint(labels.shape[0], (self.ws.minibatch,))]
            log_prob, _ = teacher_log_likelihood(actor, batch, decoder_inputs=self.ws.clone_inputs)
            total = -log_prob.mean()
            stats["loss"].append(total.detach())
            if self.slot_head is not None:
                slot_loss, hit, _ = slot_head_loss(self.slot_head, batch)
                slot_loss = slot_loss.mean()
                if self.fresh is not None:
                    drawn, _, _ = slot_head_loss(self.slot_head, self.fresh(self.ws.slot_fit_fresh))
                    slot_loss = 0.5 * (slot_loss + drawn.mean())
                stats["loss_slot"].append(slot_loss.detach())
                stats["slot_accuracy"].append(hit.float().mean())
                total = total + self.slot_coeff * slot_loss
            if critic_data is not None and self.ws.critic_coeff > 0:
                rows = torch.randint(critic_data.shape[0], (self.ws.minibatch,))
                error = self.critic_error(critic_data[rows])
                stats["loss_critic"].append(error.detach())
                total = total + self.ws.critic_coeff * error
            self.optimizer.zero_grad(set_to_none=True)
            total.backward()
            torch.nn.utils.clip_grad_norm_(self.params, self.max_grad_norm)
            self.optimizer.step()
            self.steps += 1
        return {k: float(torch.stack(v).mean()) if v else float("nan") for k, v in stats.items()}


@torch.no_grad()
def slot_figures(head, data: TensorDictBase, position_scale: float) -> dict[str, float]:
    """A slot head's figures on rollout ``data`` labelled with the teacher's allocation (held
    out: not trained on yet): the share of UAV-steps whose choice is right
    (``slot_accuracy``), the median distance of the predicted slot from the teacher's
    (``slot_error_median``, env units) and the shares of UAV-steps beyond 0.1 and 0.5 units
    (``slot_beyond_0.1``, ``slot_beyond_0.5``)."""
    _, hit, error = slot_head_loss(head, data)
    error = error.flatten() * position_scale
    return {
        "slot_accuracy": float(hit.float().mean()),
        "slot_error_median": float(error.median()),
        "slot_beyond_0.1": float((error > 0.1).float().mean()),
        "slot_beyond_0.5": float((error > 0.5).float().mean()),
    }


@torch.no_grad()
def explained_variance(loss, data: TensorDictBase) -> float:
    """``1 - Var(target - value) / Var(target)`` of the critic on ``data`` (after
    ``compute_advantage``), in reward units."""
    keys = loss.tensor_keys
    value, target = data.get(keys.value), data.get(keys.value_target)
    return float(1 - (target - value).var() / (target.var() + 1e-8))


def greedy_score(
    policy, cfg: Config, episodes: int, device, yardstick: dict | None = None
) -> dict[str, float]:
    """``score``, ``coverage_final`` and ``connected_rate`` of ``policy``'s greedy episodes on
    the evaluation seeds (:func:`~uav_marl.evaluation.scored_metrics`; the training's generators
    untouched)."""
    with torch.random.fork_rng(devices=[]):
        metrics, _ = scored_metrics(
            policy, cfg, episodes=episodes, seed=cfg.experiment.eval_seed, device=device,
            sampled=False,
        )  # fmt: skip
    out = {k: metrics[k] for k in ("score", "coverage_final", "connected_rate")}
    if yardstick is not None:  # best-known returns of the same episodes: score_best
        best = sum(yardstick["best"]) / len(yardstick["best"])
        stay = metrics["stay/team_return_mean"]
        out["score_best"] = normalised_score(metrics["team_return_mean"], stay, best)
    return out


__all__ = [
    "SUMMARY_FILE",
    "Fit",
    "explained_variance",
    "greedy_agreement",
    "greedy_score",
    "rollout",
    "slot_figures",
]
