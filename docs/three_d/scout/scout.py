"""Why a learner on ``quick3d`` leaves the chain (issue 51 item 4): the reward of a lone
scout against the relay's chain, term by term.

Three scripted swarms on ``experiment=quick3d`` (3 UAVs, one landmark, a2g urban, R_v 300),
64 held-out episodes, greedy: hovering (the score's 0), the air relay (the score's 1) and a
*lone scout* (``ScoutPolicy``: the relay's controller flying UAV 0 alone to the landmark
at the footprint's altitude while the others hover at the BS; what pure-RL MAT learned,
docs/three_d.md): each
term's weighted return per episode (the team's), coverage and connectivity, and the same
under heavier connectivity weights (``env.w_connectivity``), the lever the table points at.

    python docs/three_d/scout/scout.py > docs/three_d/scout/scout.log
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "reward_design"))
from network import preset_config  # noqa: E402

from uav_marl.builders import make_env  # noqa: E402
from uav_marl.envs import RelayPolicy, ScoutPolicy, StayPolicy  # noqa: E402

EPISODES, SEED = 64, 12345


def returns(cfg, policy) -> dict[str, float]:
    env = make_env(cfg.env, num_envs=EPISODES, device=torch.device("cpu"), seed=SEED)
    with torch.no_grad():
        data = env.rollout(cfg.env.max_steps, policy(env), tensordict=env.reset(), auto_reset=False)
    nxt = data["next"]
    terms = nxt["agents", "reward_terms"]
    weights = env.base_env.weights
    out = {k: float((w * terms[k]).sum((1, 2)).mean()) for k, w in weights.items()}
    out["return"] = float(nxt["agents", "reward"].sum((1, 2, 3)).mean())
    out["coverage"] = float(nxt["coverage"][:, -1].mean())
    out["connected"] = float(nxt["connected"].float().mean())
    return out


def main() -> None:
    torch.set_num_threads(1)
    for w_c in (None, 2.0, 4.0, 8.0):
        cfg = preset_config("quick3d")
        if w_c is not None:
            cfg.env.w_connectivity = w_c * (cfg.env.limit * (cfg.env.n_uavs + 1) / 2)
        policies = (("hovering", StayPolicy), ("relay", RelayPolicy), ("lone scout", ScoutPolicy))
        rows = {name: returns(cfg, policy) for name, policy in policies}
        label = "quick3d" if w_c is None else f"quick3d, w_connectivity x {w_c:g}"
        stay, relay = rows["hovering"]["return"], rows["relay"]["return"]
        print(f"\n{label}: team return per episode by weighted term, {EPISODES} held-out episodes")
        keys = [k for k in rows["relay"] if k not in ("coverage", "connected")]
        print("| policy | " + " | ".join(keys) + " | score | coverage | connected |")
        print("|---|" + "---:|" * (len(keys) + 3))
        for name, row in rows.items():
            score = (row["return"] - stay) / (relay - stay)
            terms = " | ".join(f"{row[k]:,.0f}" for k in keys)
            print(f"| {name} | {terms} | {score:.2f} | {row['coverage']:.2f} | "
                  f"{row['connected']:.2f} |")  # fmt: skip


if __name__ == "__main__":
    main()
