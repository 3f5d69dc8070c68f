"""The mission's network against the alternatives (issue 38 item 5, the paper's future work).

For hovering, the scripted relay, the planner (a yardstick: it knows the landmarks) and any
trained runs, on the mission presets under the unit disc (``experiment=mission``) and under
interference (``experiment=mission_sinr``), on the same held-out episodes: each landmark's
rate to the BS over the episode, the share of steps it is heard, hops, UAVs flown, coverage
and connectivity; a table (``network.md``), the rate over time per policy
(``rate_over_time.png``) and Fig. 6-style snapshots of episode 0 with links coloured by their
capacity under the link model (``snapshots_<preset>_<policy>.png``).

    python docs/reward_design/network.py --episodes 64 --out docs/reward_design
    python docs/reward_design/network.py --checkpoint "MAT mission=runs/mission/mat_s0"
    python docs/reward_design/network.py --presets mission --policies hovering,relay \
        --episodes 16 --checkpoint "MAT taught=pretrained/mission_slots" \
        --out docs/mission_imitation

The planner's plans come from the plan cache when ``uav-marl-plan preset=<preset>
episodes=64`` made them before (the same env, seed and planner keys), else they are planned
(minutes per preset).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from functools import partial
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from torchrl.envs.utils import ExplorationType, set_exploration_type

from uav_marl.analysis.plotting import plot_snapshots, save_figure
from uav_marl.builders import env_keywords, make_env
from uav_marl.config import CONF_DIR, Config, register_configs
from uav_marl.envs import RelayPolicy, StayPolicy
from uav_marl.envs.network import network_state
from uav_marl.evaluation.rollout import run_episodes
from uav_marl.planning import PlannerPolicy
from uav_marl.training.checkpoint import load_checkpoint, load_policy

PRESETS = {"mission": "unit disc", "mission_sinr": "sinr, activity 0.5"}


def preset_label(cfg: Config) -> str:
    """A preset's link model in words, and whether it flies in the air (``env.dims=3``)."""
    link = cfg.env.link
    words = {"unit_disc": "unit disc", "sinr": f"sinr, activity {getattr(link, 'activity', '')}",
             "a2g": f"a2g {getattr(link, 'environment', '')}"}[link.name]  # fmt: skip
    return f"{words}, in the air" if cfg.env.dims == 3 else words


# The env keys that shape a policy's observation: a checkpoint keeps its own.
OBSERVATION_KEYS = ("agent_id", "time_feature", "relay_slot_feature", "normalize_observations")
MBIT = 1e-6


def preset_config(name: str) -> Config:
    register_configs()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return OmegaConf.to_object(compose("config", overrides=[f"experiment={name}"]))


def policies(cfg: Config, checkpoints: dict[str, str]) -> dict:
    """name -> a policy factory (env -> module) or a trained module, and its config."""
    scripted = {
        "hovering": StayPolicy,
        "relay": RelayPolicy,
        "planner (yardstick)": partial(PlannerPolicy, env_kwargs=env_keywords(cfg.env)),
    }
    out = {name: (factory, cfg) for name, factory in scripted.items()}
    for name, path in checkpoints.items():
        actor, run_cfg = load_policy(load_checkpoint(path), torch.device("cpu"))
        # Flown on the preset's env (its link model), with the run's own observation keys.
        run_cfg.env = replace(
            cfg.env,
            **{k: getattr(run_cfg.env, k) for k in OBSERVATION_KEYS},
        )
        out[name] = (actor, run_cfg)
    return out


def network_rows(cfg: Config, policy, *, episodes: int, seed: int) -> dict:
    """Per-step network figures of ``policy`` on ``episodes`` held-out episodes."""
    torch.manual_seed(seed)
    algo = getattr(cfg, "algo", None)
    env = make_env(cfg.env, algo, cfg.model, num_envs=episodes, device=torch.device("cpu"),
                   seed=seed) if isinstance(policy, torch.nn.Module) else make_env(
                   cfg.env, num_envs=episodes, device=torch.device("cpu"), seed=seed)  # fmt: skip
    module = policy if isinstance(policy, torch.nn.Module) else policy(env)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        data = env.rollout(cfg.env.max_steps, module, tensordict=env.reset(), auto_reset=False)
    nxt = data["next"]
    net = network_state(nxt["agents", "position"], nxt["landmark_position"], env.base_env.link)
    capacity = net["landmark_capacity"] * MBIT  # [E, T, m]
    hops = net["hops"].float()
    reached = hops >= 0
    altitude = nxt["agents", "position"][..., 2] if cfg.env.dims == 3 else None  # [E, T, n]
    by_hop = "-"
    if altitude is not None:  # the flying UAVs' mean altitude at hop 1, 2, 3 and 4+ of the BS
        flying = nxt["agents", "reward_terms", "base"].squeeze(-1) != 0  # [E, T, n]
        uav_hops = net["hops"]
        bands = [uav_hops == 1, uav_hops == 2, uav_hops == 3, uav_hops >= 4]
        by_hop = " / ".join(
            f"{float(altitude[flying & band].mean()):.2f}" if bool((flying & band).any()) else "-"
            for band in bands
        )
    return {
        "rate_mbps": float(capacity.mean()),
        "heard": float((capacity > 0).float().mean()),
        "hops": float(hops[reached].mean()) if bool(reached.any()) else float("nan"),
        "uavs_flown": float(nxt["n_flying"].float().mean()),
        "coverage": float(nxt["coverage"][:, -1].mean()),
        "connected": float(nxt["connected"].float().mean()),
        "team_return": float(nxt["agents", "reward"].sum((1, 2, 3)).mean()),
        "rate_over_time": capacity.mean((0, 2)).tolist(),
        "altitude": float("nan") if altitude is None else float(altitude.mean()),
        "altitude_over_time": None if altitude is None else altitude.mean((0, 2)).tolist(),
        "altitude_by_hop": by_hop,
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=64)
    parser.add_argument("--seed", type=int, default=12345)
    parser.add_argument("--out", type=Path, default=Path("docs/reward_design"))
    parser.add_argument("--checkpoint", action="append", default=[],
                        help="'name=run dir' of a trained run, flown on each preset")  # fmt: skip
    parser.add_argument("--presets", default=",".join(PRESETS), help="comma-separated")
    parser.add_argument("--policies", default=None,
                        help="comma-separated scripted ones to fly (default: all)")  # fmt: skip
    args = parser.parse_args(argv)
    presets = {
        name: PRESETS.get(name) or preset_label(preset_config(name))
        for name in args.presets.split(",")
    }
    scripted = None if args.policies is None else set(args.policies.split(","))
    checkpoints = dict(item.split("=", 1) for item in args.checkpoint)
    import matplotlib.pyplot as plt

    lines = [
        "| preset (link model) | policy | landmark rate to the BS, Mbit/s "
        "| share of landmark-steps heard "
        "| hops | UAVs flown | coverage | connected | team return |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    air = [name for name, label in presets.items() if label.endswith("in the air")]
    if air:  # columns of the mean altitude, and the flying UAVs' by hop from the BS
        lines = [lines[0] + " mean altitude | altitude of the flying UAVs at hop 1 / 2 / 3 / 4+ |",
                 lines[1] + "---:|---|"]  # fmt: skip
        fig_z, axes_z = plt.subplots(1, len(air), figsize=(6 * len(air), 4), squeeze=False)
        altitude_axes = dict(zip(air, axes_z[0], strict=True))
    fig, axes = plt.subplots(1, len(presets), figsize=(6 * len(presets), 4), sharey=True)
    for ax, (preset, label) in zip(np.atleast_1d(axes), presets.items(), strict=True):
        cfg = preset_config(preset)
        for name, (policy, run_cfg) in policies(cfg, checkpoints).items():
            if scripted is not None and name not in checkpoints and name not in scripted:
                continue
            row = network_rows(run_cfg, policy, episodes=args.episodes, seed=args.seed)
            altitude_cells = "" if not air else " - | - |"
            if preset in air:
                altitude_cells = f" {row['altitude']:.2f} | {row['altitude_by_hop']} |"
            lines.append(
                f"| {preset} ({label}) | {name} | {row['rate_mbps']:.1f} | {row['heard']:.2f} | "
                f"{row['hops']:.2f} | {row['uavs_flown']:.2f} | {row['coverage']:.2f} | "
                f"{row['connected']:.2f} | {row['team_return']:,.0f} |{altitude_cells}"
            )
            if preset in air:
                altitude_axes[preset].plot(np.arange(1, len(row["altitude_over_time"]) + 1),
                                           row["altitude_over_time"], label=name)  # fmt: skip
            ax.plot(np.arange(1, len(row["rate_over_time"]) + 1), row["rate_over_time"],
                    label=name)  # fmt: skip
            print(lines[-1], flush=True)
            if name != "hovering":
                _, episode = run_episodes(policy, run_cfg, episodes=1, seed=args.seed,
                                          device=torch.device("cpu"))  # fmt: skip
                slug = name.split(" ")[0] if name not in checkpoints else name.replace(" ", "_")
                plot_snapshots(episode, args.out / f"snapshots_{preset}_{slug}.png")
        ax.set_title(f"experiment={preset} ({label})")
        ax.set_xlabel("step")
        ax.set_ylabel("landmark rate to the BS, Mbit/s (mean over landmarks)")
        ax.legend(fontsize="small")
    save_figure(fig, args.out / "rate_over_time.png")
    if air:
        for preset, ax in altitude_axes.items():
            ax.set(title=f"experiment={preset}", xlabel="step",
                   ylabel="mean altitude of the UAVs, env units")  # fmt: skip
            ax.legend(fontsize="small")
        save_figure(fig_z, args.out / "altitude_over_time.png")
    table = "\n".join(lines) + "\n"
    command = " ".join(sys.argv[1:] if argv is None else argv)
    (args.out / "network.md").write_text(
        f"{args.episodes} held-out episodes (seed {args.seed}), greedy; "
        f"`python docs/reward_design/network.py {command}`\n\n" + table
    )
    print(f"wrote {args.out / 'network.md'}")


if __name__ == "__main__":
    main()
