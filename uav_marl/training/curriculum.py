"""A curriculum over difficulty: landmarks near the BS first, the task's range at the end.

``uav-marl-train curriculum=linear`` (or ``coverage``; its keys:
:class:`~uav_marl.config.CurriculumConfig`) sets the env's ``landmark_range`` (the half-width
of the square new episodes draw their landmarks in) after every iteration:

- ``linear``: ``start * limit`` at first, growing linearly to ``limit`` over ``iterations``;
- ``coverage``: ``start * limit`` at first, growing by ``step * limit`` after every iteration
  whose finished training episodes reach ``threshold`` mean coverage, up to ``limit``;
- ``greedy``: the same steps, decided by a greedy evaluation of the policy at the current
  range every ``every`` iterations (``episodes`` episodes of its own ``seed``; ``metric``:
  the score against the scripted references at that range, or a report column such as
  ``coverage_final``), logged as ``curriculum/greedy_<metric>``. Its seconds count as
  training time (``time/curriculum_eval_s``, inside ``time/elapsed_s``): the curriculum
  needs them.

Only the draw changes. Observations keep the scale ``env.limit`` (so the network's inputs
mean the same at every stage), the reward weights keep theirs, and every evaluation (during
training and at the end) runs on the task itself. The stage is checkpointed, so a resumed run
continues it; ``curriculum/landmark_range`` logs the range each iteration's resets used.
"""

from __future__ import annotations

import functools
import math
import time
import warnings
from collections.abc import Callable

import torch

from uav_marl.checks import check_range
from uav_marl.config import Config, CurriculumConfig
from uav_marl.evaluation.rollout import run_episodes
from uav_marl.evaluation.score import normalised_score, reference_metrics
from uav_marl.metrics import COLUMNS

MODES = ("linear", "coverage", "greedy")
# What a greedy stage evaluation can be judged by: the score, or a column of the report.
STAGE_METRICS = ("score", *(m.name for m in COLUMNS))
FRACTIONS = ("coverage_final", "connected_rate")  # metrics in [0, 1]


def stage_evaluation(policy, cfg: Config, device) -> Callable[[float], dict[str, float]]:
    """``evaluate(landmark_range) -> metrics``: greedy episodes of ``policy`` with the
    landmarks drawn within ``landmark_range`` (``cfg.curriculum.episodes`` of them, seeded by
    ``cfg.curriculum.seed``), their :func:`~uav_marl.metrics.episode_metrics` and ``score``
    (against the scripted references at the same range and seed, when
    ``cfg.curriculum.metric`` asks for it; computed once per range, they are fixed). The
    training's random generators are left as they were."""
    c = cfg.curriculum
    kwargs = dict(episodes=c.episodes, seed=c.seed, device=device)

    @functools.cache
    def references(landmark_range: float) -> tuple[float, float]:
        refs = reference_metrics(cfg, **kwargs, landmark_range=landmark_range)
        return refs["stay"]["team_return_mean"], refs["relay"]["team_return_mean"]

    def evaluate(landmark_range: float) -> dict[str, float]:
        with torch.random.fork_rng(devices=[]), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a NaN score (logged) never passes the threshold
            metrics, _ = run_episodes(policy, cfg, **kwargs, landmark_range=landmark_range)
            if c.metric == "score":
                stay, relay = references(landmark_range)
                metrics["score"] = normalised_score(metrics["team_return_mean"], stay, relay)
        return metrics

    return evaluate


class Curriculum:
    """Drives ``env.landmark_range`` from the run's iterations (``linear``) or its training
    coverage (``coverage``); with ``cfg.name`` None it does nothing and logs nothing.

    Args:
        cfg: the ``curriculum`` config.
        env: the training ``UavSwarmEnv`` (the collector's base env).
        evaluate: ``greedy`` only: ``evaluate(landmark_range) -> metrics`` of the current
            policy (:func:`stage_evaluation`).

    Build it before the collector (whose first reset draws the first landmarks), then
    :meth:`register` it with the run's ``TrainingState`` so that its stage is checkpointed.
    """

    def __init__(
        self,
        cfg: CurriculumConfig,
        env,
        evaluate: Callable[[float], dict[str, float]] | None = None,
    ):
        self.check(cfg)
        if cfg.name == "greedy" and evaluate is None:
            raise ValueError("curriculum=greedy needs an evaluate(landmark_range) function")
        self.cfg, self.env, self.evaluate = cfg, env, evaluate
        self.iteration = 0
        self.fraction = cfg.start if cfg.name is not None else 1.0
        self._apply()

    def register(self, state) -> None:
        """Save and restore the stage with ``state`` (a ``TrainingState``)."""
        if self.cfg.name is not None:
            state.stateful["curriculum"] = self

    @staticmethod
    def check(cfg: CurriculumConfig) -> None:
        """Range checks of the ``curriculum.*`` keys."""
        if cfg.name is None:
            return
        if cfg.name not in MODES:
            raise ValueError(f"curriculum.name must be null or one of {MODES}, got {cfg.name!r}")
        check_range("curriculum.start", cfg.start, 0, 1, low_open=True)
        check_range("curriculum.iterations", cfg.iterations, 1, integer=True)
        check_range("curriculum.step", cfg.step, 0, 1, low_open=True)
        if cfg.name == "greedy":
            check_range("curriculum.every", cfg.every, 1, integer=True)
            check_range("curriculum.episodes", cfg.episodes, 1, integer=True)
            if cfg.metric not in STAGE_METRICS:
                raise ValueError(
                    f"curriculum.metric must be one of {STAGE_METRICS}, got {cfg.metric!r}"
                )
        if cfg.name == "coverage" or cfg.metric in FRACTIONS:  # a fraction of landmarks/steps
            check_range("curriculum.threshold", cfg.threshold, 0, 1)
        elif not math.isfinite(cfg.threshold):
            raise ValueError(f"curriculum.threshold must be finite, got {cfg.threshold}")

    def _apply(self) -> None:
        self.env.landmark_range = self.fraction * self.env.limit

    def step(self, metrics: dict) -> dict[str, float]:
        """After an iteration (``metrics``: what it logs): the range it used, then the range of
        the next one."""
        if self.cfg.name is None:
            return {}
        used = {"curriculum/landmark_range": self.env.landmark_range}
        self.iteration += 1
        if self.cfg.name == "linear":
            progress = min(1.0, self.iteration / self.cfg.iterations)
            self.fraction = self.cfg.start + (1.0 - self.cfg.start) * progress
        elif self.cfg.name == "coverage":
            if metrics.get("train/coverage_final", 0.0) >= self.cfg.threshold:
                self.fraction = min(1.0, self.fraction + self.cfg.step)
        elif self.iteration % self.cfg.every == 0:  # greedy, at the range this iteration used
            started = time.perf_counter()
            value = self.evaluate(self.env.landmark_range)[self.cfg.metric]
            used[f"curriculum/greedy_{self.cfg.metric}"] = value
            used["time/curriculum_eval_s"] = time.perf_counter() - started
            if value >= self.cfg.threshold:  # NaN (a score without a scale) never passes
                self.fraction = min(1.0, self.fraction + self.cfg.step)
        self._apply()
        return used

    def state_dict(self) -> dict:
        return {"iteration": self.iteration, "fraction": self.fraction}

    def load_state_dict(self, state: dict) -> None:
        self.iteration, self.fraction = int(state["iteration"]), float(state["fraction"])
        self._apply()
