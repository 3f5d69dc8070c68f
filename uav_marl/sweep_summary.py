"""``python -m uav_marl.sweep_summary``: the old spelling of ``uav-marl-sweep-summary``
(:mod:`uav_marl.cli.sweep_summary`), kept so that commands written before the entry points moved
to ``uav_marl/cli/`` still run."""

from uav_marl.cli.sweep_summary import main

if __name__ == "__main__":
    main()
