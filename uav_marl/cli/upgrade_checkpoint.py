"""``uav-marl-upgrade-checkpoint FILE [FILE ...] [--out OUT]``: rewrite checkpoints of any
format main has written (1 to 3) in the current, safe one (format 4: tensors and plain
containers only, read with ``torch.load(..., weights_only=True)``).

The file is read with PyTorch's restricted unpickler, allowing only the TensorDict a format-3
checkpoint carries, so a crafted file is refused here as by every other command. The original
is kept as ``<file>.bak`` unless ``--out`` names another file (one input only).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from uav_marl.training.checkpoint import upgrade_checkpoint_file


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("files", type=Path, nargs="+", help="checkpoint files or run directories")
    parser.add_argument("--out", type=Path, default=None, help="write here (one input only)")
    args = parser.parse_args(argv)
    if args.out is not None and len(args.files) != 1:
        parser.error("--out takes one input file")
    for file in args.files:
        try:
            written = upgrade_checkpoint_file(file, args.out)
        except (ValueError, FileNotFoundError) as err:
            parser.exit(2, f"uav-marl-upgrade-checkpoint: {err}\n")
        print(f"{file} -> {written} (format 4: tensors and plain containers only)")


if __name__ == "__main__":
    main()
