"""The learning rate of each PPO iteration (``algo.lr_schedule``).

``constant`` (the default of the MAPPO, MAT, HARL and Mava code) keeps ``algo.lr``; ``linear``
is their ``use_linear_lr_decay``: iteration ``k`` (1-based) trains at

    lr_k = lr + (lr_final - lr) * min((k - 1) / K, 1)

with ``K = algo.lr_decay_iterations`` (null: the run's ``experiment.iterations``), so the first
iteration trains at ``lr`` and iteration ``K + 1`` on at ``lr_final`` (``algo.lr_final``, 0 by
default). A function of the iteration alone: a resumed run continues it exactly. A run that
ends on its clock (``experiment.time_budget_s``) should name the iterations its budget holds
in ``algo.lr_decay_iterations``: a decay over a wall-clock budget would depend on the
machine's speed. Every parameter group keeps its ratio to ``lr`` (MAT's
``algo.block_lr_scale``).
"""

from __future__ import annotations

import torch

from uav_marl.checks import check_range

LR_SCHEDULES = ("constant", "linear")


def check_lr_schedule(algo) -> None:
    """The schedule's keys, refused by name with their range."""
    if algo.lr_schedule not in LR_SCHEDULES:
        raise ValueError(
            f"algo.lr_schedule must be one of {list(LR_SCHEDULES)}, got {algo.lr_schedule!r}"
        )
    check_range("algo.lr", algo.lr, 0, low_open=True)
    check_range("algo.lr_final", algo.lr_final, 0, algo.lr)
    if algo.lr_decay_iterations is not None:
        check_range("algo.lr_decay_iterations", algo.lr_decay_iterations, 1, integer=True)


def lr_at(algo, iteration: int, decay_iterations: int) -> float:
    """The learning rate of PPO iteration ``iteration`` (1-based) under ``algo.lr_schedule``,
    decaying over ``decay_iterations`` iterations (``algo.lr_decay_iterations`` or the run's
    ``experiment.iterations``)."""
    if algo.lr_schedule == "constant":
        return algo.lr
    progress = min((iteration - 1) / decay_iterations, 1.0)
    return algo.lr + (algo.lr_final - algo.lr) * progress


def set_lr(optimizer: torch.optim.Optimizer, lr: float, base_lr: float) -> None:
    """Every parameter group of ``optimizer`` at ``lr / base_lr`` times its ``initial_lr``
    (set when the optimiser was built), so groups with a learning rate of their own keep it
    relative to ``lr``."""
    for group in optimizer.param_groups:
        group["lr"] = group["initial_lr"] * (lr / base_lr)
