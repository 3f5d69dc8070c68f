"""Teaching: a warm start from a teacher before PPO, and the labels of the teacher term in it.

One module per idea:

- :mod:`~uav_marl.training.teaching.fit`: the fitting step every teacher shares (rollouts,
  gradient steps on the labels and the critic, held-out agreement, greedy score);
- :mod:`~uav_marl.training.teaching.dagger`: DAgger from a scripted policy that labels any
  state (``warm_start=relay``);
- :mod:`~uav_marl.training.teaching.expert_iteration`: the planner as teacher, plans of whole
  episodes improved round by round (``warm_start=planner``);
- this package: the registry :data:`TEACHERS` (name -> how it warm-starts, its config checks,
  how a report names it), the config checks every teacher shares and the labels that keep a
  taught run from reading as pure RL.

A new teacher is a module beside these two with a ``warm_start(loss, cfg, device, run_dir,
started) -> summary`` and a ``check(cfg)``, and one :class:`Teacher` entry below (a scripted
policy that labels any state is simpler still: one entry of
:data:`~uav_marl.training.teaching.dagger.SCRIPTED_TEACHERS`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

from uav_marl.algorithms import AlgorithmConfig
from uav_marl.checks import check_range
from uav_marl.config import Config
from uav_marl.envs.heuristics import RELAY_SLOTS_LABEL, RELAY_SPACING
from uav_marl.evaluation.record import teacher_name
from uav_marl.modules import SLOT_HEADS
from uav_marl.objectives.teacher import DECODER_INPUTS
from uav_marl.training.teaching import dagger, expert_iteration
from uav_marl.training.teaching.dagger import SCRIPTED_TEACHERS, TeacherLabels
from uav_marl.training.teaching.expert_iteration import PlanDemonstrations
from uav_marl.training.teaching.fit import SUMMARY_FILE, greedy_score


class Teacher(NamedTuple):
    """A registry entry: ``warm_start(loss, cfg, device, run_dir, started)`` fits the policy
    and returns the summary (``warm_start.json``); ``check(cfg)`` refuses the teacher's own
    bad keys by name; ``phrase`` names it in a sentence (``{name}``: the registry's key)."""

    warm_start: Callable[..., dict]
    check: Callable[[Config], None]
    phrase: str


def _no_keys_of_its_own(cfg: Config) -> None:
    """A scripted teacher's keywords are checked when it is built (:class:`TeacherLabels`)."""


PLANNER_TEACHER = "planner"
TEACHERS: dict[str, Teacher] = {
    **{
        name: Teacher(dagger.dagger_warm_start, _no_keys_of_its_own, "scripted {name}")
        for name in SCRIPTED_TEACHERS
    },
    PLANNER_TEACHER: Teacher(
        expert_iteration.planner_warm_start,
        expert_iteration.check,
        "planner, which knows the layouts and the dynamics,",
    ),
}
ALL_TEACHERS = sorted(TEACHERS)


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
    check_slot_head(cfg)
    check_range("algo.teacher_coeff", cfg.algo.teacher_coeff, 0)
    check_range("algo.teacher_decay", cfg.algo.teacher_decay, 0, 1, low_open=True)
    if cfg.algo.teacher_iterations is not None:
        check_range("algo.teacher_iterations", cfg.algo.teacher_iterations, 1, integer=True)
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
        ("slot_steps", 0),
        ("slot_batch", 1),
        ("slot_fit_fresh", 0),
    ):
        check_range(f"warm_start.{name}", getattr(ws, name), minimum, integer=True)
    check_range("warm_start.lr", ws.lr, 0, low_open=True)
    check_range("warm_start.critic_coeff", ws.critic_coeff, 0)
    check_range("warm_start.slot_lr", ws.slot_lr, 0, low_open=True)
    TEACHERS[ws.teacher].check(cfg)


def check_slot_head(cfg: Config) -> None:
    """``model.slot_head`` (:class:`~uav_marl.modules.SlotHead`) learns the relay's
    allocation: it needs the relay as ``warm_start.teacher`` (its labels) and the one-hot UAV
    index in the observation (``env.agent_id``: the allocation goes by index); in the air
    (``env.dims=3``) it is the air relay's choice (:class:`~uav_marl.modules.AirSlotHead`,
    built where the relay uses altitude: ``env.link=a2g`` without interference)."""
    kind = getattr(cfg.model, "slot_head", "none")
    if kind not in ("none", *SLOT_HEADS):
        raise ValueError(f"model.slot_head must be one of {['none', *SLOT_HEADS]}, got {kind!r}")
    check_range("algo.slot_coeff", cfg.algo.slot_coeff, 0)
    check_range("algo.slot_fresh", cfg.algo.slot_fresh, 0, integer=True)
    if kind == "none":
        return
    if cfg.warm_start.teacher not in SCRIPTED_TEACHERS:
        raise ValueError(
            f"model.slot_head={kind} learns the scripted relay's allocation: it needs "
            f"warm_start=relay (or relay_short), got warm_start.teacher={cfg.warm_start.teacher!r}"
        )
    if cfg.env.dims == 3:
        if kind != "choice" or cfg.model.slot_inputs != "observation":
            raise ValueError(
                "in the air (env.dims=3) the slot head learns the air relay's tree as choices: "
                f"model.slot_head must be 'choice' and model.slot_inputs 'observation', got "
                f"{kind!r} and {cfg.model.slot_inputs!r}"
            )
        link = cfg.env.link
        if getattr(link, "name", None) != "a2g" or getattr(link, "activity", 0.0) != 0.0:
            raise ValueError(
                f"model.slot_head={kind} in the air learns the air relay's tree, which flies "
                "under env/link=a2g with env.link.activity=0 (no interference); got "
                f"env.link.name={getattr(link, 'name', None)!r}"
            )
    if not cfg.env.agent_id:
        raise ValueError(
            f"model.slot_head={kind} needs env.agent_id=true: the relay allocates UAVs by index"
        )
    if cfg.env.relay_slot_feature:
        raise ValueError(
            f"model.slot_head={kind} works the slot out from the paper's observation; "
            "env.relay_slot_feature=true hands the relay's slot in: choose one"
        )


def teacher_spacing(cfg: Config) -> float:
    """The chain spacing of the relay that teaches (``warm_start.teacher_kwargs.spacing``, the
    relay's default without it): what a slot head in the air rebuilds its slots with."""
    return float(cfg.warm_start.teacher_kwargs.get("spacing", RELAY_SPACING))


def is_taught(cfg: Config) -> bool:
    """Whether a run learns from a teacher (warm start, or the teacher term in PPO)."""
    return cfg.warm_start.teacher is not None


def taught_by(cfg: Config) -> str:
    """The label of a run's teacher: ``taught by the planner`` / ``taught by the relay``;
    ``pure RL`` without one (logs, reports and READMEs say it so); the relay's matching
    assignment (``warm_start.teacher_kwargs.assignment=matching``) adds `` (matching)``; either
    followed by
    ``, observing the relay's slots`` when ``env.relay_slot_feature`` hands the policy the
    relay's plan."""
    teacher = teacher_name(cfg)
    label = "pure RL" if teacher is None else f"taught by the {teacher}"
    return label + (RELAY_SLOTS_LABEL if cfg.env.relay_slot_feature else "")


def teacher_phrase(cfg: Config) -> str:
    """What taught it, in a sentence: ``scripted relay`` or ``planner, which knows the
    layouts and the dynamics``."""
    return TEACHERS[cfg.warm_start.teacher].phrase.format(name=cfg.warm_start.teacher)


def teacher_coeff_at(algo: AlgorithmConfig, iteration: int) -> float:
    """The teacher term's weight in PPO iteration ``iteration`` (1-based):
    ``algo.teacher_coeff * algo.teacher_decay ** (iteration - 1)``, and 0 after
    ``algo.teacher_iterations`` when that is set."""
    if algo.teacher_iterations is not None and iteration > algo.teacher_iterations:
        return 0.0
    return algo.teacher_coeff * algo.teacher_decay ** (iteration - 1)


def warm_start(loss, cfg: Config, device, run_dir: Path | None = None) -> dict:
    """Fit ``loss``'s policy (and critic) to ``cfg.warm_start.teacher`` before PPO: the
    teacher's own ``warm_start`` (:data:`TEACHERS`); returns its summary (also written to
    ``run_dir/warm_start.json``)."""
    check_warm_start(cfg)
    started = time.perf_counter()
    return TEACHERS[cfg.warm_start.teacher].warm_start(loss, cfg, device, run_dir, started)


def summary_scalars(summary: dict) -> dict[str, float]:
    """``warm_start/*`` scalars of a summary for the loggers, at step 0 (its seconds as
    ``time/warm_start_s``, with the other timings)."""
    keys = ("agreement", "loss", "score", "coverage_final", "connected_rate", "frames")
    scalars = {f"warm_start/{k}": float(summary[k]) for k in keys if k in summary}
    return {**scalars, "time/warm_start_s": float(summary["seconds"])}


__all__ = [
    "ALL_TEACHERS",
    "PLANNER_TEACHER",
    "SUMMARY_FILE",
    "TEACHERS",
    "PlanDemonstrations",
    "Teacher",
    "TeacherLabels",
    "check_slot_head",
    "check_warm_start",
    "greedy_score",
    "is_taught",
    "summary_scalars",
    "taught_by",
    "teacher_coeff_at",
    "teacher_phrase",
    "teacher_spacing",
    "warm_start",
]
