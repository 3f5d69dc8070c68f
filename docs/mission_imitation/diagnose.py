"""Where a student of the relay parts from it in closed loop (issue 42, item 1's diagnosis).

Warm-starts a student from the scripted relay exactly as ``uav-marl-train warm_start=relay``
does (clone, DAgger rounds, critic; ``experiment=mission`` and the overrides given), then flies
it greedily on held-out layouts (``experiment.eval_seed``) beside the relay and asks:

- **which decision**: at every state the student reaches, the relay's own decision there is
  classified (``hold``: inside the deadband of its slot; ``go``: a thrust, a ``tie`` when its two
  axes miss within 20% of each other), and each disagreement by kind: ``overshoot`` (the relay
  holds, the student thrusts), ``stall`` (the relay thrusts, the student holds), ``reverse``
  (same axis, the other way), ``axis_tie`` / ``axis`` (the other axis, on a tie or not);
- **which errors matter**: the student flies again with one kind of error *corrected* (the
  relay's action taken wherever the student's is of that kind) and its coverage and
  connectivity are measured: the kinds whose correction restores the relay's figures are the
  ones the fix must address;
- **whether the relay recovers**: the student flies the first ``t`` steps, then the relay takes
  over (``t`` = 10, 25, 50): the relay's figures from the states the student leaves;
- **which UAV, which step**: each UAV's distance to its relay slot over the episode and the
  disagreement rate per chain rank.

Taught by the relay: never pure RL. Writes ``diagnosis_<algo>.json`` and ``.png`` to ``--out``.

    python docs/mission_imitation/diagnose.py --algo mappo --out docs/mission_imitation
    python docs/mission_imitation/diagnose.py --algo mat -- model=mat_swarm
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

import numpy as np
import torch
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from benchmarks.common import compose_config
from uav_marl.builders import make_env, make_loss
from uav_marl.envs import RelayPolicy
from uav_marl.envs.network import network_state
from uav_marl.training.teaching import warm_start

ACTION = ("agents", "action")
KINDS = ("overshoot", "stall", "reverse", "axis_tie", "axis")
TIE = 0.8  # a thrust decision is a tie when its second axis misses >= 80% of the first


def _index(action: torch.Tensor) -> torch.Tensor:
    return action.argmax(-1) if action.dim() == 3 else action


def relay_decision(relay: RelayPolicy, td) -> dict[str, torch.Tensor]:
    """The relay's action ``[B, n]``, target ``[B, n, 2]`` and whether its decision is a tie."""
    pos, vel = td.get(("agents", "position")), td.get(("agents", "velocity"))
    target = relay.targets(td)
    coast = vel * (relay.dt * relay.decay / (1.0 - relay.decay))
    miss = (target - (pos + coast)).abs()
    top, second = miss.max(-1).values, miss.min(-1).values
    action = _index(relay(td.select(*relay.in_keys).clone(False)).get(ACTION))
    tie = (action != 0) & (second >= TIE * top)
    return {"action": action, "target": target, "tie": tie}


def error_kind(student: torch.Tensor, relay: torch.Tensor, tie: torch.Tensor) -> torch.Tensor:
    """``[B, n]`` long: -1 where the student agrees, else the index of its kind in ``KINDS``."""
    s_axis, r_axis = (student - 1) // 2, (relay - 1) // 2
    kind = torch.full_like(student, -1)
    differ = student != relay
    kind = torch.where(differ & (relay == 0), 0, kind)
    kind = torch.where(differ & (relay != 0) & (student == 0), 1, kind)
    both = differ & (relay != 0) & (student != 0)
    kind = torch.where(both & (s_axis == r_axis), 2, kind)
    kind = torch.where(both & (s_axis != r_axis) & tie, 3, kind)
    return torch.where(both & (s_axis != r_axis) & ~tie, 4, kind)


class Hybrid(TensorDictModuleBase):
    """The student, with the relay's action wherever the student's is of a kind in
    ``correct``, and the relay alone from step ``takeover`` on (None: never). Records per step
    the relay's decision, the student's and the kind of every disagreement."""

    def __init__(self, actor, relay, one_hot, correct=(), takeover=None):
        super().__init__()
        self.actor, self.relay, self.one_hot = actor, relay, one_hot
        self.correct = [KINDS.index(k) for k in correct]
        self.takeover, self.t, self.log = takeover, 0, []
        self.in_keys = list(dict.fromkeys([*actor.in_keys, *relay.in_keys]))
        self.out_keys = [ACTION]

    def forward(self, td):
        decision = relay_decision(self.relay, td)
        student = _index(self.actor(td.clone(False)).get(ACTION))
        kind = error_kind(student, decision["action"], decision["tie"])
        chosen = student
        if self.correct:
            fix = torch.isin(kind, torch.tensor(self.correct))
            chosen = torch.where(fix, decision["action"], student)
        if self.takeover is not None and self.t >= self.takeover:
            chosen = decision["action"]
        pos = td.get(("agents", "position"))
        self.log.append(
            {
                "kind": kind,
                "tie": decision["tie"],
                "hold": decision["action"] == 0,
                "slot_gap": (decision["target"] - pos).norm(dim=-1),
            }
        )
        self.t += 1
        td.set(ACTION, torch.nn.functional.one_hot(chosen, 5) if self.one_hot else chosen)
        return td


def fly(env, policy, steps, link) -> dict:
    """Greedy episodes of ``policy`` on ``env``'s layouts (reset to the same seed each time)."""
    env.set_seed(SEED)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        data = env.rollout(steps, policy, break_when_any_done=False)
    nxt = data["next"]
    net = network_state(nxt["agents", "position"], nxt["landmark_position"], link)
    return {
        "coverage": float(nxt["coverage"][:, -1].mean()),
        "connected": float(nxt["connected"].float().mean()),
        "routed_uav_steps": float((net["hops"] >= 0).float().mean()),
        "data": data,
    }


SEED = 12345


def main(argv=None) -> None:
    global SEED
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--algo", default="mappo")
    parser.add_argument("--episodes", type=int, default=64)
    parser.add_argument("--out", type=Path, default=Path("docs/mission_imitation"))
    parser.add_argument("--tag", default="")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of the warm start")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    torch.set_num_threads(1)
    torch.manual_seed(0)
    overrides = ["experiment=mission", f"algo={args.algo}", "warm_start=relay"]
    cfg = compose_config([*overrides, *args.overrides])
    SEED = cfg.experiment.eval_seed
    device = torch.device("cpu")
    probe = make_env(cfg.env, cfg.algo, cfg.model, num_envs=1, device=device, seed=0)
    swarm = probe.base_env
    loss = make_loss(
        cfg.algo, cfg.model, obs_dim=swarm.obs_dim, n_agents=swarm.n_uavs, device=device
    )
    started = time.perf_counter()
    summary = warm_start(loss, cfg, device)
    ws_seconds = time.perf_counter() - started
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=args.episodes, device=device, seed=SEED)
    relay = RelayPolicy(env)
    steps, link, one_hot = cfg.env.max_steps, env.base_env.link, env.base_env.one_hot_actions
    actor = loss.actor_network

    def run(**kw):
        hybrid = Hybrid(actor, relay, one_hot, **kw)
        out = fly(env, hybrid, steps, link)
        out["log"] = hybrid.log
        return out

    relay_run = fly(env, relay, steps, link)
    student = run()
    kinds = torch.stack([entry["kind"] for entry in student["log"]], 1)  # [E, T, n]
    tie = torch.stack([entry["tie"] for entry in student["log"]], 1)
    hold = torch.stack([entry["hold"] for entry in student["log"]], 1)
    gap = torch.stack([entry["slot_gap"] for entry in student["log"]], 1)
    decisions = kinds.numel()
    result = {
        "command": "python docs/mission_imitation/diagnose.py " + " ".join(argv or []),
        "label": "taught by the relay (not pure RL)",
        "overrides": [*overrides, *args.overrides],
        "warm_start": {k: v for k, v in summary.items() if k != "rounds"},
        "warm_start_rounds": summary["rounds"],
        "warm_start_wall_s": ws_seconds,
        "relay": {k: relay_run[k] for k in ("coverage", "connected", "routed_uav_steps")},
        "student": {k: student[k] for k in ("coverage", "connected", "routed_uav_steps")},
        "agreement_on_own_states": float((kinds == -1).float().mean()),
        "relay_decisions_on_student_states": {
            "hold": float(hold.float().mean()),
            "tie": float(tie.float().mean()),
        },
        "error_share": {
            k: float((kinds == i).float().sum() / decisions) for i, k in enumerate(KINDS)
        },  # fmt: skip
        "error_share_by_third": {
            k: [
                float((kinds[:, a:b] == i).float().mean())
                for a, b in ((0, steps // 3), (steps // 3, 2 * steps // 3), (2 * steps // 3, steps))
            ]
            for i, k in enumerate(KINDS)
        },  # fmt: skip
        "error_rate_by_uav": [
            float((kinds[..., u] >= 0).float().mean()) for u in range(kinds.shape[-1])
        ],  # fmt: skip
    }
    corrected = {}
    for kind in (*KINDS, "overshoot+stall", "all_but_ties"):
        correct = {
            "overshoot+stall": ("overshoot", "stall"),
            "all_but_ties": ("overshoot", "stall", "reverse", "axis"),
        }.get(kind, (kind,))
        out = run(correct=correct)
        corrected[kind] = {k: out[k] for k in ("coverage", "connected", "routed_uav_steps")}
    result["corrected"] = corrected
    takeover = {}
    for t in (10, 25, 50):
        out = run(takeover=t)
        takeover[str(t)] = {k: out[k] for k in ("coverage", "connected", "routed_uav_steps")}
    result["relay_takes_over_at"] = takeover
    relay_gap = []
    hybrid = Hybrid(actor, relay, one_hot, takeover=0)
    fly(env, hybrid, steps, link)
    relay_gap = torch.stack([entry["slot_gap"] for entry in hybrid.log], 1)
    result["slot_gap_mean_by_step"] = {
        "student": gap.mean((0, 2)).tolist(),
        "relay": relay_gap.mean((0, 2)).tolist(),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    stem = f"diagnosis_{args.algo}{args.tag}"
    (args.out / f"{stem}.json").write_text(json.dumps(result, indent=2))
    print(json.dumps({k: v for k, v in result.items() if "rounds" not in k
                      and "by_step" not in k}, indent=2))  # fmt: skip
    figure(result, kinds, args.out / f"{stem}.png", steps)


def figure(result, kinds, path, steps) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    t = np.arange(steps)
    for i, kind in enumerate(KINDS):
        axes[0].plot(t, (kinds == i).float().mean((0, 2)).numpy(), label=kind)
    axes[0].set(title="student's disagreements with the relay, by kind",
                xlabel="step", ylabel="share of UAV decisions")  # fmt: skip
    axes[0].legend()
    gaps = result["slot_gap_mean_by_step"]
    axes[1].plot(t, gaps["student"], label="student")
    axes[1].plot(t, gaps["relay"], label="relay")
    axes[1].set(title="mean distance of a UAV to its relay slot", xlabel="step")
    axes[1].legend()
    names = ["student", "relay", *(f"fix {k}" for k in result["corrected"]),
             *(f"relay from {t}" for t in result["relay_takes_over_at"])]  # fmt: skip
    rows = [result["student"], result["relay"], *result["corrected"].values(),
            *result["relay_takes_over_at"].values()]  # fmt: skip
    y = np.arange(len(names))
    axes[2].barh(y - 0.2, [r["coverage"] for r in rows], 0.4, label="coverage")
    axes[2].barh(y + 0.2, [r["connected"] for r in rows], 0.4, label="connected")
    axes[2].set_yticks(y, names)
    axes[2].invert_yaxis()
    axes[2].set(title="closed loop, greedy (taught by the relay)", xlim=(0, 1))
    axes[2].legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
