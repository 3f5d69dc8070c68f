"""A slot head fitted on states of fresh layouts alone, against its batches: how often its
choice is the relay's on the relay's own trajectories of 64 held-out layouts (issue 49).

    python docs/mission_imitation/slot_head/head_fresh.py CELLS DEPTH LR BATCH INPUTS STEPS
    python docs/mission_imitation/slot_head/head_fresh.py 128 2 3e-3 256 observation 4000

(INPUTS: observation | geometry, ``model.slot_inputs``.) Output: head_fresh.log's lines.
"""

import sys
import time

import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from uav_marl.builders import make_env
from uav_marl.config import find_conf_dir, register_configs
from uav_marl.envs.heuristics import allocation_fractions
from uav_marl.modules import SlotHead
from uav_marl.training.teaching.dagger import TeacherLabels
from uav_marl.training.teaching.fit import rollout
from uav_marl.training.teaching.fresh_states import fresh_states

torch.set_num_threads(1)
torch.manual_seed(0)
cells, depth, lr, batch = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
register_configs()
with initialize_config_dir(config_dir=find_conf_dir(), version_base="1.3"):
    cfg = OmegaConf.to_object(compose("config", overrides=["experiment=mission"]))
env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=64, device="cpu", seed=12345)
label = TeacherLabels("relay", env, slots=True)
held = label(rollout(env, label.teacher, cfg.env.max_steps, 6400, greedy=True)).reshape(-1)
obs = held.get(("agents", "observation"))
head = SlotHead(
    obs.shape[-1],
    cfg.env.n_landmarks,
    allocation_fractions(cfg.env.n_uavs),
    num_cells=cells,
    depth=depth,
    inputs=sys.argv[5],
    n_agents=cfg.env.n_uavs,
)
opt = torch.optim.Adam(head.parameters(), lr=lr)
g = torch.Generator().manual_seed(1)
t0 = time.perf_counter()
tgen = 0
for step in range(1, int(sys.argv[6]) + 1):
    a = time.perf_counter()
    b = fresh_states(label, batch, generator=g)
    tgen += time.perf_counter() - a
    loss, hit, _ = head.loss(
        b.get(("agents", "observation")), b.get(label.keys[1]), b.get(label.keys[2])
    )
    opt.zero_grad()
    loss.mean().backward()
    opt.step()
    if step in (250, 500, 1000, 2000, 3000, 4000, 6000, 8000):
        with torch.no_grad():
            _, h, e = head.loss(obs, held.get(label.keys[1]), held.get(label.keys[2]))
        e = e * label.position_scale
        print(
            f"{sys.argv[5]} {cells}x{depth} lr {lr} b {batch} step {step}: "
            f"train acc {hit.float().mean():.3f} relay-traj acc {h.float().mean():.3f} "
            f"med err {e.median():.3f} >0.1 {(e > 0.1).float().mean():.3f} "
            f">0.5 {(e > 0.5).float().mean():.3f}  t {time.perf_counter() - t0:.0f}s "
            f"(gen {tgen:.0f}s)",
            flush=True,
        )
