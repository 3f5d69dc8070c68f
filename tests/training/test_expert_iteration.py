"""The planner as a teacher (warm_start=planner, uav_marl.training.teaching.expert_iteration):
training layouts never evaluation ones, plans replayed exactly, rounds that never ask the student
for less than it does, the plans kept in play by the teacher term, and a taught run that says it
was taught by the planner everywhere."""

import json

import pytest
import torch

from tests.helpers import RUN, compose_config, kill_when_logged, logged_rows, run, trained_run
from uav_marl.builders import env_keywords, make_env, make_loss
from uav_marl.objectives import TEACHER_ACTION_KEY, TeacherRegularisedLoss, teacher_log_likelihood
from uav_marl.planning.cem import PlannerConfig, plan_episodes
from uav_marl.training.checkpoint import load_checkpoint
from uav_marl.training.teaching import check_warm_start, warm_start
from uav_marl.training.teaching.expert_iteration import (
    PlanDemonstrations,
    evaluation_guard,
    layout_seed,
    refuse_evaluation_layouts,
    replay_plans,
)

SMOKE = ["experiment=smoke", "warm_start=planner"]


def loss_of(cfg):
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=2, device="cpu", seed=0)
    return make_loss(
        cfg.algo, cfg.model, obs_dim=env.base_env.obs_dim, n_agents=cfg.env.n_uavs, device="cpu"
    )


def test_the_planner_teacher_is_refused_an_evaluation_seed_by_name():
    with pytest.raises(
        ValueError, match=r"warm_start\.layout_seed = 12345 is experiment\.eval_seed"
    ):
        check_warm_start(compose_config(*SMOKE, "warm_start.layout_seed=12345"))
    # The default stream, experiment.seed + 7919, is refused the same way when it lands there.
    with pytest.raises(ValueError, match=r"experiment\.seed \+ 7919 .* = 12345 is experiment"):
        check_warm_start(compose_config(*SMOKE, "experiment.seed=4426"))
    check_warm_start(compose_config(*SMOKE, "warm_start.layout_seed=12346"))  # any other is fine


def test_training_layouts_and_evaluation_layouts_never_overlap():
    """The layouts the teacher plans (its env's resets) share none with the evaluation's, and
    a layout that is an evaluation episode's is refused, whatever seed produced it."""
    cfg = compose_config(*SMOKE, "experiment.eval_episodes=16")
    guard = evaluation_guard(cfg)
    assert guard.shape[0] == 16
    env = make_env(cfg.env, num_envs=64, device="cpu", seed=layout_seed(cfg))
    for _ in range(3):
        training = env.reset()["landmark_position"]
        refuse_evaluation_layouts(training, guard)  # none overlaps
        assert not bool((training[:, None] == guard[None]).flatten(2).all(-1).any())
    # An env seeded with the evaluation seed (of any size) starts with the evaluation layouts.
    leak = make_env(cfg.env, num_envs=4, device="cpu", seed=cfg.experiment.eval_seed)
    with pytest.raises(ValueError, match="training layout 0 is an evaluation episode's"):
        refuse_evaluation_layouts(leak.reset()["landmark_position"], guard)


def test_a_plan_replayed_through_the_training_env_returns_what_was_planned():
    cfg = compose_config(*SMOKE, "model.random_order=true")
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=5, device="cpu", seed=3)
    layouts = env.reset()["landmark_position"]
    kwargs = env_keywords(cfg.env)
    plan = plan_episodes(kwargs, layouts, PlannerConfig(population=16, elites=4, iterations=2))
    data = replay_plans(env, plan.actions, layouts, plan.returns)
    assert data.shape == (5, cfg.env.max_steps)
    assert torch.equal(data.get(TEACHER_ACTION_KEY), plan.actions)
    assert torch.equal(data.get("landmark_position")[:, 0], layouts)
    # Plans of another reward do not replay to their returns: said, not fitted silently.
    other = plan_episodes({**kwargs, "w_landmark": 3.0}, layouts, PlannerConfig(iterations=0))
    with pytest.raises(RuntimeError, match="did not return what it was planned to"):
        replay_plans(env, other.actions, layouts, other.returns)


@pytest.fixture(scope="module")
def smoke_expert_iteration(tmp_path_factory):
    """MAT on the smoke swarm after a planner warm start (no PPO): ``(cfg, loss, summary,
    run_dir)``."""
    cfg = compose_config(*SMOKE, "warm_start.rounds=2", "warm_start.critic_rounds=1")
    torch.manual_seed(0)
    loss = loss_of(cfg)
    run_dir = tmp_path_factory.mktemp("expert_iteration")
    return cfg, loss, warm_start(loss, cfg, "cpu", run_dir), run_dir


def test_every_round_plans_from_the_students_own_episodes_and_never_asks_for_less(
    smoke_expert_iteration,
):
    cfg, _, summary, run_dir = smoke_expert_iteration
    rounds = summary["rounds"]
    assert [r["round"] for r in rounds] == [0, 1, 2, 3]
    per_round = cfg.warm_start.round_frames // cfg.env.max_steps
    first = cfg.warm_start.teacher_frames // cfg.env.max_steps
    assert [r["plans"] for r in rounds] == [first + i * per_round for i in range(4)]
    for r in rounds[1:]:
        assert r["plan_return"] >= r["student_return"]  # planner.init=policy: never below
        assert r["plan_gain"] == pytest.approx(r["plan_return"] - r["student_return"], abs=1e-2)
        assert 0 <= r["agreement"] <= 1 and 0 <= r["changed"] <= 1
        assert r["plan_s"] >= 0 and r["fit_s"] > 0 and "score" in r
    assert rounds[0]["plan_score_relay_scale"] >= 1 - 1e-6  # planned from the relay: never below
    assert summary["teacher"] == "planner" and summary["plans"] == rounds[-1]["plans"]
    assert summary["plan_s"] == pytest.approx(sum(r["plan_s"] for r in rounds))
    assert summary["seconds"] >= summary["plan_s"] + summary["fit_s"] - 1e-6
    saved = torch.load(run_dir / "teacher_plans.pt", weights_only=True)
    assert saved["actions"].shape == (summary["plans"], cfg.env.max_steps, cfg.env.n_uavs)
    assert json.loads((run_dir / "warm_start.json").read_text())["plans"] == summary["plans"]


def test_plans_read_from_the_cache_count_the_seconds_they_took_to_make(tmp_path, monkeypatch):
    """A warm start whose plans all come from the cache costs its budget what planning them
    did: its seconds include the plans' own (before, a cache hit made a run look 10x cheaper
    than the planning it trained on)."""
    monkeypatch.setenv("UAV_MARL_CACHE", str(tmp_path / "cache"))
    cfg = compose_config(*SMOKE, "warm_start.rounds=1", "warm_start.critic_rounds=0")
    summaries = []
    for attempt in ("made", "read"):
        torch.manual_seed(0)
        (run_dir := tmp_path / attempt).mkdir()
        summaries.append(warm_start(loss_of(cfg), cfg, "cpu", run_dir))
    made, read = summaries
    assert made["cached_plan_s"] == 0.0  # every plan was made by this run
    # The seconds they took to make (the planner's own: the made run's also hold its writes).
    assert read["plan_s"] == pytest.approx(made["plan_s"], rel=0.05)
    assert read["cached_plan_s"] > 0 and read["cached_plan_s"] <= read["plan_s"]
    for summary in summaries:
        assert summary["seconds"] >= summary["plan_s"] + summary["fit_s"] - 1e-6


def test_the_teacher_term_keeps_the_plans_in_play_on_the_plans_own_states(smoke_expert_iteration):
    """With the planner, the teacher term of PPO is the cross-entropy to the plans' actions on
    the plans' replayed states (carried beside each PPO frame under "plan"), not on the
    rollout's states, which no plan labels."""
    cfg, loss, _, run_dir = smoke_expert_iteration
    demos = PlanDemonstrations.from_run(run_dir, cfg, loss.actor_network, "cpu")
    saved = torch.load(run_dir / "teacher_plans.pt", weights_only=True)
    assert demos.frames.shape[0] == saved["actions"].shape[0] * cfg.env.max_steps
    assert torch.equal(
        demos.frames.get(TEACHER_ACTION_KEY).view(-1, cfg.env.max_steps, cfg.env.n_uavs),
        saved["actions"].long(),
    )
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=4, device="cpu", seed=1)
    data = env.rollout(cfg.env.max_steps, loss.actor_network, break_when_any_done=False)
    loss.compute_advantage(data)
    demos(data)
    assert data.get("plan").shape == data.shape
    batch = data.reshape(-1)
    term = TeacherRegularisedLoss(loss, 0.5, source="plan", decoder_inputs="student")
    out = term(batch)
    log_prob, _ = teacher_log_likelihood(
        loss.actor_network, batch.get("plan"), decoder_inputs="student"
    )
    assert float(out["loss_teacher"].detach()) == pytest.approx(
        -0.5 * float(log_prob.detach().mean()), rel=1e-5
    )
    # the PPO terms are those of the rollout alone
    plain = loss(batch.exclude("plan"))
    assert float(out["loss_objective"].detach()) == pytest.approx(
        float(plain["loss_objective"].detach()), rel=1e-5
    )


def test_a_missing_plans_file_is_named():
    cfg = compose_config(*SMOKE)
    from pathlib import Path

    with pytest.raises(FileNotFoundError, match="teacher_plans.pt is missing"):
        PlanDemonstrations.from_run(Path("/nonexistent"), cfg, None, "cpu")


def test_the_smoke_preset_scales_the_planner_down():
    cfg = compose_config(*SMOKE)
    assert cfg.planner.population * cfg.planner.iterations <= 64
    assert cfg.warm_start.round_iterations <= 2
    full = compose_config("experiment=quick", "warm_start=planner")
    assert full.planner == PlannerConfig(simplify_rounds=3)
    assert full.warm_start.clone_inputs == "student" and full.warm_start.round_confidence == 0.8


PLANNED = [*RUN, *SMOKE[1:], "algo.teacher_coeff=0.5", "algo.teacher_decay=0.9"]


@pytest.fixture(scope="module")
def planner_taught(tmp_path_factory):
    return trained_run(tmp_path_factory, "planner_taught", *PLANNED)


@pytest.mark.slow
def test_a_planner_taught_run_says_so_in_its_checkpoint_evaluation_and_report(tmp_path):
    overrides = [o for o in PLANNED if not o.startswith("experiment.eval_episodes")]
    run_dir = tmp_path / "run"
    run("uav_marl.cli.train", *overrides, "experiment.eval_episodes=2", "experiment.iterations=2",
        f"hydra.run.dir={run_dir}")  # fmt: skip
    assert json.loads((run_dir / "warm_start.json").read_text())["teacher"] == "planner"
    checkpoint = load_checkpoint(run_dir)
    assert checkpoint["warm_start"]["teacher"] == "planner"
    assert checkpoint["config"]["warm_start"]["teacher"] == "planner"
    recorded = json.loads((run_dir / "eval_metrics.json").read_text())
    assert recorded["teacher"] == "planner" and recorded["warm_start"]["plans"] > 0
    assert "taught by the planner, not pure RL" in (run_dir / "train.log").read_text()
    # Re-evaluated beside the run, with the torch threads of training's key.
    proc = run("uav_marl.cli.evaluate", f"checkpoint={run_dir}", "episodes=2", "figures=false",
               "gif=false", "write_to_run=true", "experiment.torch_threads=1")  # fmt: skip
    assert "torch threads 1 (experiment.torch_threads=1)" in proc.stdout
    evaluated = json.loads(
        (run_dir / "evaluations" / "seed12345_episodes2" / "eval_metrics.json").read_text()
    )
    assert evaluated["teacher"] == "planner" and evaluated["teacher_coeff"] == 0.5
    from uav_marl.analysis.report import find_runs, table_rows

    rows = table_rows(find_runs([run_dir]), reps=100)
    assert {r["teacher"] for r in rows if r["runs"] != "-"} == {"planner (taught)"}


@pytest.mark.slow
def test_a_planner_taught_run_killed_after_its_warm_start_resumes_exactly(planner_taught, tmp_path):
    """The plans the teacher term replays come from the run's teacher_plans.pt, and the PPO
    frames draw them from the checkpointed generator: a resumed run logs the same numbers."""
    run_dir = tmp_path / "killed"
    kill_when_logged(run_dir, "iter 3 ", *PLANNED)
    assert load_checkpoint(run_dir)["iteration"] == 2
    run("uav_marl.cli.train", *PLANNED, f"resume={run_dir}", f"hydra.run.dir={tmp_path / 'r'}")
    assert (run_dir / "train.log").read_text().count("warm start (taught by the planner) done") == 1
    rows = logged_rows(run_dir)
    assert rows == logged_rows(planner_taught)
    assert "loss/loss_teacher.csv" in rows
