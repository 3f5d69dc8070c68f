"""The W&B promise, offline (``WANDB_MODE=offline``: no account, no network): a resumed run
continues the same W&B run id, its step axis is the iteration, and after a kill it is rewound
to the checkpoint, so the axis holds every iteration once. Read back from the offline run
files W&B writes (``logs/wandb/offline-run-*/run-<id>.wandb``)."""

import struct
from pathlib import Path

import pytest
import torch

from tests.helpers import run
from uav_marl.training.checkpoint import save_checkpoint

wandb_internal = pytest.importorskip("wandb.proto.wandb_internal_pb2")

COMMON = [
    "experiment=smoke",
    "logger=wandb",
    "logger.wandb_mode=offline",
    "experiment.eval_episodes=0",
    "experiment.figures=false",
    "experiment.progress=false",
]
BLOCK = 32768  # W&B's transaction log is LevelDB's log format: 32 KiB blocks


def records(path: Path) -> list:
    """The protobuf records of one offline ``.wandb`` file (a 7-byte ``:W&B`` header, then
    LevelDB log records: crc32, length, type (1 full, 2 first, 3 middle, 4 last), data)."""
    data = path.read_bytes()
    assert data[:4] == b":W&B"
    out, pending, pos = [], b"", 7
    while pos + 7 <= len(data):
        left = BLOCK - pos % BLOCK
        if left < 7:  # a block's tail too short for a header is padding
            pos += left
            continue
        _, length, kind = struct.unpack("<IHB", data[pos : pos + 7])
        if length == 0 and kind == 0:
            pos += left
            continue
        chunk, pos = data[pos + 7 : pos + 7 + length], pos + 7 + length
        pending = chunk if kind in (1, 2) else pending + chunk
        if kind in (1, 4):
            record = wandb_internal.Record()
            record.ParseFromString(pending)
            out.append(record)
    return out


def offline_runs(run_dir: Path) -> list[dict]:
    """Each process's offline run, oldest first: its run id, where it branches from (a
    rewind: ``(run id, step)``, or None) and the steps of its history rows."""
    found = []
    for folder in sorted((run_dir / "logs" / "wandb").glob("offline-run-*")):
        (file,) = folder.glob("run-*.wandb")
        info = {"id": None, "branch": None, "steps": []}
        for record in records(file):
            kind = record.WhichOneof("record_type")
            if kind == "run":
                info["id"] = record.run.run_id
                if record.run.HasField("branch_point"):
                    point = record.run.branch_point
                    info["branch"] = (point.run, int(point.value))
            elif kind == "history":
                info["steps"].append(record.history.step.num)
        found.append(info)
    return found


def axis(runs: list[dict]) -> list[int]:
    """The run's step axis after W&B replays the processes in order: a rewind drops what the
    run held after its branch point."""
    steps: list[int] = []
    for info in runs:
        if info["branch"] is not None:
            steps = [s for s in steps if s <= info["branch"][1]]
        steps += [s for s in info["steps"] if s > 0]  # step 0: the config's row
    return steps


@pytest.mark.slow
def test_a_resumed_wandb_run_continues_its_id_and_logs_every_iteration_once(tmp_path, monkeypatch):
    monkeypatch.setenv("WANDB_MODE", "offline")
    monkeypatch.setenv("WANDB_SILENT", "true")
    # A clean stop, then a resume: the same run continues, no rewind needed.
    clean = tmp_path / "clean"
    run("uav_marl.cli.train", *COMMON, "experiment.iterations=2", f"hydra.run.dir={clean}")
    run(
        "uav_marl.cli.train", *COMMON, "experiment.iterations=4", f"resume={clean}",
        f"hydra.run.dir={tmp_path / 'clean_resumed'}",
    )  # fmt: skip
    first, second = offline_runs(clean)
    assert first["id"] == second["id"] and first["id"].startswith("uav-marl-")
    assert second["branch"] is None and axis([first, second]) == [1, 2, 3, 4]

    # Iteration 3 was logged, its checkpoint not written (killed): the resume rewinds W&B to
    # iteration 2, so the axis has each iteration once (the resumed process's 3 and 4).
    killed = tmp_path / "killed"
    run("uav_marl.cli.train", *COMMON, "experiment.iterations=3", f"hydra.run.dir={killed}")
    path = killed / "checkpoints" / "checkpoint.pt"
    wound_back = {**torch.load(path, weights_only=True), "iteration": 2}
    wound_back.pop("carried")
    save_checkpoint(path, wound_back)
    run(
        "uav_marl.cli.train", *COMMON, "experiment.iterations=4", f"resume={killed}",
        f"hydra.run.dir={tmp_path / 'killed_resumed'}",
    )  # fmt: skip
    first, second = offline_runs(killed)
    assert first["id"] == second["id"] and [s for s in first["steps"] if s] == [1, 2, 3]
    assert second["branch"] == (first["id"], 2)
    assert axis([first, second]) == [1, 2, 3, 4]
