"""MAT policy speed: sampling, collection with the env, and one PPO epoch.

``python -m benchmarks.policy_throughput [--envs 256 4096] [--uavs 6]``

- sampling env-steps/s of ``MATActor`` (encoder + autoregressive decoding with cached keys
  and values) against the naive decoding that reruns the whole decoder for every agent
  (what the original code does), measured alternately in the same run;
- collection frames/s: TorchRL ``Collector`` over ``UavSwarmEnv`` with MAT as policy;
- PPO epoch seconds for 25,600 frames (one minibatch, as the authors' MPE setting), with the
  gradient chunks on one thread and on the default worker threads, and the speed-up.
"""

from __future__ import annotations

import statistics

import torch
from tensordict import TensorDict
from torchrl.collectors import Collector

from benchmarks.common import (
    grid_arguments,
    make_setup,
    measure,
    measure_interleaved,
    print_header,
    rate,
    row,
)
from uav_marl.algorithms import MATConfig
from uav_marl.envs import UavSwarmEnv
from uav_marl.modules import MATActor, MultiAgentTransformer
from uav_marl.objectives import default_workers
from uav_marl.training.update import make_buffer, make_gradient, ppo_update

CPU = torch.device("cpu")


@torch.no_grad()
def naive_sample(mat: MultiAgentTransformer, obs: torch.Tensor) -> torch.Tensor:
    """Decoding without a cache: the full decoder runs once per agent (n passes of n)."""
    _, rep = mat.encode(obs)
    action = torch.zeros(obs.shape[:-1], dtype=torch.long)
    for i in range(mat.n_agents):
        logits = mat.decode(rep, action)[..., i, :]
        action[..., i] = torch.multinomial(logits.softmax(-1), 1).squeeze(-1)
    return action


def sampling(
    num_envs: int, n_uavs: int, repeats: int, naive: bool = True
) -> dict[str, tuple[float, float]]:
    """Env-steps/s of cached sampling (and of the naive decoder rerun when ``naive``)."""
    obs_dim = UavSwarmEnv(n_uavs=n_uavs).obs_dim
    mat = MultiAgentTransformer(obs_dim, 5, n_uavs)
    actor = MATActor(mat)
    obs = torch.randn(num_envs, n_uavs, obs_dim)
    td = TensorDict({("agents", "observation"): obs}, [num_envs])
    fns = {"cached": lambda: actor(td)}
    if naive:
        fns["naive"] = lambda: naive_sample(mat, obs)
    with torch.no_grad():
        times = measure_interleaved(fns, repeats=repeats)
    return {k: rate(num_envs, v) for k, v in times.items()}


def collection(num_envs: int, n_uavs: int, steps: int, repeats: int) -> tuple[float, float]:
    env, actor, _ = make_setup(num_envs, n_uavs)
    collector = Collector(
        env,
        actor,
        frames_per_batch=num_envs * steps,
        total_frames=-1,
        auto_register_policy_transforms=False,
    )
    batches = iter(collector)
    result = rate(num_envs * steps, measure(lambda: next(batches), repeats=repeats))
    collector.shutdown()
    return result


def ppo_epoch(num_envs: int, n_uavs: int, steps: int, repeats: int) -> dict[str, list[float]]:
    """Seconds of one PPO iteration of 1 epoch (GAE included) with the gradient chunks on one
    thread (torch's intra-op threads) and on the default worker threads, interleaved."""
    env, actor, loss = make_setup(num_envs, n_uavs)
    with torch.no_grad():
        data = env.rollout(steps, actor, break_when_any_done=False)
    optimizer = torch.optim.Adam(loss.parameters(), lr=MATConfig.lr)
    buffer = make_buffer(num_envs * steps, 1, CPU)
    fns = {}
    for name, workers in (("one thread", 1), ("workers", 0)):
        algo = MATConfig(epochs=1, minibatches=1, gradient_workers=workers)
        gradient = make_gradient(loss, algo, CPU)
        fns[name] = lambda g=gradient, a=algo: ppo_update(
            data.clone(), loss, g, optimizer, buffer, a
        )
    return measure_interleaved(fns, repeats=repeats)


def sampling_report(num_envs: int, n_uavs: int, repeats: int, naive: bool = True) -> list[str]:
    r = sampling(num_envs, n_uavs, repeats, naive=naive)
    label = f"{num_envs} envs, n={n_uavs}"
    rows = [row(f"MAT sampling (KV cache), {label}", *r["cached"], "env-steps/s")]
    if naive:
        speedup = r["cached"][0] / r["naive"][0]
        rows += [
            row(f"MAT sampling (decoder rerun per agent), {label}", *r["naive"], "env-steps/s"),
            f"| speed-up of the KV cache, {label} | {speedup:.3g} | | |",
        ]
    return rows


def collection_report(n_uavs: int, steps: int, repeats: int) -> str:
    c = collection(256, n_uavs, steps, repeats)
    return row(f"collection (Collector, env + MAT), 256 envs, n={n_uavs}", *c, "frames/s")


def epoch_report(n_uavs: int, repeats: int) -> list[str]:
    times = ppo_epoch(256, n_uavs, 100, repeats)
    workers = default_workers(CPU)
    label = f"25,600 frames, n={n_uavs}"
    rows = []
    for name, t in (("one thread", times["one thread"]), (f"{workers} workers", times["workers"])):
        median, spread = statistics.median(t), (max(t) - min(t)) / 2
        rows.append(
            f"| PPO epoch + GAE, gradient on {name}, {label} | {median:.2f} | ±{spread:.2f} | s |"
        )
    pairs = zip(times["one thread"], times["workers"], strict=True)
    speedup = statistics.median([a / b for a, b in pairs])
    rows.append(f"| speed-up of {workers} gradient workers, {label} | {speedup:.3g} | | |")
    return rows


def main(argv=None) -> None:
    args = grid_arguments(__doc__, argv)
    print_header()
    for n in args.uavs:
        for b in args.envs:
            print("\n".join(sampling_report(b, n, args.repeats)))
        print(collection_report(n, 100, max(2, args.repeats // 2)))
        print("\n".join(epoch_report(n, max(2, args.repeats // 2))))


if __name__ == "__main__":
    main()
