"""Evaluate a policy on fixed seeds -> metrics JSON (with the normalised score) and figures.

``uav-marl-eval checkpoint=<run_dir or checkpoint.pt> episodes=16 seed=12345`` (Hydra app;
``overrides`` changes env keys, e.g. ``+overrides.l_wave=4``) evaluates a trained policy;
``uav-marl-eval policy=relay env=mpe env.n_uavs=4`` (``stay``, ``random``) a scripted one on
the env group given. Every evaluation runs the scripted references ``StayPolicy`` and
``RelayPolicy`` on the same seeds and reports ``score = (R - R_stay) / (R_relay - R_stay)``
(R: the team return per episode), greedy and with sampled actions. ``write_evaluation`` is
also what ``train`` calls at the end of every run.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import asdict, replace
from functools import partial
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from uav_marl.builders import EPISODE_REWARD_KEY, make_env, make_loss, resolve_device
from uav_marl.checkpoint import load_checkpoint, load_loss_state, upgrade_checkpoint
from uav_marl.checks import check_range
from uav_marl.config import CONF_DIR, Config, EvalConfig, config_from_container, register_configs
from uav_marl.envs import REWARD_TERMS, RandomPolicy, RelayPolicy, StayPolicy

SCRIPTED_POLICIES = {"stay": StayPolicy, "random": RandomPolicy, "relay": RelayPolicy}
REFERENCES = ("stay", "relay")  # the score's 0 and 1


@torch.no_grad()
def run_episodes(
    policy,
    cfg: Config,
    *,
    episodes: int,
    seed: int,
    device: torch.device,
    greedy: bool = True,
) -> tuple[dict[str, float | list[float]], dict]:
    """Run ``episodes`` episodes in one batched env seeded with ``seed`` (so every policy
    evaluated with the same seed meets the same landmarks).

    Args:
        policy: a TensorDict module (e.g. a trained policy), or a callable that builds one
            from the env (a scripted policy class such as ``RelayPolicy``).
        greedy: argmax decoding (TorchRL's ``DETERMINISTIC`` exploration) or, if False,
            actions sampled from the policy (seeded by ``seed`` too).

    Returns:
        ``(metrics, episode)``: :func:`episode_metrics` over the episodes plus
        ``per_episode/<team_return|coverage_final|connected_rate>``, one figure per episode in
        env order (the first k of them are what ``episodes=k`` with the same seed gives under
        greedy decoding: the landmarks are drawn row by row), and the trajectory of the first
        episode for the figures (``position [T+1, n, 2]``,
        ``landmark_position``, ``landmark_visited [T+1, m]``, ``l_wave``, ``limit``).
    """
    torch.manual_seed(seed)
    env = make_env(cfg.env, cfg.model, num_envs=episodes, device=device, seed=seed)
    if not isinstance(policy, torch.nn.Module):
        policy = policy(env)
    mode = ExplorationType.DETERMINISTIC if greedy else ExplorationType.RANDOM
    with set_exploration_type(mode):
        reset = env.reset()
        data = env.rollout(cfg.env.max_steps, policy, tensordict=reset, auto_reset=False)
    metrics = episode_metrics(data)
    nxt = data["next"]  # [episodes, max_steps]: one episode per env, ending at the last step
    metrics["per_episode/team_return"] = nxt["agents", "reward"].sum((1, 2, 3)).tolist()
    metrics["per_episode/coverage_final"] = nxt["coverage"][:, -1].tolist()
    metrics["per_episode/connected_rate"] = nxt["connected"].float().mean(1).tolist()
    first = data[0]
    episode = {
        "position": torch.cat(
            [reset["agents", "position"][0:1], first["next", "agents", "position"]]
        )
        .cpu()
        .numpy(),
        "landmark_position": reset["landmark_position"][0].cpu().numpy(),
        "landmark_visited": torch.cat(
            [reset["landmark_visited"][0:1], first["next", "landmark_visited"]]
        )
        .cpu()
        .numpy(),
        "l_wave": cfg.env.l_wave,
        "limit": cfg.env.limit,
    }
    return metrics, episode


def normalised_score(team_return: float, stay_return: float, relay_return: float) -> float:
    """``(R - R_stay) / (R_relay - R_stay)``: 0 is no better than hovering at the BS, 1 is as
    good as the scripted relay. NaN, with a warning saying why, where the relay does not beat
    hovering (e.g. the paper's actuation, under which no UAV reaches a landmark): the scale
    is then meaningless."""
    if not relay_return > stay_return:
        warnings.warn(
            f"score is NaN: the scripted relay (team return {relay_return:.1f}) does not beat "
            f"hovering at the BS ({stay_return:.1f}) on these episodes, so there is no scale "
            "from 'staying home' to 'relaying': flying does not pay on this task (under the "
            "paper's actuation no UAV reaches a landmark, env=mpe is the one that flies; "
            "landmarks near the BS are not worth w_b per step in the air)",
            stacklevel=2,
        )
        return float("nan")
    return (team_return - stay_return) / (relay_return - stay_return)


# The paper's weights (Table II): w_c and w_b derived from limit, n and L_wave (None).
TABLE_II_WEIGHTS = {"w_landmark": 1.0, "w_separation": 1.0, "w_connectivity": None, "w_base": None}
TABLE_II_KEYS = ("score", "team_return_mean", "coverage_final", "connected_rate")


def table_two_metrics(
    policy, cfg: Config, metrics: dict, *, episodes: int, seed: int, device: torch.device
) -> dict[str, float]:
    """``table2/<score|team_return_mean|coverage_final|connected_rate>``: the greedy evaluation
    of ``policy`` on the same seeds with the paper's reward weights, whatever weights it was
    trained with: a sweep over weights ranks its runs by this (a run's own return would favour
    small penalties). With Table II's weights already, these are ``metrics``' own figures."""
    if all(getattr(cfg.env, k) == v for k, v in TABLE_II_WEIGHTS.items()):
        return {f"table2/{k}": metrics[k] for k in TABLE_II_KEYS}
    paper = replace(cfg, env=replace(cfg.env, **TABLE_II_WEIGHTS))
    ours, _ = scored_metrics(
        policy, paper, episodes=episodes, seed=seed, device=device, sampled=False
    )
    return {f"table2/{k}": ours[k] for k in TABLE_II_KEYS}


SUMMARY = (
    "team_return_mean",
    "episode_reward_mean",
    "coverage_final",
    "connected_rate",
    "n_flying_mean",
)


def reference_metrics(
    cfg: Config, *, episodes: int, seed: int, device: torch.device
) -> dict[str, dict]:
    """:func:`episode_metrics` of the scripted references (``stay``: the score's 0, ``relay``:
    its 1) on the episodes of ``seed``."""
    kwargs = dict(episodes=episodes, seed=seed, device=device)
    return {name: run_episodes(SCRIPTED_POLICIES[name], cfg, **kwargs)[0] for name in REFERENCES}


def scored_metrics(
    policy, cfg: Config, *, episodes: int, seed: int, device: torch.device, sampled: bool
) -> tuple[dict, dict]:
    """Greedy metrics of ``policy`` with the references and the score on the same seeds.

    Returns ``(metrics, episode)``: the greedy :func:`episode_metrics`, plus
    ``<stay|relay>/<summary>`` of the scripted references, ``score``, and, with ``sampled``,
    ``sampled/<summary>`` and ``sampled/score`` of sampled actions; the first greedy episode.
    """
    kwargs = dict(cfg=cfg, episodes=episodes, seed=seed, device=device)
    metrics, episode = run_episodes(policy, **kwargs)
    refs = reference_metrics(**kwargs)
    for name, ref in refs.items():
        metrics.update({f"{name}/{k}": ref[k] for k in SUMMARY})
    stay, relay = refs["stay"]["team_return_mean"], refs["relay"]["team_return_mean"]
    metrics["score"] = normalised_score(metrics["team_return_mean"], stay, relay)
    if sampled:
        with warnings.catch_warnings():  # said once above
            warnings.simplefilter("ignore")
            sample, _ = run_episodes(policy, **kwargs, greedy=False)
            metrics.update({f"sampled/{k}": sample[k] for k in SUMMARY})
            metrics["sampled/score"] = normalised_score(sample["team_return_mean"], stay, relay)
    return metrics, episode


def episode_metrics(data: TensorDictBase) -> dict[str, float | list[float]]:
    """Scalar metrics of a rollout ``[B, T]``.

    ``episode_reward_mean``: return of finished episodes averaged over episodes and UAVs (the
    paper's Fig. 4); ``team_return_mean``: the sum over UAVs of it, averaged over episodes
    (the same with or without ``shared_reward``); ``episode_reward_per_uav`` (Fig. 5);
    ``term_per_step/<k>``: mean unweighted reward term per UAV and step; ``connected_rate``,
    ``n_flying_mean``: per-step means; ``coverage_final``: landmarks visited at the end of
    finished episodes.
    """
    nxt = data.get("next")
    done = nxt.get("done").squeeze(-1)
    metrics: dict[str, float | list[float]] = {}
    if bool(done.any()):
        ep_reward = nxt.get(EPISODE_REWARD_KEY)[done]  # [episodes, n, 1]
        metrics["episode_reward_mean"] = float(ep_reward.mean())
        metrics["team_return_mean"] = float(ep_reward.sum((-2, -1)).mean())
        metrics["episode_reward_per_uav"] = ep_reward.mean(0).squeeze(-1).tolist()
        metrics["coverage_final"] = float(nxt.get("coverage")[done].mean())
        metrics["episodes"] = int(done.sum())
    for k in REWARD_TERMS:
        metrics[f"term_per_step/{k}"] = float(nxt.get(("agents", "reward_terms", k)).mean())
    metrics["reward_per_step"] = float(nxt.get(("agents", "reward")).mean())
    metrics["connected_rate"] = float(nxt.get("connected").float().mean())
    metrics["n_flying_mean"] = float(nxt.get("n_flying").float().mean())
    return metrics


def load_policy(checkpoint: dict, device: torch.device) -> tuple[TensorDictModuleBase, Config]:
    """The policy of a checkpoint (any algorithm; ``loss.actor_network``, in eval mode: it acts
    on the env's TensorDicts, greedily under TorchRL's deterministic exploration type) and the
    run's training config. ``checkpoint`` is what :func:`~uav_marl.checkpoint.load_checkpoint`
    returns (a checkpoint of an earlier format is upgraded here too)."""
    checkpoint = upgrade_checkpoint(checkpoint)
    cfg = config_from_container(checkpoint["config"])
    loss = make_loss(
        cfg.algo,
        cfg.model,
        obs_dim=checkpoint["obs_dim"],
        n_agents=cfg.env.n_uavs,
        device=device,
    )
    load_loss_state(loss, checkpoint["loss"], "checkpoint")
    policy = loss.actor_network
    policy.eval()
    return policy, cfg


def teaching_record(cfg: Config, warm_start: dict | None = None) -> dict:
    """What ``eval_metrics.json`` says of how a trained policy was taught: ``teacher`` (the
    scripted policy of ``warm_start.teacher``, or None: pure RL), ``teacher_coeff`` (its term
    in the PPO loss) and, for a warm-started run, ``warm_start`` (its summary without the
    per-round rows)."""
    record = {"teacher": cfg.warm_start.teacher, "teacher_coeff": cfg.algo.teacher_coeff}
    if warm_start is not None:
        record["warm_start"] = {k: v for k, v in warm_start.items() if k != "rounds"}
    return record


def write_evaluation(
    policy,
    cfg: Config,
    out_dir: Path,
    *,
    episodes: int,
    seed: int,
    device: torch.device,
    figures: bool,
    gif: bool,
    sampled: bool = True,
    label: str = "checkpoint",
    record: dict | None = None,
) -> dict:
    """Run :func:`scored_metrics` (plus :func:`table_two_metrics`) and write
    ``eval_metrics.json`` and the Fig. 6 snapshots / GIF of the first greedy episode. ``label``
    names the policy in the JSON; ``record`` adds entries to it (:func:`teaching_record`)."""
    from uav_marl import plotting

    metrics, episode = scored_metrics(
        policy, cfg, episodes=episodes, seed=seed, device=device, sampled=sampled
    )
    metrics.update(
        table_two_metrics(policy, cfg, metrics, episodes=episodes, seed=seed, device=device)
    )
    metrics = {"policy": label, "episodes": episodes, "seed": seed, **(record or {}), **metrics}
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "eval_metrics.json").write_text(json.dumps(metrics, indent=2))
    if figures:
        plotting.plot_snapshots(episode, out_dir / "fig6_snapshots.png")
        if gif:
            plotting.animate_episode(episode, out_dir / "episode.gif")
    return metrics


register_configs()


def _env_overrides_on_the_command_line() -> list[str]:
    from hydra.core.hydra_config import HydraConfig

    return [o for o in HydraConfig.get().overrides.task if o.lstrip("+~").startswith("env")]


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="eval")
def main(dict_cfg: DictConfig) -> dict:
    from hydra.core.hydra_config import HydraConfig

    eval_cfg: EvalConfig = OmegaConf.to_object(dict_cfg)
    check_range("episodes", eval_cfg.episodes, 1, integer=True)
    device = resolve_device(eval_cfg.device, name="device")
    if eval_cfg.policy is not None:
        if eval_cfg.policy not in SCRIPTED_POLICIES:
            raise ValueError(
                f"policy must be one of {sorted(SCRIPTED_POLICIES)} (a scripted policy), "
                f"got {eval_cfg.policy!r}; for a trained one pass checkpoint=<run dir> instead"
            )
        if eval_cfg.checkpoint is not None:
            raise ValueError("pass either policy= (a scripted policy) or checkpoint=, not both")
        if eval_cfg.overrides:
            raise ValueError("overrides.* is for checkpoints; set env.<key>=... for policy=")
        cfg = Config(env=eval_cfg.env)
        policy = SCRIPTED_POLICIES[eval_cfg.policy]
        if eval_cfg.policy == "random":
            policy = partial(RandomPolicy, seed=eval_cfg.seed)
        label = eval_cfg.policy
        record = None
    else:
        if eval_cfg.checkpoint is None:
            raise ValueError(
                "pass checkpoint=<run dir or checkpoint.pt>, or policy=stay|random|relay"
            )
        env_overrides = _env_overrides_on_the_command_line()
        if env_overrides:
            raise ValueError(
                "a checkpoint is evaluated on its own env: change env keys with "
                f"+overrides.<key>=..., not {env_overrides}"
            )
        checkpoint = load_checkpoint(eval_cfg.checkpoint, map_location=device)
        policy, cfg = load_policy(checkpoint, device)
        for key, value in eval_cfg.overrides.items():
            if key not in asdict(cfg.env):
                raise ValueError(
                    f"overrides.{key}: not an env key; choose from {sorted(asdict(cfg.env))}"
                )
            setattr(cfg.env, key, value)
        label = "checkpoint"
        record = teaching_record(cfg, checkpoint.get("warm_start"))
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    metrics = write_evaluation(
        policy,
        cfg,
        out_dir,
        episodes=eval_cfg.episodes,
        seed=eval_cfg.seed,
        device=device,
        figures=eval_cfg.figures,
        gif=eval_cfg.gif,
        sampled=eval_cfg.sampled and eval_cfg.policy in (None, "random"),  # stay/relay: fixed
        label=label,
        record=record,
    )
    print(json.dumps({k: v for k, v in metrics.items() if not isinstance(v, list)}, indent=2))
    print(f"wrote {out_dir}")
    return metrics


__all__ = [
    "SCRIPTED_POLICIES",
    "episode_metrics",
    "load_policy",
    "main",
    "normalised_score",
    "run_episodes",
    "scored_metrics",
    "teaching_record",
    "write_evaluation",
]


if __name__ == "__main__":
    main()
