"""The presets in the air (issue 43): ``experiment=quick3d`` and ``experiment=paper3d`` are
their plane presets flown in 3-D under the air-to-ground channel, and quick3d smoke-trains MAT
and MAPPO with the seven actions."""

import pytest
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from tests.helpers import SMALL, compose_config
from uav_marl.builders import make_env, make_loss
from uav_marl.training.checkpoint import load_checkpoint, load_policy
from uav_marl.training.loop import train


@pytest.mark.parametrize(("preset", "plane"), [("quick3d", "quick"), ("paper3d", "paper_mpe")])
def test_a_3d_preset_is_its_plane_preset_in_the_air(preset, plane):
    air, flat = compose_config(f"experiment={preset}"), compose_config(f"experiment={plane}")
    assert (air.env.dims, flat.env.dims) == (3, 2)
    assert air.env.link.name == "a2g" and air.env.link.environment == "urban"
    same = ("n_uavs", "n_landmarks", "l_wave", "limit", "accel", "max_steps", "visit_radius",
            "w_landmark", "w_separation", "w_connectivity", "w_base", "shared_reward")  # fmt: skip
    for key in same:
        assert getattr(air.env, key) == getattr(flat.env, key), key
    assert air.collector == flat.collector and air.algo == flat.algo
    env = make_env(air.env, num_envs=2, device=torch.device("cpu"), seed=0).base_env
    assert env.n_actions == 7 and type(env.link).__name__ == "AirToGround"


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:score is NaN")
@pytest.mark.parametrize("algo", [("algo=mat",), ("algo=mappo",)])
def test_quick3d_smoke_trains_with_seven_actions(algo, tmp_path):
    cfg = compose_config("experiment=quick3d", *algo, *SMALL)
    env = make_env(cfg.env, num_envs=16, device=torch.device("cpu"), seed=5)
    torch.manual_seed(cfg.experiment.seed)  # the run's initial weights
    initial = make_loss(cfg.algo, cfg.model, obs_dim=env.base_env.obs_dim, n_agents=3,
                        device=torch.device("cpu"), n_actions=7).state_dict()  # fmt: skip
    train(cfg, tmp_path)
    checkpoint = load_checkpoint(tmp_path)
    assert checkpoint["iteration"] == 3 and checkpoint["obs_dim"] == env.base_env.obs_dim
    assert all(v.shape == initial[k].shape for k, v in checkpoint["loss"].items() if k in initial)
    moved = [k for k, v in checkpoint["loss"].items() if k in initial and v.is_floating_point()
             and not torch.equal(v, initial[k])]  # fmt: skip
    assert any("actor_network" in k for k in moved), "no actor weight changed: nothing trained"
    policy, _ = load_policy(checkpoint, torch.device("cpu"))
    # The trained policy acts in the air: seven actions, and its rollout stays in the band.
    with set_exploration_type(ExplorationType.RANDOM), torch.no_grad():
        data = env.rollout(20, policy)
    actions = data["agents", "action"]
    assert int(actions.max()) <= 6 and bool((actions >= 5).any())
    z = data["next", "agents", "position"][..., 2]
    assert float(z.min()) >= cfg.env.z_min and float(z.max()) <= cfg.env.z_max


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:score is NaN")
@pytest.mark.parametrize("algo", [("algo=mat",), ("algo=mappo",)])
def test_paper3d_smoke_trains_and_its_taught_variant_says_so_everywhere(algo, tmp_path):
    """``experiment=paper3d_taught`` (``paper3d`` taught by the air relay, its term held)
    trains MAT and MAPPO (the paper's 6 UAVs in the air, 7 actions): labelled taught in
    train.log, the checkpoint, eval_metrics.json and the report."""
    import json

    from tests.helpers import run
    from uav_marl.analysis.report import find_runs, table_rows

    warm = ("warm_start.teacher_frames=400", "warm_start.rounds=1",
            "warm_start.round_frames=200", "warm_start.critic_rounds=0", "warm_start.steps=3",
            "warm_start.minibatch=64", "warm_start.eval_episodes=2",
            "warm_start.slot_steps=3")  # fmt: skip
    run_dir = tmp_path / "run"
    run("uav_marl.cli.train", "experiment=paper3d_taught", *algo, *SMALL, *warm,
        f"hydra.run.dir={run_dir}")  # fmt: skip
    assert "taught by the relay" in (run_dir / "train.log").read_text()
    checkpoint = load_checkpoint(run_dir)
    assert checkpoint["warm_start"]["teacher"] == "relay" and checkpoint["iteration"] == 3
    policy, cfg = load_policy(checkpoint, torch.device("cpu"))
    assert cfg.env.dims == 3 and cfg.env.n_uavs == 6 and cfg.algo.teacher_decay == 1.0
    assert json.loads((run_dir / "eval_metrics.json").read_text())["teacher"] == "relay"
    rows = table_rows(find_runs([run_dir]), reps=10)
    assert {r["teacher"] for r in rows if r["runs"] != "-"} == {"relay (taught)"}


def test_quick3d_linked_prices_the_lone_scouts_cut_links_above_the_chain():
    """On quick3d a lone scout (UAV 0 alone to the landmark, the others at the BS) returns more
    than the air relay's chain: its cut-off steps cost less R_c than the chain's R_b and R_u.
    quick3d_linked is quick3d but for 8 times the connectivity weight, and there the chain
    returns more; neither the scout's nor the relay's coverage moves with the weight."""
    from uav_marl.envs import RelayPolicy, ScoutPolicy

    base, linked = compose_config("experiment=quick3d"), compose_config("experiment=quick3d_linked")
    assert linked.env.w_connectivity == 8 * base.env.limit * (base.env.n_uavs + 1) / 2
    assert {k: v for k, v in vars(linked.env).items() if k != "w_connectivity"} == {
        k: v for k, v in vars(base.env).items() if k != "w_connectivity"
    }
    figures = {}
    for name, cfg in (("quick3d", base), ("linked", linked)):
        for policy in (RelayPolicy, ScoutPolicy):
            env = make_env(cfg.env, num_envs=16, device=torch.device("cpu"), seed=3)
            nxt = env.rollout(cfg.env.max_steps, policy(env), tensordict=env.reset(),
                              auto_reset=False)["next"]  # fmt: skip
            figures[name, policy.__name__] = (float(nxt["agents", "reward"].sum((1, 2, 3)).mean()),
                                              float(nxt["coverage"][:, -1].mean()))  # fmt: skip
    assert figures["quick3d", "ScoutPolicy"][0] > figures["quick3d", "RelayPolicy"][0]
    assert figures["linked", "RelayPolicy"][0] > figures["linked", "ScoutPolicy"][0]
    assert figures["linked", "RelayPolicy"][1] == figures["quick3d", "RelayPolicy"][1] == 1.0
