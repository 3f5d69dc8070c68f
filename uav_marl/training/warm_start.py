"""A warm start from a scripted teacher, for every algorithm: ``uav-marl-train warm_start=relay``.

Before the first PPO iteration (``warm_start.*`` keys, :class:`~uav_marl.config.WarmStartConfig`):

1. **Clone** the teacher: its own rollouts (``teacher_frames``), the policy fitted to its
   actions by maximum likelihood (:func:`~uav_marl.objectives.teacher_log_likelihood`: MAT
   teacher-forced on them, MAPPO/IPPO through their actors), ``steps`` minibatches.
2. **DAgger** (``rounds``): roll out the *student* (sampled actions, ``round_frames``), let
   the teacher label the states it visits, add them to the data and fit again on all of it.
   Plain cloning drifts off the states it was shown (compounding error); the teacher's labels
   on the student's own states are what brings it back.
3. **Critic**: every round also fits the critic to the returns of the student's rollout
   (GAE with the run's ``gamma`` and ``lmbda``; the value normaliser is fed them as in PPO),
   and ``critic_rounds`` more rounds at the end fit it to the final student, so PPO's first
   advantages are not noise (actor-only cloning is known to collapse under PPO).

Each round logs the *held-out* agreement: the share of UAV decisions on the new rollout (not
yet trained on) where the student's greedy action is the teacher's. At the end the student's
greedy score on the evaluation seeds, before any PPO. The summary goes to ``warm_start.json``,
the checkpoint, ``eval_metrics.json`` and the report, so a taught run never reads as pure RL.

``algo.teacher_coeff`` adds the teacher's cross-entropy on every PPO batch afterwards
(:class:`~uav_marl.objectives.TeacherRegularisedLoss`), decaying by ``algo.teacher_decay``
per iteration; :class:`TeacherLabels` writes the teacher's actions into the rollouts.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import torch
from tensordict import TensorDictBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from uav_marl.algorithms import AlgorithmConfig
from uav_marl.builders import make_env
from uav_marl.checks import check_range
from uav_marl.config import Config, WarmStartConfig
from uav_marl.envs import RelayPolicy
from uav_marl.evaluation.score import normalised_score, scored_metrics
from uav_marl.objectives import TEACHER_ACTION_KEY, greedy_agreement, teacher_log_likelihood
from uav_marl.objectives.teacher import DECODER_INPUTS

# The scripted policies that can teach by labelling any state (any policy beside the env
# that writes actions), and the planner, which teaches by plans of whole episodes
# (uav_marl.training.expert_iteration).
TEACHERS = {"relay": RelayPolicy}
PLANNER_TEACHER = "planner"
ALL_TEACHERS = sorted([*TEACHERS, PLANNER_TEACHER])
ACTION_KEY = ("agents", "action")
SUMMARY_FILE = "warm_start.json"
log = logging.getLogger("uav_marl.warm_start")


def check_warm_start(cfg: Config) -> None:
    """Range checks of ``warm_start.*`` and of the teacher term's ``algo.teacher_*``."""
    ws = cfg.warm_start
    if ws.teacher is not None and ws.teacher not in ALL_TEACHERS:
        raise ValueError(
            f"warm_start.teacher must be null or one of {ALL_TEACHERS}, got {ws.teacher!r}"
        )
    if ws.clone_inputs not in DECODER_INPUTS:
        raise ValueError(
            f"warm_start.clone_inputs must be one of {list(DECODER_INPUTS)}, got "
            f"{ws.clone_inputs!r}"
        )
    check_range("algo.teacher_coeff", cfg.algo.teacher_coeff, 0)
    check_range("algo.teacher_decay", cfg.algo.teacher_decay, 0, 1, low_open=True)
    if cfg.algo.teacher_coeff > 0 and ws.teacher is None:
        raise ValueError(
            f"algo.teacher_coeff={cfg.algo.teacher_coeff} needs a teacher: pass warm_start=relay "
            "(warm_start.teacher_frames=0 warm_start.rounds=0 for the PPO term alone)"
        )
    if ws.teacher is None:
        return
    for name, minimum in (
        ("teacher_frames", 0),
        ("rounds", 0),
        ("round_frames", 1),
        ("critic_rounds", 0),
        ("steps", 0),
        ("minibatch", 1),
        ("eval_episodes", 0),
    ):
        check_range(f"warm_start.{name}", getattr(ws, name), minimum, integer=True)
    check_range("warm_start.lr", ws.lr, 0, low_open=True)
    check_range("warm_start.critic_coeff", ws.critic_coeff, 0)
    if ws.teacher == PLANNER_TEACHER:
        check_range("warm_start.round_iterations", ws.round_iterations, 0, integer=True)
        check_range("warm_start.round_confidence", ws.round_confidence, 0, 1)
        if ws.teacher_kwargs:
            raise ValueError(
                f"warm_start.teacher_kwargs {ws.teacher_kwargs} are a scripted teacher's: the "
                "planner's keys are planner.*"
            )
        cfg.planner.check()
        from uav_marl.training.expert_iteration import check_layout_seed

        check_layout_seed(cfg)


def is_taught(cfg: Config) -> bool:
    """Whether a run learns from a teacher (warm start, or the teacher term in PPO)."""
    return cfg.warm_start.teacher is not None


def taught_by(cfg: Config) -> str:
    """The label of a run's teacher: ``taught by the planner`` / ``taught by the relay``;
    ``pure RL`` without one (logs, reports and READMEs say it so)."""
    return (
        "pure RL" if cfg.warm_start.teacher is None else f"taught by the {cfg.warm_start.teacher}"
    )


def teacher_phrase(cfg: Config) -> str:
    """What taught it, in a sentence: ``scripted relay`` or ``planner, which knows the
    layouts and the dynamics``."""
    if cfg.warm_start.teacher == PLANNER_TEACHER:
        return "planner, which knows the layouts and the dynamics,"
    return f"scripted {cfg.warm_start.teacher}"


def teacher_coeff_at(algo: AlgorithmConfig, iteration: int) -> float:
    """The teacher term's weight in PPO iteration ``iteration`` (1-based):
    ``algo.teacher_coeff * algo.teacher_decay ** (iteration - 1)``."""
    return algo.teacher_coeff * algo.teacher_decay ** (iteration - 1)


class TeacherLabels:
    """Writes a scripted teacher's actions ``[*B, n]`` at ``key`` into rollouts ``[*B]`` (any
    leading dims: one batched call, the teacher reads the env's state keys). ``kwargs`` go to
    the teacher's constructor (``warm_start.teacher_kwargs``)."""

    source = None  # the teacher term is on the rollout's own frames

    def __init__(self, name: str, env, key=TEACHER_ACTION_KEY, **kwargs):
        try:
            self.teacher = TEACHERS[name](env, **kwargs)
        except TypeError as err:
            raise ValueError(
                f"warm_start.teacher_kwargs {kwargs} do not fit {name}: {err}"
            ) from err
        self.key = key

    @torch.no_grad()
    def __call__(self, data: TensorDictBase) -> TensorDictBase:
        labelled = self.teacher(data.select(*self.teacher.in_keys).clone(False))
        data.set(self.key, labelled.get(ACTION_KEY))
        return data


def _rollout(env, policy, steps: int, frames: int, greedy: bool) -> TensorDictBase:
    """``ceil(frames / (num_envs * steps))`` rollouts of whole episodes, ``[R * num_envs, T]``."""
    per = env.batch_size.numel() * steps
    mode = ExplorationType.DETERMINISTIC if greedy else ExplorationType.RANDOM
    parts = []
    with torch.no_grad(), set_exploration_type(mode):
        for _ in range(-(-frames // per)):
            parts.append(env.rollout(steps, policy, break_when_any_done=False))
    return torch.cat(parts, 0)


_greedy_agreement = greedy_agreement  # the held-out agreement of every round


class _Fit:
    """Gradient steps on the teacher's labels (all data so far) and on the critic's targets
    (the latest student rollout), with their own Adam."""

    def __init__(self, loss, ws: WarmStartConfig, max_grad_norm: float):
        self.loss, self.ws, self.max_grad_norm = loss, ws, max_grad_norm
        self.params = list(loss.parameters())
        self.optimizer = torch.optim.Adam(self.params, lr=ws.lr)
        self.steps = 0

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
        for _ in range(self.ws.steps):
            batch = labels[torch.randint(labels.shape[0], (self.ws.minibatch,))]
            log_prob, _ = teacher_log_likelihood(actor, batch, decoder_inputs=self.ws.clone_inputs)
            total = -log_prob.mean()
            stats["loss"].append(total.detach())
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
def explained_variance(loss, data: TensorDictBase) -> float:
    """``1 - Var(target - value) / Var(target)`` of the critic on ``data`` (after
    ``compute_advantage``), in reward units."""
    keys = loss.tensor_keys
    value, target = data.get(keys.value), data.get(keys.value_target)
    return float(1 - (target - value).var() / (target.var() + 1e-8))


def warm_start(loss, cfg: Config, device, run_dir: Path | None = None) -> dict:
    """Clone ``cfg.warm_start.teacher`` into ``loss``'s policy and fit its critic (see the
    module's docstring); returns the summary (also written to ``run_dir/warm_start.json``).

    The rollouts run in envs of their own (``collector.num_envs`` of them, seeded from
    ``experiment.seed`` apart from the training env's), and every draw comes from torch's
    global generator, so a warm start is repeatable from the run's seed."""
    check_warm_start(cfg)
    ws, started = cfg.warm_start, time.perf_counter()
    if ws.teacher == PLANNER_TEACHER:
        return _planner_warm_start(loss, cfg, device, run_dir, started)
    steps = cfg.env.max_steps
    num_envs = max(1, min(cfg.collector.num_envs, -(-ws.round_frames // steps)))
    env = make_env(
        cfg.env, cfg.algo, cfg.model, num_envs=num_envs, device=device,
        seed=cfg.experiment.seed + 7919,
    )  # fmt: skip
    label = TeacherLabels(ws.teacher, env, **ws.teacher_kwargs)
    actor = loss.actor_network
    keep = list(dict.fromkeys([*actor.in_keys, TEACHER_ACTION_KEY]))
    fit = _Fit(loss, ws, cfg.algo.max_grad_norm)
    rounds: list[dict] = []
    frames = 0
    labels = None
    if ws.teacher_frames:
        shown = label(_rollout(env, label.teacher, steps, ws.teacher_frames, greedy=True))
        frames += shown.numel()
        labels = shown.select(*keep).reshape(-1)
        rounds.append({"round": 0, "frames": shown.numel(), **fit(labels, None)})
        log.info("warm start: cloned %s on %d frames: loss %.3f", ws.teacher, frames,
                 rounds[-1]["loss"])  # fmt: skip
    for index in range(1, ws.rounds + ws.critic_rounds + 1):
        data = label(_rollout(env, actor, steps, ws.round_frames, greedy=False))
        frames += data.numel()
        agreement = _greedy_agreement(actor, data)  # held out: not trained on yet
        loss.compute_advantage(data, normalize=False)
        loss.update_value_norm(data)
        fresh = data.select(*keep).reshape(-1)
        labels = fresh if labels is None else torch.cat([labels, fresh], 0)
        critic_data = data.select(*loss.critic_network.in_keys, loss.tensor_keys.value_target)
        stats = fit(labels, critic_data.reshape(-1))
        rounds.append(
            {
                "round": index,
                "frames": data.numel(),
                "agreement": agreement,
                "coverage": float(data.get(("next", "coverage"))[:, -1].mean()),
                "connected_rate": float(data.get(("next", "connected")).float().mean()),
                "explained_variance": explained_variance(loss, data),
                **stats,
            }
        )
        log.info(
            "warm start round %d: agreement %.3f, coverage %.2f, connected %.2f, loss %.3f, "
            "critic %.3f", index, agreement, rounds[-1]["coverage"],
            rounds[-1]["connected_rate"], stats["loss"], stats["loss_critic"],
        )  # fmt: skip
    summary = {
        "teacher": ws.teacher,
        "frames": frames,
        "gradient_steps": fit.steps,
        "agreement": rounds[-1].get("agreement", float("nan")) if rounds else float("nan"),
        "loss": rounds[-1]["loss"] if rounds else float("nan"),
    }
    if ws.eval_episodes:
        summary.update(greedy_score(actor, cfg, ws.eval_episodes, device))
    summary["seconds"] = time.perf_counter() - started
    summary["rounds"] = rounds
    if run_dir is not None:
        (run_dir / SUMMARY_FILE).write_text(json.dumps(summary, indent=2))
    log.info("warm start done in %.0f s: %s", summary["seconds"],
             {k: v for k, v in summary.items() if k != "rounds"})  # fmt: skip
    return summary


def _planner_warm_start(loss, cfg: Config, device, run_dir: Path | None, started) -> dict:
    """``warm_start=planner``: expert iteration (:mod:`uav_marl.training.expert_iteration`)
    with this module's fitting step and greedy score; its seconds are training time less the
    per-round evaluations (as the loop's periodic evaluations are not training time), plus the
    seconds the plans read from the cache took to make (``cached_plan_s``): a cache hit costs
    the run's budget what planning them did."""
    from uav_marl.training.expert_iteration import planner_warm_start

    ws = cfg.warm_start
    fit = _Fit(loss, ws, cfg.algo.max_grad_norm)

    def evaluate(actor, yardstick) -> dict:
        return greedy_score(actor, cfg, ws.eval_episodes, device, yardstick)

    summary = planner_warm_start(loss, cfg, device, run_dir, fit, evaluate)
    rounds = summary.pop("rounds")
    wall = time.perf_counter() - started
    summary["seconds"] = wall - summary["eval_s"] + summary["cached_plan_s"]
    summary["rounds"] = rounds
    if run_dir is not None:
        (run_dir / SUMMARY_FILE).write_text(json.dumps(summary, indent=2))
    log.info("warm start (taught by the planner) done in %.0f s (%.0f s planning): %s",
             summary["seconds"], summary["plan_s"],
             {k: v for k, v in summary.items() if k not in ("rounds", "planner")})  # fmt: skip
    return summary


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


def summary_scalars(summary: dict) -> dict[str, float]:
    """``warm_start/*`` scalars of a summary for the loggers, at step 0 (its seconds as
    ``time/warm_start_s``, with the other timings)."""
    keys = ("agreement", "loss", "score", "coverage_final", "connected_rate", "frames")
    scalars = {f"warm_start/{k}": float(summary[k]) for k in keys if k in summary}
    return {**scalars, "time/warm_start_s": float(summary["seconds"])}
