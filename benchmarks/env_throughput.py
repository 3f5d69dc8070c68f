"""Env steps/s of ``UavSwarmEnv`` through the TorchRL API vs a raw-tensor loop of the same maths.

``python -m benchmarks.env_throughput [--envs 256 4096] [--uavs 6] [--compile]
[--links unit_disc sinr]``. Each run is one reset, then steps, under each link model
(``uav_marl.envs.links``; default both: the paper's unit disc, then ``sinr`` with its
defaults, whose interference costs an ``[N, N] @ [N, N]`` product per step). The raw loop
does the reset's maths and then calls the env's own pure step function
(``envs.transition.transition``, with the same link model) on bare tensors, so the ratio (the
median of back-to-back pairs) is what TorchRL and TensorDict cost on top. ``--compile`` adds
the same rows with ``UavSwarmEnv(compile=True)`` against the compiled raw loop. Both run the
same pre-drawn actions for fewer steps than an episode (no resets after the first).
"""

from __future__ import annotations

import statistics

import torch

from benchmarks.common import (
    grid_arguments,
    measure_interleaved,
    print_header,
    rate,
    row,
)
from uav_marl.envs import UavSwarmEnv
from uav_marl.envs.dynamics import ACTION_DIRECTIONS, observation, others_index, within_reach
from uav_marl.envs.rewards import reward_term_tensors
from uav_marl.envs.transition import transition

STEPS = 50


def torchrl_loop(env: UavSwarmEnv, actions: torch.Tensor):
    def run():
        td = env.reset()
        for a in actions:
            td.set(("agents", "action"), a)
            _, td = env.step_and_maybe_reset(td)

    return run


def raw_loop(env: UavSwarmEnv, actions: torch.Tensor, compile: bool = False):
    """The env's maths on bare tensors: the reset's, then per step the action check,
    :func:`~uav_marl.envs.transition.transition` (kinematics, visited, rewards, observation)
    and the step counter; with ``compile``, ``torch.compile(transition)`` as the env runs it."""
    b, n, m = env.num_envs, env.n_uavs, env.n_landmarks
    directions = torch.tensor(ACTION_DIRECTIONS, device=env.device)
    others, ids = others_index(n, env.device), torch.eye(n, device=env.device)
    weights = tuple(env.reward_weights.values())
    step = torch.compile(transition, dynamic=False) if compile else transition

    def run():
        # The reset's maths, as the env's reset does it: landmarks, the start state, its
        # reward terms (the env's metrics) and its observation.
        landmarks = (torch.rand(b, m, 2, device=env.device) * 2 - 1) * env.limit
        pos = torch.zeros(b, n, 2, device=env.device)
        vel = torch.zeros_like(pos)
        visited = within_reach(landmarks, pos, env.visit_radius)
        reward_term_tensors(pos, landmarks, visited, link=env.link, bs_radius=env.bs_radius)
        observation(pos, vel, landmarks, visited, others, ids)
        count = torch.zeros(b, dtype=torch.long, device=env.device)
        for a in actions:
            if bool(((a < 0) | (a >= 5)).any()):  # the env's action check
                raise ValueError
            pos, vel, visited, _, _, _ = step(
                pos,
                vel,
                directions[a],
                landmarks,
                visited,
                others,
                ids,
                accel=env.accel,
                velocity_decay=env.velocity_decay,
                dt=env.dt,
                visit_radius=env.visit_radius,
                link=env.link,
                bs_radius=env.bs_radius,
                weights=weights,
            )
            count = count + 1
            done = count >= env.max_steps  # noqa: F841

    return run


def bench(
    num_envs: int,
    n_uavs: int,
    repeats: int,
    steps: int = STEPS,
    device: str = "cpu",
    compile: bool = False,
    link: str = "unit_disc",
) -> dict[str, tuple]:
    """Rates of the TorchRL env and the raw loop (both compiled with ``compile``; the first,
    untimed, run compiles) under the link model ``link``, interleaved, and their ratio."""
    env = UavSwarmEnv(
        num_envs=num_envs,
        n_uavs=n_uavs,
        accel=5.0,
        link=link,
        seed=0,
        device=device,
        compile=compile,
    )
    actions = torch.randint(0, 5, (steps, num_envs, n_uavs), device=env.device)
    work = num_envs * steps
    loops = {"torchrl": torchrl_loop(env, actions), "raw": raw_loop(env, actions, compile)}
    times = measure_interleaved(loops, repeats=repeats)
    torchrl, raw = rate(work, times["torchrl"]), rate(work, times["raw"])
    # The median of the paired ratios: each pair ran back to back, so drift cancels in it.
    pairs = zip(times["raw"], times["torchrl"], strict=True)
    return {"torchrl": torchrl, "raw": raw, "ratio": statistics.median(r / t for r, t in pairs)}


def report(
    num_envs: int,
    n_uavs: int,
    repeats: int,
    steps: int = STEPS,
    compile: bool = False,
    link: str = "unit_disc",
) -> list[str]:
    """The table rows of :func:`bench`: both rates and their ratio."""
    r = bench(num_envs, n_uavs, repeats, steps=steps, compile=compile, link=link)
    label = f"{num_envs} envs, n={n_uavs}, {link}" + (", compiled" if compile else "")
    return [
        row(f"env step, TorchRL API, {label}", *r["torchrl"], "env-steps/s"),
        row(f"env step, raw tensors, {label}", *r["raw"], "env-steps/s"),
        f"| ratio TorchRL / raw, {label} | {r['ratio']:.3g} | | |",
    ]


def main(argv=None) -> None:
    args = grid_arguments(__doc__, argv, compile_flag=True, links=True)
    print_header()
    for n in args.uavs:
        for b in args.envs:
            for link in args.links:
                print("\n".join(report(b, n, args.repeats, link=link)))
                if args.compile:
                    print("\n".join(report(b, n, args.repeats, compile=True, link=link)))


if __name__ == "__main__":
    main()
