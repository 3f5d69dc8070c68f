"""Issue 49, item 5's first question: does a slot head trained on the paper's swarm (6 UAVs,
2 landmarks) name the relay's allocation on 12 UAVs and 4 landmarks, the same weights?

The choice head (flat MLP, classes tied to n and m) cannot even run there; the pointer head
(uav_marl.modules.PointerSlotHead, no weight tied to n or m) can. Both fitted alone on fresh
layouts (the warm start's slot pretraining, warm_start.slot_* of experiment=mission_taught),
then scored on held-out fresh states (accuracy of the class, median slot error in units, the
share beyond 0.5 units) of the training swarm and, for the pointer, of 12 / 4 and 9 / 3, with
the accuracy split by the UAV's index (below 6, the paper's ids, and above) and by whether the
relay keeps it home. ``--train-sizes`` fits the head on fresh layouts of several swarms (each
step a batch of each), the lever the zero-shot figures call for.

    python docs/mission_imitation/pointer_head/head_sizes.py --out head_sizes.json > head_sizes.log
    python docs/mission_imitation/pointer_head/head_sizes.py --heads pointer \
        --train-sizes 3x1,6x2,9x3,12x4 --out head_sizes_mixed.json > head_sizes_mixed.log
"""

import argparse
import json
import time

import torch

from tests.helpers import compose_config
from uav_marl.builders import make_env, make_slot_head
from uav_marl.training.teaching.dagger import TeacherLabels
from uav_marl.training.teaching.fresh_states import fresh_states

parser = argparse.ArgumentParser()
parser.add_argument("--steps", type=int, default=4000)
parser.add_argument("--batch", type=int, default=256)
parser.add_argument("--heads", default="choice,pointer")
parser.add_argument("--sizes", default="6x2,9x3,12x4")
parser.add_argument("--train-sizes", default="6x2")
parser.add_argument("--out", default=None)
args = parser.parse_args()
torch.set_num_threads(1)


def swarm(n, m, kind):
    cfg = compose_config(
        "experiment=mission_taught", f"env.n_uavs={n}", f"env.n_landmarks={m}",
        f"model.slot_head={kind}", "model.slot_max_chain=6",
    )  # fmt: skip
    env = make_env(cfg.env, num_envs=1, device="cpu", seed=0)
    return cfg, env.base_env


def score(head, label, count=4096):
    torch.manual_seed(1)
    with torch.no_grad():
        held = fresh_states(label, count)
        _, hit, error = head.loss(
            held.get(("agents", "observation")), *(held.get(k) for k in label.keys[1:])
        )
    error = error * label.position_scale
    home = held.get(label.keys[1]) == 0
    first = torch.arange(hit.shape[-1]) < 6
    return {
        "accuracy": round(float(hit.float().mean()), 4),
        "error_median": round(float(error.median()), 3),
        "beyond_0.5": round(float((error > 0.5).float().mean()), 4),
        "accuracy_uav_0_5": round(float(hit[:, first].float().mean()), 4),
        "accuracy_uav_6_up": round(float(hit[:, ~first].float().mean()), 4)
        if (~first).any()
        else None,
        "accuracy_home": round(float(hit[home].float().mean()), 4),
        "accuracy_in_a_chain": round(float(hit[~home].float().mean()), 4),
        "share_home": round(float(home.float().mean()), 4),
    }


results = {}
for kind in args.heads.split(","):
    cfg, base = swarm(6, 2, kind)
    head = make_slot_head(
        cfg.model, obs_dim=base.obs_dim, n_agents=6, n_landmarks=2, dims=2, device="cpu"
    )
    label = TeacherLabels.for_head("relay", base, head)
    train = [tuple(map(int, size.split("x"))) for size in args.train_sizes.split(",")]
    labels = {
        nm: label if nm == (6, 2) else TeacherLabels.for_head("relay", swarm(*nm, kind)[1], head)
        for nm in train
    }
    optim = torch.optim.Adam(head.parameters(), lr=cfg.warm_start.slot_lr)
    torch.manual_seed(0)
    started = time.perf_counter()
    for step in range(args.steps):
        optim.zero_grad(set_to_none=True)
        for nm, lab in labels.items():  # a batch of each training swarm
            if kind == "pointer":
                head.set_swarm(*nm)
            batch = fresh_states(lab, args.batch // len(labels))
            loss, hit, _ = head.loss(
                batch.get(("agents", "observation")), *(batch.get(k) for k in lab.keys[1:])
            )
            (loss.mean() / len(labels)).backward()
        optim.step()
        if (step + 1) % max(1, args.steps // 5) == 0:
            print(
                f"{kind} step {step + 1}: train accuracy {float(hit.float().mean()):.3f}",
                flush=True,
            )
    seconds = time.perf_counter() - started
    row = {
        "params": sum(p.numel() for p in head.parameters()),
        "fit_s": round(seconds, 1),
        "train_sizes": args.train_sizes,
    }
    for size in args.sizes.split(","):
        n, m = map(int, size.split("x"))
        if (n, m) != (6, 2) and kind != "pointer":
            row[size] = "cannot run (weights tied to n, m)"
            continue
        if kind == "pointer":
            head.set_swarm(n, m)
        row[size] = score(
            head,
            label
            if (n, m) == (6, 2)
            else TeacherLabels.for_head("relay", swarm(n, m, kind)[1], head),
        )
    results[kind] = row
    print(kind, json.dumps(row), flush=True)
print(json.dumps(results, indent=2))
if args.out:
    with open(args.out, "w") as file:
        file.write(json.dumps(results, indent=2))
