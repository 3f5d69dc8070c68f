"""``python -m uav_marl.train``: the old spelling of ``uav-marl-train``
(:mod:`uav_marl.cli.train`), kept so that commands written before the entry points moved
to ``uav_marl/cli/`` still run."""

from uav_marl.cli.train import main

if __name__ == "__main__":
    main()
