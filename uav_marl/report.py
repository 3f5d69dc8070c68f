"""``python -m uav_marl.report``: the old spelling of ``uav-marl-report``
(:mod:`uav_marl.cli.report`), kept so that commands written before the entry points moved
to ``uav_marl/cli/`` still run."""

from uav_marl.cli.report import main

if __name__ == "__main__":
    main()
