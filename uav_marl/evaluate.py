"""``python -m uav_marl.evaluate``: the old spelling of ``uav-marl-eval``
(:mod:`uav_marl.cli.evaluate`), kept so that commands written before the entry points moved
to ``uav_marl/cli/`` still run."""

from uav_marl.cli.evaluate import main

if __name__ == "__main__":
    main()
