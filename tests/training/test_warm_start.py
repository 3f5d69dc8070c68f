"""The warm start from a scripted teacher and the teacher term in PPO: the clone imitates and
scores, the critic is fitted, the untaught path is unchanged, and a taught run resumes exactly
and says it was taught."""

import json
from pathlib import Path

import pytest
import torch

from tests.helpers import RUN, compose_config, kill_when_logged, logged_rows, run, trained_run
from uav_marl.builders import make_env, make_loss
from uav_marl.envs import RelayPolicy
from uav_marl.objectives import TEACHER_ACTION_KEY, TeacherRegularisedLoss, teacher_log_likelihood
from uav_marl.training.checkpoint import load_checkpoint
from uav_marl.training.teaching import (
    TeacherLabels,
    check_warm_start,
    greedy_score,
    teacher_coeff_at,
    warm_start,
)
from uav_marl.training.teaching.fit import greedy_agreement, rollout

DATA = Path(__file__).resolve().parents[1] / "data"
# A warm start of a few seconds (smoke swarm, 20-step episodes).
TINY = [
    "warm_start=relay",
    "warm_start.teacher_frames=640",
    "warm_start.rounds=1",
    "warm_start.round_frames=160",
    "warm_start.critic_rounds=1",
    "warm_start.steps=5",
    "warm_start.minibatch=64",
    "warm_start.eval_episodes=2",
]


def loss_of(cfg, env):
    return make_loss(
        cfg.algo, cfg.model, obs_dim=env.base_env.obs_dim, n_agents=cfg.env.n_uavs, device="cpu"
    )


@pytest.fixture(scope="module")
def quick_clone():
    """MAT on ``quick`` after a warm start from the relay (no PPO): ``(cfg, loss, summary)``."""
    cfg = compose_config(
        "experiment=quick",
        "warm_start=relay",
        "warm_start.teacher_frames=51200",
        "warm_start.rounds=5",
        "warm_start.critic_rounds=1",
        "warm_start.eval_episodes=32",
    )
    torch.manual_seed(0)
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=8, device="cpu", seed=0)
    loss = loss_of(cfg, env)
    return cfg, loss, warm_start(loss, cfg, "cpu")


@pytest.mark.slow
def test_the_warm_started_policy_imitates_the_relay_on_held_out_states_and_scores(quick_clone):
    cfg, loss, summary = quick_clone
    # Held-out states: the clone's own episodes from a seed neither the warm start nor the
    # evaluation used, labelled by the relay.
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=64, device="cpu", seed=987)
    torch.manual_seed(987)
    data = TeacherLabels("relay", env)(rollout(env, loss.actor_network, 100, 6400, greedy=True))
    agreement = greedy_agreement(loss.actor_network, data)
    assert agreement >= 0.9, agreement
    score = greedy_score(loss.actor_network, cfg, 32, "cpu")
    assert score["score"] >= 0.8, score
    assert summary["score"] == pytest.approx(score["score"])  # the summary says the same
    rounds = summary["rounds"]
    assert [r["round"] for r in rounds] == list(range(7)) and summary["gradient_steps"] == 7 * 300
    assert rounds[-1]["agreement"] > rounds[1]["agreement"]  # DAgger improves on plain cloning


@pytest.mark.slow
def test_a_student_that_observes_the_relays_slots_flies_the_relays_mission_in_closed_loop():
    """Issue 42's fix: the relay's decision is a simple function of where its allocation puts
    the UAV (``env.relay_slot_feature``) and of the UAV's velocity, so a small warm start
    (MAPPO 2 x 128, ~45k frames) gives a student whose own greedy episodes score the relay's
    return and cover what it covers (on this budget the paper's observation alone gave 0.56
    coverage and score -0.03: the allocation is what the student could not learn)."""
    cfg = compose_config(
        "experiment=quick", "algo=mappo", "warm_start=relay", "env.relay_slot_feature=true",
        "warm_start.teacher_frames=12800", "warm_start.rounds=3", "warm_start.round_frames=6400",
        "warm_start.critic_rounds=0", "warm_start.steps=200", "warm_start.minibatch=1024",
        "warm_start.eval_episodes=32",
    )  # fmt: skip
    torch.manual_seed(0)
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=1, device="cpu", seed=0)
    summary = warm_start(loss_of(cfg, env), cfg, "cpu")
    assert summary["score"] >= 0.9, summary
    assert summary["coverage_final"] >= 0.9 and summary["connected_rate"] >= 0.95, summary


@pytest.mark.slow
def test_after_critic_pretraining_the_first_ppo_epoch_explains_the_returns(quick_clone):
    cfg, loss, _ = quick_clone
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=64, device="cpu", seed=55)
    torch.manual_seed(55)
    fresh = loss_of(cfg, env)

    def first_epoch_explained_variance(candidate) -> float:
        data = rollout(env, loss.actor_network, 100, 6400, greedy=False)  # the clone acts
        candidate.compute_advantage(data, normalize=True)
        candidate.update_value_norm(data)
        return float(candidate(data.reshape(-1))["explained_variance"])

    assert first_epoch_explained_variance(loss) > 0.5
    assert first_epoch_explained_variance(fresh) < 0.5  # an unfitted critic does not


@pytest.mark.slow
def test_the_teacher_term_is_the_cross_entropy_to_the_teachers_actions_and_pulls_toward_them():
    cfg = compose_config("experiment=smoke")
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=8, device="cpu", seed=0)
    loss = loss_of(cfg, env)
    torch.manual_seed(0)
    data = TeacherLabels("relay", env)(env.rollout(20, loss.actor_network))
    assert torch.equal(
        data[TEACHER_ACTION_KEY],
        RelayPolicy(env)(data.select(*RelayPolicy(env).in_keys).clone())["agents", "action"],
    )
    loss.compute_advantage(data)
    batch = data.reshape(-1)
    plain = loss(batch)
    taught = TeacherRegularisedLoss(loss, 0.5)(batch)
    log_prob, _ = teacher_log_likelihood(loss.actor_network, batch)
    assert torch.allclose(taught["loss_teacher"], -0.5 * log_prob.mean())
    for key in ("loss_objective", "loss_critic", "loss_entropy"):
        assert torch.equal(taught[key], plain[key])  # PPO's own terms are untouched
    # A few steps on the term alone raise the likelihood of the teacher's actions.
    optimizer = torch.optim.Adam(loss.parameters(), lr=1e-2)
    for _ in range(5):
        optimizer.zero_grad()
        TeacherRegularisedLoss(loss, 1.0)(batch)["loss_teacher"].backward()
        optimizer.step()
    assert teacher_log_likelihood(loss.actor_network, batch)[0].mean() > log_prob.mean() + 0.1


def test_the_teachers_arguments_reach_it_and_bad_ones_are_named():
    cfg = compose_config(
        "experiment=smoke", "warm_start=relay", "+warm_start.teacher_kwargs.spacing=0.5"
    )
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=4, device="cpu", seed=0)
    labels = TeacherLabels("relay", env, **cfg.warm_start.teacher_kwargs)
    assert labels.teacher.link_length == pytest.approx(0.5 * cfg.env.l_wave)
    with pytest.raises(ValueError, match="teacher_kwargs .'gap': 1. do not fit relay"):
        TeacherLabels("relay", env, gap=1)


def test_mats_teacher_likelihood_is_teacher_forced_on_the_teachers_earlier_actions():
    cfg = compose_config("experiment=smoke")
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=4, device="cpu", seed=0)
    loss = loss_of(cfg, env)
    td = env.reset()
    td[TEACHER_ACTION_KEY] = torch.zeros(4, cfg.env.n_uavs, dtype=torch.long)
    before, _ = teacher_log_likelihood(loss.actor_network, td)
    changed = td.clone()
    changed[TEACHER_ACTION_KEY][:, 1] = 3  # agent 1's teacher action
    after, _ = teacher_log_likelihood(loss.actor_network, changed)
    assert torch.equal(after[:, 0], before[:, 0])  # agent 0 decodes first: unaffected
    assert not torch.equal(after[:, 2:], before[:, 2:])  # later agents condition on it


def test_the_teacher_weight_decays_per_iteration_and_bad_settings_are_named():
    cfg = compose_config("warm_start=relay", "algo.teacher_coeff=0.4", "algo.teacher_decay=0.5")
    assert [teacher_coeff_at(cfg.algo, i) for i in (1, 2, 3)] == [0.4, 0.2, 0.1]
    # algo.teacher_iterations: the term's last iteration, PPO's alone after it.
    cut = compose_config(
        "warm_start=relay", "algo.teacher_coeff=0.4", "algo.teacher_decay=0.5",
        "algo.teacher_iterations=2",
    )  # fmt: skip
    assert [teacher_coeff_at(cut.algo, i) for i in (1, 2, 3, 50)] == [0.4, 0.2, 0.0, 0.0]
    from uav_marl.evaluation import teaching_record

    assert teaching_record(cut)["teacher_iterations"] == 2  # eval_metrics.json says so
    assert "teacher_iterations" not in teaching_record(cfg)
    for overrides, message in (
        (
            ["warm_start=relay", "algo.teacher_iterations=0"],
            "algo.teacher_iterations must be an integer >= 1",
        ),
        (["algo.teacher_coeff=0.1"], "algo.teacher_coeff=0.1 needs a teacher: pass warm_start"),
        (["warm_start=relay", "algo.teacher_coeff=-1"], "algo.teacher_coeff must be >= 0"),
        (["warm_start=relay", "algo.teacher_decay=0"], "algo.teacher_decay must be in (0, 1]"),
        (["warm_start=relay", "warm_start.rounds=-1"], "warm_start.rounds must be an integer >= 0"),
        (["warm_start=relay", "warm_start.lr=0"], "warm_start.lr must be > 0"),
        (
            ["warm_start.teacher=stay"],
            "warm_start.teacher must be null or one of ['planner', 'relay']",
        ),
        (
            ["warm_start=relay", "warm_start.clone_inputs=own"],
            "warm_start.clone_inputs must be one of",
        ),
        (
            ["warm_start=planner", "warm_start.round_iterations=-1"],
            "warm_start.round_iterations must be",
        ),
        (
            ["warm_start=planner", "+warm_start.teacher_kwargs.spacing=1"],
            "are a scripted teacher.s: the planner.s keys are planner",
        ),
    ):
        with pytest.raises(ValueError, match=message.replace("(", r"\(").replace("[", r"\[")):
            check_warm_start(compose_config(*overrides))


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["mat", "mappo"])
def test_without_a_teacher_the_logs_are_those_of_the_code_before_it(algo, tmp_path):
    """``warm_start=none`` and ``algo.teacher_coeff=0`` (the defaults) log what main logged
    before the warm start existed (commit 7050d73, ``tests/data/logs``): every loss, training
    metric and per-UAV reward of a 3-iteration smoke run (and, under the default unit disc,
    the link models changed none of them)."""
    golden = json.loads((DATA / "logs" / "smoke_7050d73.json").read_text())[algo]
    run_dir = tmp_path / "run"
    run(
        "uav_marl.cli.train",
        "experiment=smoke",
        f"algo={algo}",
        "warm_start=none",
        "algo.teacher_coeff=0",
        "experiment.iterations=3",
        "experiment.eval_episodes=0",
        "experiment.figures=false",
        "experiment.progress=false",
        f"hydra.run.dir={run_dir}",
    )
    rows = logged_rows(run_dir)
    # Metrics that came later: routing (issue 21), the closest approach to a landmark (19),
    # the UAVs beyond a spanning tree's need (30) and beyond the mission's (38).
    later = {name for name in rows if name.startswith("train/net/")}
    later |= {"train/landmark_approach.csv", "train/excess_uavs.csv"}
    later |= {"train/excess_uavs_mission.csv"}
    assert later <= set(rows) and set(rows) - later == set(golden)
    for name, text in golden.items():
        expected = [r.split(",") for r in text.split()]
        got = [r.split(",") for r in rows[name].split()]
        assert [step for step, _ in got] == [step for step, _ in expected], name
        # The same code path, so the same numbers up to the float summation order of another
        # CPU's kernels (CI runs on a machine like, not identical to, the one that wrote them).
        values = [float(v) for _, v in got]
        assert values == pytest.approx([float(v) for _, v in expected], rel=1e-4, abs=1e-6), name


TAUGHT = [*RUN, *TINY, "algo.teacher_coeff=0.5", "algo.teacher_decay=0.9"]


@pytest.fixture(scope="module")
def taught_reference(tmp_path_factory) -> Path:
    return trained_run(tmp_path_factory, "taught", *TAUGHT)


@pytest.mark.slow
def test_a_taught_run_killed_after_its_warm_start_resumes_to_the_uninterrupted_numbers(
    taught_reference, tmp_path
):
    run_dir = tmp_path / "killed"
    kill_when_logged(run_dir, "iter 3 ", *TAUGHT)  # the checkpoint of iteration 2 is there
    assert load_checkpoint(run_dir)["iteration"] == 2
    run("uav_marl.cli.train", *TAUGHT, f"resume={run_dir}", f"hydra.run.dir={tmp_path / 'resumed'}")
    train_log = (run_dir / "train.log").read_text()
    assert train_log.count("warm start done") == 1  # the resumed run did not warm-start again
    rows = logged_rows(run_dir)
    assert rows == logged_rows(taught_reference)
    assert "loss/loss_teacher.csv" in rows and "warm_start/agreement.csv" in rows
    coeff = [float(r.split(",")[1]) for r in rows["loss/teacher_coeff.csv"].split()]
    assert coeff == pytest.approx([0.5 * 0.9**i for i in range(6)])


@pytest.mark.slow
def test_a_run_killed_right_after_its_warm_start_keeps_it_and_resumes_exactly(
    taught_reference, tmp_path
):
    run_dir = tmp_path / "killed"
    kill_when_logged(run_dir, "saved as iteration 0", *TAUGHT)
    assert load_checkpoint(run_dir)["iteration"] in (0, 2)  # 2 if it got that far
    run("uav_marl.cli.train", *TAUGHT, f"resume={run_dir}", f"hydra.run.dir={tmp_path / 'resumed'}")
    assert (run_dir / "train.log").read_text().count("warm start done") == 1
    assert logged_rows(run_dir) == logged_rows(taught_reference)


@pytest.mark.slow
def test_a_taught_run_says_so_in_its_checkpoint_evaluation_and_report(taught_reference, tmp_path):
    checkpoint = load_checkpoint(taught_reference)
    assert checkpoint["warm_start"]["teacher"] == "relay"
    assert checkpoint["config"]["warm_start"]["teacher"] == "relay"
    summary = json.loads((taught_reference / "warm_start.json").read_text())
    assert summary["gradient_steps"] == 3 * 5 and len(summary["rounds"]) == 3
    assert checkpoint["warm_start"]["frames"] == summary["frames"] == 640 + 2 * 160
    # A re-evaluation of the checkpoint says it too.
    run("uav_marl.cli.evaluate", f"checkpoint={taught_reference}", "episodes=2", "figures=false",
        f"hydra.run.dir={tmp_path / 'eval'}")  # fmt: skip
    evaluated = json.loads((tmp_path / "eval" / "eval_metrics.json").read_text())
    assert evaluated["teacher"] == "relay" and evaluated["warm_start"]["frames"] == 960
    assert evaluated["teacher_coeff"] == 0.5
    # ... and the report's rows (an untaught run beside it says "pure RL").
    evaluated_runs = [o for o in RUN if not o.startswith("experiment.eval_episodes")]
    evaluated_runs += ["experiment.eval_episodes=2", "experiment.iterations=2"]
    untaught = tmp_path / "untaught"
    run("uav_marl.cli.train", *evaluated_runs, f"hydra.run.dir={untaught}")
    eval_run = tmp_path / "taught_eval"
    run("uav_marl.cli.train", *evaluated_runs, *TAUGHT[len(RUN) :], f"hydra.run.dir={eval_run}")
    recorded = json.loads((eval_run / "eval_metrics.json").read_text())
    assert recorded["teacher"] == "relay"
    assert recorded["time_to_score"]["total_frames"] == 960 + 2 * 160  # the warm start counts
    from uav_marl.analysis.report import find_runs, table_rows

    rows = table_rows(find_runs([eval_run, untaught]), reps=100)
    teachers = {r["teacher"] for r in rows if r["runs"] != "-"}
    assert teachers == {"relay (taught)", "none (pure RL)"}


def test_the_smoke_preset_scales_the_warm_start_down_and_no_other_preset_does():
    """experiment=smoke warm_start=relay is a seconds-long smoke run: its warm start rolls out
    a few smoke batches (8 envs x 20 steps), not the relay group's 10 rounds of 12,800
    frames; every other preset keeps the group's values."""

    def frames(ws):
        return ws.teacher_frames + (ws.rounds + ws.critic_rounds) * ws.round_frames

    smoke = compose_config("experiment=smoke", "warm_start=relay").warm_start
    batch = 8 * 20
    assert smoke.teacher == "relay" and frames(smoke) <= 20 * batch
    assert smoke.steps * (smoke.rounds + smoke.critic_rounds + 1) <= 50
    full = compose_config("experiment=quick", "warm_start=relay").warm_start
    assert frames(full) == 102_400 + 10 * 12_800 and full.steps == 300
    assert compose_config("experiment=paper_mpe_taught").warm_start.round_frames == 12_800


def test_the_short_relay_warm_start_is_the_relays_with_fewer_rounds_and_steps():
    """warm_start=relay_short (MAT's 428-s warm start of issue 42): the relay group's teacher,
    frames, minibatch and learning rate, 3 DAgger rounds + 1 critic round of 200 steps; it
    replaces a preset's warm start (mission_slots') without touching the rest."""
    from dataclasses import asdict

    full = compose_config("experiment=mission_slots", "model=mat_swarm")
    short = compose_config("experiment=mission_slots", "model=mat_swarm", "warm_start=relay_short")
    changed = {k for k, v in asdict(short.warm_start).items() if asdict(full.warm_start)[k] != v}
    assert changed == {"rounds", "critic_rounds", "steps"}
    ws = short.warm_start
    assert (ws.teacher, ws.rounds, ws.critic_rounds, ws.steps) == ("relay", 3, 1, 200)
    assert ws.steps * (1 + ws.rounds + ws.critic_rounds) == 1_000  # 3,300 in the full one
    assert short.env.relay_slot_feature and short.algo.teacher_coeff == full.algo.teacher_coeff


def test_mats_student_decoded_likelihood_feeds_each_uav_the_students_own_earlier_actions():
    """warm_start.clone_inputs=student: the decoder's input for UAV i is the action the student
    itself decodes (greedily) for the UAVs before it, so the teacher's actions of earlier UAVs
    change nothing but their own rows; the log-likelihood is that of the teacher's action of
    each UAV given the student's earlier ones."""
    from uav_marl.objectives import own_greedy_actions

    cfg = compose_config("experiment=smoke")
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=6, device="cpu", seed=0)
    loss = loss_of(cfg, env)
    with torch.no_grad():  # weights that make every input visible (a fresh MAT is near-constant)
        for p in loss.actor_network.parameters():
            if p.ndim >= 2:
                p.normal_(0.0, 1.0 / p.shape[-1] ** 0.5)
    td = env.reset()
    n = cfg.env.n_uavs
    td[TEACHER_ACTION_KEY] = torch.randint(0, 5, (6, n))
    own = own_greedy_actions(loss.actor_network, td)
    before, _ = teacher_log_likelihood(loss.actor_network, td, decoder_inputs="student")
    changed = td.clone()
    changed[TEACHER_ACTION_KEY][:, 0] = (td[TEACHER_ACTION_KEY][:, 0] + 1) % 5
    after, _ = teacher_log_likelihood(loss.actor_network, changed, decoder_inputs="student")
    assert torch.equal(after[:, 1:], before[:, 1:])  # later UAVs never see the teacher's action
    assert not torch.equal(after[:, 0], before[:, 0])  # UAV 0's own term scores its new label
    # It is the teacher-forced likelihood with the student's own actions as the decoder's input.
    forced = td.clone()
    forced["agents", "action"] = own
    dist = loss.actor_network.get_dist(forced)
    assert torch.allclose(before, dist.log_prob(td[TEACHER_ACTION_KEY]))
    # ... which differs from teacher forcing wherever the student and teacher disagree early.
    teacher_forced, _ = teacher_log_likelihood(loss.actor_network, td)
    assert not torch.allclose(teacher_forced[:, 1:], before[:, 1:])
    with pytest.raises(ValueError, match="decoder_inputs must be one of"):
        teacher_log_likelihood(loss.actor_network, td, decoder_inputs="mixed")
