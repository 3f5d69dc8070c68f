"""The mission presets (issue 38): ``experiment=mission`` and ``experiment=mission_sinr`` are the
paper's swarm with the mission terms added, compose, and smoke-train with those terms in the
reward the run logs; the taught mission says so everywhere."""

import json

import pytest
import torch

from tests.helpers import SMALL, compose_config
from uav_marl.builders import make_env, make_loss
from uav_marl.envs.rewards import DELIVERY_TERM, VISIT_TERM
from uav_marl.training.checkpoint import load_checkpoint
from uav_marl.training.loop import train

MISSION = (VISIT_TERM, DELIVERY_TERM)
PAPER_KEYS = ("n_uavs", "n_landmarks", "l_wave", "limit", "accel", "max_steps", "w_landmark",
              "w_separation", "w_connectivity", "w_base", "shared_reward")  # fmt: skip


@pytest.mark.parametrize("preset", ["mission", "mission_sinr"])
def test_a_mission_preset_is_the_papers_swarm_with_the_mission_terms_added(preset):
    mission, paper = compose_config(f"experiment={preset}"), compose_config("experiment=paper_mpe")
    for key in PAPER_KEYS:
        assert getattr(mission.env, key) == getattr(paper.env, key), key
    assert mission.collector == paper.collector and mission.algo == paper.algo
    assert mission.env.w_visit > 0 or mission.env.w_delivery > 0
    assert (paper.env.w_visit, paper.env.w_delivery) == (0.0, 0.0)
    env = make_env(mission.env, num_envs=2, device=torch.device("cpu"), seed=0).base_env
    weights = (env.weights.get(VISIT_TERM, 0.0), env.weights.get(DELIVERY_TERM, 0.0))
    assert weights == (mission.env.w_visit, mission.env.w_delivery)
    link = type(env.link).__name__
    assert link == ("Sinr" if preset == "mission_sinr" else "UnitDisc")
    if preset == "mission_sinr":
        assert mission.env.link.activity == 0.5


@pytest.mark.filterwarnings("ignore:score is NaN")  # 20-step episodes: the relay cannot pay
def test_the_mission_preset_smoke_trains_with_its_terms_in_the_reward(tmp_path):
    # The preset pays R_v alone (w_delivery 0); R_d at a small weight beside it, so that both
    # mission terms are checked in the logged reward.
    cfg = compose_config("experiment=mission", "env.w_delivery=1.0", *SMALL)
    torch.manual_seed(cfg.experiment.seed)  # the run's initial weights
    initial = make_loss(
        cfg.algo, cfg.model, obs_dim=36, n_agents=cfg.env.n_uavs, device=torch.device("cpu")
    ).state_dict()
    train(cfg, tmp_path)
    checkpoint = load_checkpoint(tmp_path)
    assert checkpoint["iteration"] == 3 and checkpoint["obs_dim"] == 36
    assert checkpoint["config"]["env"]["w_visit"] == cfg.env.w_visit
    moved = [k for k, v in checkpoint["loss"].items() if k in initial and v.is_floating_point()
             and not torch.equal(v, initial[k])]  # fmt: skip
    assert any("actor_network" in k for k in moved), "no actor weight changed: nothing trained"
    # The reward the run logs is the weighted sum of its logged terms, the mission's among
    # them: without them the sum misses it (landmarks heard from the BS pay R_d at once).
    logs = tmp_path / "logs" / "scalars" / "train"
    weights = make_env(cfg.env, num_envs=1, device=torch.device("cpu"), seed=0).base_env.weights
    assert {"visit", "delivery"} <= set(weights)
    terms = {name: logged(logs / "term_per_step" / f"{name}.csv") for name in weights}
    reward = logged(logs / "reward_per_step.csv")
    assert len(reward) == 3  # every iteration
    paper = sum(weights[k] * torch.tensor(terms[k]) for k in weights if k not in MISSION)
    mission = sum(weights[k] * torch.tensor(terms[k]) for k in MISSION)
    assert torch.allclose(torch.tensor(reward), paper + mission, rtol=1e-5, atol=1e-4)
    assert not torch.allclose(torch.tensor(reward), paper, rtol=1e-5, atol=1e-4)


def logged(path) -> list[float]:
    """The values of a scalar CSV log (``step,value`` rows)."""
    return [float(row.split(",")[1]) for row in path.read_text().split()]


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:score is NaN")
@pytest.mark.parametrize("model", [("algo=mat", "model=mat_swarm"), ("algo=mappo",)])
def test_the_slot_input_mission_smoke_trains_and_says_it_was_taught_everywhere(model, tmp_path):
    """``experiment=mission_slots`` (the mission, the relay's warm start, its slots in the
    observation) trains MAT and MAPPO, and the run says it was taught by the relay and observed
    its slots in train.log, the checkpoint, eval_metrics.json and the report's rows."""
    from tests.helpers import run
    from uav_marl.analysis.report import find_runs, table_rows

    tiny = ("warm_start.teacher_frames=320", "warm_start.rounds=1", "warm_start.round_frames=160",
            "warm_start.critic_rounds=0", "warm_start.steps=3", "warm_start.minibatch=64",
            "warm_start.eval_episodes=2")  # fmt: skip
    run_dir = tmp_path / "run"
    run("uav_marl.cli.train", "experiment=mission_slots", *model, *SMALL, *tiny,
        f"hydra.run.dir={run_dir}")  # fmt: skip
    log = (run_dir / "train.log").read_text()
    assert "taught by the relay, observing the relay's slots" in log
    checkpoint = load_checkpoint(run_dir)
    assert checkpoint["warm_start"]["teacher"] == "relay"
    assert checkpoint["config"]["env"]["relay_slot_feature"] is True
    assert checkpoint["obs_dim"] == 36 + 2  # the paper's observation and the slot
    metrics = json.loads((run_dir / "eval_metrics.json").read_text())
    assert metrics["teacher"] == "relay" and metrics["relay_slot_feature"] is True
    rows = table_rows(find_runs([run_dir]), reps=10)
    assert {r["teacher"] for r in rows if r["runs"] != "-"} == {
        "relay (taught), observing the relay's slots"
    }
