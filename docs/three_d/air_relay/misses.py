"""Where the air relay still misses landmarks (issue 51): each held-out layout of ``paper3d``
flown by the air relay (one high hub, chains low from it) beside the plane's relay on the same
layouts (``paper_mpe``), the first-visit step of every landmark, and the misses by how far the
landmark is from the BS and whether the plane's relay reaches it.

    python docs/three_d/air_relay/misses.py > docs/three_d/air_relay/misses.log
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "reward_design"))
from network import preset_config  # noqa: E402

from uav_marl.builders import make_env  # noqa: E402
from uav_marl.envs import RelayPolicy  # noqa: E402

EPISODES, SEED = 64, 12345


def first_visits(preset: str) -> tuple[torch.Tensor, torch.Tensor, float, float]:
    """``(first visit step [E, m] (-1: never), landmarks [E, m, 2], coverage, connected)``."""
    cfg = preset_config(preset)
    env = make_env(cfg.env, num_envs=EPISODES, device=torch.device("cpu"), seed=SEED)
    with torch.no_grad():
        data = env.rollout(
            cfg.env.max_steps, RelayPolicy(env), tensordict=env.reset(), auto_reset=False
        )
    visited = data["next", "landmark_visited"]  # [E, T, m]
    step = torch.where(visited.any(1), visited.float().argmax(1) + 1, -1)
    coverage = float(visited[:, -1].float().mean())
    return (
        step,
        data["landmark_position"][:, 0],
        coverage,
        float(data["next", "connected"].float().mean()),
    )


def main() -> None:
    torch.set_num_threads(1)
    air, layout, air_cov, air_conn = first_visits("paper3d")
    plane, plane_layout, plane_cov, plane_conn = first_visits("paper_mpe")
    assert torch.equal(layout, plane_layout), "the two presets drew different layouts"
    print(
        f"{EPISODES} held-out layouts (seed {SEED}); air relay coverage {air_cov:.3f} "
        f"connected {air_conn:.3f}; plane relay {plane_cov:.3f} / {plane_conn:.3f}"
    )
    dist = layout.norm(dim=-1)
    both = (air > 0) & (plane > 0)
    print(
        f"visited by both: {int(both.sum())} landmarks, the air relay "
        f"{float((air - plane)[both].float().mean()):+.1f} steps later on average"
    )
    missed = air < 0
    rank = dist.argsort(-1).argsort(-1)  # 0: the nearer landmark
    print(
        f"missed by the air relay: {int(missed.sum())} landmarks in "
        f"{int(missed.any(-1).sum())} episodes; {int((missed & (rank == 1)).sum())} of them "
        f"the farther landmark; {int((missed & (plane > 0)).sum())} reached by the plane's relay"
    )
    far = dist[missed]
    print(
        f"  their distance from the BS: min {float(far.min()):.1f}, median "
        f"{float(far.median()):.1f}, max {float(far.max()):.1f} units"
    )
    print(
        f"  the nearer landmark's visit in those episodes: median step "
        f"{float(air[missed.any(-1)].amax(-1).float().median()):.0f}"
    )
    print("episode  D near / far  air first visits  plane first visits")
    for e in missed.any(-1).nonzero()[:, 0].tolist():
        order = dist[e].argsort()
        print(
            f"{e:7d}  {float(dist[e, order[0]]):5.1f} / {float(dist[e, order[1]]):4.1f}  "
            f"{air[e, order].tolist()!s:16}  {plane[e, order].tolist()}"
        )


if __name__ == "__main__":
    main()
