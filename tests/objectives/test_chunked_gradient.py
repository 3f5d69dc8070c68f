"""ChunkedGradient: the whole minibatch's gradient, chunk by chunk, on worker threads."""

import threading

import pytest
import torch

from uav_marl.algorithms import MATConfig
from uav_marl.objectives import ChunkedGradient, default_chunk_frames, default_workers
from uav_marl.training.update import LOSS_STATS, LOSS_TERMS, gradient_settings

from .test_mat_ppo import collect, setup


def rollout_batch(n_uavs=3):
    env, actor, critic, loss = setup(n_uavs=n_uavs)
    data = collect(env, actor, steps=12)  # 6 envs x 12 steps = 72 frames
    loss.compute_advantage(data)
    loss.update_value_norm(data)
    return loss, list(actor.transformer.parameters()), data.reshape(-1)


def gradient_of(loss, params, batch, **kwargs):
    for p in params:
        p.grad = None
    stats = ChunkedGradient(loss, params, loss_keys=LOSS_TERMS, stat_keys=LOSS_STATS, **kwargs)(
        batch
    )
    return [p.grad.clone() for p in params], stats


@pytest.mark.parametrize("chunk_frames,workers", [(7, 1), (7, 3), (36, 2), (100, 2)])
def test_chunked_gradient_equals_one_pass_over_the_minibatch(chunk_frames, workers):
    loss, params, batch = rollout_batch()
    whole, whole_stats = gradient_of(loss, params, batch)  # chunk_frames=0: one pass
    out = loss(batch)
    total = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
    reference = torch.autograd.grad(total, params)
    for a, b in zip(whole, reference, strict=True):
        assert torch.allclose(a, b, rtol=1e-5, atol=1e-8)
    chunked, stats = gradient_of(loss, params, batch, chunk_frames=chunk_frames, workers=workers)
    for a, b in zip(chunked, whole, strict=True):
        assert torch.allclose(a, b, rtol=1e-4, atol=1e-7)
    assert all(g.abs().sum() > 0 for g in chunked)
    for key in LOSS_TERMS:  # means over frames: the share-weighted chunk means
        assert torch.allclose(stats[key], whole_stats[key], rtol=1e-4, atol=1e-7), key


def test_threaded_gradient_is_reproducible_whatever_the_thread_timing():
    loss, params, batch = rollout_batch()
    runs = [gradient_of(loss, params, batch, chunk_frames=5, workers=4)[0] for _ in range(3)]
    for run in runs[1:]:
        assert all(torch.equal(a, b) for a, b in zip(run, runs[0], strict=True))


def test_workers_run_single_threaded_and_leave_the_caller_alone():
    loss, params, batch = rollout_batch()
    seen = {}

    def spy(td):
        seen[threading.current_thread().name] = torch.get_num_threads()
        return loss(td)

    before = torch.get_num_threads()
    ChunkedGradient(spy, params, loss_keys=LOSS_TERMS, chunk_frames=10, workers=2)(batch)
    assert torch.get_num_threads() == before
    assert seen and all(name.startswith("chunked-gradient") for name in seen)
    assert set(seen.values()) == {1}


def test_defaults_per_device_and_explicit_settings_win():
    assert default_workers("cpu") == torch.get_num_threads()
    assert default_workers("cuda") == 1
    assert default_chunk_frames("cpu") == 1600
    assert default_chunk_frames("cuda") == 0  # one pass: chunks only add kernel launches
    assert gradient_settings(MATConfig(), "cpu") == (1600, torch.get_num_threads())
    assert gradient_settings(MATConfig(), "cuda") == (0, 1)
    explicit = MATConfig(chunk_frames=0, gradient_workers=3)
    assert gradient_settings(explicit, "cpu") == gradient_settings(explicit, "cuda") == (0, 3)


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"chunk_frames": -1}, "chunk_frames must be an integer >= 0"),
        ({"chunk_frames": 2.5}, "chunk_frames must be an integer >= 0"),
        ({"workers": 0}, "workers must be an integer >= 1"),
        ({"workers": True}, "workers must be an integer >= 1"),
        ({"loss_keys": ()}, "loss_keys"),
    ],
)
def test_bad_arguments(kwargs, message):
    loss, params, _ = rollout_batch()
    kwargs = {"loss_keys": LOSS_TERMS, **kwargs}
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        ChunkedGradient(loss, params, **kwargs)


def test_batch_must_be_flat():
    loss, params, batch = rollout_batch()
    with pytest.raises(ValueError, match=r"one batch dimension \[F\]"):
        ChunkedGradient(loss, params, loss_keys=LOSS_TERMS)(batch.reshape(8, 9))


def test_concurrent_loss_calls_leave_the_global_exploration_type_alone():
    # TorchRL losses set a process-global exploration type on entry and restore the old one
    # on exit; unguarded, concurrent calls can leave the process in deterministic mode.
    from torchrl.envs.utils import exploration_type

    loss, params, batch = rollout_batch()
    before = exploration_type()  # None: TorchRL's default (sampling)
    assert before != loss.deterministic_sampling_mode
    gradient = ChunkedGradient(loss, params, loss_keys=LOSS_TERMS, chunk_frames=1, workers=4)
    for _ in range(10):
        gradient(batch)
        assert exploration_type() == before
