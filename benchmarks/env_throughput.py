"""Env steps/s of ``UavSwarmEnv`` through the TorchRL API vs a raw-tensor loop of the same maths.

``python -m benchmarks.env_throughput [--envs 256 4096] [--uavs 6]``. The raw loop calls the
env's own pure functions (``dynamics.integrate``/``observation``, ``rewards.reward_terms``)
on bare tensors, so the ratio is what TorchRL and TensorDict cost on top. Both run the same
pre-drawn actions for fewer steps than an episode (no resets on either side).
"""

from __future__ import annotations

import torch

from benchmarks.common import (
    TABLE_HEADER,
    grid_arguments,
    machine,
    measure_interleaved,
    rate,
    row,
)
from uav_marl.envs import REWARD_TERMS, UavSwarmEnv, reward_terms
from uav_marl.envs.dynamics import (
    ACTION_DIRECTIONS,
    integrate,
    observation,
    others_index,
    within_reach,
)

STEPS = 50


def torchrl_loop(env: UavSwarmEnv, actions: torch.Tensor):
    def run():
        td = env.reset()
        for a in actions:
            td.set(("agents", "action"), a)
            _, td = env.step_and_maybe_reset(td)

    return run


def raw_loop(env: UavSwarmEnv, actions: torch.Tensor):
    """The env's step maths on bare tensors: kinematics, visited, reward terms, observation."""
    b, n, m = env.num_envs, env.n_uavs, env.n_landmarks
    directions = torch.tensor(ACTION_DIRECTIONS, device=env.device)
    others, ids = others_index(n, env.device), torch.eye(n, device=env.device)
    weights = env.reward_weights
    landmarks = (torch.rand(b, m, 2, device=env.device) * 2 - 1) * env.limit

    def run():
        pos = torch.zeros(b, n, 2, device=env.device)
        vel = torch.zeros_like(pos)
        visited = within_reach(landmarks, pos, env.visit_radius)
        count = torch.zeros(b, dtype=torch.long, device=env.device)
        for a in actions:
            if bool(((a < 0) | (a >= 5)).any()):  # the env's action check
                raise ValueError
            pos, vel = integrate(
                pos,
                vel,
                directions[a],
                accel=env.accel,
                velocity_decay=env.velocity_decay,
                dt=env.dt,
            )
            visited = visited | within_reach(landmarks, pos, env.visit_radius)
            count = count + 1
            terms = reward_terms(
                pos, landmarks, visited, l_wave=env.l_wave, bs_radius=env.bs_radius
            )
            reward = sum(weights[k] * terms[k] for k in REWARD_TERMS)  # noqa: F841
            obs = observation(pos, vel, landmarks, visited, others, ids)  # noqa: F841
            done = count >= env.max_steps  # noqa: F841

    return run


def bench(
    num_envs: int, n_uavs: int, repeats: int, steps: int = STEPS, device: str = "cpu"
) -> dict[str, tuple]:
    env = UavSwarmEnv(num_envs=num_envs, n_uavs=n_uavs, accel=5.0, seed=0, device=device)
    actions = torch.randint(0, 5, (steps, num_envs, n_uavs), device=env.device)
    work = num_envs * steps
    times = measure_interleaved(
        {"torchrl": torchrl_loop(env, actions), "raw": raw_loop(env, actions)}, repeats=repeats
    )
    torchrl, raw = rate(work, times["torchrl"]), rate(work, times["raw"])
    return {"torchrl": torchrl, "raw": raw, "ratio": torchrl[0] / raw[0]}


def report(num_envs: int, n_uavs: int, repeats: int, steps: int = STEPS) -> list[str]:
    """The table rows of :func:`bench`: both rates and their ratio."""
    r = bench(num_envs, n_uavs, repeats, steps=steps)
    label = f"{num_envs} envs, n={n_uavs}"
    return [
        row(f"env step, TorchRL API, {label}", *r["torchrl"], "env-steps/s"),
        row(f"env step, raw tensors, {label}", *r["raw"], "env-steps/s"),
        f"| ratio TorchRL / raw, {label} | {r['ratio']:.2f} | | |",
    ]


def main(argv=None) -> None:
    args = grid_arguments(__doc__, argv)
    print(machine())
    print(TABLE_HEADER)
    for n in args.uavs:
        for b in args.envs:
            print("\n".join(report(b, n, args.repeats)))


if __name__ == "__main__":
    main()
