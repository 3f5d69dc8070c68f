"""Atomic training checkpoints: model, optimiser, value normaliser, iteration and RNG state.

Every checkpoint carries ``format_version``; :func:`load_checkpoint` upgrades every format main
has written to the current one, so a checkpoint of any earlier version loads, evaluates and
resumes (``tests/data/checkpoints`` holds one of each, with the commit that wrote it).

Format history:

- **1** (no ``format_version`` key): ``iteration``, ``transformer``, ``value_norm``,
  ``optimizer``, ``rng`` (``torch``, ``env``, ``cuda`` on GPU machines), ``config``,
  ``obs_dim``, and until commit 582e469 an unread ``run_dir``. Its ``config`` lacks the keys
  added since; each defaults to the behaviour of the code that wrote it, except
  ``algo.value_norm_beta``, which did not exist: the value normaliser then decayed with
  ``PopArtValueNorm``'s default 0.99999.
- **2**: ``format_version: 2``; ``config`` spells out ``algo.value_norm_beta``.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import torch

CHECKPOINT_NAME = "checkpoint.pt"
FORMAT_VERSION = 2
# Keys every format has; a file without them is not a uav-marl checkpoint.
REQUIRED_KEYS = ("iteration", "transformer", "value_norm", "optimizer", "rng", "config", "obs_dim")


def save_checkpoint(path: str | Path, state: dict[str, Any]) -> Path:
    """Write ``state`` (stamped with ``format_version``) to ``path`` atomically (temporary file in
    the same folder, then rename), so an interrupted save never leaves a truncated checkpoint
    behind."""
    state = {"format_version": FORMAT_VERSION, **state}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(state, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def resolve_checkpoint(path: str | Path) -> Path:
    """A checkpoint file, or a run directory holding ``checkpoints/checkpoint.pt``."""
    path = Path(path).expanduser()
    candidates = [path, path / "checkpoints" / CHECKPOINT_NAME, path / CHECKPOINT_NAME]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(
        f"no checkpoint at {str(path)!r} (looked for a file, or "
        f"<run_dir>/checkpoints/{CHECKPOINT_NAME})"
    )


def upgrade_checkpoint(checkpoint: dict[str, Any], source: str = "checkpoint") -> dict[str, Any]:
    """``checkpoint`` of any format (see the module's history) in the current format; raises a
    ``ValueError`` naming ``source`` for a file that is not a checkpoint or is newer than this
    code."""
    missing = [k for k in REQUIRED_KEYS if not isinstance(checkpoint, dict) or k not in checkpoint]
    if missing:
        raise ValueError(f"{source} is not a uav-marl checkpoint: no {', '.join(missing)}")
    version = checkpoint.get("format_version", 1)
    if not isinstance(version, int) or not 1 <= version <= FORMAT_VERSION:
        raise ValueError(
            f"{source} has format_version {version!r}; this uav-marl reads 1..{FORMAT_VERSION} "
            "(a newer version wrote it: upgrade uav-marl)"
        )
    checkpoint = dict(checkpoint)
    if version == 1:
        checkpoint.pop("run_dir", None)
        config = {
            key: dict(value) if isinstance(value, dict) else value
            for key, value in checkpoint["config"].items()
        }
        config["algo"].setdefault("value_norm_beta", 0.99999)
        checkpoint["config"] = config
    checkpoint["format_version"] = FORMAT_VERSION
    return checkpoint


def load_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """Load a checkpoint written by :func:`save_checkpoint` (file or run directory), in the
    current format whatever format wrote it (:func:`upgrade_checkpoint`)."""
    file = resolve_checkpoint(path)
    try:
        checkpoint = torch.load(file, map_location=map_location, weights_only=False)
    except Exception as err:  # truncated, not a torch file, unpicklable
        raise ValueError(
            f"cannot read checkpoint {str(file)!r}: {type(err).__name__}: {err}"
        ) from err
    return upgrade_checkpoint(checkpoint, source=f"checkpoint {str(file)!r}")
