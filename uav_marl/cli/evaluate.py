"""``uav-marl-eval``: evaluate a policy on fixed seeds -> ``eval_metrics.json`` (with the
normalised score) and figures.

``uav-marl-eval checkpoint=<run_dir or checkpoint.pt> episodes=16 seed=12345`` (Hydra app over
``conf/eval.yaml``; ``overrides`` changes env keys, e.g. ``+overrides.l_wave=4``) evaluates a
trained policy (``+overrides.n_uavs=12 +overrides.n_landmarks=4``: a size-free one on another
swarm, the same weights); ``uav-marl-eval policy=relay env=mpe env.n_uavs=4`` (``stay``,
``random``) a scripted one on the env group given. Every evaluation runs the scripted references
``StayPolicy`` and ``RelayPolicy`` on the same seeds and reports ``score = (R - R_stay) /
(R_relay - R_stay)`` (R: the team return per episode), greedy and with sampled actions.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from functools import partial
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig, OmegaConf

from uav_marl.builders import env_keywords, resolve_device
from uav_marl.checks import check_range
from uav_marl.config import CONF_DIR, Config, EvalConfig, PolicyChoice, register_configs
from uav_marl.cpus import CpuLoad, usable_cores
from uav_marl.envs import SCRIPTED_POLICIES, RandomPolicy
from uav_marl.evaluation import teaching_record, write_evaluation
from uav_marl.planning import PlannerPolicy
from uav_marl.planning.yardstick import best_returns
from uav_marl.training.checkpoint import load_checkpoint, load_policy
from uav_marl.training.teaching import taught_by
from uav_marl.training.threads import START_WINDOW_S, choose_threads

register_configs()


def _env_overrides_on_the_command_line() -> list[str]:
    from hydra.core.hydra_config import HydraConfig

    return [o for o in HydraConfig.get().overrides.task if o.lstrip("+~").startswith("env")]


POLICIES = [*sorted(SCRIPTED_POLICIES), "planner"]


def preset_env(name: str):
    """The env of the training preset ``preset=<name>`` (``uav-marl-train
    experiment=<name>``) with the command line's env overrides (``env.<key>=``,
    ``env/link=``) on top, composed as ``uav-marl-train`` would (Hydra's compose inside the
    running app)."""
    from hydra import compose
    from hydra.errors import MissingConfigException

    overrides = [f"experiment={name}", *_env_overrides_on_the_command_line()]
    try:
        composed = compose("config", overrides=overrides)
    except MissingConfigException as error:
        raise ValueError(f"preset={name!r} is not a training preset of conf/experiment/") from error
    return OmegaConf.to_object(composed).env


def evaluate(eval_cfg: EvalConfig, out_dir: Path) -> dict:
    """The evaluation ``eval_cfg`` asks for, written to ``out_dir`` (``eval_metrics.json``,
    figures); returns its metrics. Runs inside a Hydra app (``uav-marl-eval``,
    ``uav-marl-plan``): ``preset=`` and the env overrides are read from the running app."""
    check_range("episodes", eval_cfg.episodes, 1, integer=True)
    device = resolve_device(eval_cfg.device, name="device")
    set_eval_threads(eval_cfg.experiment.torch_threads)
    if eval_cfg.write_to_run and eval_cfg.policy is not None:
        raise ValueError("write_to_run=true is for checkpoint=<run dir>, not policy=")
    if eval_cfg.write_to_run and eval_cfg.checkpoint is None:
        raise ValueError("write_to_run=true writes beside a run: pass checkpoint=<run dir>")
    policy, cfg, label, record = choose_policy(eval_cfg, device)
    if eval_cfg.write_to_run:
        out_dir = beside_the_run(eval_cfg)
    elif record is not None and record["teacher"] is not None:
        print(f"this policy was {taught_by(cfg)}: its scores are a taught run's, not pure RL")
    yardstick = None
    if eval_cfg.yardstick:
        eval_cfg.planner.check()
        yardstick = best_returns(
            cfg.env, episodes=eval_cfg.episodes, seed=eval_cfg.seed, config=eval_cfg.planner
        )
        said = "read from" if yardstick["cached"] else "planned and cached in"
        print(f"yardstick: best-known returns {said} {yardstick['file']}")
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
        yardstick=yardstick,
    )
    print(json.dumps({k: v for k, v in metrics.items() if not isinstance(v, list)}, indent=2))
    print(f"wrote {out_dir / 'eval_metrics.json'} and the figures in {out_dir}")
    if eval_cfg.checkpoint is not None and not eval_cfg.write_to_run:
        print(f"(write_to_run=true writes them beside the run: {beside_the_run(eval_cfg)})")
    return metrics


def choose_policy(eval_cfg: PolicyChoice, device: torch.device):
    """The policy ``eval_cfg`` names and the config it runs on: ``(policy, cfg, label,
    record)``. ``policy=<scripted|planner>`` on ``env`` or ``preset=``'s env, or
    ``checkpoint=`` on its own env plus ``overrides``; ``label`` is ``policy``'s name or
    ``"checkpoint"``, ``record`` a checkpoint's teaching record (None for a scripted policy).
    Shared by ``uav-marl-eval`` and ``uav-marl-netsim`` (their configs'
    :class:`~uav_marl.config.PolicyChoice` keys)."""
    if eval_cfg.policy is not None:
        if eval_cfg.policy not in POLICIES:
            raise ValueError(
                f"policy must be one of {POLICIES} (a scripted policy or the planner), "
                f"got {eval_cfg.policy!r}; for a trained one pass checkpoint=<run dir> instead"
            )
        if eval_cfg.checkpoint is not None:
            raise ValueError("pass either policy= (a scripted policy) or checkpoint=, not both")
        if eval_cfg.overrides:
            raise ValueError("overrides.* is for checkpoints; set env.<key>=... for policy=")
        cfg = Config(env=preset_env(eval_cfg.preset) if eval_cfg.preset else eval_cfg.env)
        if eval_cfg.policy == "planner":
            eval_cfg.planner.check()
            policy = partial(
                PlannerPolicy, env_kwargs=env_keywords(cfg.env), config=eval_cfg.planner
            )
        else:
            policy = SCRIPTED_POLICIES[eval_cfg.policy]
        if eval_cfg.policy == "random":
            policy = partial(RandomPolicy, seed=eval_cfg.seed)
        return policy, cfg, eval_cfg.policy, None
    if eval_cfg.checkpoint is None:
        raise ValueError("pass checkpoint=<run dir or checkpoint.pt>, or policy=stay|random|relay")
    if eval_cfg.preset is not None:
        raise ValueError(
            f"preset={eval_cfg.preset} is for policy=: a checkpoint is evaluated on its own "
            "env (change keys with +overrides.<key>=...)"
        )
    env_overrides = _env_overrides_on_the_command_line()
    if env_overrides:
        raise ValueError(
            "a checkpoint is evaluated on its own env: change env keys with "
            f"+overrides.<key>=..., not {env_overrides}"
        )
    checkpoint = load_checkpoint(eval_cfg.checkpoint, map_location=device)
    size = {k: eval_cfg.overrides.get(k) for k in ("n_uavs", "n_landmarks")}
    policy, cfg = load_policy(checkpoint, device, **size)  # a size-free policy on another swarm
    for key, value in eval_cfg.overrides.items():
        if key not in asdict(cfg.env):
            raise ValueError(
                f"overrides.{key}: not an env key; choose from {sorted(asdict(cfg.env))}"
            )
        setattr(cfg.env, key, value)
    return policy, cfg, "checkpoint", teaching_record(cfg, checkpoint.get("warm_start"))


def beside_the_run(eval_cfg: EvalConfig) -> Path:
    """``<run dir>/evaluations/seed<seed>_episodes<episodes>`` (plus the overrides, e.g.
    ``_l_wave=4``) for ``checkpoint=`` (a run dir, or a checkpoint file inside one's
    ``checkpoints/``)."""
    source = Path(eval_cfg.checkpoint)
    run = source if source.is_dir() else source.parent
    if run.name == "checkpoints":
        run = run.parent
    name = f"seed{eval_cfg.seed}_episodes{eval_cfg.episodes}"
    for key, value in sorted(eval_cfg.overrides.items()):
        name += f"_{key}={value}".replace("/", "-").replace(" ", "")
    if eval_cfg.yardstick:
        name += "_yardstick"
    return run / "evaluations" / name


def set_eval_threads(requested: int) -> None:
    """``experiment.torch_threads`` as training chooses it (0: auto), said on the console."""
    check_range("experiment.torch_threads", requested, 0, integer=True)
    load = CpuLoad()
    other = load.other(START_WINDOW_S) if requested == 0 else None
    choice = choose_threads(requested, cores=usable_cores(), other_load=other)
    torch.set_num_threads(choice.threads)
    print(f"torch threads {choice.threads} ({choice.reason})")


def output_dir() -> Path:
    """The running Hydra job's output directory."""
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="eval")
def main(dict_cfg: DictConfig) -> dict:
    return evaluate(OmegaConf.to_object(dict_cfg), output_dir())


if __name__ == "__main__":
    main()
