"""A teacher's actions as a training signal: the policy's log-likelihood of them.

Any policy with ``get_dist`` (TorchRL's ``ProbabilisticActor``, :class:`~uav_marl.modules.MATActor`)
scores a teacher's actions stored beside the observations. For MAT the decoder needs the
actions of the agents decoded before each one, and there are two choices
(``decoder_inputs``):

- ``"teacher"`` (teacher forcing): the *teacher's* earlier actions, so the log-likelihood is
  that of the teacher's joint action under the autoregressive policy;
- ``"student"``: the actions the policy itself decodes greedily for the earlier agents, the
  inputs it acts on in a rollout, so that what is fitted and what is flown agree (a clone
  teacher-forced on a teacher's actions meets its own, different, earlier actions when it
  flies, and its later agents were never fitted to those).

A policy whose actions do not feed its later agents (an MLP actor) gives the same numbers
either way.

:class:`TeacherRegularisedLoss` adds ``loss_teacher = coeff * cross-entropy`` to a PPO loss's
terms (the kickstarting / DAPG idea on the PPO batch: the student's own states, labelled by
the teacher), for :class:`~uav_marl.objectives.ChunkedGradient`; the loss module itself, its
parameters and its ``state_dict`` are unchanged.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import LossModule

from uav_marl.checks import check_range

TEACHER_ACTION_KEY = ("agents", "teacher_action")
# A teacher's allocation beside its actions (training time only), for a policy's slot head
# (uav_marl.modules.SlotHead): the class of each UAV [*B, n] and its slot relative to it
# [*B, n, D] in observation units.
TEACHER_SLOT_CLASS_KEY = ("agents", "teacher_slot_class")
TEACHER_SLOT_KEY = ("agents", "teacher_slot")
OBSERVATION_KEY = ("agents", "observation")
ACTION_KEY = ("agents", "action")
DECODER_INPUTS = ("teacher", "student")


def teacher_log_likelihood(
    actor,
    tensordict: TensorDictBase,
    *,
    teacher_action_key: NestedKey = TEACHER_ACTION_KEY,
    action_key: NestedKey = ACTION_KEY,
    decoder_inputs: str = "teacher",
) -> tuple[torch.Tensor, torch.Tensor]:
    """``(log_prob, agree)``: ``log pi(a_teacher | s)`` per agent ``[*B, n]`` (differentiable)
    and whether the policy's most likely action is the teacher's ``[*B, n]`` (bool; for MAT,
    given the earlier agents' actions that ``decoder_inputs`` names: the teacher's, or the
    policy's own greedy ones, see the module docstring).

    ``tensordict`` holds the actor's inputs and the teacher's actions ``[*B, n]`` (long) at
    ``teacher_action_key``; it is not modified."""
    if decoder_inputs not in DECODER_INPUTS:
        raise ValueError(
            f"decoder_inputs must be one of {list(DECODER_INPUTS)}, got {decoder_inputs!r}"
        )
    teacher = tensordict.get(teacher_action_key)
    forced = tensordict.clone(False)
    forced.set(
        action_key,
        teacher
        if decoder_inputs == "teacher"
        else own_greedy_actions(actor, tensordict, action_key),
    )
    dist = actor.get_dist(forced)
    log_prob = dist.log_prob(teacher)
    agree = dist.logits.detach().argmax(-1) == teacher
    return log_prob, agree


def slot_head_loss(
    head, tensordict: TensorDictBase, observation_key: NestedKey = OBSERVATION_KEY
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """``(loss, hit, error)`` per agent ``[*B, n]`` of a policy's
    :class:`~uav_marl.modules.SlotHead` against the teacher's allocation stored in
    ``tensordict`` (:data:`TEACHER_SLOT_CLASS_KEY`, :data:`TEACHER_SLOT_KEY`): see
    :meth:`~uav_marl.modules.SlotHead.loss`."""
    return head.loss(
        tensordict.get(observation_key),
        tensordict.get(TEACHER_SLOT_CLASS_KEY),
        tensordict.get(TEACHER_SLOT_KEY),
    )


@torch.no_grad()
def own_greedy_actions(actor, tensordict: TensorDictBase, action_key: NestedKey = ACTION_KEY):
    """The actions ``[*B, n]`` the policy decodes greedily on ``tensordict``'s observations
    (for MAT agent after agent, each on its own earlier decisions); no gradient."""
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        acted = actor(tensordict.select(*actor.in_keys).clone(False))
    return acted.get(action_key)


@torch.no_grad()
def greedy_agreement(
    actor, data: TensorDictBase, key: NestedKey = TEACHER_ACTION_KEY, action_key=ACTION_KEY
) -> float:
    """Share of agent decisions in ``data`` where the policy's greedy action (decoded on its
    own, for MAT agent after agent) is the teacher's at ``key``."""
    return float((own_greedy_actions(actor, data, action_key) == data.get(key)).float().mean())


class TeacherRegularisedLoss:
    """``loss(tensordict)`` plus ``loss_teacher``: ``coeff`` times the policy's mean
    cross-entropy to the teacher's actions (:func:`teacher_log_likelihood`) on the same
    frames, and the stat ``teacher_agreement``.

    Args:
        loss: the algorithm's PPO loss module (its ``actor_network`` is scored).
        coeff: the weight of the term (>= 0); the training loop sets it every iteration
            (:attr:`coeff`, e.g. a decaying schedule).
        teacher_action_key: where the frames hold the teacher's actions ``[F, n]``.
        source: None: the term is on the PPO frames themselves (a teacher that labels any
            state); a key: on the frames stored under it beside each PPO frame (a teacher's
            own states, e.g. the planner's plans: ``PlanDemonstrations``), which the
            minibatches and chunks carry along with the PPO frames.
        decoder_inputs: MAT's earlier actions in the term, ``"teacher"`` or ``"student"``
            (:func:`teacher_log_likelihood`).
        slot_head: the policy's :class:`~uav_marl.modules.SlotHead`, or None; with one, the
            term ``loss_slot = slot_coeff * slot_head_loss`` (on the frames the teacher term
            reads, labelled with the teacher's allocation) and the stat ``slot_accuracy``.
        slot_coeff: its weight (>= 0).
        slot_fresh: ``count -> TensorDict [count]`` of labelled states of fresh layouts
            (:func:`~uav_marl.training.teaching.fresh_states.fresh_states`), or None; with
            one, ``loss_slot`` averages the frames' term with that of ``slot_fresh_count`` of
            them.
        slot_fresh_count: how many (>= 1 with ``slot_fresh``).
    """

    def __init__(
        self,
        loss: LossModule,
        coeff: float,
        *,
        teacher_action_key: NestedKey = TEACHER_ACTION_KEY,
        source: NestedKey | None = None,
        decoder_inputs: str = "teacher",
        slot_head=None,
        slot_coeff: float = 0.0,
        slot_fresh=None,
        slot_fresh_count: int = 0,
    ):
        self.loss = loss
        self.coeff = coeff
        self.slot_head = slot_head
        self.slot_coeff = check_range("slot_coeff", slot_coeff, 0)
        self.slot_fresh = slot_fresh
        if slot_fresh is not None:
            self.slot_fresh_count = check_range("slot_fresh", slot_fresh_count, 1, integer=True)
        self.teacher_action_key = teacher_action_key
        self.source = source
        self.decoder_inputs = decoder_inputs

    @property
    def coeff(self) -> float:
        return self._coeff

    @coeff.setter
    def coeff(self, value: float) -> None:
        self._coeff = check_range("teacher_coeff", value, 0)

    @property
    def deterministic_sampling_mode(self):  # what ChunkedGradient enters around its threads
        return self.loss.deterministic_sampling_mode

    def __call__(self, tensordict: TensorDictBase) -> TensorDictBase:
        out = self.loss(tensordict.exclude(self.source) if self.source else tensordict)
        frames = tensordict if self.source is None else tensordict.get(self.source)
        log_prob, agree = teacher_log_likelihood(
            self.loss.actor_network,
            frames,
            teacher_action_key=self.teacher_action_key,
            decoder_inputs=self.decoder_inputs,
        )
        out.set("loss_teacher", -self.coeff * log_prob.mean())
        out.set("teacher_agreement", agree.float().mean())
        if self.slot_head is not None:
            slot_loss, hit, _ = slot_head_loss(self.slot_head, frames)
            slot_loss = slot_loss.mean()
            if self.slot_fresh is not None:
                drawn = self.slot_fresh(self.slot_fresh_count)
                slot_loss = 0.5 * (slot_loss + slot_head_loss(self.slot_head, drawn)[0].mean())
            out.set("loss_slot", self.slot_coeff * slot_loss)
            out.set("slot_accuracy", hit.float().mean())
        return out
