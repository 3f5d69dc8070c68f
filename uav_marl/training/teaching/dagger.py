"""DAgger from a scripted teacher (the relay), for every algorithm: ``warm_start=relay``.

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

A new scripted teacher (any policy beside the env that reads its state keys and writes
``("agents", "action")``) is one entry of :data:`SCRIPTED_TEACHERS`; the fitting step is
:mod:`~uav_marl.training.teaching.fit`'s.
"""

from __future__ import annotations

import json
import logging
import time
from functools import partial
from pathlib import Path

import torch
from tensordict import TensorDictBase

from uav_marl.builders import make_env
from uav_marl.config import Config
from uav_marl.envs import RelayPolicy
from uav_marl.envs.heuristics import (
    allocation_classes,
    allocation_fractions,
    hub_candidate_count,
)
from uav_marl.modules import find_slot_head
from uav_marl.objectives import TEACHER_ACTION_KEY, TEACHER_SLOT_CLASS_KEY, TEACHER_SLOT_KEY
from uav_marl.training.teaching.fit import (
    LAYOUT_SEED_OFFSET,
    SUMMARY_FILE,
    Fit,
    explained_variance,
    greedy_agreement,
    greedy_score,
    rollout,
    slot_figures,
)
from uav_marl.training.teaching.fresh_states import fresh_states, pretrain_slot_head

# The scripted policies that teach by labelling any state the student reaches.
SCRIPTED_TEACHERS = {"relay": RelayPolicy}
ACTION_KEY = ("agents", "action")
log = logging.getLogger("uav_marl.warm_start")


class TeacherLabels:
    """Writes a scripted teacher's actions ``[*B, n]`` at ``key`` into rollouts ``[*B]`` (any
    leading dims: one batched call, the teacher reads the env's state keys). ``kwargs`` go to
    the teacher's constructor (``warm_start.teacher_kwargs``).

    With ``slots=True`` also the teacher's allocation, for a policy's slot head: each UAV's
    class (:func:`~uav_marl.envs.heuristics.allocation_classes`) at
    :data:`~uav_marl.objectives.TEACHER_SLOT_CLASS_KEY` and its slot relative to it, in the
    observation's units, at :data:`~uav_marl.objectives.TEACHER_SLOT_KEY` (a teacher with an
    ``allocation`` method: the relay). In the air relay's tree the class is ``place H + hub``
    (:class:`~uav_marl.modules.AirSlotHead`) and the slot three-dimensional."""

    source = None  # the teacher term is on the rollout's own frames

    def __init__(
        self,
        name: str,
        env,
        key=TEACHER_ACTION_KEY,
        slots: bool = False,
        fractions: torch.Tensor | None = None,
        **kwargs,
    ):
        try:
            self.teacher = SCRIPTED_TEACHERS[name](env, **kwargs)
        except TypeError as err:
            raise ValueError(
                f"warm_start.teacher_kwargs {kwargs} do not fit {name}: {err}"
            ) from err
        self.env, self.key = env, key
        self.slots = bool(slots)
        self.keys = (key, TEACHER_SLOT_CLASS_KEY, TEACHER_SLOT_KEY) if self.slots else (key,)
        if self.slots:
            if not hasattr(self.teacher, "allocation") or not hasattr(self.teacher, "act"):
                raise ValueError(f"a slot head needs a teacher with an allocation, not {name}")
            swarm = getattr(env, "base_env", env)
            # The head's classes (model.slot_max_chain), else every chain of up to n UAVs.
            self.fractions = allocation_fractions(swarm.n_uavs) if fractions is None else fractions
            self.n_hubs = hub_candidate_count(swarm.n_landmarks)
            scale = swarm.observation_scale() if swarm.normalize_observations else (1.0, 1.0)
            self.position_scale = scale[0]

    @classmethod
    def for_head(cls, name: str, env, head, **kwargs) -> TeacherLabels:
        """The labels a policy whose slot head is ``head`` learns from: the actions, and with a
        head the allocation in the head's own classes (its ``fractions``; None: no head)."""
        fractions = getattr(head, "fractions", None)
        return cls(name, env, slots=head is not None, fractions=fractions, **kwargs)

    @torch.no_grad()
    def __call__(self, data: TensorDictBase) -> TensorDictBase:
        state = data.select(*self.teacher.in_keys).clone(False)
        if not self.slots:
            data.set(self.key, self.teacher(state).get(ACTION_KEY))
            return data
        allocation = self.teacher.allocation(state)  # once, for the slots and the actions
        slot = self.teacher.targets(state, allocation) - state.get(("agents", "position"))
        if allocation.place is None:  # the plane's relay: landmark j at a fraction
            choice = allocation_classes(allocation.weight, self.fractions)
        else:  # the air relay's tree: the UAV's place and the hub's, as one label
            choice = allocation.place * self.n_hubs + allocation.hub.unsqueeze(-1)
        data.set(TEACHER_SLOT_CLASS_KEY, choice)
        data.set(TEACHER_SLOT_KEY, slot / self.position_scale)
        labelled = self.teacher.act(state, allocation)
        data.set(self.key, labelled.get(ACTION_KEY))
        return data


def dagger_warm_start(loss, cfg: Config, device, run_dir: Path | None, started: float) -> dict:
    """Clone ``cfg.warm_start.teacher`` into ``loss``'s policy and fit its critic (see the
    module's docstring); returns the summary (also written to ``run_dir/warm_start.json``).

    ``started``: the ``time.perf_counter()`` the warm start's seconds count from. The rollouts
    run in envs of their own (``collector.num_envs`` of them, seeded from ``experiment.seed``
    apart from the training env's), and every draw comes from torch's global generator, so a
    warm start is repeatable from the run's seed."""
    ws = cfg.warm_start
    steps = cfg.env.max_steps
    num_envs = max(1, min(cfg.collector.num_envs, -(-ws.round_frames // steps)))
    env = make_env(
        cfg.env, cfg.algo, cfg.model, num_envs=num_envs, device=device,
        seed=cfg.experiment.seed + LAYOUT_SEED_OFFSET,
    )  # fmt: skip
    actor = loss.actor_network
    head = find_slot_head(actor)
    label = TeacherLabels.for_head(ws.teacher, env, head, **ws.teacher_kwargs)
    keep = list(dict.fromkeys([*actor.in_keys, *label.keys]))
    draw = None if head is None else partial(fresh_states, label)  # states of fresh layouts
    fit = Fit(loss, ws, cfg.algo.max_grad_norm, cfg.algo.slot_coeff, draw)
    rounds: list[dict] = []
    frames = 0
    labels = None
    pretrained = None
    if head is not None and ws.slot_steps:
        pretrained = pretrain_slot_head(head, label, ws)
        log.info("warm start: slot head fitted on %d states of fresh layouts in %.0f s: "
                 "held-out accuracy %.3f", pretrained["states"], pretrained["seconds"],
                 pretrained["accuracy"])  # fmt: skip
    if ws.teacher_frames:
        shown = label(rollout(env, label.teacher, steps, ws.teacher_frames, greedy=True))
        frames += shown.numel()
        labels = shown.select(*keep).reshape(-1)
        rounds.append({"round": 0, "frames": shown.numel(), **fit(labels, None)})
        log.info("warm start: cloned %s on %d frames: loss %.3f", ws.teacher, frames,
                 rounds[-1]["loss"])  # fmt: skip
    for index in range(1, ws.rounds + ws.critic_rounds + 1):
        data = label(rollout(env, actor, steps, ws.round_frames, greedy=False))
        frames += data.numel()
        agreement = greedy_agreement(actor, data)  # held out: not trained on yet
        slots = {} if head is None else slot_figures(head, data, label.position_scale)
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
                **{f"held_out_{k}": v for k, v in slots.items()},
                **stats,
            }
        )
        log.info(
            "warm start round %d: agreement %.3f, coverage %.2f, connected %.2f, loss %.3f, "
            "critic %.3f%s", index, agreement, rounds[-1]["coverage"],
            rounds[-1]["connected_rate"], stats["loss"], stats["loss_critic"],
            "".join(f", {k} {v:.3f}" for k, v in slots.items()),
        )  # fmt: skip
    summary = {
        "teacher": ws.teacher,
        "frames": frames,
        "gradient_steps": fit.steps,
        "agreement": rounds[-1].get("agreement", float("nan")) if rounds else float("nan"),
        "loss": rounds[-1]["loss"] if rounds else float("nan"),
    }
    if head is not None:  # the head's figures on the last held-out rollout
        summary["slot_head"] = cfg.model.slot_head  # choice, coordinate, pointer
        if pretrained is not None:
            summary["slot_fresh_layouts"] = pretrained
        if rounds:  # none when the head alone was fitted (teacher_frames=0, rounds=0)
            summary.update({k: v for k, v in rounds[-1].items() if k.startswith("held_out_slot")})
    if ws.eval_episodes:
        summary.update(greedy_score(actor, cfg, ws.eval_episodes, device))
    summary["seconds"] = time.perf_counter() - started
    summary["rounds"] = rounds
    if run_dir is not None:
        (run_dir / SUMMARY_FILE).write_text(json.dumps(summary, indent=2))
    log.info("warm start done in %.0f s: %s", summary["seconds"],
             {k: v for k, v in summary.items() if k != "rounds"})  # fmt: skip
    return summary
