"""Can a network read the relay's slot off the paper's observation? (issue 42's diagnosis)

The relay's decision is bang-bang control towards its slot (``RelayPolicy.targets``), and the
slot is a function of the layout, the visited flags and the UAV's index only (the allocation:
nearest landmark first, ``ceil(D / 4.5)`` UAVs a chain, consecutive indices). This script fits
the MAPPO actor's network (2 x 128, layer norm, the same inputs: the paper's observation of
``experiment=mission``) to *regress* the slot relative to the UAV, on states of the relay's own
episodes and of random-action episodes (UAVs everywhere), and reports the error on held-out
layouts: the share of UAV-steps whose slot it misses by more than the relay's hold deadband
and by more than a visit radius. Writes ``slot_regression.json`` to ``--out``.

    python docs/mission_imitation/slot_regression.py --out docs/mission_imitation
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from benchmarks.common import compose_config
from uav_marl.builders import make_env
from uav_marl.envs import RandomPolicy, RelayPolicy
from uav_marl.modules.mlp import multi_agent_mlp


def states(cfg, seed: int, episodes: int):
    """Observations ``[F, n, O]`` and relay slots relative to each UAV ``[F, n, 2]`` (scaled as
    the observation's positions) of the relay's and of random episodes on ``seed``'s layouts."""
    env = make_env(cfg.env, num_envs=episodes, device=torch.device("cpu"), seed=seed)
    relay = RelayPolicy(env)
    obs, slots = [], []
    scale = env.base_env.observation_scale()[0] if cfg.env.normalize_observations else 1.0
    for policy in (relay, RandomPolicy(env, seed=seed)):
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            data = env.rollout(cfg.env.max_steps, policy, break_when_any_done=False)
        flat = data.reshape(-1)
        obs.append(flat["agents", "observation"])
        slots.append((relay.targets(flat) - flat["agents", "position"]) / scale)
    return torch.cat(obs), torch.cat(slots), scale


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--layouts", type=int, default=256)
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--out", type=Path, default=Path("docs/mission_imitation"))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    torch.manual_seed(0)
    cfg = compose_config(["experiment=mission", "algo=mappo"])
    x, y, scale = states(cfg, seed=7919, episodes=args.layouts)
    x_test, y_test, _ = states(cfg, seed=cfg.experiment.eval_seed, episodes=64)
    n, obs_dim = x.shape[1], x.shape[2]
    net = multi_agent_mlp(obs_dim, 2, n, centralised=False, num_cells=128, depth=2)
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    started, curve = time.perf_counter(), []
    for step in range(1, args.steps + 1):
        rows = torch.randint(x.shape[0], (2048,))
        loss = (net(x[rows]) - y[rows]).pow(2).sum(-1).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if step % 500 == 0:
            curve.append((step, float(loss.detach())))
    deadband = RelayPolicy(make_env(cfg.env, num_envs=1, device="cpu", seed=0)).deadband
    with torch.no_grad():
        error = (net(x_test) - y_test).norm(dim=-1) * scale  # world units, [F, n]
        train_error = (net(x[:20000]) - y[:20000]).norm(dim=-1) * scale
    half = error.shape[0] // 2  # the relay's states first, then the random ones
    result = {
        "command": "python docs/mission_imitation/slot_regression.py " + " ".join(argv or []),
        "layouts": args.layouts,
        "steps": args.steps,
        "seconds": time.perf_counter() - started,
        "loss_curve": curve,
        "deadband": deadband,
        "train_error_median": float(train_error.median()),
        "held_out": {
            name: {
                "median_error": float(part.median()),
                "share_beyond_deadband": float((part > deadband).float().mean()),
                "share_beyond_visit_radius": float((part > cfg.env.visit_radius).float().mean()),
            }
            for name, part in (("relay_states", error[:half]), ("random_states", error[half:]))
        },
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "slot_regression.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
