"""The gradient of a loss over a large minibatch, computed chunk by chunk, on worker threads.

A PPO minibatch of the paper's size (25,600 frames x n agents) is one gradient step. Its
loss terms are means over frames, so the gradient of the whole minibatch is the
share-weighted sum of the gradients of its chunks: computing it chunk by chunk gives the
same step with a bounded peak memory and activations that stay in the CPU caches.

On a CPU the chunks can also be differentiated *concurrently*: ``workers`` threads each
take whole chunks and run them with one intra-op torch thread. Small ``[rows, 64] x [64,
64]`` GEMMs, LayerNorms and GELUs split poorly over cores inside one op, but independent
chunks keep every core busy (``benchmarks/policy_throughput.py`` measures the two against
each other; figures in ``benchmarks/README.md``). Torch
releases the GIL inside its ops and its CPU autograd engine runs on the calling thread,
so plain Python threads suffice.

The result does not depend on the thread timing: the chunks' gradients are summed in their
order in the minibatch, so a run is reproducible.

One catch: a TorchRL ``LossModule`` call enters *process-global* modes (the exploration type,
the recurrent mode) and restores the previous ones on exit. Two threads doing that at once
can restore a stale mode, e.g. leave the whole process in deterministic exploration. The
caller's thread therefore enters the same modes around the concurrent section (whatever the
callable, since it may wrap a loss), so that every save and restore inside sees the same
values, and the caller's own come back at the end.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import torch
from tensordict import TensorDictBase
from torchrl.envs.utils import set_exploration_type
from torchrl.modules import set_recurrent_mode
from torchrl.objectives import LossModule

from uav_marl.checks import check_range

CPU_CHUNK_FRAMES = 1600


def default_chunk_frames(device: torch.device | str) -> int:
    """Frames per chunk for :class:`ChunkedGradient` on ``device``: ``CPU_CHUNK_FRAMES`` on a
    CPU (the fastest of the sizes measured, ``benchmarks/README.md``), 0 (the whole batch in
    one pass) on an accelerator, where chunks would only multiply the kernel launches of a
    small model."""
    return CPU_CHUNK_FRAMES if torch.device(device).type == "cpu" else 0


def default_workers(device: torch.device | str) -> int:
    """Worker threads for :class:`ChunkedGradient` on ``device``: one per torch CPU thread
    on a CPU (each then runs single-threaded ops), one on an accelerator (a single stream
    gains nothing from more host threads)."""
    return torch.get_num_threads() if torch.device(device).type == "cpu" else 1


class ChunkedGradient:
    """Gradient of ``sum(out[k] for k in loss_keys)`` over a batch, accumulated over chunks.

    Args:
        loss: a module mapping a TensorDict of frames ``[F]`` to a TensorDict of scalar
            loss terms that are *means* over those frames (TorchRL losses are).
        params: the parameters to differentiate; :meth:`__call__` writes their ``.grad``.
        loss_keys: the terms summed into the loss that is differentiated.
        stat_keys: further terms to average (share-weighted) and return, e.g. the entropy or
            the clip fraction; keys missing from the loss output are skipped.
        chunk_frames: at most this many frames per chunk; 0 differentiates the batch in one
            pass.
        workers: threads that differentiate chunks concurrently, each with one intra-op
            torch thread; 1 runs the chunks in turn on the calling thread with torch's own
            threads. See :func:`default_workers`.
    """

    def __init__(
        self,
        loss: Callable[[TensorDictBase], TensorDictBase],
        params: Sequence[torch.nn.Parameter],
        *,
        loss_keys: Sequence[str],
        stat_keys: Sequence[str] = (),
        chunk_frames: int = 0,
        workers: int = 1,
    ):
        check_range("chunk_frames", chunk_frames, 0, integer=True)
        check_range("workers", workers, 1, integer=True)
        if not loss_keys:
            raise ValueError("loss_keys must name at least one loss term")
        self.loss = loss
        self.params = list(params)
        self.loss_keys = tuple(loss_keys)
        self.stat_keys = tuple(dict.fromkeys((*loss_keys, *stat_keys)))
        self.chunk_frames = chunk_frames
        self.workers = workers
        self._pool: ThreadPoolExecutor | None = None
        self._lock = threading.Lock()

    def chunks(self, batch: TensorDictBase) -> tuple[TensorDictBase, ...]:
        """``batch [F]`` split into chunks of at most ``chunk_frames`` frames, in order."""
        if not self.chunk_frames or batch.numel() <= self.chunk_frames:
            return (batch,)
        return batch.split(self.chunk_frames)

    def _chunk(self, chunk: TensorDictBase, share: float):
        """Share-weighted gradient and detached terms of one chunk."""
        out = self.loss(chunk)
        total = sum(out.get(key) for key in self.loss_keys) * share
        grads = torch.autograd.grad(total, self.params, allow_unused=True, materialize_grads=True)
        stats = {k: out.get(k).detach().float().mean() * share for k in self.stat_keys if k in out}
        return grads, stats

    def _global_modes(self) -> contextlib.ExitStack:
        """The process-global modes a TorchRL loss call enters (see the module docstring):
        the loss's ``deterministic_sampling_mode`` (TorchRL's default if it has none) and the
        recurrent mode."""
        mode = getattr(
            self.loss, "deterministic_sampling_mode", LossModule.deterministic_sampling_mode
        )
        stack = contextlib.ExitStack()
        stack.enter_context(set_exploration_type(mode))
        stack.enter_context(set_recurrent_mode(True))
        return stack

    def _map(self, chunks: Sequence[TensorDictBase], shares: Sequence[float]):
        """The chunks' ``(grads, stats)`` in chunk order, computed on the worker threads."""
        if self.workers == 1 or len(chunks) == 1:
            yield from map(self._chunk, chunks, shares)
            return
        with self._lock:  # one pool per instance, made on first use
            if self._pool is None:
                self._pool = ThreadPoolExecutor(
                    self.workers,
                    thread_name_prefix="chunked-gradient",
                    initializer=torch.set_num_threads,
                    initargs=(1,),
                )
        with self._global_modes():  # held until the last chunk is consumed
            yield from self._pool.map(self._chunk, chunks, shares)

    def __call__(self, batch: TensorDictBase) -> dict[str, torch.Tensor]:
        """Write the gradient of the whole ``batch`` into ``params``' ``.grad``.

        Args:
            batch: frames ``[F]`` (one flat batch dimension).

        Returns:
            The share-weighted mean of each term in ``loss_keys`` and ``stat_keys`` over the
            batch, as detached scalars.
        """
        if batch.batch_dims != 1:
            raise ValueError(f"batch must have one batch dimension [F], got {batch.batch_size}")
        chunks = self.chunks(batch)
        shares = [c.numel() / batch.numel() for c in chunks]
        stats: dict[str, torch.Tensor] = {}
        # Summed as they come, in chunk order (independent of the thread timing), into the
        # first chunk's tensors: no chunk's gradient outlives its turn.
        for i, (grads, chunk_stats) in enumerate(self._map(chunks, shares)):
            for param, grad in zip(self.params, grads, strict=True):
                if i == 0:
                    param.grad = grad
                else:
                    param.grad.add_(grad)
            for key, value in chunk_stats.items():
                stats[key] = stats[key] + value if key in stats else value
        return stats

    def close(self) -> None:
        """Stop the worker threads (they are also stopped when the instance is collected)."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
