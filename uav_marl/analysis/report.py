"""Results report over run directories: interquartile means with 95% stratified-bootstrap
confidence intervals (rliable; Agarwal et al. 2021, the protocol Gorsane et al. 2022 use for
cooperative MARL), the normalised score, coverage, connectivity and speed, with the scripted
references as rows.

``uav-marl-report DIR... [--out OUT]`` (or ``python -m uav_marl.cli.report``): each DIR is a run
directory or a Hydra multirun directory (its jobs). Writes ``report.md``, ``report.csv`` and
``report.png`` to ``OUT`` (default: the first DIR) and prints the Markdown table.

Rows group runs by task (experiment name and swarm), algorithm and overrides (all but the
seed); a run's entry in the score matrix (runs x tasks, one task per row here) is its mean
over its final evaluation episodes. The bootstrap uses ``reps`` resamples from a fixed seed,
so a report is reproducible; with few runs the intervals are wide, and the table gives
their width. ``report.png``: IQM learning curves against frames with 95% CI bands, one line
per algorithm and task, from the ``eval/`` curves a run logs with ``experiment.eval_every``
(else from its training rollouts, labelled so).

``score_best`` (``(R - R_stay) / (R_best - R_stay)``, R_best the best of hovering, the relay and
the planner on each evaluation episode: :mod:`uav_marl.planning.yardstick`) is taken from a
run's ``eval_metrics.json`` where its evaluation had ``yardstick=true``; ``--yardstick`` (the
``yardstick`` argument) computes it for every other run from its own evaluation's episodes
and seed (planned once per env setting, cached), and adds the planner as a reference row.
"""

from __future__ import annotations

import csv
import json
import math
import statistics
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from uav_marl.analysis.plotting import read_scalar
from uav_marl.analysis.sweep_jobs import group_name, job_dirs
from uav_marl.analysis.time_to_score import LEVELS, time_to_score
from uav_marl.envs.heuristics import REFERENCES, RELAY_SLOTS_LABEL
from uav_marl.metrics import COLUMNS as METRIC_COLUMNS

BOOTSTRAP_SEED = 0
BOOTSTRAP_REPS = 2000
CURVE_POINTS = 40  # learning-curve points bootstrapped per line
# The registry's columns shown as means over a row's runs (the team return has its IQM).
MEANS = tuple(m for m in METRIC_COLUMNS if m.name != "team_return_mean")


@dataclass
class Run:
    """One finished run: where, what, and its final greedy evaluation."""

    path: Path
    task: str
    algorithm: str
    group: str  # overrides other than the seed (multirun jobs), or ""
    seed: int
    metrics: dict
    fps: float = math.nan
    wall_s: float = math.nan
    curve: tuple[np.ndarray, np.ndarray] | None = None  # (frames, team return)
    curve_source: str = ""
    references: dict = field(default_factory=dict)
    teacher: str | None = None  # the scripted teacher of a taught run; None: pure RL
    times: dict = field(default_factory=dict)  # uav_marl.analysis.time_to_score.time_to_score
    env: dict = field(default_factory=dict)  # the run's env config (for the yardstick)


def algorithm_name(cfg: dict) -> str:
    """The algorithm of a run's config: ``algo.name``, where MAT-PPO runs written before the
    algorithm registry say ``ppo`` (their model is MAT)."""
    name = cfg.get("algo", {}).get("name", "ppo")
    return cfg.get("model", {}).get("name", "mat") if name == "ppo" else name


def task_name(cfg: dict) -> str:
    env = cfg["env"]
    actuation = "mpe" if env.get("accel", 0.5) >= 5.0 else "paper"
    return (
        f"{cfg['experiment']['name']} (n={env['n_uavs']}, m={env['n_landmarks']}, "
        f"limit {env['limit']:g}, {actuation} actuation)"
    )


def _config(run_dir: Path) -> dict | None:
    hydra_cfg = run_dir / ".hydra" / "config.yaml"
    if hydra_cfg.is_file():
        return OmegaConf.to_container(OmegaConf.load(hydra_cfg))
    return None


def _overrides(run_dir: Path) -> list[str]:
    path = run_dir / ".hydra" / "overrides.yaml"
    return list(OmegaConf.to_container(OmegaConf.load(path))) if path.is_file() else []


def _speed(run_dir: Path) -> tuple[float, float]:
    """Mean frames/s and wall time (the sum of iteration times) from the logged ``time/*``."""
    try:
        _, fps = read_scalar(run_dir, "time/fps")
        _, frames = read_scalar(run_dir, "time/frames")
    except FileNotFoundError:
        return math.nan, math.nan
    per_iteration = np.diff(np.concatenate([[0.0], frames]))
    return float(fps.mean()), float((per_iteration / fps).sum())


def _curve(run_dir: Path) -> tuple[tuple[np.ndarray, np.ndarray] | None, str]:
    """``(frames, team return)`` of the greedy evaluations during training (``eval/``), or of
    the training rollouts, and which it is."""
    for name, source in (("eval/team_return_mean", "eval"), ("train/team_return_mean", "train")):
        try:
            steps, values = read_scalar(run_dir, name)
            frame_steps, frames = read_scalar(run_dir, "time/frames")
        except FileNotFoundError:
            continue
        if len(steps) < 2:  # the final evaluation alone (no experiment.eval_every)
            continue
        by_step = dict(zip(frame_steps.tolist(), frames.tolist(), strict=True))
        keep = [i for i, s in enumerate(steps.tolist()) if s in by_step]
        return (np.array([by_step[steps[i]] for i in keep]), values[keep]), source
    return None, ""


def load_run(run_dir: Path, pool: tuple[str, ...] = ()) -> Run | None:
    """A :class:`Run` from a run directory with ``eval_metrics.json``, or None. ``pool``:
    override keys left out of its row's name besides the seed (runs that differ only in
    them share a row, e.g. ``experiment.iterations`` of runs all stopped at one budget)."""
    metrics_file = run_dir / "eval_metrics.json"
    cfg = _config(run_dir)
    if not metrics_file.is_file() or cfg is None:
        return None
    metrics = json.loads(metrics_file.read_text())
    overrides = _overrides(run_dir)
    # What the runs of a row share besides task and algorithm: the learning overrides.
    kept = [o for o in overrides if not o.lstrip("+~").startswith(("experiment=", "algo="))]
    group = "" if not kept else group_name(kept, pool).replace("(no overrides)", "")
    fps, wall = _speed(run_dir)
    curve, source = _curve(run_dir)
    try:
        times = time_to_score(run_dir)
    except FileNotFoundError:
        times = {}
    references = {
        name: {k.split("/", 1)[1]: v for k, v in metrics.items() if k.startswith(f"{name}/")}
        for name in REFERENCES
    }
    return Run(
        path=run_dir,
        task=task_name(cfg),
        algorithm=algorithm_name(cfg),
        group=group,
        seed=int(cfg["experiment"]["seed"]),
        metrics=metrics,
        fps=fps,
        wall_s=wall,
        curve=curve,
        curve_source=source,
        references=references,
        teacher=metrics.get("teacher", (cfg.get("warm_start") or {}).get("teacher")),
        times=times,
        env=cfg.get("env") or {},
    )


def find_runs(paths: list[Path], pool: tuple[str, ...] = ()) -> list[Run]:
    """Every finished run in ``paths`` (run directories, or multirun directories whose jobs
    are run directories), in order; ``pool``: as in :func:`load_run`."""
    runs = []
    for path in paths:
        path = Path(path)
        candidates = [path] if (path / "eval_metrics.json").is_file() else job_dirs(path)
        runs += [r for r in (load_run(c, pool) for c in candidates) if r is not None]
    return runs


def iqm_with_ci(
    scores: np.ndarray, reps: int = BOOTSTRAP_REPS, seed: int = BOOTSTRAP_SEED
) -> tuple[float, float, float]:
    """``(IQM, CI low, CI high)`` of a ``[runs, tasks]`` score matrix: rliable's
    interquartile mean and 95% stratified-bootstrap percentile interval (``reps`` resamples
    from ``seed``: the same call gives the same interval)."""
    try:
        from rliable import library as rly
        from rliable import metrics
    except ImportError as err:
        raise ImportError("uav-marl-report needs rliable: pip install 'uav-marl[report]'") from err

    scores = np.asarray(scores, dtype=np.float64)
    # rliable's StratifiedBootstrap draws its resampling indices from NumPy's global generator
    # (np.random.choice), whatever random_state says: seed that one too, and put it back.
    saved = np.random.get_state()
    np.random.seed(seed)
    try:
        with warnings.catch_warnings():  # arch's notice that random_state will be renamed
            warnings.simplefilter("ignore", FutureWarning)
            point, interval = rly.get_interval_estimates(
                {"x": scores},
                lambda x: np.array([metrics.aggregate_iqm(x)]),
                reps=reps,
                random_state=np.random.RandomState(seed),
            )
    finally:
        np.random.set_state(saved)
    return float(point["x"][0]), float(interval["x"][0, 0]), float(interval["x"][1, 0])


def add_yardstick(runs: list[Run], planner=None) -> dict[str, dict]:
    """Give every run without one a ``score_best`` (and ``best/team_return_mean``) from the
    best-known returns of its evaluation episodes (:func:`~uav_marl.planning.yardstick.
    best_returns`, once per env setting, episode count and seed, cached); returns per task
    the yardstick's mean returns (``stay``, ``relay``, ``planner``, ``best``) of its first
    run's episodes, for the reference rows."""
    from uav_marl.config import config_from_container
    from uav_marl.evaluation.score import normalised_score
    from uav_marl.planning.yardstick import best_returns

    found: dict[str, dict] = {}
    by_task: dict[str, dict] = {}
    for run in runs:
        env_cfg = config_from_container({"env": run.env}).env
        episodes, seed = int(run.metrics["episodes"]), int(run.metrics["seed"])
        key = json.dumps([run.env, episodes, seed], sort_keys=True, default=str)
        if key not in found:
            yardstick = best_returns(env_cfg, episodes=episodes, seed=seed, config=planner)
            found[key] = {
                k: float(np.mean(yardstick[k])) for k in ("stay", "relay", "planner", "best")
            }
        means = found[key]
        by_task.setdefault(run.task, means)
        if "score_best" not in run.metrics:
            stay = run.metrics.get("stay/team_return_mean", means["stay"])
            run.metrics["best/team_return_mean"] = means["best"]
            run.metrics["score_best"] = normalised_score(
                run.metrics["team_return_mean"], stay, means["best"]
            )
    return by_task


def _iqm_of(members, name: str, reps: int) -> tuple[float, float, float]:
    """IQM and CI of a per-run figure, NaN unless every run of the row has it."""
    values = np.array([[r.metrics.get(name, math.nan)] for r in members], dtype=np.float64)
    return (math.nan,) * 3 if np.isnan(values).any() else iqm_with_ci(values, reps=reps)


def _mean_of(members, name: str) -> float:
    """The mean of a registry column over a row's runs (NaN where a run has none: written
    before the metric existed)."""
    values = [r.metrics.get(name, math.nan) for r in members]
    return float(np.mean(values)) if values else math.nan


def _finite_mean(values) -> float:
    """The mean of the finite values, NaN (without numpy's empty-slice warning) where none
    is: a run that logged no speed or wall time (an evaluation folder) has none."""
    finite = [float(v) for v in values if v is not None and math.isfinite(v)]
    return statistics.fmean(finite) if finite else math.nan


def _fmt(value: float, digits: int = 2) -> str:
    return "n/a" if value is None or math.isnan(value) else f"{value:,.{digits}f}"


ROW_FIELDS = (
    "task",
    "algorithm",
    "overrides",
    "runs",
    "return_iqm",
    "return_ci_low",
    "return_ci_high",
    "return_ci_width",
    "score_iqm",
    "score_ci_low",
    "score_ci_high",
    "score_best_iqm",
    "score_best_ci_low",
    "score_best_ci_high",
    *(m.column for m in MEANS),
    "fps",
    "wall_min",
    "teacher",
    *(f"{kind}_to_score_{level}" for level in LEVELS for kind in ("seconds", "frames")),
    *(f"reached_{level}" for level in LEVELS),
)


def taught_label(teachers: set) -> str:
    """The report's ``teacher`` entry of a row: ``none (pure RL)`` or the teacher's name."""
    named = sorted(t for t in teachers if t)
    return ", ".join(named) + " (taught)" if named else "none (pure RL)"


def median_time(members: list, key: str) -> tuple[float, int]:
    """``(median over the runs that reached it, how many did)`` of a time-to-score entry."""
    values = [r.times.get(key, math.nan) for r in members]
    reached = [v for v in values if not math.isnan(v)]
    return (float(np.median(reached)) if reached else math.nan), len(reached)


def table_rows(
    runs: list[Run], reps: int = BOOTSTRAP_REPS, yardstick: dict[str, dict] | None = None
) -> list[dict]:
    """One row per (task, algorithm, overrides) and one per scripted reference and task
    (and the planner's, per task of ``yardstick``: :func:`add_yardstick`'s means)."""
    from uav_marl.evaluation.score import normalised_score

    yardstick = yardstick or {}
    groups: dict[tuple[str, str, str], list[Run]] = {}
    for run in runs:
        groups.setdefault((run.task, run.algorithm, run.group), []).append(run)
    rows = []
    for (task, algorithm, group), members in groups.items():
        times = {}
        for level in LEVELS:
            for kind in ("seconds", "frames"):
                key = f"{kind}_to_score_{level}"
                times[key], times[f"reached_{level}"] = median_time(members, key)
        returns = np.array([[r.metrics["team_return_mean"]] for r in members])
        ret = iqm_with_ci(returns, reps=reps)
        score = _iqm_of(members, "score", reps)
        best = _iqm_of(members, "score_best", reps)
        rows.append(
            {
                "task": task,
                "algorithm": algorithm,
                "overrides": group,
                "runs": len(members),
                "return_iqm": ret[0],
                "return_ci_low": ret[1],
                "return_ci_high": ret[2],
                "return_ci_width": ret[2] - ret[1],
                "score_iqm": score[0],
                "score_ci_low": score[1],
                "score_ci_high": score[2],
                "score_best_iqm": best[0],
                "score_best_ci_low": best[1],
                "score_best_ci_high": best[2],
                **{m.column: _mean_of(members, m.name) for m in MEANS},
                "fps": _finite_mean(r.fps for r in members),
                "wall_min": _finite_mean(r.wall_s for r in members) / 60,
                "teacher": taught_label({r.teacher for r in members})
                + (
                    RELAY_SLOTS_LABEL
                    if any(r.env.get("relay_slot_feature") for r in members)
                    else ""
                ),
                **times,
            }
        )
    for task in dict.fromkeys(r.task for r in runs):
        first = next(r for r in runs if r.task == task)
        known = yardstick.get(task)
        references = dict(first.references)
        if known is not None:  # the planner's own figures beyond its return are not kept
            for name in REFERENCES:
                references[name] = references.get(name) or {"team_return_mean": known[name]}
            references["planner"] = {"team_return_mean": known["planner"]}
        for name, ref in references.items():
            if not ref:
                continue
            ref_score = {"stay": 0.0, "relay": 1.0}.get(name, math.nan)
            ref_best = math.nan
            if known is not None:
                ref_best = normalised_score(ref["team_return_mean"], known["stay"], known["best"])
                if name == "planner":
                    ret = ref["team_return_mean"]
                    ref_score = normalised_score(ret, known["stay"], known["relay"])
            rows.append(
                {
                    "task": task,
                    "algorithm": "planner (yardstick)"
                    if name == "planner"
                    else f"{name} (scripted)",
                    "overrides": "",
                    "runs": "-",
                    "return_iqm": ref["team_return_mean"],
                    "return_ci_low": math.nan,
                    "return_ci_high": math.nan,
                    "return_ci_width": math.nan,
                    "score_iqm": ref_score,
                    "score_ci_low": math.nan,
                    "score_ci_high": math.nan,
                    "score_best_iqm": ref_best,
                    "score_best_ci_low": math.nan,
                    "score_best_ci_high": math.nan,
                    **{m.column: ref.get(m.name, math.nan) for m in MEANS},
                    "fps": math.nan,
                    "wall_min": math.nan,
                    "teacher": "-",
                    **{k: math.nan for k in ROW_FIELDS if "_to_score_" in k},
                    **{f"reached_{level}": "-" for level in LEVELS},
                }
            )
    return rows


def markdown(rows: list[dict], runs: list[Run], reps: int) -> str:
    episodes = sorted({r.metrics.get("episodes") for r in runs})
    lines = [
        "# Results",
        "",
        f"{len(runs)} runs. Final greedy evaluation: {episodes} episodes per run on fixed seeds "
        f"({sorted({r.metrics.get('seed') for r in runs})}). IQM over runs of each run's mean "
        f"team return, with 95% stratified-bootstrap CIs ({reps} resamples, seed "
        f"{BOOTSTRAP_SEED}); score 0 = hovering at the BS, 1 = the scripted relay. Few runs "
        "give wide intervals: the width column says how wide. teacher: whether the runs "
        "learned from a scripted teacher (a warm start and/or its term in PPO: taught, not "
        "pure RL). Time to score s: the median training seconds (warm start included) until "
        "the greedy score first reached the level, over the runs that reached it (how many "
        "did, of the row's runs). score_best: 0 = hovering, 1 = the best-known return of each "
        "episode (the best of hovering, the relay and the planner, which knows the landmarks: "
        "a yardstick, not a policy); n/a where the run was not scored against it "
        "(`uav-marl-report --yardstick`).",
        "",
        "| task | algorithm | teacher | overrides | runs | team return IQM [95% CI] | CI width "
        "| score IQM [95% CI] | score_best IQM [95% CI] "
        + "".join(f"| {m.header} " for m in MEANS)
        + "| frames/s | wall (min) "
        + "".join(f"| time to score {level} s " for level in LEVELS)
        + "|",
        "|---|---|---|---|---:|---:|---:|---:|---:"
        + "|---:" * (len(MEANS) + 2 + len(LEVELS))
        + "|",
    ]
    for row in rows:
        ret = _fmt(row["return_iqm"], 0)
        if not math.isnan(row["return_ci_low"]):
            ret += f" [{_fmt(row['return_ci_low'], 0)}, {_fmt(row['return_ci_high'], 0)}]"
        score = _fmt(row["score_iqm"])
        if not math.isnan(row["score_ci_low"]):
            score += f" [{_fmt(row['score_ci_low'])}, {_fmt(row['score_ci_high'])}]"
        best = _fmt(row["score_best_iqm"])
        if not math.isnan(row["score_best_ci_low"]):
            best += f" [{_fmt(row['score_best_ci_low'])}, {_fmt(row['score_best_ci_high'])}]"
        times = ""
        for level in LEVELS:
            reached = row[f"reached_{level}"]
            cell = _fmt(row[f"seconds_to_score_{level}"], 0)
            times += f"| {cell} ({reached}/{row['runs']}) " if reached != "-" else "| - "
        lines.append(
            f"| {row['task']} | {row['algorithm']} | {row['teacher']} "
            f"| {row['overrides'] or '-'} | {row['runs']} "
            f"| {ret} | {_fmt(row['return_ci_width'], 0)} | {score} | {best} "
            + "".join(f"| {_fmt(row[m.column])} " for m in MEANS)
            + f"| {_fmt(row['fps'], 0)} | {_fmt(row['wall_min'], 1)} {times}|"
        )
    return "\n".join(lines) + "\n"


def plot_curves(runs: list[Run], out: Path, reps: int = BOOTSTRAP_REPS) -> Path:
    """IQM learning curves (team return against frames) with 95% CI bands, one line per
    algorithm and task; runs of a line are cut to their common length."""
    import matplotlib.pyplot as plt

    from uav_marl.analysis.plotting import save_figure

    fig, ax = plt.subplots(figsize=(7, 4.2))
    lines: dict[tuple[str, str], list[Run]] = {}
    for run in runs:
        if run.curve is not None and len(run.curve[0]):
            lines.setdefault((run.task, run.algorithm), []).append(run)
    sources = set()
    for (task, algorithm), members in lines.items():
        length = min(len(r.curve[0]) for r in members)
        idx = np.unique(np.linspace(0, length - 1, min(length, CURVE_POINTS)).astype(int))
        frames = members[0].curve[0][idx]
        values = np.stack([r.curve[1][idx] for r in members])  # [runs, points]
        iqm, low, high = zip(
            *(iqm_with_ci(values[:, [k]], reps=reps) for k in range(len(idx))), strict=True
        )
        label = algorithm if len(lines) == len({a for _, a in lines}) else f"{algorithm}, {task}"
        ax.plot(frames, iqm, label=f"{label} ({len(members)} runs)")
        ax.fill_between(frames, low, high, alpha=0.25)
        sources |= {r.curve_source for r in members}
    ax.set_xlabel("frames")
    kind = "greedy evaluation" if sources == {"eval"} else "training rollouts"
    ax.set_ylabel(f"team return ({kind})")
    ax.set_title("IQM with 95% stratified-bootstrap CI")
    if lines:
        ax.legend()
    return save_figure(fig, out)


def write_report(
    paths: list[Path],
    out_dir: Path | None = None,
    reps: int = BOOTSTRAP_REPS,
    pool: tuple[str, ...] = (),
    yardstick: bool = False,
    planner=None,
) -> tuple[str, Path]:
    """Write ``report.md``, ``report.csv`` and ``report.png`` for the runs under ``paths``;
    returns the Markdown and the output folder. ``pool``: override keys whose values the rows
    pool, besides the seed (:func:`load_run`). ``yardstick``: score every run against the
    best-known returns (:func:`add_yardstick`, ``planner``: its ``PlannerConfig``)."""
    runs = find_runs(paths, tuple(pool))
    if not runs:
        raise ValueError(
            f"no finished runs under {[str(p) for p in paths]} (a run directory has "
            "eval_metrics.json and .hydra/config.yaml; a multirun directory has them per job)"
        )
    out_dir = Path(out_dir or paths[0])
    out_dir.mkdir(parents=True, exist_ok=True)
    known = add_yardstick(runs, planner) if yardstick else None
    rows = table_rows(runs, reps=reps, yardstick=known)
    text = markdown(rows, runs, reps)
    if pool:
        text += f"\nRows pool runs whatever their {', '.join(pool)} (`--pool`).\n"
    (out_dir / "report.md").write_text(text)
    with open(out_dir / "report.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=ROW_FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    plot_curves(runs, out_dir / "report.png", reps=reps)
    return text, out_dir


__all__ = ["Run", "find_runs", "iqm_with_ci", "table_rows", "write_report"]
