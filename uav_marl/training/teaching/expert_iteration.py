"""The planner as a teacher: expert iteration, ``uav-marl-train warm_start=planner``.

The planner (:mod:`uav_marl.planning`) finds better episodes than any policy we have, but it
knows the landmarks and the dynamics and takes seconds per episode: a teacher, not a policy.
This warm start amortises it into the policy before PPO (Anthony et al. 2017's expert
iteration; DAgger's point, Ross et al. 2011, that the student must be corrected on its own
states):

0. **Plans**: ``teacher_frames / max_steps`` training layouts, planned with ``planner.*``
   (from the relay's sequence: never below the relay), each plan replayed through the
   training env to record the observations the student sees there; the policy is fitted to
   the plans' actions (``steps`` minibatches).
1. **Rounds** (``rounds + critic_rounds``): the student flies ``round_frames / max_steps``
   fresh training layouts greedily; its own sequences seed the planner
   (``planner.init=policy``, ``round_iterations`` CEM iterations from a distribution that
   puts ``round_confidence`` on the student's action: a plan never returns less than the
   student there), the improved plans are simplified back towards the student
   wherever that costs no return (``planner.simplify_rounds``: what the student need not
   change, it is not asked to), replayed, and added to the data; the policy is fitted on
   every plan so far, the critic on the returns of a sampled student rollout (GAE, as the
   relay's warm start does).

Each round logs the student's greedy score on the evaluation seeds (and ``score_best`` with
``warm_start.yardstick``), the plans' return over the student's own on the same layouts, the
held-out agreement (the student's greedy action against the plan's, on the plan's states,
before it is fitted to them), the share of the student's decisions the plan changed, and the
seconds planning and fitting. Planning seconds are training time (a plan read from the cache
counts the seconds it took to make). The plans go to ``<run>/teacher_plans.pt`` (layouts and
actions: the teacher term of PPO replays them, :class:`PlanDemonstrations`).

Training layouts come from their own seed (``warm_start.layout_seed``, default
``experiment.seed + 7919``); one equal to the evaluation seed, or any layout equal to an
evaluation episode's, is refused by name: the planner never sees an evaluation episode.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import asdict, replace
from pathlib import Path

import torch
from tensordict import TensorDictBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from uav_marl.builders import env_keywords, make_env
from uav_marl.checks import check_range
from uav_marl.config import Config
from uav_marl.objectives import TEACHER_ACTION_KEY, greedy_agreement
from uav_marl.planning import SequencePolicy
from uav_marl.planning.cem import relay_sequences, sequence_returns
from uav_marl.planning.plan_cache import cached_plan, progress_log
from uav_marl.planning.yardstick import best_returns, evaluation_layouts
from uav_marl.training.teaching.fit import LAYOUT_SEED_OFFSET, SUMMARY_FILE, Fit, greedy_score

ACTION_KEY = ("agents", "action")
REWARD_KEY = ("next", "agents", "reward")
PLANS_FILE = "teacher_plans.pt"
log = logging.getLogger("uav_marl.warm_start")


def layout_seed(cfg: Config) -> int:
    """The seed of the training layouts: ``warm_start.layout_seed``, else
    ``experiment.seed + 7919``."""
    seed = cfg.warm_start.layout_seed
    return cfg.experiment.seed + LAYOUT_SEED_OFFSET if seed is None else int(seed)


def check_layout_seed(cfg: Config) -> None:
    """Refuse a training-layout seed that is the evaluation seed, by name."""
    seed = layout_seed(cfg)
    if seed == cfg.experiment.eval_seed:
        named = (
            "warm_start.layout_seed"
            if cfg.warm_start.layout_seed is not None
            else ("experiment.seed + 7919 (warm_start.layout_seed=null)")
        )
        raise ValueError(
            f"{named} = {seed} is experiment.eval_seed: the planner teacher plans training "
            "layouts only, never the evaluation episodes; pick another warm_start.layout_seed"
        )


def check(cfg: Config) -> None:
    """The planner teacher's own keys: ``warm_start.round_*``, ``planner.*`` and the training
    layouts' seed (never the evaluation seed)."""
    ws = cfg.warm_start
    check_range("warm_start.round_iterations", ws.round_iterations, 0, integer=True)
    check_range("warm_start.round_confidence", ws.round_confidence, 0, 1)
    if ws.teacher_kwargs:
        raise ValueError(
            f"warm_start.teacher_kwargs {ws.teacher_kwargs} are a scripted teacher's: the "
            "planner's keys are planner.*"
        )
    cfg.planner.check()
    check_layout_seed(cfg)


def evaluation_guard(cfg: Config) -> torch.Tensor:
    """The layouts ``[E, m, 2]`` of the largest evaluation the run makes on
    ``experiment.eval_seed`` (an evaluation of fewer episodes meets the first of them)."""
    episodes = max(cfg.experiment.eval_episodes, cfg.warm_start.eval_episodes, 1)
    return evaluation_layouts(cfg.env, episodes=episodes, seed=cfg.experiment.eval_seed)


def refuse_evaluation_layouts(layouts: torch.Tensor, guard: torch.Tensor) -> None:
    """Raise when any training layout ``[L, m, 2]`` is one of the evaluation layouts
    ``guard [E, m, 2]``."""
    same = (layouts.cpu()[:, None] == guard[None]).flatten(2).all(-1)  # [L, E]
    if bool(same.any()):
        hit = same.any(1).nonzero()[0].item()
        raise ValueError(
            f"training layout {hit} is an evaluation episode's (experiment.eval_seed="
            "…): the planner teacher never plans evaluation layouts; set "
            "warm_start.layout_seed to a seed of its own"
        )


def team_return(data: TensorDictBase) -> torch.Tensor:
    """Each episode's team return ``[E]`` of a rollout ``[E, T]``."""
    return data.get(REWARD_KEY).sum((-3, -2, -1))


def fly(env, policy, steps: int, *, greedy: bool, layouts=None) -> TensorDictBase:
    """One episode of every swarm of ``env`` ``[E, T]`` (from a reset at ``layouts`` when
    given), greedy or sampled."""
    base = env.base_env
    if layouts is None:
        td = env.reset()
    else:
        with base.landmarks_at(layouts):
            td = env.reset()
    mode = ExplorationType.DETERMINISTIC if greedy else ExplorationType.RANDOM
    with torch.no_grad(), set_exploration_type(mode):
        return env.rollout(
            steps, policy, auto_reset=False, tensordict=td, break_when_any_done=False
        )


def replay_plans(env, actions: torch.Tensor, layouts: torch.Tensor, expected: torch.Tensor):
    """The plans ``actions [E, T, n]`` flown through ``env`` from ``layouts``: ``[E, T]``
    frames with the plan's action also at the teacher's key. The replay must give the
    planned returns ``expected [E]`` (the env is deterministic after its reset)."""
    data = fly(env, SequencePolicy(actions), actions.shape[1], greedy=True, layouts=layouts)
    got = team_return(data)
    if not torch.allclose(got, expected.to(got), rtol=1e-4, atol=1e-2):
        raise RuntimeError(
            f"a replayed plan did not return what it was planned to (largest gap "
            f"{float((got - expected.to(got)).abs().max()):.3g}): the training env and the "
            "planner's env keys differ"
        )
    data.set(TEACHER_ACTION_KEY, data.get(ACTION_KEY).clone())
    return data


class PlanStore:
    """Every plan the teacher made: layouts ``[L, m, 2]``, actions ``[L, T, n]`` and returns
    ``[L]``; saved to ``teacher_plans.pt`` for the teacher term (:class:`PlanDemonstrations`)."""

    def __init__(self):
        self.layouts, self.actions, self.returns = [], [], []

    def add(self, layouts, actions, returns) -> None:
        self.layouts.append(layouts.cpu())
        self.actions.append(actions.cpu().to(torch.int8))
        self.returns.append(returns.cpu())

    def count(self) -> int:
        return int(sum(len(r) for r in self.returns))

    def state(self) -> dict:
        return {
            "layouts": torch.cat(self.layouts),
            "actions": torch.cat(self.actions),
            "returns": torch.cat(self.returns),
        }


def expert_iteration(loss, cfg: Config, device, run_dir: Path | None = None) -> dict:
    """Expert iteration into ``loss``'s policy (the module docstring) with the shared fitting
    step (:class:`~uav_marl.training.teaching.fit.Fit`) and greedy score; returns the summary
    of :func:`planner_warm_start` without its seconds (the plans go to
    ``run_dir/teacher_plans.pt``)."""
    check_layout_seed(cfg)
    ws, steps = cfg.warm_start, cfg.env.max_steps
    fit = Fit(loss, ws, cfg.algo.max_grad_norm)

    def evaluate(actor, yardstick) -> dict:
        return greedy_score(actor, cfg, ws.eval_episodes, device, yardstick)

    per_round = max(1, math.ceil(ws.round_frames / steps))
    first = math.ceil(ws.teacher_frames / steps)
    env = make_env(
        cfg.env, cfg.algo, cfg.model, num_envs=per_round, device=device, seed=layout_seed(cfg)
    )
    guard = evaluation_guard(cfg)
    kwargs = env_keywords(cfg.env)
    actor = loss.actor_network
    keep = list(dict.fromkeys([*actor.in_keys, TEACHER_ACTION_KEY]))
    yardstick = None
    if ws.yardstick and ws.eval_episodes:
        yardstick = best_returns(
            cfg.env, episodes=ws.eval_episodes, seed=cfg.experiment.eval_seed, config=cfg.planner
        )
    store, labels, rounds = PlanStore(), None, []
    # cached_plan_s: the seconds the plans read from the cache took to make less the read,
    # added to the run's wall time so that a cache hit costs its run what planning did.
    totals = {"plan_s": 0.0, "cached_plan_s": 0.0, "fit_s": 0.0, "eval_s": 0.0, "frames": 0}

    def plan(layouts, config, init_actions=None):
        started = time.perf_counter()
        # Progress of the long first plans only (a round's few iterations take seconds).
        progress = (
            progress_log("planner teacher:", config.iterations) if init_actions is None else None
        )
        result, cached = cached_plan(
            kwargs, layouts, config, device=device, init_actions=init_actions, progress=progress
        )
        spent = time.perf_counter() - started
        # A cached plan counts the seconds it took to make (when known), not the read.
        seconds = result.seconds if cached and math.isfinite(result.seconds) else spent
        totals["plan_s"] += seconds
        totals["cached_plan_s"] += seconds - spent
        return result, seconds

    def add_labels(data):
        nonlocal labels
        fresh = data.select(*keep).reshape(-1)
        labels = fresh if labels is None else torch.cat([labels, fresh], 0)

    def record(row: dict, fit_stats: dict, fit_s: float) -> None:
        started = time.perf_counter()
        row.update(fit_stats, fit_s=fit_s)
        if ws.eval_episodes:
            row.update(evaluate(actor, yardstick))
        totals["eval_s"] += time.perf_counter() - started
        rounds.append(row)
        shown = {k: round(v, 4) if isinstance(v, float) else v for k, v in row.items()}
        log.info("planner teacher round %d: %s", row["round"], shown)

    # Round 0: plans of fresh training layouts from the relay's sequences (planner.*).
    if first:
        plans_s, gains = 0.0, []
        for _ in range(math.ceil(first / per_round)):
            layouts = env.reset()["landmark_position"].clone()
            refuse_evaluation_layouts(layouts, guard)
            result, seconds = plan(layouts, cfg.planner)
            plans_s += seconds
            store.add(layouts, result.actions, result.returns)
            data = replay_plans(env, result.actions, layouts, result.returns)
            totals["frames"] += data.numel()
            add_labels(data)
            relay_return, stay_return = references(kwargs, layouts, steps, device)
            gains.append((result.returns - stay_return).sum() / (relay_return - stay_return).sum())
        started = time.perf_counter()
        stats = fit(labels, None)
        record(
            {"round": 0, "plans": store.count(),
             "plan_score_relay_scale": float(torch.tensor(gains).mean()), "plan_s": plans_s},
            stats, time.perf_counter() - started,
        )  # fmt: skip

    improve = replace(
        cfg.planner,
        init="policy",
        iterations=ws.round_iterations,
        init_confidence=ws.round_confidence,
    )
    for index in range(1, ws.rounds + ws.critic_rounds + 1):
        own = fly(env, actor, steps, greedy=True)
        layouts = own.get("landmark_position")[:, 0].clone()
        refuse_evaluation_layouts(layouts, guard)
        own_actions, own_return = own.get(ACTION_KEY), team_return(own)
        result, plan_s = plan(layouts, improve, init_actions=own_actions)
        relay_return, stay_return = references(kwargs, layouts, steps, device)

        def scale(returns, relay=relay_return, stay=stay_return) -> float:
            return float((returns.mean() - stay.mean()) / (relay.mean() - stay.mean()))

        store.add(layouts, result.actions, result.returns)
        data = replay_plans(env, result.actions, layouts, result.returns)
        agreement = greedy_agreement(actor, data)  # held out: not fitted yet
        changed = float((result.actions != own_actions.to(result.actions)).float().mean())
        add_labels(data)
        critic = fly(env, actor, steps, greedy=False)  # the returns PPO's critic will meet
        loss.compute_advantage(critic, normalize=False)
        loss.update_value_norm(critic)
        critic_data = critic.select(*loss.critic_network.in_keys, loss.tensor_keys.value_target)
        totals["frames"] += own.numel() + data.numel() + critic.numel()
        started = time.perf_counter()
        stats = fit(labels, critic_data.reshape(-1))
        record(
            {
                "round": index,
                "plans": store.count(),
                "student_return": float(own_return.mean()),
                "plan_return": float(result.returns.mean()),
                "plan_gain": float((result.returns - own_return.to(result.returns)).mean()),
                "agreement": agreement,
                "changed": changed,
                "student_score_relay_scale": scale(own_return),
                "plan_score_relay_scale": scale(result.returns),
                "plan_s": plan_s,
            },
            stats, time.perf_counter() - started,
        )  # fmt: skip
    if run_dir is not None and store.returns:
        torch.save(store.state(), run_dir / PLANS_FILE)
    last = rounds[-1] if rounds else {}
    summary = {
        "teacher": "planner",
        "plans": store.count(),
        "frames": totals["frames"],
        "gradient_steps": fit.steps,
        "agreement": last.get("agreement", float("nan")),
        "loss": last.get("loss", float("nan")),
        "plan_s": totals["plan_s"],
        "cached_plan_s": totals["cached_plan_s"],
        "fit_s": sum(r["fit_s"] for r in rounds),
        "eval_s": totals["eval_s"],
        "planner": asdict(cfg.planner),
        "round_iterations": ws.round_iterations,
        "round_confidence": ws.round_confidence,
        "clone_inputs": ws.clone_inputs,
    }
    first_row = next((r for r in rounds if r["round"] == 0), None)
    if first_row is not None:  # the first plans' return on the relay's scale (1: the relay)
        summary["plan_score_relay_scale"] = first_row["plan_score_relay_scale"]
    for key in ("score", "score_best", "coverage_final", "connected_rate"):
        if key in last:
            summary[key] = last[key]
    summary["rounds"] = rounds
    return summary


def planner_warm_start(loss, cfg: Config, device, run_dir: Path | None, started: float) -> dict:
    """``warm_start=planner``: :func:`expert_iteration` (counted from ``started``, a
    ``time.perf_counter()``), its summary written to ``run_dir/warm_start.json``; its seconds
    are training time less the per-round evaluations (as the loop's periodic evaluations are
    not training time), plus the seconds the plans read from the cache took to make
    (``cached_plan_s``): a cache hit costs the run's budget what planning them did."""
    summary = expert_iteration(loss, cfg, device, run_dir)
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


def references(kwargs: dict, layouts: torch.Tensor, steps: int, device):
    """The relay's and hovering's team returns ``[E]`` on ``layouts``: the relay's scale of
    the per-round figures (0 hovering, 1 the relay, on the same layouts)."""
    relay = relay_sequences(kwargs, layouts, steps, device=device)[1]
    hover = torch.zeros(layouts.shape[0], steps, kwargs["n_uavs"], dtype=torch.long)
    return relay, sequence_returns(kwargs, layouts, hover, device=device)


class PlanDemonstrations:
    """The teacher term of PPO for the planner (``warm_start=planner algo.teacher_coeff>0``):
    the plans kept in play (kickstarting, Schmitt et al. 2018; DAPG, Rajeswaran et al. 2018).

    The planner cannot label the student's states (a plan is an episode, not a rule), so the
    term is on the plans' own states: every plan of ``teacher_plans.pt`` is replayed once
    through the training env (its observations, decoding orders and the plan's actions,
    ``[F]`` frames), and each PPO rollout frame carries one of them, drawn from torch's
    generator, under :attr:`source` (what the minibatches and chunks keep beside the PPO
    frames; :class:`~uav_marl.objectives.TeacherRegularisedLoss` reads it). The file holds
    the layouts and actions only, so a resumed run replays the same frames.
    """

    source = key = "plan"

    def __init__(self, plans: dict, cfg: Config, actor, device):
        layouts, actions = plans["layouts"], plans["actions"].long()
        env = make_env(
            cfg.env, cfg.algo, cfg.model, num_envs=layouts.shape[0], device=device,
            seed=layout_seed(cfg) + 1,
        )  # fmt: skip
        data = fly(
            env, SequencePolicy(actions.to(device)), actions.shape[1], greedy=True,
            layouts=layouts.to(device),
        )  # fmt: skip
        data.set(TEACHER_ACTION_KEY, data.get(ACTION_KEY).clone())
        keep = list(dict.fromkeys([*actor.in_keys, TEACHER_ACTION_KEY]))
        self.frames = data.select(*keep).reshape(-1)

    @classmethod
    def from_run(cls, run_dir: Path, cfg: Config, actor, device) -> PlanDemonstrations:
        """From ``<run_dir>/teacher_plans.pt`` (written by the warm start)."""
        file = run_dir / PLANS_FILE
        if not file.is_file():
            raise FileNotFoundError(
                f"{file} is missing: warm_start=planner with algo.teacher_coeff > 0 keeps the "
                "warm start's plans in play and reads them from the run directory"
            )
        return cls(torch.load(file, weights_only=True), cfg, actor, device)

    def __call__(self, data: TensorDictBase) -> TensorDictBase:
        rows = torch.randint(self.frames.shape[0], data.shape, device=self.frames.device)
        data.set(self.source, self.frames[rows.reshape(-1)].reshape(data.shape))
        return data
