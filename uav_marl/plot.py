"""``python -m uav_marl.plot``: the old spelling of ``uav-marl-plot``
(:mod:`uav_marl.cli.plot`), kept so that commands written before the entry points moved
to ``uav_marl/cli/`` still run."""

from uav_marl.cli.plot import main

if __name__ == "__main__":
    main()
