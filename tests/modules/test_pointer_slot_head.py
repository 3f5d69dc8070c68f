"""The pointer slot head (issue 49, item 5): the relay's choice scored on landmark tokens, with
no weight tied to the swarm's size. One state dict runs at n = 3, 6, 12 and m = 1, 2, 4; the
landmarks' order in the observation permutes its classes with them and changes nothing else;
its classes are the relay's labels (the slot rebuilt from a right choice is the relay's); and
it learns the relay's allocation on fresh layouts where the same steps leave an untrained
head at chance."""

import pytest
import torch

from tests.helpers import compose_config
from tests.modules.test_entity_encoder import permute_inside
from uav_marl.builders import make_env, make_slot_head
from uav_marl.envs.heuristics import allocation_fractions
from uav_marl.modules import PointerSlotHead, SlotHead
from uav_marl.training.teaching.dagger import TeacherLabels
from uav_marl.training.teaching.fresh_states import fresh_states

OBSERVATION = ("agents", "observation")


def labelled(n: int, m: int, head: PointerSlotHead, count: int = 256, seed: int = 0):
    """Fresh states of a swarm of n UAVs and m landmarks, labelled in ``head``'s classes."""
    cfg = compose_config("experiment=mission_taught", f"env.n_uavs={n}", f"env.n_landmarks={m}")
    swarm = make_env(cfg.env, num_envs=1, device="cpu", seed=0).base_env
    head.set_swarm(n, m)
    label = TeacherLabels.for_head("relay", swarm, head)
    torch.manual_seed(seed)
    return fresh_states(label, count), label


def test_one_state_dict_runs_on_swarms_of_any_size():
    """A head of 6 UAVs and 2 landmarks loads into heads of other sizes (no shape differs) and
    names one of 1 + m F classes for each of their UAVs."""
    fractions = allocation_fractions(6)
    trained = PointerSlotHead(6, 2, fractions, embed=32, depth=1)
    for n, m in [(3, 1), (6, 2), (12, 4)]:
        head = PointerSlotHead(n, m, fractions, embed=32, depth=1)
        head.load_state_dict(trained.state_dict())  # strict: every shape fits
        data, _ = labelled(n, m, head, count=8)
        logits = head.predict(data.get(OBSERVATION))
        assert logits.shape == (8, n, 1 + m * fractions.numel())
        assert head.out_dim == data.get(OBSERVATION).shape[-1] + 2


def test_reordering_the_landmarks_reorders_the_choice_and_nothing_else():
    """Listing the landmarks in another order inside each observation permutes the logits'
    landmark blocks the same way and leaves home's and the rebuilt slot unchanged: the head
    points at landmarks, not at places in the observation."""
    torch.manual_seed(0)
    n, m = 6, 4
    head = PointerSlotHead(n, m, allocation_fractions(6), embed=32, depth=2)
    data, _ = labelled(n, m, head, count=32)
    obs = data.get(OBSERVATION)
    moved = permute_inside(obs, n, m, seed=3)
    order = torch.randperm(m, generator=torch.Generator().manual_seed(3))  # permute_inside's
    with torch.no_grad():
        a, b = head.predict(obs), head.predict(moved)
        f = head.fractions.numel()
        blocks = a[..., 1:].unflatten(-1, (m, f))[..., order, :].flatten(-2)
        torch.testing.assert_close(b[..., 1:], blocks, atol=1e-5, rtol=1e-5)
        torch.testing.assert_close(b[..., 0], a[..., 0], atol=1e-5, rtol=1e-5)
        torch.testing.assert_close(head.slot(moved), head.slot(obs), atol=1e-5, rtol=1e-5)


def test_its_classes_are_the_relays_labels():
    """The classes the labels name, rebuilt by the head, are the relay's slots exactly (the
    fractions of chains up to model.slot_max_chain name every chain of the paper's swarm
    and of 12 UAVs among 4 landmarks)."""
    head = PointerSlotHead(6, 2, allocation_fractions(6), embed=16, depth=0)
    for n, m in [(6, 2), (12, 4)]:
        data, label = labelled(n, m, head, count=512)
        rebuilt = head.rebuild(data.get(OBSERVATION), data.get(label.keys[1]))
        error = (rebuilt - data.get(label.keys[2])).norm(dim=-1)
        assert float(error.max()) < 1e-4


def test_the_builder_makes_it_and_checks_its_keys():
    """model.slot_head=pointer builds the pointer head at model.slot_max_chain's fractions (the
    choice head at n's without it); bad keys are refused by name."""
    cfg = compose_config(
        "experiment=mission_taught", "model.slot_head=pointer", "model.slot_max_chain=4"
    )
    kwargs = dict(obs_dim=36, n_agents=6, n_landmarks=2, dims=2, device="cpu")
    head = make_slot_head(cfg.model, **kwargs)
    assert isinstance(head, PointerSlotHead)
    assert torch.equal(head.fractions, allocation_fractions(4))
    cfg.model.slot_head, cfg.model.slot_max_chain = "choice", None
    assert isinstance(make_slot_head(cfg.model, **kwargs), SlotHead)
    cfg.model.slot_head, cfg.model.slot_max_chain = "pointer", 0
    with pytest.raises(ValueError, match="model.slot_max_chain"):
        make_slot_head(cfg.model, **kwargs)
    cfg.model.slot_max_chain, cfg.model.slot_inputs = 6, "geometry"
    with pytest.raises(ValueError, match="model.slot_inputs"):
        make_slot_head(cfg.model, **kwargs)
    with pytest.raises(ValueError, match="divisible"):
        PointerSlotHead(6, 2, allocation_fractions(6), embed=30, heads=4)
    with pytest.raises(ValueError, match="reads observations of 36"):
        PointerSlotHead(6, 2, allocation_fractions(6), embed=16).predict(torch.zeros(1, 6, 35))


@pytest.mark.slow  # trains to a score
def test_it_learns_the_relays_allocation_on_fresh_layouts():
    """200 Adam steps on fresh layouts of the paper's swarm take the head from chance to most
    of the relay's choices on held-out layouts (and the rebuilt slot onto the relay's for
    them)."""
    torch.manual_seed(0)
    head = PointerSlotHead(6, 2, allocation_fractions(6), embed=64, depth=1)
    held, label = labelled(6, 2, head, count=1024, seed=99)

    def accuracy():
        with torch.no_grad():
            _, hit, error = head.loss(held.get(OBSERVATION), *(held.get(k) for k in label.keys[1:]))
        return float(hit.float().mean()), float(error.median())

    before, _ = accuracy()
    optim = torch.optim.Adam(head.parameters(), lr=3e-3)
    for _ in range(200):
        batch = fresh_states(label, 256)
        loss, _, _ = head.loss(batch.get(OBSERVATION), *(batch.get(k) for k in label.keys[1:]))
        optim.zero_grad()
        loss.mean().backward()
        optim.step()
    after, median_error = accuracy()
    assert before < 0.3
    assert after > 0.6 and median_error < 1e-4
