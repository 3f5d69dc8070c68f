"""A teacher's actions as a training signal: the policy's log-likelihood of them.

Any policy with ``get_dist`` (TorchRL's ``ProbabilisticActor``, :class:`~uav_marl.modules.MATActor`)
scores a teacher's actions stored beside the observations. For MAT the distribution is
teacher-forced on the *teacher's* actions, so the log-likelihood is that of the teacher's
joint action under the autoregressive policy (agent ``i`` conditioned on the teacher's
actions of the agents decoded before it).

:class:`TeacherRegularisedLoss` adds ``loss_teacher = coeff * cross-entropy`` to a PPO loss's
terms (the kickstarting / DAPG idea on the PPO batch: the student's own states, labelled by
the teacher), for :class:`~uav_marl.objectives.ChunkedGradient`; the loss module itself, its
parameters and its ``state_dict`` are unchanged.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from uav_marl.checks import check_range

TEACHER_ACTION_KEY = ("agents", "teacher_action")
ACTION_KEY = ("agents", "action")


def teacher_log_likelihood(
    actor,
    tensordict: TensorDictBase,
    *,
    teacher_action_key: NestedKey = TEACHER_ACTION_KEY,
    action_key: NestedKey = ACTION_KEY,
) -> tuple[torch.Tensor, torch.Tensor]:
    """``(log_prob, agree)``: ``log pi(a_teacher | s)`` per agent ``[*B, n]`` (differentiable)
    and whether the policy's most likely action is the teacher's ``[*B, n]`` (bool; for MAT,
    given the teacher's actions of the agents before it).

    ``tensordict`` holds the actor's inputs and the teacher's actions ``[*B, n]`` (long) at
    ``teacher_action_key``; it is not modified."""
    teacher = tensordict.get(teacher_action_key)
    forced = tensordict.clone(False)
    forced.set(action_key, teacher)
    dist = actor.get_dist(forced)
    log_prob = dist.log_prob(teacher)
    agree = dist.logits.detach().argmax(-1) == teacher
    return log_prob, agree


class TeacherRegularisedLoss:
    """``loss(tensordict)`` plus ``loss_teacher``: ``coeff`` times the policy's mean
    cross-entropy to the teacher's actions (:func:`teacher_log_likelihood`) on the same
    frames, and the stat ``teacher_agreement``.

    Args:
        loss: the algorithm's PPO loss module (its ``actor_network`` is scored).
        coeff: the weight of the term (>= 0); the training loop sets it every iteration
            (:attr:`coeff`, e.g. a decaying schedule).
        teacher_action_key: where the frames hold the teacher's actions ``[F, n]``.
    """

    def __init__(
        self,
        loss: LossModule,
        coeff: float,
        *,
        teacher_action_key: NestedKey = TEACHER_ACTION_KEY,
    ):
        self.loss = loss
        self.coeff = coeff
        self.teacher_action_key = teacher_action_key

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
        out = self.loss(tensordict)
        log_prob, agree = teacher_log_likelihood(
            self.loss.actor_network, tensordict, teacher_action_key=self.teacher_action_key
        )
        out.set("loss_teacher", -self.coeff * log_prob.mean())
        out.set("teacher_agreement", agree.float().mean())
        return out
