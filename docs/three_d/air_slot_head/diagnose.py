"""The air relay's tree learned from the paper's observation (issue 51 item 3, the slot head in
the air): an :class:`~uav_marl.modules.AirSlotHead` fitted on states of fresh 3-D layouts
alone, then

1. its choices on the relay's own trajectories of 64 held-out layouts (the eval seed): the
   share right, the median slot error and the shares beyond 0.1 and 0.5 units;
2. the closed loop: the relay's own controller steering each UAV to the slot the head rebuilds
   from the paper's observation, greedy on the 64 held-out episodes: coverage and connected,
   beside the relay's.

    python docs/three_d/air_slot_head/diagnose.py [STEPS] [CELLS] [DEPTH]
    python docs/three_d/air_slot_head/diagnose.py 4000 128 2   # diagnose.log

Nothing here is pure RL: the relay labels every state (a taught head).
"""

import sys
import time

import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from uav_marl.builders import make_env
from uav_marl.config import find_conf_dir, register_configs
from uav_marl.envs import RelayPolicy
from uav_marl.envs.heuristics import air_slot_geometry
from uav_marl.evaluation.rollout import run_episodes
from uav_marl.modules import AirSlotHead
from uav_marl.training.teaching.dagger import TeacherLabels
from uav_marl.training.teaching.fit import rollout
from uav_marl.training.teaching.fresh_states import fresh_states

OBS = ("agents", "observation")


class HeadSteeredRelay(RelayPolicy):
    """The relay's controller flying to the slots ``head`` rebuilds from the observation."""

    def __init__(self, env, head, scale: float):
        super().__init__(env)
        self.head, self.head_scale = head, scale
        self.in_keys = [*self.in_keys, OBS]

    def targets(self, tensordict, allocation=None):
        with torch.no_grad():
            obs = tensordict.get(OBS)
            rel = self.head.slot(obs) * self.head_scale
        return tensordict.get(("agents", "position")) + rel


def fly(cfg, policy) -> str:
    """Greedy on the 64 held-out episodes (the eval seed): coverage, connected, team return."""
    m, _ = run_episodes(
        policy, cfg, episodes=64, seed=cfg.experiment.eval_seed, device=torch.device("cpu")
    )
    return (
        f"coverage {m['coverage_final']:.3f} connected {m['connected_rate']:.3f} "
        f"return {m['team_return_mean']:.0f}"
    )


def main(steps: int, cells: int, depth: int) -> None:
    torch.set_num_threads(1)
    torch.manual_seed(0)
    register_configs()
    with initialize_config_dir(config_dir=find_conf_dir(), version_base="1.3"):
        cfg = OmegaConf.to_object(compose("config", overrides=["experiment=paper3d"]))
    # The head's held-out states: the relay's trajectories on 64 layouts of the eval seed.
    env = make_env(cfg.env, num_envs=64, device="cpu", seed=cfg.experiment.eval_seed)
    swarm = env.base_env
    label = TeacherLabels("relay", env, slots=True)
    scale = label.position_scale
    held = label(rollout(env, label.teacher, cfg.env.max_steps, 64 * cfg.env.max_steps, True))
    held = held.reshape(-1)
    head = AirSlotHead(
        swarm.obs_dim, swarm.n_uavs, swarm.n_landmarks, air_slot_geometry(swarm), scale,
        num_cells=cells, depth=depth,
    )  # fmt: skip
    opt = torch.optim.Adam(head.parameters(), lr=3e-3)
    g = torch.Generator().manual_seed(1)
    t0 = time.perf_counter()
    marks = {steps // 8, steps // 4, steps // 2, steps}
    for step in range(1, steps + 1):
        batch = fresh_states(label, 256, generator=g)
        loss, hit, _ = head.loss(batch.get(OBS), *(batch.get(k) for k in label.keys[1:]))
        opt.zero_grad()
        loss.mean().backward()
        opt.step()
        if step in marks:
            with torch.no_grad():
                _, h, e = head.loss(held.get(OBS), *(held.get(k) for k in label.keys[1:]))
            e = e * scale
            print(
                f"{cells}x{depth} step {step}: fresh acc {hit.float().mean():.3f} "
                f"relay-trajectory acc {h.float().mean():.3f} median error {e.median():.3f} "
                f">0.1 {(e > 0.1).float().mean():.3f} >0.5 {(e > 0.5).float().mean():.3f} "
                f"({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
    with torch.no_grad():  # where it misses: which choice, which UAV, when in the episode
        obs = held.get(OBS)
        place_logits, hub_logits = head.predict(obs)
        place, hub = head.split(held.get(label.keys[1]))
        _, h, e = head.loss(obs, *(held.get(k) for k in label.keys[1:]))
        wrong_place = place_logits.argmax(-1) != place
        miss = ~h
        print(
            f"misses {miss.float().mean():.3f}: the place wrong {wrong_place.float().mean():.3f}, "
            f"the place right and the hub's slot wrong {(miss & ~wrong_place).float().mean():.3f}"
        )
        print("misses by UAV:", [round(float(v), 3) for v in miss.float().mean(0)])
        t = torch.arange(held.shape[0]) % cfg.env.max_steps
        quarter = [miss[(t >= q * 25) & (t < (q + 1) * 25)].float().mean() for q in range(4)]
        print("misses by quarter of the episode:", [round(float(v), 3) for v in quarter])
        true_kind = torch.where(place >= 2, 2, place)
        for k, name in enumerate(("home", "hub", "member")):
            sel = true_kind == k
            share, missed = sel.float().mean(), miss[sel].float().mean()
            print(f"  true {name}: {share:.3f} of UAV-steps, missed {missed:.3f}")
    relay = fly(cfg, RelayPolicy)
    loop = fly(cfg, lambda e: HeadSteeredRelay(e, head, scale))
    print(f"closed loop, 64 held-out episodes: relay: {relay}")
    print(f"closed loop, 64 held-out episodes: the relay's controller on the head's slots: {loop}")


if __name__ == "__main__":
    args = [int(a) for a in sys.argv[1:]] + [4000, 128, 2][len(sys.argv) - 1 :]
    main(*args)
