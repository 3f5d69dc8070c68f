"""Fresh layouts for the slot head (issue 49): every state a new layout, observed as the env
observes and labelled by the relay, and what they buy over a fixed set of layouts."""

import torch

from uav_marl.envs import UavSwarmEnv
from uav_marl.envs.heuristics import allocation_classes, allocation_fractions, relay_allocation
from uav_marl.modules import SlotHead
from uav_marl.training.teaching.dagger import TeacherLabels
from uav_marl.training.teaching.fresh_states import fresh_states

OBSERVATION = ("agents", "observation")


def small_swarm(**kwargs):
    """3 UAVs, 2 landmarks, the MPE actuation, normalised observations, the time feature."""
    env = UavSwarmEnv(num_envs=4, n_uavs=3, n_landmarks=2, accel=5.0, seed=0,
                      normalize_observations=True, time_feature=True, **kwargs)  # fmt: skip
    return env, TeacherLabels("relay", env, slots=True)


def test_fresh_states_are_observed_as_the_env_observes_and_labelled_by_the_relay():
    env, label = small_swarm()
    data = fresh_states(label, 500, generator=torch.Generator().manual_seed(0))
    assert data.batch_size == torch.Size([500])
    pos, vel = data["agents", "position"], data["agents", "velocity"]
    landmarks, visited = data["landmark_position"], data["landmark_visited"]
    # The paper's layout, in the env's scale: own velocity, own position, landmarks relative
    # to the UAV, their flags (then the others, the id, the step).
    scale, speed = env.observation_scale()
    obs = data[OBSERVATION]
    torch.testing.assert_close(obs[..., :2], vel / speed)
    torch.testing.assert_close(obs[..., 2:4], pos / scale)
    rel = (landmarks.unsqueeze(1) - pos.unsqueeze(2)) / scale
    torch.testing.assert_close(obs[..., 4:8], rel.flatten(-2))
    assert torch.equal(obs[..., 8:10], visited.float().unsqueeze(1).expand(-1, 3, -1))
    assert obs.shape[-1] == env.obs_dim and obs[..., -1].min() >= 0 and obs[..., -1].max() < 1
    # Labels: the relay's allocation of each state, its slot in the observation's units.
    weight = relay_allocation(landmarks, visited, 3, label.teacher.link_length).weight
    classes = allocation_classes(weight, allocation_fractions(3))
    assert torch.equal(data["agents", "teacher_slot_class"], classes)
    slot = (weight @ landmarks - pos) / env.observation_scale()[0]
    torch.testing.assert_close(data["agents", "teacher_slot"], slot)
    # New layouts everywhere, inside the env's landmark range, a mix of visited flags.
    assert landmarks.abs().max() <= env.landmark_range
    assert torch.unique(landmarks.flatten(0, 1), dim=0).shape[0] == 1000
    assert 0.25 < visited.float().mean() < 0.55
    assert pos.abs().max() <= env.limit


def test_the_env_observes_its_own_state_through_observation_of():
    env, _ = small_swarm(relay_slot_feature=True)
    with torch.no_grad():
        data = env.rollout(7, break_when_any_done=False)
    own = env.observation_of(env._pos, env._vel, env._landmarks, env._visited, env._step_count)
    torch.testing.assert_close(own, data["next", "agents", "observation"][:, -1])


def test_fresh_states_are_repeatable_from_their_generator():
    _, label = small_swarm()
    a = fresh_states(label, 50, generator=torch.Generator().manual_seed(3))
    b = fresh_states(label, 50, generator=torch.Generator().manual_seed(3))
    assert torch.equal(a[OBSERVATION], b[OBSERVATION])
    c = fresh_states(label, 50, generator=torch.Generator().manual_seed(4))
    assert not torch.equal(a[OBSERVATION], c[OBSERVATION])


def held_out_accuracy(fresh: bool, steps: int = 300) -> float:
    """A 2 x 128 choice head fitted ``steps`` batches of 128 states, drawn fresh each batch or
    from a fixed set of 16 layouts (2,048 states of them); its accuracy on 1,024 states of
    layouts neither saw."""
    torch.manual_seed(0)
    env, label = small_swarm()
    head = SlotHead(env.obs_dim, 2, allocation_fractions(3), num_cells=128, depth=2)
    optimizer = torch.optim.Adam(head.parameters(), lr=3e-3)
    g = torch.Generator().manual_seed(1)
    layouts = fresh_states(label, 16, generator=g)
    pool = []
    for _ in range(128):  # 16 layouts, new positions: the states of a fixed set of layouts
        batch = fresh_states(label, 16, generator=g)
        batch["landmark_position"], batch["landmark_visited"] = (
            layouts["landmark_position"], layouts["landmark_visited"])  # fmt: skip
        pos, vel = batch["agents", "position"], batch["agents", "velocity"]
        batch["agents", "observation"] = env.observation_of(
            pos, vel, batch["landmark_position"], batch["landmark_visited"]
        )
        pool.append(label(batch))
    pool = torch.cat(pool)
    for _ in range(steps):
        if fresh:
            batch = fresh_states(label, 128, generator=g)
        else:
            batch = pool[torch.randint(pool.shape[0], (128,), generator=g)]
        loss, _, _ = head.loss(batch[OBSERVATION], *(batch[k] for k in label.keys[1:]))
        optimizer.zero_grad()
        loss.mean().backward()
        optimizer.step()
    held = fresh_states(label, 1024, generator=torch.Generator().manual_seed(99))
    with torch.no_grad():
        _, hit, _ = head.loss(held[OBSERVATION], *(held[k] for k in label.keys[1:]))
    return float(hit.float().mean())


def test_only_fresh_layouts_teach_the_head_the_allocation_of_layouts_it_never_saw():
    fresh, fixed = held_out_accuracy(True), held_out_accuracy(False)
    """After the same 300 batches, fresh layouts: 0.64 of the held-out choices right; a fixed set
    of 16 layouts: 0.30 (it learns those layouts, not the allocation)."""
    assert fresh > 0.55 and fixed < 0.45 and fresh - fixed > 0.2, (fresh, fixed)


def test_fresh_states_in_every_fit_step_keep_the_head_right_off_the_fits_own_layouts():
    """The warm start's Fit on the labels of 8 layouts (one rollout of 8 envs): with
    ``warm_start.slot_fit_fresh`` its head also learns from fresh layouts on every step and
    is right far more often on layouts neither saw than with the labels' states alone."""
    from dataclasses import replace
    from functools import partial

    from tests.helpers import compose_config
    from uav_marl.builders import make_env, make_loss
    from uav_marl.modules import find_slot_head
    from uav_marl.training.teaching.fit import Fit, rollout

    cfg = compose_config("experiment=mission_taught", "algo=mappo", "env.n_uavs=3")
    accuracy = {}
    for fresh_count in (0, 128):
        torch.manual_seed(0)
        env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=8, device="cpu", seed=0)
        loss = make_loss(cfg.algo, cfg.model, obs_dim=env.base_env.obs_dim, n_agents=3,
                         device="cpu", n_landmarks=2, dims=2)  # fmt: skip
        label = TeacherLabels("relay", env, slots=True)
        labels = label(rollout(env, label.teacher, 100, 800, greedy=True)).reshape(-1)
        ws = replace(cfg.warm_start, steps=300, minibatch=128, lr=3e-3, slot_fit_fresh=fresh_count)
        draw = partial(fresh_states, label, generator=torch.Generator().manual_seed(1))
        Fit(loss, ws, 1.0, 1.0, draw)(labels, None)
        held = fresh_states(label, 1024, generator=torch.Generator().manual_seed(99))
        with torch.no_grad():
            head = find_slot_head(loss.actor_network)
            _, hit, _ = head.loss(held[OBSERVATION], *(held[k] for k in label.keys[1:]))
        accuracy[fresh_count] = float(hit.float().mean())
    assert accuracy[128] > accuracy[0] + 0.15 and accuracy[128] > 0.5, accuracy


def test_a_warm_start_of_the_head_alone_fits_it_and_says_so():
    """warm_start.teacher_frames=0 rounds=0 critic_rounds=0 with a slot head: the warm start is
    the head's fit on fresh layouts alone (a refit of a grown student's head): it runs, moves
    the head, and its summary has the head's figures and no round's."""
    from tests.helpers import compose_config
    from uav_marl.builders import make_env, make_loss
    from uav_marl.modules import find_slot_head
    from uav_marl.training.teaching import warm_start

    cfg = compose_config(
        "experiment=mission_taught", "algo=mappo", "env.n_uavs=3", "warm_start.teacher_frames=0",
        "warm_start.rounds=0", "warm_start.critic_rounds=0", "warm_start.slot_steps=3",
        "warm_start.slot_batch=16", "warm_start.eval_episodes=0",
    )  # fmt: skip
    env = make_env(cfg.env, cfg.algo, cfg.model, num_envs=2, device="cpu", seed=0)
    loss = make_loss(cfg.algo, cfg.model, obs_dim=env.base_env.obs_dim, n_agents=3,
                     device="cpu", n_landmarks=2, dims=2)  # fmt: skip
    head = find_slot_head(loss.actor_network)
    before = [p.detach().clone() for p in head.parameters()]
    summary = warm_start(loss, cfg, "cpu")
    assert summary["rounds"] == [] and summary["frames"] == 0
    assert summary["slot_fresh_layouts"]["steps"] == 3
    assert not any(k.startswith("held_out_slot") for k in summary)
    assert any(not torch.equal(a, b) for a, b in zip(before, head.parameters(), strict=True))
