"""The MAT lever study on the paper's swarm (issue 28): one row per lever, the figure.

``python docs/mat_paper_mpe/study.py RUNS_DIR [--out docs/mat_paper_mpe]`` reads the run
directories ``RUNS_DIR/<lever>_s<seed>`` that ``docs/mat_paper_mpe/levers.sh`` trains (MAT,
``experiment=paper_mpe``, pure RL, 300 iterations = 1.92M frames, 1 torch thread, greedy and
sampled evaluations of 32 episodes of the held-out seed 12345 every 25 iterations and at the
end), and writes ``study.md`` (the table: the diagnostics are means over the last 50
iterations), ``study.png`` (``plot_lever_study``: greedy and sampled score curves against
frames beside the PPO diagnostics, every run) and ``depth_critic.png`` (the same for the
fourth round's runs alone).
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from uav_marl.analysis.plotting import plot_lever_study, read_scalar

LEVERS = {
    "base": "today's MAT (`paper_mpe` preset: clip 0.05, value clip 0.05, lr 7e-4, 5 x 4)",
    "clip0.2": "`algo.clip_epsilon=0.2` (ratio and value clip 0.2, MAPPO's)",
    "clip0.1": "`algo.clip_epsilon=0.1`",
    "vclip_off": "`algo.clip_value_loss=false` (ratio clip 0.05, no value clip)",
    "clip0.2_vclip0.05": "`algo.clip_epsilon=0.2 algo.value_clip_epsilon=0.05`",
    "lr2e-3": "`algo.lr=2e-3`",
    "epochs10x1": "`algo.epochs=10 algo.minibatches=1` (the authors' MPE schedule)",
    "ent0.001": "`algo.entropy_coeff=0.001`",
    "embd128": "`model.n_embd=128`",
    "vclip_off_ent0.001": "`algo.clip_value_loss=false algo.entropy_coeff=0.001` (the two best)",
    "critic0.1": "`algo.critic_coeff=0.1` (less value gradient in the shared encoder)",
    "critic_mlp": "`model.critic=mlp` (a centralised MLP critic of its own, MAPPO's)",
    "nonar": "`model.autoregressive=false` (no UAV sees the actions decoded before its own)",
    "mappo_matppo": "MAPPO 2 x 128 with MAT's PPO (`algo=mappo algo.clip_epsilon=0.05`)",
    "decentral": "`model.encoder_attention=false model.autoregressive=false model.critic=mlp` "
    "(MAT's network as a decentralised actor beside MAPPO's critic)",
    "mappo64_matppo": "MAPPO 2 x 64 with MAT's PPO (`algo=mappo model.num_cells=64 "
    "algo.clip_epsilon=0.05`)",
    "matmlp128": "`model.actor=mlp model.critic=mlp model.actor_cells=128` (MAT's objective and "
    "sampling with MAPPO's 2 x 128 actor network in the transformer's place)",
    "adameps1e-8": "`algo.adam_eps=1e-8`",
    "adameps1e-4": "`algo.adam_eps=1e-4`",
    "blockgain1": "`model.block_gain=1.0` (the blocks' inner layers at full scale)",
    "prenorm": "`model.pre_norm=true` (pre-LN blocks)",
    "headnorm_off": "`model.head_norm=false` (no LayerNorm inside the heads)",
    "matmlp128_gelu": "`model.actor=mlp model.critic=mlp model.actor_cells=128 "
    "model.actor_activation=gelu` (the MLP actor with MAT's GELU)",
    "lr3e-4": "`algo.lr=3e-4`",
    "matmlp128_normafter": "`model.actor=mlp model.critic=mlp model.actor_cells=128 "
    "model.actor_norm=after` (the MLP actor's LayerNorms after the activation, MAT's order)",
    "matmlp64_gelu_normafter": "`model.actor=mlp model.critic=mlp model.actor_cells=64 "
    "model.actor_activation=gelu model.actor_norm=after` (MAT's decentralised actor without "
    "its blocks)",
    "mappo64_depth4_matppo": "MAPPO 4 x 64 with MAT's PPO (`algo=mappo model.num_cells=64 "
    "model.depth=4 algo.clip_epsilon=0.05`)",
    "blocklr0.1": "`algo.block_lr_scale=0.1` (the blocks learn at lr / 10)",
    "blocklr0.001": "`algo.block_lr_scale=0.001` (the blocks all but frozen at their start)",
    "shallow": "`model.block_mlp=false model.head_hidden=false` (attention-only blocks, "
    "one-Linear heads)",
    "shallow_criticmlp": "**`model.block_mlp=false model.head_hidden=false model.critic=mlp`** "
    "(`model=mat_swarm`: attention-only blocks, one-Linear heads, a critic of its own)",
    "shallow_criticmlp_clip0.2": "`model.block_mlp=false model.head_hidden=false "
    "model.critic=mlp algo.clip_epsilon=0.2` (`model=mat_swarm` at MAPPO's clip)",
    "blockmlp_off": "`model.block_mlp=false` (attention-only blocks)",
    "blocklr0.001_criticmlp": "`algo.block_lr_scale=0.001 model.critic=mlp` (the blocks all "
    "but frozen, beside a critic of its own)",
}


# The runs of the fourth round's figure (depth_critic.png): the baseline, the recipe, and
# what located it.
FOURTH_ROUND = (
    "base",
    "mappo64_matppo",
    "matmlp64_gelu_normafter",
    "mappo64_depth4_matppo",
    "blocklr0.001",
    "blocklr0.001_criticmlp",
    "shallow_criticmlp",
    "shallow_criticmlp_clip0.2",
)


def at(run: Path, name: str, iteration: int) -> float:
    try:
        steps, values = read_scalar(run, name)
    except FileNotFoundError:
        return float("nan")
    hit = values[steps == iteration]
    return float(hit[-1]) if len(hit) else float("nan")


def tail_mean(run: Path, name: str, last: int = 50) -> float:
    try:
        _, values = read_scalar(run, name)
    except FileNotFoundError:
        return float("nan")
    return float(np.mean(values[-last:]))


def fmt(values: list[float], digits: int = 2) -> str:
    values = [v for v in values if v == v]
    if not values:
        return "n/a"
    return " / ".join(f"{v:.{digits}f}" for v in values)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", type=Path)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent)
    args = parser.parse_args()
    groups: dict[str, list[Path]] = defaultdict(list)
    for run in sorted(args.runs.iterdir()):
        if (run / "eval_metrics.json").is_file() and "_s" in run.name:
            groups[run.name.rsplit("_s", 1)[0]].append(run)
    order = [k for k in LEVERS if k in groups] + [k for k in groups if k not in LEVERS]
    rows = [
        "| lever | seeds | greedy score at 0.96M / 1.92M frames | sampled at 1.92M | coverage "
        "| KL | clip frac. | value clip frac. | entropy | expl. var. |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name in order:
        runs = groups[name]
        final = [json.loads((r / "eval_metrics.json").read_text()) for r in runs]
        rows.append(
            f"| {LEVERS.get(name, name)} | {len(runs)} "
            f"| {fmt([at(r, 'eval/score', 150) for r in runs])} ; "
            f"{fmt([m['score'] for m in final])} "
            f"| {fmt([m.get('sampled/score', float('nan')) for m in final])} "
            f"| {fmt([m['coverage_final'] for m in final])} "
            f"| {fmt([tail_mean(r, 'loss/kl_approx') for r in runs], 4)} "
            f"| {fmt([tail_mean(r, 'loss/clip_fraction') for r in runs])} "
            f"| {fmt([tail_mean(r, 'loss/value_clip_fraction') for r in runs])} "
            f"| {fmt([tail_mean(r, 'loss/entropy') for r in runs])} "
            f"| {fmt([tail_mean(r, 'loss/explained_variance') for r in runs], 3)} |"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "study.md").write_text("\n".join(rows) + "\n")
    plot_lever_study({name: groups[name] for name in order}, args.out / "study.png")
    fourth = [name for name in FOURTH_ROUND if name in groups]
    plot_lever_study({name: groups[name] for name in fourth}, args.out / "depth_critic.png")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
