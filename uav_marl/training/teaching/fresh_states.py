"""Fresh layouts for a slot head: states drawn anew for every batch, labelled by the teacher.

A slot head (:class:`~uav_marl.modules.SlotHead`, in the air
:class:`~uav_marl.modules.AirSlotHead`) learns the relay's allocation, a function of the
landmarks, their visited flags and the UAV's index (in the air also of where the hub, UAV 0,
is). Rollouts show it a few hundred layouts; :func:`fresh_states` draws as many as asked, each
a new layout with landmarks where the env draws them, a random set of them visited, every UAV
somewhere the relay's swarm goes (at its slot, on its way out from the BS to it, or anywhere
in the arena: a third each) at a random velocity and step, observed exactly as the env
observes (``observation_of``) and labelled by the teacher
(:class:`~uav_marl.training.teaching.TeacherLabels`: its action, the UAV's class and slot).
In the air the relay's tree reads the hub's place, so the slots the UAVs are drawn around are
those of the UAVs drawn anywhere first (altitudes in ``[z_min, z_max]``), and the labels are
those of where they end up. :func:`pretrain_slot_head` fits the head on them alone before the
clone (``warm_start.slot_steps``), so the student's first rollouts already know their slots.
"""

from __future__ import annotations

import logging
import time

import torch
from tensordict import TensorDict

log = logging.getLogger("uav_marl.warm_start")

# The share of UAVs drawn at their slot, on the way out to it, anywhere (in that order).
PLACES = (1 / 3, 1 / 3, 1 / 3)
VISITED_PROBABILITY = 0.4  # each landmark visited, independently
SLOT_SPREAD = 0.1  # the spread around a slot, a fraction of env.limit (1.3 units on the paper's)


def fresh_states(label, count: int, *, generator: torch.Generator | None = None) -> TensorDict:
    """``count`` states ``[count]`` on fresh layouts of ``label``'s env, with the observation
    and the teacher's labels (``label``: a :class:`TeacherLabels` with ``slots=True``).

    Keys: ``("agents", "observation")`` ``[count, n, O]``, ``("agents", "position" |
    "velocity")`` ``[count, n, D]``, ``landmark_position`` ``[count, m, 2]``,
    ``landmark_visited`` ``[count, m]`` and the teacher's keys (``label.keys``)."""
    swarm = getattr(label.env, "base_env", label.env)
    n, m, dims, dev = swarm.n_uavs, swarm.n_landmarks, swarm.dims, swarm.device

    def uniform(*shape):
        return torch.rand(*shape, generator=generator, device=dev) * 2 - 1

    landmarks = uniform(count, m, 2) * swarm.landmark_range
    visited = torch.rand(count, m, generator=generator, device=dev) < VISITED_PROBABILITY
    state = TensorDict(
        {"landmark_position": landmarks, "landmark_visited": visited}, batch_size=(count,)
    )
    if dims == 2:
        slot = label.teacher.allocation(state).weight @ landmarks  # [count, n, 2]
        spread = SLOT_SPREAD * swarm.limit
        anywhere = None  # drawn below, after the places (the plane's draws in their order)
    else:  # the air relay's slots read the UAVs' positions (the hub's): drawn anywhere first
        low, high = swarm.z_min, swarm.z_max
        anywhere = torch.cat(
            [
                uniform(count, n, 2) * swarm.limit,
                low + (high - low) * torch.rand(count, n, 1, generator=generator, device=dev),
            ],
            dim=-1,
        )
        state["agents"] = TensorDict({"position": anywhere}, batch_size=(count, n))
        slot = label.teacher.targets(state)  # [count, n, 3]
        spread = torch.tensor(
            [SLOT_SPREAD * swarm.limit] * 2 + [SLOT_SPREAD * (high - low)], device=dev
        )
        anywhere = anywhere[torch.randperm(count, generator=generator, device=dev)]
    place = torch.rand(count, n, 1, generator=generator, device=dev)
    share = torch.rand(count, n, 1, generator=generator, device=dev)
    near = slot + spread * torch.randn(count, n, dims, generator=generator, device=dev)
    pos = torch.where(place < PLACES[0], near, share * near)
    if anywhere is None:
        anywhere = uniform(count, n, 2) * swarm.limit
    pos = torch.where(place >= PLACES[0] + PLACES[1], anywhere, pos)
    pos = torch.cat([pos[..., :2].clamp(-swarm.limit, swarm.limit), pos[..., 2:]], dim=-1)
    if dims == 3:
        pos[..., 2].clamp_(swarm.z_min, swarm.z_max)
    top_speed = swarm.observation_scale()[1]
    vel = uniform(count, n, dims) * top_speed
    step = torch.randint(0, swarm.max_steps, (count,), generator=generator, device=dev)
    state["agents"] = TensorDict(
        {
            "position": pos,
            "velocity": vel,
            "observation": swarm.observation_of(pos, vel, landmarks, visited, step),
        },
        batch_size=(count, n),
    )
    return label(state)


def pretrain_slot_head(head, label, cfg, *, generator=None) -> dict:
    """Fit ``head`` alone on fresh states (:func:`fresh_states`): ``cfg.slot_steps`` Adam
    steps (``cfg.slot_lr``) of ``cfg.slot_batch`` states each (``cfg``: the warm start's config).
    Returns ``{"steps", "states", "accuracy", "error_median", "seconds"}``, the last three on
    a held-out batch of fresh states after the fit (0 steps: the head as it was)."""
    started = time.perf_counter()
    optim = torch.optim.Adam(head.parameters(), lr=cfg.slot_lr)
    for step in range(cfg.slot_steps):
        batch = fresh_states(label, cfg.slot_batch, generator=generator)
        obs = batch.get(("agents", "observation"))
        loss, hit, _ = head.loss(obs, *(batch.get(k) for k in label.keys[1:]))
        optim.zero_grad(set_to_none=True)
        loss.mean().backward()
        optim.step()
        if (step + 1) % max(1, cfg.slot_steps // 5) == 0:
            log.info(
                "warm start: slot head on fresh layouts, step %d/%d: accuracy %.3f",
                step + 1, cfg.slot_steps, float(hit.float().mean()),
            )  # fmt: skip
    with torch.no_grad():
        held = fresh_states(label, max(cfg.slot_batch, 512), generator=generator)
        _, hit, error = head.loss(
            held.get(("agents", "observation")), *(held.get(k) for k in label.keys[1:])
        )
    return {
        "steps": cfg.slot_steps,
        "states": cfg.slot_steps * cfg.slot_batch,
        "accuracy": float(hit.float().mean()),
        "error_median": float(error.median()) * label.position_scale,
        "seconds": time.perf_counter() - started,
    }


__all__ = ["fresh_states", "pretrain_slot_head"]
