"""The curriculum over the landmark range: its schedule, its stage in checkpoints, and
observations that mean the same at every stage."""

import pytest
import torch

from tests.helpers import compose_config, run
from uav_marl.analysis.plotting import read_scalar
from uav_marl.config import CurriculumConfig
from uav_marl.envs import RelayPolicy, StayPolicy, UavSwarmEnv
from uav_marl.training.checkpoint import load_checkpoint
from uav_marl.training.curriculum import Curriculum, stage_evaluation
from uav_marl.training.validate import validate


def test_the_linear_curriculum_grows_the_landmark_range_to_the_limit_on_schedule():
    env = UavSwarmEnv(num_envs=256, limit=10.0, seed=0)
    curriculum = Curriculum(CurriculumConfig(name="linear", start=0.2, iterations=4), env)
    used = [curriculum.step({})["curriculum/landmark_range"] for _ in range(6)]
    assert used == pytest.approx([2.0, 4.0, 6.0, 8.0, 10.0, 10.0])
    # The draw follows the range; at the task's range it is the env's own draw.
    env.landmark_range = 3.0
    assert float(env.reset()["landmark_position"].abs().max()) <= 3.0
    assert float(env.reset()["landmark_position"].abs().max()) > 2.5


def test_the_coverage_curriculum_steps_only_after_iterations_that_reach_the_threshold():
    env = UavSwarmEnv(num_envs=2, limit=10.0, seed=0)
    cfg = CurriculumConfig(name="coverage", start=0.5, threshold=0.8, step=0.2)
    curriculum = Curriculum(cfg, env)
    for coverage in (0.5, 0.8, 0.79, 0.9, 1.0, 1.0):
        curriculum.step({"train/coverage_final": coverage})
    assert env.landmark_range == pytest.approx(10.0)  # 5 -> 7 -> 9 -> 10 (capped)
    curriculum = Curriculum(cfg, env)
    curriculum.step({"train/coverage_final": 0.9})
    again = Curriculum(cfg, env)
    again.load_state_dict(curriculum.state_dict())  # what a checkpoint restores
    assert env.landmark_range == pytest.approx(7.0) and again.fraction == pytest.approx(0.7)


def test_the_greedy_curriculum_evaluates_every_few_iterations_at_the_range_it_used():
    env = UavSwarmEnv(num_envs=2, limit=10.0, seed=0)
    asked, values = [], iter([0.5, 0.85, 0.2, 0.9])

    def evaluate(landmark_range):
        asked.append(landmark_range)
        return {"coverage_final": next(values), "score": float("nan")}

    cfg = CurriculumConfig(name="greedy", start=0.4, threshold=0.8, step=0.3, every=2)
    curriculum = Curriculum(cfg, env, evaluate)
    logged = [curriculum.step({"train/coverage_final": 1.0}) for _ in range(8)]
    # Evaluated after iterations 2, 4, 6, 8 only, each time at the range that iteration used;
    # the training coverage (1.0 every time) plays no part.
    assert asked == pytest.approx([4.0, 4.0, 7.0, 7.0])
    assert [g["curriculum/landmark_range"] for g in logged] == pytest.approx(
        [4.0, 4.0, 4.0, 4.0, 7.0, 7.0, 7.0, 7.0]
    )
    assert [g.get("curriculum/greedy_coverage_final") for g in logged] == [
        None, 0.5, None, 0.85, None, 0.2, None, 0.9
    ]  # fmt: skip
    assert all(g["time/curriculum_eval_s"] >= 0 for g in logged[1::2])
    assert env.landmark_range == pytest.approx(10.0)  # 4 -> 7 -> 10 (capped from 10)
    # A score without a scale (NaN) never passes.
    nan = Curriculum(
        CurriculumConfig(name="greedy", metric="score", threshold=-5.0, every=1), env, evaluate
    )
    values = iter([0.0])
    nan.step({})
    assert nan.fraction == pytest.approx(0.3)


def test_the_stage_evaluation_draws_its_landmarks_within_the_stage():
    cfg = compose_config("experiment=smoke", "curriculum=greedy", "curriculum.episodes=16")
    visit = cfg.env.visit_radius
    evaluate = stage_evaluation(StayPolicy, cfg, torch.device("cpu"))
    # Landmarks within a square of half-width visit / 2 lie within visit of the BS: visited at
    # reset, so hovering covers them all; at the task's range it does not.
    assert evaluate(visit / 2)["coverage_final"] == 1.0
    assert evaluate(cfg.env.limit)["coverage_final"] < 0.5
    # The score is against the references at the same range: the relay scores exactly 1.
    cfg.curriculum.metric = "score"
    relay = stage_evaluation(RelayPolicy, cfg, torch.device("cpu"))
    assert relay(0.6 * cfg.env.limit)["score"] == pytest.approx(1.0)
    # The training's generators are left as they were.
    torch.manual_seed(3)
    expected = torch.rand(3)
    torch.manual_seed(3)
    relay(cfg.env.limit)
    assert torch.equal(torch.rand(3), expected)


@pytest.mark.parametrize("normalize", [False, True])
def test_the_observation_of_a_state_is_the_same_at_every_stage(normalize):
    layout = torch.tensor([[1.5, -2.0], [0.5, 3.0]])
    observations = []
    for fraction in (0.25, 0.6, 1.0):
        env = UavSwarmEnv(num_envs=3, limit=12.0, normalize_observations=normalize, seed=1)
        env.landmark_range = fraction * env.limit
        td = env.reset_with_landmarks(layout)
        td["agents", "action"] = torch.tensor([[1, 3, 0, 2, 4, 1]]).expand(3, 6)
        observations.append(env.step(td)["next", "agents", "observation"])
    assert all(torch.equal(o, observations[0]) for o in observations[1:])
    assert env.observation_scale()[0] == 12.0


def test_bad_curriculum_settings_are_named():
    env = UavSwarmEnv(num_envs=1, limit=10.0)
    with pytest.raises(ValueError, match=r"landmark_range must be in \(0, 10.0\], got 11"):
        env.landmark_range = 11
    for cfg, message in (
        (CurriculumConfig(name="steps"), "curriculum.name must be null or one of"),
        (CurriculumConfig(name="linear", start=0), r"curriculum.start must be in \(0, 1\]"),
        (CurriculumConfig(name="linear", iterations=0), "curriculum.iterations must be an"),
        (CurriculumConfig(name="coverage", step=0), r"curriculum.step must be in \(0, 1\]"),
        (CurriculumConfig(name="greedy", every=0), "curriculum.every must be an"),
        (CurriculumConfig(name="greedy", episodes=0), "curriculum.episodes must be an"),
        (CurriculumConfig(name="greedy", metric="reward"), "curriculum.metric must be one of"),
        (CurriculumConfig(name="greedy", threshold=1.5), r"curriculum.threshold must be in"),
        (CurriculumConfig(name="greedy", metric="score", threshold=float("inf")), "finite"),
    ):
        with pytest.raises(ValueError, match=message):
            Curriculum(cfg, env, evaluate=dict)
    # A score threshold may pass the relay's 1.
    Curriculum(CurriculumConfig(name="greedy", metric="score", threshold=1.2), env, dict)
    with pytest.raises(ValueError, match="needs an evaluate"):
        Curriculum(CurriculumConfig(name="greedy"), env)
    assert compose_config("curriculum=linear").curriculum.name == "linear"
    held_out = compose_config("curriculum=greedy", "curriculum.seed=12345")
    with pytest.raises(ValueError, match=r"curriculum.seed \(12345\) must differ from experiment"):
        validate(held_out)


@pytest.mark.slow
@pytest.mark.parametrize(
    "mode", [["curriculum=coverage"], ["curriculum=greedy", "curriculum.every=1",
                                      "curriculum.episodes=4"]]
)  # fmt: skip
def test_a_run_logs_its_curriculum_and_resumes_its_stage(tmp_path, mode):
    common = [*mode, "experiment=smoke", "curriculum.threshold=0",
              "curriculum.start=0.5", "curriculum.step=0.25", "experiment.eval_episodes=0",
              "experiment.figures=false", "experiment.progress=false"]  # fmt: skip
    run_dir = tmp_path / "run"
    run("uav_marl.cli.train", *common, "experiment.iterations=2", f"hydra.run.dir={run_dir}")
    assert load_checkpoint(run_dir)["stateful"]["curriculum"]["fraction"] == 1.0
    run("uav_marl.cli.train", *common, "experiment.iterations=3", f"resume={run_dir}",
        f"hydra.run.dir={tmp_path / 'again'}")  # fmt: skip
    _, used = read_scalar(run_dir, "curriculum/landmark_range")
    limit = compose_config("experiment=smoke").env.limit
    assert used.tolist() == pytest.approx([0.5 * limit, 0.75 * limit, limit])
    if mode[0] == "curriculum=greedy":  # evaluated after every iteration, its time counted
        _, coverage = read_scalar(run_dir, "curriculum/greedy_coverage_final")
        assert len(coverage) == 3 and all(0 <= c <= 1 for c in coverage)
        _, spent = read_scalar(run_dir, "time/curriculum_eval_s")
        _, elapsed = read_scalar(run_dir, "time/elapsed_s")
        _, update = read_scalar(run_dir, "time/update_s")
        assert (spent > 0).all() and (elapsed[1:] - elapsed[:-1] > spent[1:] + update[1:]).all()
