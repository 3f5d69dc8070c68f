"""Where a student's slot head misses the relay's allocation on the greedy held-out episodes
of its run (issue 49): per UAV, per step, per true class, near chain-length boundaries and
around disconnections.

    python docs/mission_imitation/slot_head/where_it_misses.py RUN_DIR
"""

import sys

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from uav_marl.builders import make_env
from uav_marl.modules import find_slot_head
from uav_marl.objectives import TEACHER_SLOT_CLASS_KEY
from uav_marl.training.checkpoint import load_checkpoint, load_policy
from uav_marl.training.teaching.dagger import TeacherLabels

torch.set_num_threads(1)
ck = load_checkpoint(sys.argv[1])
policy, cfg = load_policy(ck, torch.device("cpu"))
env = make_env(
    cfg.env, cfg.algo, cfg.model, num_envs=64, device="cpu", seed=cfg.experiment.eval_seed
)
head = find_slot_head(policy)
label = TeacherLabels("relay", env, slots=True)
with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
    td = env.rollout(cfg.env.max_steps, policy, break_when_any_done=False)
label(td)
obs = td["agents", "observation"]
tc = td[TEACHER_SLOT_CLASS_KEY]
with torch.no_grad():
    pred = head.predict(obs).argmax(-1)
hit = (pred == tc).float()  # [E, T, n]
print(
    "coverage",
    float(td["next", "coverage"][:, -1].mean()),
    "connected",
    float(td["next", "connected"].float().mean()),
)
print("accuracy", float(hit.mean()))
print("per UAV", [round(float(x), 3) for x in hit.mean((0, 1))])
print("per 10 steps", [round(float(x), 3) for x in hit.mean((0, 2)).view(10, -1).mean(-1)])
home = tc == 0
print(
    "true home acc",
    float(hit[home].mean()),
    "share",
    float(home.float().mean()),
    " chain acc",
    float(hit[~home].mean()),
)
F = head.fractions.numel()
lm = (tc - 1) // F
fr = (tc - 1) % F
plm = (pred - 1) // F
pfr = (pred - 1) % F
miss = (hit == 0) & ~home
print(
    "chain misses: home predicted",
    float((pred[miss] == 0).float().mean()),
    " wrong landmark",
    float(((plm != lm) & (pred != 0))[miss].float().mean()),
    " right landmark wrong fraction",
    float(((plm == lm) & (pred != 0))[miss].float().mean()),
)
# misses on true home: predicted chain
mh = (hit == 0) & home
print("home misses share of all misses", float(mh.sum() / (hit == 0).sum()))
# does the relay's allocation change at the step? (just after a visit)
vis = td["landmark_visited"].float().sum(-1)  # [E,T]
changed = torch.zeros_like(vis, dtype=torch.bool)
changed[:, 1:] = (tc[:, 1:] != tc[:, :-1]).any(-1)
print(
    "acc at steps where the allocation just changed",
    float(hit[changed].mean()) if changed.any() else None,
    "share of steps",
    float(changed.float().mean()),
)
# distance of the landmark from chain-length boundaries: ceil(D/4.5) ambiguity
d = td["landmark_position"].norm(dim=-1)  # [E,T,m]
L = label.teacher.link_length
frac = (d / L) - torch.floor(d / L)
near = ((frac < 0.05) | (frac > 0.95)).any(-1)  # [E,T]
print(
    "acc where a landmark is within 5% of a chain-length boundary",
    float(hit[near].mean()),
    "share",
    float(near.float().mean()),
    " else",
    float(hit[~near].mean()),
)
dc = td["next", "connected"]
print("acc on steps disconnected", float(hit[~dc].mean()), "connected", float(hit[dc].mean()))
# episodes that lose connectivity: the share of their UAV-steps missed
per_ep_conn = dc.float().mean(1)
per_ep_acc = hit.mean((1, 2))
print(
    "episodes conn<0.9:",
    int((per_ep_conn < 0.9).sum()),
    "their acc",
    float(per_ep_acc[per_ep_conn < 0.9].mean()),
    " others",
    float(per_ep_acc[per_ep_conn >= 0.9].mean()),
)
