"""Where the size-free student breaks on 12 UAVs and 4 landmarks (issue 49, item 5): its own
greedy rollouts on held-out layouts, every state labelled with the relay's allocation; the slot
head's accuracy per UAV index and per kind of place (home, or a chain by the landmark's order of
service), and how often each UAV is cut off from the BS. The student is taught (the relay), and
reads the paper's observation alone.

    python docs/mission_imitation/growing/where_it_breaks.py \\
        docs/mission_imitation/growing/student_s0 > where_it_breaks.log
"""

import json
import sys

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from uav_marl.builders import make_env
from uav_marl.modules import find_slot_head
from uav_marl.training.checkpoint import load_checkpoint, load_policy
from uav_marl.training.teaching.dagger import TeacherLabels

torch.set_num_threads(1)
source = sys.argv[1]
n, m = (int(x) for x in (sys.argv[2:4] if len(sys.argv) > 3 else (12, 4)))
policy, cfg = load_policy(load_checkpoint(source), torch.device("cpu"), n_uavs=n, n_landmarks=m)
env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=64, device="cpu", seed=12345)
head = find_slot_head(policy)
label = TeacherLabels.for_head("relay", env, head)
with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
    data = env.rollout(cfg.env.max_steps, policy, break_when_any_done=False)
data = label(data)
_, hit, error = head.loss(
    data.get(("agents", "observation")), *(data.get(k) for k in label.keys[1:])
)
target = data.get(label.keys[1])  # [E, T, n]
connected = (
    data.get(("next", "agents", "connected"))
    if ("next", "agents", "connected") in data.keys(True)
    else None
)
f = head.fractions.numel()
chain = torch.where(target > 0, (target - 1) // f, -1)  # the landmark whose chain (env order)
report = {
    "swarm": [n, m],
    "accuracy": round(float(hit.float().mean()), 3),
    "accuracy_by_uav": [round(float(hit[..., i].float().mean()), 3) for i in range(n)],
    "home_share_by_uav": [round(float((target[..., i] == 0).float().mean()), 3) for i in range(n)],
    "accuracy_home": round(float(hit[target == 0].float().mean()), 3),
    "accuracy_in_a_chain": round(float(hit[target > 0].float().mean()), 3),
    "coverage_final": round(float(data.get(("next", "coverage"))[:, -1].mean()), 3),
    "connected_rate": round(float(data.get(("next", "connected")).float().mean()), 3),
}
if connected is not None:
    report["cut_off_by_uav"] = [
        round(float((~connected[..., i]).float().mean()), 3) for i in range(n)
    ]
print(json.dumps(report, indent=1))
