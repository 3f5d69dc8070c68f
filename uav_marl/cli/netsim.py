"""``uav-marl-netsim``: a policy's held-out episodes replayed in ns-3 -> ``netsim.json``,
``netsim.md`` and ``netsim.png`` in the run dir.

``uav-marl-netsim policy=relay preset=mission episodes=64 routing=olsr`` flies the scripted
relay on the mission's env (``policy=stay|hovering|relay|planner``, or
``checkpoint=<run dir>``, chosen as ``uav-marl-eval`` chooses: the same seeds are the same
episodes), writes them to ``episodes.npz``, then replays each in ns-3
(:mod:`uav_marl.netsim`): IEEE 802.11g ad hoc, ``routing=aodv|olsr|dsdv``, constant-rate UDP
from every landmark to the BS. ``episodes_file=<episodes.npz>`` replays saved episodes under
another protocol or traffic without flying them again. Config: ``conf/netsim.yaml``
(:class:`~uav_marl.config.NetsimConfig`). Needs the ``ns3`` extra; without it the command
stops with one line that names it.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from uav_marl.checks import check_range
from uav_marl.config import CONF_DIR, NetsimConfig, register_configs
from uav_marl.netsim.ns3_replay import ns3_missing

register_configs()

ALIASES = {"hovering": "stay"}  # the and the paper's word for the stay policy


def policy_label(name: str, cfg, record: dict | None, source: str) -> str:
    """What flew the episodes, as every report says it: a scripted policy by name, a checkpoint
    by its path and its teaching (``pure RL``, ``taught by the relay``, ``..., observing the
    relay's slots``)."""
    if name != "checkpoint":
        return {"stay": "hovering (stay)", "relay": "scripted relay", "planner": "planner"}.get(
            name, name
        )
    from uav_marl.training.teaching import taught_by

    return f"{source} ({taught_by(cfg)})"


def netsim(cfg: NetsimConfig, out_dir: Path) -> dict:
    """The replay ``cfg`` asks for, written to ``out_dir``; returns ``netsim.json``'s dict."""
    from uav_marl.builders import env_keywords, resolve_device
    from uav_marl.cli.evaluate import choose_policy, set_eval_threads
    from uav_marl.cpus import usable_cores
    from uav_marl.envs.links import make_link
    from uav_marl.netsim.episodes import fly, graph_figures, load_episodes, save_episodes
    from uav_marl.netsim.replay import replay_all
    from uav_marl.netsim.scenario import channel_of, scenario_of
    from uav_marl.netsim.summary import markdown_table, plot_over_episode, summarise

    options = cfg.check().simulation_options()
    check_range("episodes", cfg.episodes, 1, integer=True)
    check_range("workers", cfg.workers, 0, integer=True)
    out_dir.mkdir(parents=True, exist_ok=True)
    if cfg.episodes_file is not None:
        if cfg.policy is not None or cfg.checkpoint is not None:
            raise ValueError(
                "episodes_file= replays saved episodes: pass no policy= or checkpoint="
            )
        episodes = load_episodes(cfg.episodes_file)
        channel_of(episodes.link(), options.wifi_rate_mbps)
        print(f"replaying {episodes.count} episodes of {episodes.policy} from {cfg.episodes_file}")
    else:
        if cfg.policy in ALIASES:
            cfg.policy = ALIASES[cfg.policy]
        device = resolve_device(cfg.device, name="device")
        set_eval_threads(cfg.experiment.torch_threads)
        policy, run_cfg, name, record = choose_policy(cfg, device)
        link = make_link(run_cfg.env.l_wave, env_keywords(run_cfg.env)["link"])
        channel_of(
            link, options.wifi_rate_mbps
        )  # a link model ns-3 does not match is refused before anything flies
        label = policy_label(name, run_cfg, record, str(cfg.checkpoint))
        episodes = fly(
            policy, run_cfg, episodes=cfg.episodes, seed=cfg.seed, device=device, label=label
        )
        save_episodes(episodes, out_dir / "episodes.npz")
        print(f"flew {episodes.count} episodes of {label}: {out_dir / 'episodes.npz'}")
    link = episodes.link()
    scenarios = [
        scenario_of(episodes.uav_position[e], episodes.landmark_position[e], link, options)
        for e in range(episodes.count)
    ]
    workers = cfg.workers or usable_cores()
    results = replay_all(scenarios, options, workers=workers)
    meta = {
        "policy": episodes.policy,
        "seed": episodes.seed,
        **{k: getattr(options, k) for k in options.__dataclass_fields__},
        "metres_per_unit": link.metres_per_unit,
        "link": link.config(),
        "channel": scenarios[0].channel.kind,
        "coverage_final": sum(episodes.coverage_final) / episodes.count,
        "connected_rate": sum(episodes.connected_rate) / episodes.count,
    }
    summary = summarise(results, graph_figures(episodes), meta=meta)
    (out_dir / "netsim.md").write_text(markdown_table({episodes.policy: summary}))
    if cfg.figures:
        plot_over_episode({episodes.policy: summary}, out_dir / "netsim.png")
    tmp = out_dir / "netsim.json.tmp"
    tmp.write_text(json.dumps(summary, indent=2))
    tmp.replace(out_dir / "netsim.json")  # last: a netsim.json is always a finished replay
    shown = ("pdr", "delay_mean_s", "delay_p95_s", "throughput_bps", "control_packets")
    print(json.dumps({k: summary[k] for k in ("policy", "routing", *shown, "heard_share")}))
    print(f"wrote {out_dir / 'netsim.json'}, netsim.md and netsim.png")
    return summary


def _output_dir() -> Path:
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="netsim")
def _app(dict_cfg: DictConfig) -> dict:
    return netsim(OmegaConf.to_object(dict_cfg), _output_dir())


def main():
    """The entry point: one line naming the extra when ns-3 is missing, else the Hydra app."""
    missing = ns3_missing()
    if missing is not None:
        sys.exit(missing)
    return _app()


if __name__ == "__main__":
    main()
