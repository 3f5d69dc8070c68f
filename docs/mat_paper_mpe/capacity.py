"""Can the policy network represent a good policy of the paper's swarm, and how fast does it
fit one? A supervised check beside the RL lever study (issue 28).

``python docs/mat_paper_mpe/capacity.py [--steps 1500] [--variants mat mappo ...]`` clones the
scripted relay on ``experiment=paper_mpe``: the relay flies ``--frames`` env frames (its
greedy rollouts, seed 1), each variant's policy is fitted to its actions by maximum
likelihood (MAT teacher-forced on the relay's actions, as the warm start does) with Adam at
lr 7e-4, minibatches of 2,048 frames, gradient norm clipped at 10, and every ``--every``
steps it prints the held-out negative log-likelihood per UAV decision and the greedy
agreement (the policy decoding on its own, MAT agent after agent) on relay rollouts of
another seed. No RL and no critic: only whether the *network* fits the task's best-known
behaviour, the same data and steps for every variant.

Variants: ``NAME=override,override`` (Hydra overrides of ``uav-marl-train``), or the names of
:data:`VARIANTS`.
"""

from __future__ import annotations

import argparse
import time

import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from torchrl.envs.utils import ExplorationType, set_exploration_type

from uav_marl.builders import make_env, make_loss
from uav_marl.cli.train import CONF_DIR
from uav_marl.envs import RelayPolicy
from uav_marl.objectives import TEACHER_ACTION_KEY, teacher_log_likelihood

VARIANTS = {
    "mat": ["algo=mat"],
    "mat_embd128": ["algo=mat", "model.n_embd=128"],
    "mat_block2": ["algo=mat", "model.n_block=2"],
    "mappo64": ["algo=mappo"],
    "mappo128": ["algo=mappo", "model.num_cells=128"],
}
ACTION_KEY = ("agents", "action")


def config(overrides: list[str]):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return OmegaConf.to_object(compose("config", ["experiment=paper_mpe", *overrides]))


@torch.no_grad()
def relay_frames(cfg, frames: int, seed: int):
    """The relay's greedy rollouts flattened to frames ``[F]`` with the teacher's actions."""
    env = make_env(cfg.env, num_envs=64, device=torch.device("cpu"), seed=seed)
    relay = RelayPolicy(env)
    parts = []
    for _ in range(-(-frames // (64 * cfg.env.max_steps))):
        parts.append(env.rollout(cfg.env.max_steps, relay, break_when_any_done=False))
    data = torch.cat(parts, 0).reshape(-1)[:frames]
    data.set(TEACHER_ACTION_KEY, data.get(ACTION_KEY))
    return data


@torch.no_grad()
def held_out(actor, data) -> tuple[float, float]:
    """``(nll per UAV decision, greedy agreement)`` of ``actor`` on ``data``."""
    log_prob, _ = teacher_log_likelihood(actor, data)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        acted = actor(data.select(*actor.in_keys).clone(False))
    agree = (acted.get(ACTION_KEY) == data.get(TEACHER_ACTION_KEY)).float().mean()
    return float(-log_prob.mean()), float(agree)


def fit(name: str, overrides: list[str], train, test, steps: int, every: int) -> None:
    torch.manual_seed(0)
    cfg = config(overrides)
    obs = train.get(("agents", "observation"))
    loss = make_loss(
        cfg.algo, cfg.model, obs_dim=obs.shape[-1], n_agents=obs.shape[-2], device="cpu"
    )
    actor = loss.actor_network
    params = [p for p in actor.parameters() if p.requires_grad]
    optimizer = torch.optim.Adam(params, lr=7e-4, eps=1e-5)
    keep = list(dict.fromkeys([*actor.in_keys, TEACHER_ACTION_KEY]))
    train = train.select(*keep)
    started = time.perf_counter()
    n_params = sum(p.numel() for p in params)
    print(f"{name} ({' '.join(overrides)}): {n_params} parameters")
    for step in range(1, steps + 1):
        batch = train[torch.randint(train.shape[0], (2048,))]
        log_prob, _ = teacher_log_likelihood(actor, batch)
        optimizer.zero_grad(set_to_none=True)
        (-log_prob.mean()).backward()
        torch.nn.utils.clip_grad_norm_(params, 10.0)
        optimizer.step()
        if step % every == 0 or step == steps:
            nll, agree = held_out(actor, test)
            print(
                f"  step {step:5d}  held-out nll {nll:.3f}  greedy agreement {agree:.3f}  "
                f"({time.perf_counter() - started:.0f} s)",
                flush=True,
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--every", type=int, default=250)
    parser.add_argument("--frames", type=int, default=51200)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS))
    args = parser.parse_args()
    torch.set_num_threads(1)
    base = config([])
    train = relay_frames(base, args.frames, seed=1)
    test = relay_frames(base, 6400, seed=2)
    print(f"relay frames: {train.shape[0]} to fit, {test.shape[0]} held out")
    for spec in args.variants:
        name, _, rest = spec.partition("=")
        overrides = rest.split(",") if rest else VARIANTS[name]
        fit(name, overrides, train, test, args.steps, args.every)


if __name__ == "__main__":
    main()
