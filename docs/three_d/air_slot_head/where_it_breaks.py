"""Where a student with the air slot head loses the chain (issue 51 item 3): its greedy episodes
on the 64 held-out layouts of ``paper3d`` (the eval seed), each state labelled by the air
relay; by quarter of the episode: the share of steps connected, the head's share right (place
and slot) and the policy's agreement with the relay's action, beside the relay's own
connectivity; and the head's misses by UAV.

    python docs/three_d/air_slot_head/where_it_breaks.py RUN_DIR   # where_it_breaks_<run>.log

Taught by the air relay at training time, on the paper's observation at run time.
"""

import sys
from pathlib import Path

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from uav_marl.builders import make_env
from uav_marl.envs import RelayPolicy
from uav_marl.modules import find_slot_head
from uav_marl.objectives import TEACHER_ACTION_KEY, slot_head_loss
from uav_marl.training.checkpoint import load_checkpoint, load_policy
from uav_marl.training.teaching.dagger import TeacherLabels


def quarters(values: torch.Tensor, steps: int) -> list[float]:
    """``values [E, T, ...]`` averaged per quarter of the episode's ``T`` steps."""
    q = steps // 4
    return [round(float(values[:, i * q : (i + 1) * q].float().mean()), 3) for i in range(4)]


def main(run_dir: Path) -> None:
    torch.set_num_threads(1)
    policy, cfg = load_policy(load_checkpoint(run_dir), torch.device("cpu"))
    steps, seed = cfg.env.max_steps, cfg.experiment.eval_seed
    torch.manual_seed(seed)
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=64, device="cpu", seed=seed)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        data = env.rollout(steps, policy, break_when_any_done=False)
        label = TeacherLabels("relay", env, slots=True)
        data = label(data)
        _, hit, _ = slot_head_loss(find_slot_head(policy), data)
    agree = data["agents", "action"] == data[TEACHER_ACTION_KEY]
    connected = data["next", "connected"]
    relay_env = make_env(cfg.env, num_envs=64, device="cpu", seed=seed)
    with torch.no_grad():
        relay = relay_env.rollout(steps, RelayPolicy(relay_env), break_when_any_done=False)
    print(f"{run_dir.name}: 64 held-out episodes of {steps} steps, greedy")
    print(f"  connected by quarter: {quarters(connected, steps)}; the relay's: "
          f"{quarters(relay['next', 'connected'], steps)}")  # fmt: skip
    print(f"  head right by quarter: {quarters(hit, steps)} (all {float(hit.float().mean()):.3f})")
    print(f"  action = relay's by quarter: {quarters(agree, steps)}")
    print("  head misses by UAV:", [round(float(v), 3) for v in (~hit).float().mean((0, 1))])
    broken = ~connected  # [E, T]
    on, off = float(hit[broken].float().mean()), float(hit[~broken].float().mean())
    print(
        f"  steps cut off: {float(broken.float().mean()):.3f}; head right on them {on:.3f}, "
        f"elsewhere {off:.3f}"
    )
    episodes = connected.float().mean(-1)
    print(f"  episodes connected < 0.9: {int((episodes < 0.9).sum())} of 64")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
