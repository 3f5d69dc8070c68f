"""The swarm's network in ns-3: a policy's episodes replayed at the packet level (issue 50,
docs/netsim.md).

The env's routing metrics (:mod:`uav_marl.envs.network`) are a perfect, instantaneous router's.
This package replays the same episodes in ns-3, the field's network simulator: the BS, the UAVs
(their positions per step as waypoints) and the landmarks as nodes, IEEE 802.11g ad hoc, a
routing protocol (AODV, OLSR, DSDV), constant-rate UDP from every landmark to the BS, and reads
what the stack delivered (packet delivery ratio, end-to-end delay, throughput, routing
overhead) beside the env's graph figures of the same states. The command is
``uav-marl-netsim`` (:mod:`uav_marl.cli.netsim`).

- :mod:`~uav_marl.netsim.options`: the stack, the traffic and the mapping of units and steps;
- :mod:`~uav_marl.netsim.scenario`: an episode as ns-3 is given it (the channel matched to
  the env's link model, or a refusal);
- :mod:`~uav_marl.netsim.episodes`: the episodes flown, saved, loaded and their graph figures;
- :mod:`~uav_marl.netsim.ns3_replay`: one episode in ns-3 (the only module importing it);
- :mod:`~uav_marl.netsim.replay`: many, in worker processes;
- :mod:`~uav_marl.netsim.summary`: ``netsim.json``, the table and the figure.

ns-3 is an optional extra (``pip install -e ".[ns3]"``); nothing here imports it at import
time.
"""
