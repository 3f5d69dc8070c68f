"""The entry points, and nothing else: ``uav-marl-train`` (:mod:`~uav_marl.cli.train`),
``uav-marl-eval`` (:mod:`~uav_marl.cli.evaluate`), ``uav-marl-plot``, ``uav-marl-report`` and
``uav-marl-sweep-summary``; each also runs as ``python -m uav_marl.cli.<name>``."""
