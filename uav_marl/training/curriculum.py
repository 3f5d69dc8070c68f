"""A curriculum over difficulty: landmarks near the BS first, the task's range at the end.

``uav-marl-train curriculum=linear`` (or ``coverage``; its keys:
:class:`~uav_marl.config.CurriculumConfig`) sets the env's ``landmark_range`` (the half-width
of the square new episodes draw their landmarks in) after every iteration:

- ``linear``: ``start * limit`` at first, growing linearly to ``limit`` over ``iterations``;
- ``coverage``: ``start * limit`` at first, growing by ``step * limit`` after every iteration
  whose finished training episodes reach ``threshold`` mean coverage, up to ``limit``.

Only the draw changes. Observations keep the scale ``env.limit`` (so the network's inputs
mean the same at every stage), the reward weights keep theirs, and every evaluation (during
training and at the end) runs on the task itself. The stage is checkpointed, so a resumed run
continues it; ``curriculum/landmark_range`` logs the range each iteration's resets used.
"""

from __future__ import annotations

from uav_marl.checks import check_range
from uav_marl.config import CurriculumConfig

MODES = ("linear", "coverage")


class Curriculum:
    """Drives ``env.landmark_range`` from the run's iterations (``linear``) or its training
    coverage (``coverage``); with ``cfg.name`` None it does nothing and logs nothing.

    Args:
        cfg: the ``curriculum`` config.
        env: the training ``UavSwarmEnv`` (the collector's base env).

    Build it before the collector (whose first reset draws the first landmarks), then
    :meth:`register` it with the run's ``TrainingState`` so that its stage is checkpointed.
    """

    def __init__(self, cfg: CurriculumConfig, env):
        self.check(cfg)
        self.cfg, self.env = cfg, env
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
        check_range("curriculum.threshold", cfg.threshold, 0, 1)
        check_range("curriculum.step", cfg.step, 0, 1, low_open=True)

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
        elif metrics.get("train/coverage_final", 0.0) >= self.cfg.threshold:
            self.fraction = min(1.0, self.fraction + self.cfg.step)
        self._apply()
        return used

    def state_dict(self) -> dict:
        return {"iteration": self.iteration, "fraction": self.fraction}

    def load_state_dict(self, state: dict) -> None:
        self.iteration, self.fraction = int(state["iteration"]), float(state["fraction"])
        self._apply()
