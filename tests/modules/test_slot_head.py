"""The slot head (issue 49): the relay's allocation as a choice per UAV, the slot rebuilt from
that choice and the paper's observation exactly, and a head that learns the choice where a
regression of the coordinates does not reach the relay's precision."""

import pytest
import torch

from uav_marl.envs import RelayPolicy, UavSwarmEnv
from uav_marl.envs.heuristics import (
    allocation_classes,
    allocation_fractions,
    relay_allocation,
    relay_slots,
)
from uav_marl.modules import SlotHead
from uav_marl.objectives import TEACHER_SLOT_CLASS_KEY, TEACHER_SLOT_KEY, slot_head_loss
from uav_marl.training.teaching.dagger import TeacherLabels


def relay_states(n=6, m=2, num_envs=64, seed=0, normalize=True, steps=100):
    """The relay's own rollout on the paper's swarm under the MPE actuation, labelled with its
    allocation: ``(env, data [num_envs, steps])``."""
    env = UavSwarmEnv(num_envs=num_envs, n_uavs=n, n_landmarks=m, accel=5.0, seed=seed,
                      normalize_observations=normalize)  # fmt: skip
    with torch.no_grad():
        data = env.rollout(steps, RelayPolicy(env))
    return env, TeacherLabels("relay", env, slots=True)(data)


def test_the_fractions_are_every_hop_of_a_chain_of_at_most_n_uavs():
    assert allocation_fractions(1).tolist() == [1.0]
    six = allocation_fractions(6)
    assert six.numel() == 12 and six[0] == pytest.approx(1 / 6) and six[-1] == 1.0
    assert bool((six.diff() > 0).all())  # distinct, ascending
    with pytest.raises(ValueError, match="n \\(UAVs\\)"):
        allocation_fractions(0)


def test_the_allocation_is_the_relays_slots_with_one_weight_per_uav():
    generator = torch.Generator().manual_seed(3)
    landmarks = (torch.rand(4096, 3, 2, generator=generator) * 2 - 1) * 13
    visited = torch.rand(4096, 3, generator=generator) < 0.3
    allocation = relay_allocation(landmarks, visited, 6, 4.5)
    weight, last = allocation.weight, allocation.last
    assert allocation.place is None and allocation.hub is None  # the air relay's only
    assert ((weight > 0).sum(-1) <= 1).all()  # at most one chain per UAV
    assert torch.equal(weight @ landmarks, relay_slots(landmarks, visited, 6, 4.5))
    assert torch.equal(last, (weight == 1.0).any(-1))  # the last of a chain sits on it
    choice = allocation_classes(weight, allocation_fractions(6))
    assert int(choice.min()) == 0 and int(choice.max()) <= 3 * 12
    assert torch.equal(choice == 0, weight.sum(-1) == 0)  # 0 is home


@pytest.mark.parametrize("normalize", [True, False])
def test_the_relays_slots_are_rebuilt_exactly_from_its_choices_and_the_papers_observation(
    normalize,
):
    """Given each UAV's class (home, or landmark j at a hop fraction) the slot relative to the
    UAV is arithmetic on the observation's own numbers: on the relay's trajectories it equals
    the relay's slot (what env.relay_slot_feature would hand the policy) to float precision."""
    env, data = relay_states(normalize=normalize)
    head = SlotHead(env.obs_dim, 2, allocation_fractions(6))
    obs = data["agents", "observation"]
    rebuilt = head.rebuild(obs, data[TEACHER_SLOT_CLASS_KEY])
    target = data[TEACHER_SLOT_KEY]
    scale = env.observation_scale()[0] if normalize else 1.0
    assert (rebuilt - target).abs().max() * scale < 1e-4
    # ...and the label is the relay's slot itself (the observation key of the slot input).
    slots = relay_slots(data["landmark_position"], data["landmark_visited"], 6,
                        RelayPolicy(env).link_length) - data["agents", "position"]  # fmt: skip
    assert torch.allclose(target * scale, slots, atol=1e-5)
    # Every class occurs: home, chain members and landmark visitors of both landmarks.
    classes = data[TEACHER_SLOT_CLASS_KEY].unique()
    assert 0 in classes and (classes > 12).any() and ((classes > 0) & (classes <= 12)).any()


def test_the_head_appends_its_slot_and_passes_no_gradient_through_it():
    env, data = relay_states(num_envs=4, steps=5)
    head = SlotHead(env.obs_dim, 2, allocation_fractions(6), num_cells=32, depth=1)
    obs = data["agents", "observation"].requires_grad_(True)
    out = head(obs)
    assert out.shape == (*obs.shape[:-1], env.obs_dim + 2) and head.out_dim == env.obs_dim + 2
    assert torch.equal(out[..., : env.obs_dim], obs)
    out[..., -2:].sum().backward() if out[..., -2:].requires_grad else None
    assert all(p.grad is None for p in head.parameters())  # the actor's gradient stops here
    loss, hit, error = slot_head_loss(head, data)
    loss.mean().backward()
    assert all(p.grad is not None for p in head.parameters())
    assert loss.shape == hit.shape == error.shape == obs.shape[:-1]


def test_bad_slot_heads_are_refused_by_name():
    with pytest.raises(ValueError, match="model.slot_head"):
        SlotHead(36, 2, allocation_fractions(6), kind="pointer")
    with pytest.raises(ValueError, match="dims must be 2, got 3 .* AirSlotHead"):
        SlotHead(42, 2, allocation_fractions(6), dims=3)
    with pytest.raises(ValueError, match="at least 10 features"):
        SlotHead(8, 2, allocation_fractions(6))


def fit_head(kind: str, steps: int, seed: int = 0) -> float:
    """Fit a slot head of ``kind`` on the relay's states of a small swarm (3 UAVs, 2
    landmarks) on 2,048 layouts, batches of 1,024 states; return its median slot error on
    256 held-out layouts in env units."""
    torch.manual_seed(seed)
    env, pool = relay_states(n=3, num_envs=2048, seed=100, steps=60)
    pool = pool.reshape(-1)
    head = SlotHead(env.obs_dim, 2, allocation_fractions(3), kind=kind, num_cells=128, depth=2)
    optimizer = torch.optim.Adam(head.parameters(), lr=2e-3)
    for _ in range(steps):
        loss, _, _ = slot_head_loss(head, pool[torch.randint(pool.shape[0], (1024,))])
        optimizer.zero_grad()
        loss.mean().backward()
        optimizer.step()
    _, held_out = relay_states(n=3, num_envs=256, seed=10_000, steps=60)
    with torch.no_grad():
        _, _, error = slot_head_loss(head, held_out)
    return float(error.median()) * env.observation_scale()[0]


def test_a_head_that_chooses_finds_the_relays_slot_where_a_regression_does_not():
    """On held-out layouts, after the same 120 batches, the choice head's median slot error is
    within the relay's hold deadband (0.1 units), the coordinate regression's many times it."""
    choice, coordinate = fit_head("choice", 120), fit_head("coordinate", 120)
    assert choice < 0.1, choice
    assert coordinate > 3 * max(choice, 0.05), (choice, coordinate)
