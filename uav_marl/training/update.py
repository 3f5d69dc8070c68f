"""One PPO iteration's update, the same for every algorithm, and its contract with a loss.

:class:`PPOLoss` is what the loop asks of an algorithm's loss module (every registered
algorithm's loss satisfies it: ``tests/training/test_algorithms.py``); :func:`ppo_update` is
advantage -> value normaliser -> ``epochs`` x ``minibatches`` of loss -> gradient -> clip ->
step, stopping with :class:`NonFiniteUpdate` before a NaN or Inf reaches the parameters.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
from torchrl.data import LazyTensorStorage, SamplerWithoutReplacement, TensorDictReplayBuffer

from uav_marl.algorithms import AlgorithmConfig
from uav_marl.objectives import (
    ChunkedGradient,
    TeacherRegularisedLoss,
    default_chunk_frames,
    default_workers,
)

log = logging.getLogger("uav_marl.train")  # the name train.log lines carry

LOSS_TERMS = ("loss_objective", "loss_critic", "loss_entropy")
LOSS_STATS = ("entropy", "clip_fraction", "kl_approx", "value_clip_fraction", "explained_variance")


@runtime_checkable
class PPOLoss(Protocol):
    """The loop's contract with an algorithm's loss module (a TorchRL ``LossModule``).

    - ``actor_network``: the policy the collector runs (it acts on the env's TensorDicts,
      greedily under TorchRL's deterministic exploration type);
    - ``compute_advantage(data, normalize)``: GAE on the rollout ``[num_envs, steps]``, writing
      ``advantage`` and ``value_target`` ``[..., n, 1]`` (standardised with ``normalize``);
    - ``update_value_norm(data)``: feed the iteration's returns to the value normaliser, once;
    - ``training_keys``: the rollout entries the loss reads (what the minibatch buffer keeps);
    - calling it on a minibatch returns the TensorDict of ``loss_*`` terms and statistics.

    The loop optimises ``parameters()`` and checkpoints ``state_dict()``.
    """

    actor_network: TensorDictModuleBase
    training_keys: Sequence[NestedKey]

    def compute_advantage(self, data: TensorDictBase, normalize: bool = True) -> object: ...

    def update_value_norm(self, data: TensorDictBase) -> None: ...

    def __call__(self, tensordict: TensorDictBase) -> TensorDictBase: ...


def gradient_settings(algo: AlgorithmConfig, device) -> tuple[int, int]:
    """``(chunk_frames, workers)`` on ``device``: ``algo.chunk_frames`` (None:
    :func:`default_chunk_frames`) and ``algo.gradient_workers`` (0: :func:`default_workers`)."""
    chunk_frames = default_chunk_frames(device) if algo.chunk_frames is None else algo.chunk_frames
    return chunk_frames, algo.gradient_workers or default_workers(device)


def make_gradient(loss, algo: AlgorithmConfig, device, objective=None) -> ChunkedGradient:
    """The minibatch gradient of ``loss`` over ``loss.parameters()``. With ``chunk_frames=0``
    and one worker it is ``sum(loss terms).backward()`` in one pass; otherwise the same
    gradient, chunk by chunk on worker threads (:class:`~uav_marl.objectives.ChunkedGradient`,
    :func:`gradient_settings`). ``objective``: a callable around ``loss`` to differentiate
    instead, e.g. a :class:`~uav_marl.objectives.TeacherRegularisedLoss` (its
    ``loss_teacher`` joins the terms, and ``loss_slot`` with a slot head)."""
    chunk_frames, workers = gradient_settings(algo, device)
    loss_keys, stat_keys = LOSS_TERMS, LOSS_STATS
    if isinstance(objective, TeacherRegularisedLoss):
        loss_keys, stat_keys = (*loss_keys, "loss_teacher"), (*stat_keys, "teacher_agreement")
        if objective.slot_head is not None:
            loss_keys, stat_keys = (*loss_keys, "loss_slot"), (*stat_keys, "slot_accuracy")
    return ChunkedGradient(
        loss if objective is None else objective,
        list(loss.parameters()),
        loss_keys=loss_keys,
        stat_keys=stat_keys,
        chunk_frames=chunk_frames,
        workers=workers,
    )


def warn_if_compiled_on_cpu(compile: bool, gradient: ChunkedGradient, device) -> None:
    """``compile=true`` on a CPU with several gradient workers: inductor's CPU kernels hold the
    GIL, so the workers take turns on them and training is slower than eager
    (``benchmarks/README.md``)."""
    if compile and torch.device(device).type == "cpu" and gradient.workers > 1:
        log.warning(
            "compile=true on a CPU: inductor's CPU kernels hold the GIL, so the %d gradient "
            "workers take turns on them and training runs slower than eager "
            "(benchmarks/README.md). Keep compile=false on CPUs.",
            gradient.workers,
        )


def make_buffer(frames_per_batch: int, minibatches: int, device) -> TensorDictReplayBuffer:
    """On-policy buffer: one iteration's frames, sampled in minibatches without replacement."""
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(frames_per_batch, device=device),
        sampler=SamplerWithoutReplacement(),
        batch_size=frames_per_batch // minibatches,
    )


def ppo_update(
    data,
    loss,
    gradient: ChunkedGradient,
    optimizer,
    buffer,
    algo: AlgorithmConfig,
    extra_keys: tuple = (),
) -> dict[str, float]:
    """One iteration's update, the same for every algorithm: advantage (GAE) and the value
    normaliser's update on the rollout ``[num_envs, steps_per_env]``, then ``epochs`` x
    ``minibatches`` steps of loss -> gradient (:func:`make_gradient`) -> clip to
    ``max_grad_norm`` -> optimiser step. Returns the loss terms and the gradient norm,
    averaged over the steps. ``extra_keys``: rollout entries the gradient's objective reads
    besides the loss's ``training_keys`` (the teacher's actions)."""
    loss.compute_advantage(data, normalize=algo.normalize_advantage)
    loss.update_value_norm(data)
    buffer.empty()
    buffer.extend(data.select(*loss.training_keys, *extra_keys).reshape(-1))
    stats: dict[str, list[torch.Tensor]] = {}
    for epoch in range(algo.epochs):
        for minibatch in range(algo.minibatches):
            where = f"epoch {epoch + 1}, minibatch {minibatch + 1}"
            try:
                step = gradient(buffer.sample())
            except (RuntimeError, ValueError) as err:  # e.g. a distribution of NaN logits
                if mentions_non_finite(err):
                    message = f"{where}: the loss failed on non-finite values ({err})"
                    raise NonFiniteUpdate(message) from err
                raise
            step["grad_norm"] = torch.nn.utils.clip_grad_norm_(gradient.params, algo.max_grad_norm)
            check_finite({k: step[k] for k in (*LOSS_TERMS, "grad_norm")}, where)
            before = [p.detach().clone() for p in gradient.params]
            optimizer.step()
            if not all(bool(torch.isfinite(p).all()) for p in gradient.params):
                with torch.no_grad():  # undo the step: no non-finite parameter is kept
                    for param, old in zip(gradient.params, before, strict=True):
                        param.copy_(old)
                raise NonFiniteUpdate(f"{where}: the optimiser step made a parameter non-finite")
            for key, value in step.items():
                stats.setdefault(key, []).append(value.detach())
    return {k: float(torch.stack(v).mean()) for k, v in stats.items()}


class NonFiniteUpdate(RuntimeError):
    """A NaN or Inf in the loss, the gradient or the parameters: training stops before the
    optimiser step that would have made it (a step that made a parameter non-finite is
    undone), so no non-finite parameter is kept or saved; the steps of the same iteration
    before it stay applied but unsaved (``uav-marl-train`` exits with a non-zero status)."""


def mentions_non_finite(err: Exception) -> bool:
    """Whether a torch error says it met NaN or Inf (a categorical of NaN logits: "invalid
    values", "probability tensor contains either `inf`, `nan` ...")."""
    return re.search(r"\b(nan|inf)\b|invalid values", str(err).lower()) is not None


def check_finite(values: dict[str, torch.Tensor], where: str) -> None:
    """Raise :class:`NonFiniteUpdate` naming the first non-finite entry of ``values``."""
    for name, value in values.items():
        if not bool(torch.isfinite(value).all()):
            raise NonFiniteUpdate(f"{where}: {name} is {float(value)}")
