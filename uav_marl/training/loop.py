"""The training loop, the same for every algorithm: build -> collect -> update -> log ->
checkpoint, and at the end the evaluation and the figures.

:func:`train` reads top to bottom. :func:`iterations` (collect, then the :class:`Learner`'s
update, timed) is the loop's core, which the training benchmark runs too. Everything lands in
the run directory:

- ``logs/``: TorchRL logger output (CSV by default: ``logs/scalars/<name>.csv``);
- ``checkpoints/checkpoint.pt``: a :class:`~uav_marl.training.checkpoint.TrainingState`,
  written atomically every ``checkpoint_every`` iterations, at the end and on Ctrl-C;
  ``resume=<run_dir or file>`` continues it (same run directory);
- the figures (:data:`~uav_marl.analysis.plotting.FIGURES`) and ``eval_metrics.json``.
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections.abc import Iterator
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector

from uav_marl.algorithms import AlgorithmConfig
from uav_marl.analysis import plotting
from uav_marl.analysis.time_to_score import OBJECTIVES as TIME_OBJECTIVES
from uav_marl.analysis.time_to_score import censored, time_to_score
from uav_marl.builders import make_env, make_loss, resolve_device
from uav_marl.config import Config
from uav_marl.cpus import CpuLoad, usable_cores
from uav_marl.envs.links import LinkModel
from uav_marl.evaluation import teaching_record, write_evaluation
from uav_marl.modules import find_slot_head
from uav_marl.objectives import TeacherRegularisedLoss
from uav_marl.planning.relay_bound import AirSpacing, tree_spacing
from uav_marl.training.checkpoint import CHECKPOINT_NAME, TrainingState, start_from_policy
from uav_marl.training.curriculum import Curriculum, stage_evaluation
from uav_marl.training.lr_schedule import lr_at, set_lr
from uav_marl.training.resume import resume_point, spent_time_budget
from uav_marl.training.run_log import RunLog, iteration_metrics
from uav_marl.training.signals import StopAtIterationEnd
from uav_marl.training.teaching import (
    PLANNER_TEACHER,
    TeacherLabels,
    summary_scalars,
    taught_by,
    teacher_coeff_at,
    teacher_phrase,
    teacher_spacing,
    warm_start,
)
from uav_marl.training.teaching.expert_iteration import PlanDemonstrations
from uav_marl.training.teaching.fresh_states import fresh_states
from uav_marl.training.threads import START_WINDOW_S, choose_threads
from uav_marl.training.update import (
    NonFiniteUpdate,
    PPOLoss,
    make_buffer,
    make_gradient,
    mentions_non_finite,
    ppo_update,
    warn_if_compiled_on_cpu,
)
from uav_marl.training.validate import validate

log = logging.getLogger("uav_marl.train")  # the name train.log lines carry, from every module


@dataclass
class Learner:
    """What turns a rollout into an update: the loss (policy and critic inside), its
    optimiser, the minibatch gradient and buffer, the update schedule, and optionally a
    scripted teacher that labels the rollout for the teacher term
    (:class:`~uav_marl.objectives.TeacherRegularisedLoss`, weight ``teacher_coeff *
    teacher_decay ** (iteration - 1)``)."""

    loss: PPOLoss
    optimizer: torch.optim.Optimizer
    gradient: object  # ChunkedGradient
    buffer: object  # TensorDictReplayBuffer
    algo: AlgorithmConfig
    teacher: TeacherLabels | None = None
    objective: TeacherRegularisedLoss | None = None
    decay_iterations: int = 1  # the lr schedule's K (uav_marl.training.lr_schedule)

    @classmethod
    def build(
        cls,
        loss: PPOLoss,
        algo: AlgorithmConfig,
        device,
        frames: int,
        teacher=None,
        decoder_inputs: str = "teacher",
        iterations: int = 1,
    ) -> Learner:
        """Adam over ``loss.parameters()`` (in ``algo.param_groups``), the gradient of the
        loss (or of the teacher term's objective around it, with a ``teacher``: a
        :class:`TeacherLabels` or the planner's ``PlanDemonstrations``) and a buffer of
        ``frames``. ``decoder_inputs``: MAT's earlier actions in the teacher term;
        ``iterations``: the run's, over which ``algo.lr_schedule`` decays unless
        ``algo.lr_decay_iterations`` says otherwise."""
        optimizer = torch.optim.Adam(algo.param_groups(loss), lr=algo.lr, eps=algo.adam_eps)
        for group in optimizer.param_groups:  # what set_lr scales
            group["initial_lr"] = group["lr"]
        objective = None
        if teacher is not None:
            head = find_slot_head(loss.actor_network)
            fresh = None
            if head is not None and algo.slot_fresh:
                fresh = partial(fresh_states, teacher)
            objective = TeacherRegularisedLoss(
                loss, algo.teacher_coeff, source=teacher.source, decoder_inputs=decoder_inputs,
                slot_head=head, slot_coeff=algo.slot_coeff if head is not None else 0.0,
                slot_fresh=fresh, slot_fresh_count=algo.slot_fresh,
            )  # fmt: skip
        gradient = make_gradient(loss, algo, device, objective)
        buffer = make_buffer(frames, algo.minibatches, device)
        decay = algo.lr_decay_iterations or iterations
        return cls(loss, optimizer, gradient, buffer, algo, teacher, objective, decay)

    def lr(self, iteration: int) -> float:
        """The learning rate of PPO iteration ``iteration`` (1-based)."""
        return lr_at(self.algo, iteration, self.decay_iterations)

    def update(self, data: TensorDictBase, iteration: int) -> dict[str, float]:
        """PPO on the rollout ``data`` of iteration ``iteration`` (1-based): the teacher labels
        its states first when there is one. Returns the update's loss terms."""
        extra = ()
        set_lr(self.optimizer, self.lr(iteration), self.algo.lr)
        if self.teacher is not None:
            self.objective.coeff = teacher_coeff_at(self.algo, iteration)
            self.teacher(data)
            extra = tuple(getattr(self.teacher, "keys", (self.teacher.key,)))
        return ppo_update(
            data, self.loss, self.gradient, self.optimizer, self.buffer, self.algo, extra
        )


def iterations(
    collector: Collector, learner: Learner, first: int = 1, synchronize: bool = False
) -> Iterator[tuple[TensorDictBase, dict[str, float], dict[str, float]]]:
    """The loop's core: per rollout of ``collector``, the learner's update and the new weights
    to the collector; yields ``(rollout, update, times)`` with ``times`` the ``collect_s`` and
    ``update_s`` of the iteration (``first``: the number of the first one;
    ``synchronize``: wait for CUDA before each clock reading)."""

    def clock() -> float:
        if synchronize:
            torch.cuda.synchronize()
        return time.perf_counter()

    started = clock()
    for iteration, data in enumerate(collector, start=first):
        collected = clock()
        update = learner.update(data, iteration)
        collector.update_policy_weights_()
        times = {"collect_s": collected - started, "update_s": clock() - collected}
        yield data, update, times
        started = clock()


@dataclass
class Run:
    """The built parts of a training run (:func:`build_run`)."""

    learner: Learner
    collector: Collector
    state: TrainingState
    curriculum: Curriculum
    run_log: RunLog
    checkpoint_file: Path
    frames: int  # per iteration
    link: LinkModel  # the env's, for the routing metrics (train/net/*)
    tree_spacing: float | AirSpacing  # the excess_uavs bounds' relay spacing (tree_spacing)

    def record(self, data: TensorDictBase, update: dict, times: dict) -> dict:
        """Count the iteration done and log it: its training time and frames (the warm start
        included), its metrics, the curriculum's next stage; returns its greedy evaluation's
        ``eval/*`` when one was due (``experiment.eval_every``), else an empty dict."""
        state = self.state
        state.iteration += 1
        state.elapsed_s += times["collect_s"] + times["update_s"]
        times = {
            **times,
            "iteration": state.iteration,
            "elapsed_s": state.elapsed_s,
            "total_frames": state.warm_start_frames + state.iteration * self.frames,
        }
        metrics = iteration_metrics(data, update, self.frames, times, self.link, self.tree_spacing)
        if self.learner.objective is not None:  # the teacher term's weight this iteration
            metrics["loss/teacher_coeff"] = self.learner.objective.coeff
        if self.learner.algo.lr_schedule != "constant":  # the lr this iteration trained at
            metrics["loss/lr"] = self.learner.lr(state.iteration)
        metrics.update(self.curriculum.step(metrics))
        if "time/curriculum_eval_s" in metrics:  # a greedy stage evaluation is training time
            state.elapsed_s += metrics["time/curriculum_eval_s"]
            metrics["time/elapsed_s"] = state.elapsed_s
        return self.run_log.iteration(metrics, state.iteration, self.learner.loss.actor_network)

    def close(self) -> None:
        self.run_log.close()
        self.learner.gradient.close()
        self.collector.shutdown()


def build_run(cfg: Config, device, checkpoint: dict | None, run_dir: Path) -> Run:
    """Env, loss (policy and critic inside), warm start (a new taught run), learner,
    collector and the state a checkpoint holds (restored from ``checkpoint``), curriculum,
    loggers."""
    env = make_env(
        cfg.env, cfg.algo, cfg.model, num_envs=cfg.collector.num_envs, device=device,
        seed=cfg.experiment.seed, compile=cfg.compile,
    )  # fmt: skip
    loss = make_loss(
        cfg.algo, cfg.model, obs_dim=env.base_env.obs_dim, n_agents=env.base_env.n_uavs,
        device=device, compile=cfg.compile, n_actions=env.base_env.n_actions,
        n_landmarks=env.base_env.n_landmarks, dims=env.base_env.dims, swarm=env.base_env,
        agent_id=env.base_env.agent_id, relay_spacing=teacher_spacing(cfg),
    )  # fmt: skip
    if checkpoint is None and cfg.experiment.init_policy is not None:  # a fine-tuning
        source = start_from_policy(loss, cfg, cfg.experiment.init_policy)
        log.warning("experiment.init_policy: the policy of %s (iteration %d, n=%d, m=%d, "
                    "taught by %s) starts this run; its critic %s", source["source"],
                    source["iteration"], *source["swarm"], source["teacher"] or "none (pure RL)",
                    "too" if source["critic"] else "does not fit: a new one")  # fmt: skip
    taught = None  # the warm start's summary: this run is taught, never pure RL
    if checkpoint is None and cfg.warm_start.teacher is not None:
        taught = warm_start(loss, cfg, device, run_dir)  # before the collector draws
    frames = cfg.collector.num_envs * cfg.collector.steps_per_env
    teacher = None
    slot_head = find_slot_head(loss.actor_network)
    slot_term = slot_head is not None and cfg.algo.slot_coeff > 0
    if cfg.algo.teacher_coeff > 0 or slot_term:  # the teacher's terms on every PPO batch
        if cfg.warm_start.teacher == PLANNER_TEACHER:  # on the plans' states
            teacher = PlanDemonstrations.from_run(run_dir, cfg, loss.actor_network, device)
        else:  # on the rollout's states, labelled by the scripted teacher
            teacher = TeacherLabels.for_head(
                cfg.warm_start.teacher, env, slot_head, **cfg.warm_start.teacher_kwargs
            )
    learner = Learner.build(
        loss, cfg.algo, device, frames, teacher, cfg.warm_start.clone_inputs,
        iterations=cfg.experiment.iterations,
    )  # fmt: skip
    curriculum = Curriculum(  # before the collector's first reset
        cfg.curriculum, env.base_env, stage_evaluation(loss.actor_network, cfg, device)
    )
    start = 0 if checkpoint is None else checkpoint["iteration"]
    if cfg.collector.stagger:  # before the collector's first reset (a resume loads its steps)
        env.base_env.stagger_starts()
    collector = Collector(
        env, loss.actor_network, frames_per_batch=frames,
        total_frames=frames * (cfg.experiment.iterations - start),
        device=device, auto_register_policy_transforms=False,
    )  # fmt: skip
    state = TrainingState(loss, learner.optimizer, env, cfg, collector)
    state.warm_start = taught
    curriculum.register(state)
    if taught is not None:
        state.elapsed_s, state.warm_start_frames = taught["seconds"], taught["frames"]
    if checkpoint is not None:  # after the collector's first reset: it draws from the RNGs
        state.load_state_dict(checkpoint, source=f"checkpoint {cfg.resume!r}")
    warn_if_compiled_on_cpu(cfg.compile, learner.gradient, device)
    run = Run(
        learner, collector, state, curriculum, RunLog(cfg, run_dir, state.iteration, device),
        run_dir / "checkpoints" / CHECKPOINT_NAME, frames, env.base_env.link,
        tree_spacing(env.base_env),
    )  # fmt: skip
    if taught is not None:  # saved at once: a kill from here on does not redo the warm start
        run.run_log.write(summary_scalars(taught), 0)
        state.save(run.checkpoint_file)
        log.warning("taught run (%s, not pure RL): warm start from the %s (warm_start.json), "
                    "saved as iteration 0", taught_by(cfg), teacher_phrase(cfg))  # fmt: skip
    if cfg.env.relay_slot_feature:
        log.warning("%s: env.relay_slot_feature puts the scripted relay's slot of each UAV in "
                    "its observation (not the paper's observation)", taught_by(cfg))  # fmt: skip
    if cfg.model.slot_head != "none":
        log.warning("%s: a slot head (model.slot_head=%s) works each UAV's place in the relay's "
                    "chains out from the paper's observation; the relay's allocation trains it "
                    "(algo.slot_coeff=%g), the policy reads the paper's observation alone",
                    taught_by(cfg), cfg.model.slot_head, cfg.algo.slot_coeff)  # fmt: skip
    return run


def set_threads(cfg: Config, device, checkpoint, share: int | None, load: CpuLoad) -> None:
    """Choose and set the torch threads (:func:`~uav_marl.training.threads.choose_threads`),
    say so in ``train.log`` and record the count in ``cfg`` (so in the checkpoint: a resume
    reuses it)."""
    auto = cfg.experiment.torch_threads == 0 and checkpoint is None
    resumed = checkpoint["config"]["experiment"].get("torch_threads") if checkpoint else None
    cores = usable_cores()
    choice = choose_threads(
        cfg.experiment.torch_threads,
        cores=cores,
        share=share,
        other_load=load.other(START_WINDOW_S if auto else 0.0),
        resumed=resumed,
    )
    torch.set_num_threads(choice.threads)
    cfg.experiment.torch_threads = choice.threads
    workers = cfg.algo.gradient_workers or (choice.threads if device.type == "cpu" else 1)
    policy = os.environ.get("OMP_WAIT_POLICY", "unset")
    log.info("torch threads %d (%s), gradient workers %d, OMP_WAIT_POLICY %s",
             choice.threads, choice.reason, workers, policy)  # fmt: skip
    if device.type == "cpu" and workers > choice.threads:
        log.warning("algo.gradient_workers=%d runs more busy threads than the %d torch "
                    "thread(s) of this job: algo.gradient_workers=0 follows them", workers,
                    choice.threads)  # fmt: skip


def train(cfg: Config, run_dir: Path, thread_share: int | None = None) -> dict:
    """Run (or resume) one training run of ``cfg.algo``; returns the final evaluation.

    ``thread_share``: the cores a multirun launcher gives this job (None: one job at a time);
    see :mod:`uav_marl.training.threads`."""
    load = CpuLoad()  # other processes' load from here to the thread choice
    validate(cfg)
    device = resolve_device(cfg.experiment.device)
    checkpoint, run_dir = resume_point(cfg, run_dir, device)
    run_dir.mkdir(parents=True, exist_ok=True)
    print(f"run directory: {run_dir}")
    set_threads(cfg, device, checkpoint, thread_share, load)
    torch.manual_seed(cfg.experiment.seed)

    run = build_run(cfg, device, checkpoint, run_dir)
    state = run.state
    state.stopped_at_score = None  # a resumed run trains on: it is no longer stopped
    try:
        with StopAtIterationEnd() as stop:  # Ctrl-C / SIGTERM: finish the iteration, save, exit
            for data, update, times in iterations(run.collector, run.learner, state.iteration + 1):
                evaluation = run.record(data, update, times)
                if state.iteration % cfg.experiment.checkpoint_every == 0 or stop.signal:
                    state.save(run.checkpoint_file)
                stop.exit_if_requested(state.iteration, run_dir)
                if reached_stop_score(evaluation, cfg.experiment.stop_at_score, state.iteration):
                    state.stopped_at_score = float(evaluation["eval/score"])
                    break
                if spent_time_budget(state.elapsed_s, cfg.experiment.time_budget_s):
                    log.warning("iteration %d: %.0f s of training reached "
                                "experiment.time_budget_s=%s; stopping", state.iteration,
                                state.elapsed_s, cfg.experiment.time_budget_s)  # fmt: skip
                    break
            state.save(run.checkpoint_file)
    except (NonFiniteUpdate, RuntimeError, ValueError) as err:
        if not isinstance(err, NonFiniteUpdate) and not mentions_non_finite(err):
            raise
        raise non_finite_error(err, state.iteration + 1, run.checkpoint_file) from None
    finally:
        run.close()

    results = finish(
        state.loss.actor_network, cfg, run_dir, device, run.run_log, state.iteration,
        state.warm_start,
    )  # fmt: skip
    log.info("done: %s", run_dir)
    print(f"done: {run_dir}")
    return results


def reached_stop_score(evaluation: dict, stop_at_score: float | None, iteration: int) -> bool:
    """Whether this iteration's greedy evaluation (``eval/score``; none: an empty dict)
    reached ``experiment.stop_at_score`` (said in ``train.log``)."""
    score = evaluation.get("eval/score", float("nan"))
    if stop_at_score is None or not score >= stop_at_score:  # NaN never reaches it
        return False
    log.warning(
        "iteration %d: greedy score %.3f reached experiment.stop_at_score=%s; stopping",
        iteration, score, stop_at_score,
    )  # fmt: skip
    return True


def non_finite_error(err: Exception, iteration: int, checkpoint_file: Path) -> NonFiniteUpdate:
    """What a run says when iteration ``iteration`` met a NaN or Inf: the failing optimiser
    step was not applied (or undone), nothing of the iteration was saved, and where to resume
    from."""
    last = (
        f"the last good checkpoint is {checkpoint_file} (resume from it with a smaller "
        "algo.lr or a larger algo.max_grad_norm)"
        if checkpoint_file.is_file()
        else "no checkpoint was written before it"
    )
    return NonFiniteUpdate(
        f"iteration {iteration}: {err}. The failing step was not applied and nothing of this "
        f"iteration was saved; {last}"
    )


def finish(
    policy,
    cfg: Config,
    run_dir: Path,
    device,
    run_log: RunLog,
    iteration: int,
    taught: dict | None = None,
) -> dict:
    """After the last iteration: the greedy evaluation on the fixed seeds
    (``eval_metrics.json``, logged under ``eval/``, with the run's time-to-score) and the
    figures; returns the metrics. ``taught``: the warm start's summary, recorded in
    ``eval_metrics.json`` beside the teacher
    (:func:`~uav_marl.evaluation.teaching_record`)."""
    results = {"iteration": iteration}
    if cfg.experiment.eval_episodes:
        results.update(
            write_evaluation(
                policy,
                cfg,
                run_dir,
                episodes=cfg.experiment.eval_episodes,
                seed=cfg.experiment.eval_seed,
                device=device,
                figures=cfg.experiment.figures,
                gif=cfg.experiment.gif,
                record=teaching_record(cfg, taught),
            )
        )
        run_log.write(
            {f"eval/{k}": v for k, v in results.items() if isinstance(v, float)}, iteration
        )
        times = time_to_score(run_dir)  # the final evaluation counts too
        results.update(times)
        results.update({f"{k}_censored": censored(times, k) for k in TIME_OBJECTIVES})
        metrics_file = run_dir / "eval_metrics.json"
        recorded = json.loads(metrics_file.read_text())
        metrics_file.write_text(json.dumps({**recorded, "time_to_score": times}, indent=2))
    if cfg.experiment.figures:
        plotting.plot_run(run_dir)
    return results
