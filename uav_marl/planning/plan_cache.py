"""Plans cached by what determines them: the env's keys, the planner's keys and the layouts.

The planner is deterministic under its seed, so a plan of the same landmark layouts with the
same env and planner keys is the same plan. :func:`cached_plan` stores each
:class:`~uav_marl.planning.cem.PlanResult` under ``$UAV_MARL_CACHE`` (default
``~/.cache/uav_marl``) ``/plans/<key>.pt``, the key hashing every env key, every planner key,
the layouts' values, the starting sequences of ``planner.init=policy`` and the device type;
``uav-marl-eval policy=planner``, the yardstick (``yardstick=true``) and the planner teacher
(``warm_start=planner``) then plan a set of episodes once between them. The file holds
plain tensors and numbers only (read with ``weights_only=True``), among them the seconds the
planning took, which a budget that reads the plan counts as if it had planned.

Safe to share: each writer saves to a file of its own and renames it into place (atomic on
one file system), so two jobs planning the same key at once (a joblib sweep over seeds)
leave one whole file; a truncated or unreadable file is planned again with a warning naming
it, never a crash.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
from dataclasses import asdict
from pathlib import Path

import torch

from uav_marl.planning.cem import PlannerConfig, PlanResult, plan_episodes

PLAN_CACHE_VERSION = 1
log = logging.getLogger("uav_marl.planning")


def cache_root() -> Path:
    """``$UAV_MARL_CACHE``, else ``~/.cache/uav_marl``."""
    return Path(os.environ.get("UAV_MARL_CACHE", Path.home() / ".cache" / "uav_marl"))


# Env keys added after the caches' first version, at their neutral values (env_key_fields).
_LATER_ENV_KEYS = {
    "w_visit": 0.0,
    "w_delivery": 0.0,
    "delivery_rate": 0.0,
    "time_feature": False,
    "relay_slot_feature": False,
    "dims": 2,
    "z_min": 0.0,
    "z_max": 3.0,
}


def env_key_fields(env_kwargs: dict) -> dict:
    """``env_kwargs`` as the cache keys hash them: keys added after the caches' first version
    are left out at their neutral values (the mission terms off), so plans and yardsticks
    made before those keys existed stay valid."""
    neutral = _LATER_ENV_KEYS
    return {k: v for k, v in env_kwargs.items() if not (k in neutral and v == neutral[k])}


# The relay's revision in the air (env.dims=3): its sequences start the planner (init=relay)
# and score the yardstick, so a cache made with an earlier air relay is not this one's. 2: the
# shared hub of issue 51. The plane's relay has not changed, so its keys carry none.
AIR_RELAY_REVISION = 2


def relay_revision(env_kwargs: dict) -> dict:
    """What the cache keys add for the relay of ``env_kwargs``: its revision in the air, none
    in the plane (the plane's keys stay those of the caches made before)."""
    return {"air_relay": AIR_RELAY_REVISION} if env_kwargs.get("dims", 2) == 3 else {}


def spec_digest(spec: dict, length: int, extra: bytes = b"") -> str:
    """The first ``length`` hex digits of the SHA-256 of ``spec`` (JSON, keys sorted) and
    ``extra``: the cache keys of the plans and of the yardstick."""
    text = json.dumps(spec, sort_keys=True, default=str)
    return hashlib.sha256(text.encode() + extra).hexdigest()[:length]


def progress_log(prefix: str, iterations: int):
    """A ``plan_episodes`` progress callback logging ``prefix`` with the mean best team return
    every tenth of ``iterations`` (and at the last)."""
    every = max(1, iterations // 10)

    def progress(iteration: int, best: torch.Tensor) -> None:
        if iteration % every == 0 or iteration == iterations:
            log.warning("%s iteration %d of %d, mean best team return %.1f",
                        prefix, iteration, iterations, best.mean().item())  # fmt: skip

    return progress


def plan_key(
    env_kwargs: dict,
    landmarks: torch.Tensor,
    config: PlannerConfig,
    device,
    init_actions: torch.Tensor | None = None,
) -> str:
    """A hash of every env key, every planner key, the layouts ``[E, m, 2]``, the starting
    sequences ``[E, T, n]`` of ``init="policy"`` and the device type (float sums may differ
    between devices)."""
    layout = landmarks.detach().to("cpu", torch.float32).contiguous().numpy().tobytes()
    if init_actions is not None:  # absent otherwise: the keys of plans made before stay
        layout += torch.as_tensor(init_actions).to("cpu", torch.int8).contiguous().numpy().tobytes()
    spec = {
        "version": PLAN_CACHE_VERSION,
        "env": env_key_fields(env_kwargs),
        "planner": config.key_fields(),
        "device": torch.device(device).type,
        **relay_revision(env_kwargs),
    }
    return spec_digest(spec, 24, extra=layout)


def cached_plan(
    env_kwargs: dict,
    landmarks: torch.Tensor,
    config: PlannerConfig | None = None,
    *,
    device="cpu",
    progress=None,
    cache: Path | None = None,
    init_actions: torch.Tensor | None = None,
) -> tuple[PlanResult, bool]:
    """``(plan_episodes(...), cached)``: the plan of ``landmarks [E, m, 2]`` (from
    ``init_actions [E, T, n]`` with ``config.init="policy"``) from the cache when it was made
    before with the same keys (``progress`` is then not called), else planned and stored.
    Either way torch's global generators are left as they were.
    ``cache``: the folder of the plan files (default ``cache_root() / "plans"``)."""
    config = config or PlannerConfig()
    config.check()
    landmarks = torch.as_tensor(landmarks, dtype=torch.float32)
    key = plan_key(env_kwargs, landmarks, config, device, init_actions)
    file = (cache or cache_root() / "plans") / f"{key}.pt"
    found = read_plan(file, config, device)
    if found is not None:
        return found, True
    # Planning leaves the caller's generators as a cache hit does (a taught run resumes and
    # repeats exactly whether its plans were made or read).
    forked = [device] if torch.device(device).type == "cuda" else []
    with torch.random.fork_rng(devices=forked):
        result = plan_episodes(
            env_kwargs, landmarks, config, device=device, progress=progress,
            init_actions=init_actions,
        )  # fmt: skip
    state = {
        "actions": result.actions.to(torch.int8).cpu(),
        "returns": result.returns.cpu(),
        "init_returns": result.init_returns.cpu(),
        "curve": result.curve.cpu(),
        "candidates": result.candidates,
        "seconds": result.seconds,
    }
    write_atomically(file, lambda tmp: torch.save(state, tmp))
    return result, False


def read_plan(file: Path, config: PlannerConfig, device) -> PlanResult | None:
    """The plan stored in ``file``, or None when there is none; a truncated or unreadable
    file is left to be planned again, with a warning naming it."""
    if not file.is_file():
        return None
    try:
        found = torch.load(file, map_location=device, weights_only=True)
        return PlanResult(
            actions=found["actions"].long(),
            returns=found["returns"],
            init_returns=found["init_returns"],
            curve=found["curve"],
            candidates=int(found["candidates"]),
            config=asdict(config),
            seconds=float(found.get("seconds", float("nan"))),
        )
    except Exception as err:  # torch.load raises many kinds on a damaged file
        log.warning("plan cache: %s is unreadable (%s: %s); planning it again",
                    file, type(err).__name__, err)  # fmt: skip
        return None


def write_atomically(file: Path, write) -> None:
    """``write(tmp)`` into a temporary file of this writer's own beside ``file``, then renamed
    onto ``file``: readers see the old file or the whole new one, and concurrent writers of
    the same key never share a temporary file (the last rename wins, every one is whole)."""
    file.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{file.stem}.", suffix=".tmp", dir=file.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        tmp.replace(file)
    finally:
        tmp.unlink(missing_ok=True)
