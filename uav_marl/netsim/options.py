"""What a packet-level replay in ns-3 is asked to simulate: the protocol stack, the traffic and
the mapping from env units and steps to metres and seconds.

:class:`NetsimOptions` is the constructor's side of ``uav-marl-netsim``'s config
(:class:`uav_marl.config.NetsimConfig` adds which policy flies the episodes). Every value is
checked where it enters (:meth:`NetsimOptions.check`), with the key's name and its allowed
range, before a policy flies or ns-3 is imported. Pure Python: nothing here imports ns-3.

The mapping, stated once (docs/netsim.md):

- **space**: one env unit is ``link.metres_per_unit`` metres (100 by default: ``l_wave`` 5 is
  500 m); the BS is a ground node at the origin, each landmark a ground node at its place, each
  UAV at its position (its altitude under ``env.dims=3``, 0 in the plane).
- **time**: one env step is ``seconds_per_step`` seconds (1 s by default: the MPE actuation's
  terminal speed, 0.2 units a step, is then 20 m/s, a small multirotor's cruise). Step ``t``'s
  positions are the waypoints at ``settle_s + t * seconds_per_step``; before ``settle_s`` the
  swarm holds its first positions so that a proactive protocol (OLSR, DSDV) has converged on
  the start when traffic begins (``settle_s = 0``: it has not).
- **traffic**: every landmark sends constant-rate UDP (``rate_bps``, ``packet_bytes``) to the BS
  from ``settle_s`` to the episode's end; with ``telemetry_bps > 0`` every UAV does too.
"""

from __future__ import annotations

from dataclasses import dataclass

from uav_marl.checks import check_range

ROUTING_PROTOCOLS = ("aodv", "olsr", "dsdv")

# IEEE 802.11g's OFDM rates as ns-3 names them (ErpOfdmRate<N>Mbps), every frame at one rate.
WIFI_RATES_MBPS = (6, 9, 12, 18, 24, 36, 48, 54)


@dataclass
class NetsimOptions:
    """The ns-3 side of a replay.

    Args:
        routing: the routing protocol of every node, one of :data:`ROUTING_PROTOCOLS`.
        seconds_per_step: seconds of simulated time per env step, in (0, 60].
        rate_bps: each landmark's UDP rate to the BS, bit/s, in (0, 1e8].
        packet_bytes: the UDP payload of every packet, bytes, in [12, 1472] (one frame, no
            IP fragmentation; 12 is the smallest an ns-3 sequence header leaves).
        telemetry_bps: each UAV's own UDP rate to the BS, bit/s, in [0, 1e8] (0: none).
        settle_s: seconds the swarm holds its first positions before the episode (and its
            traffic) begins, in [0, 600].
        ns3_seed: ns-3's run number (``RngSeedManager::SetRun``), >= 1: what is random in ns-3
            (backoffs, jitter of the routing protocols) changes with it, nothing else does.
        wifi_rate_mbps: the one 802.11g OFDM rate every frame is sent at
            (:data:`WIFI_RATES_MBPS`; 6, the most robust, by default).
        ground_links: whether ground nodes (the BS and the landmarks) link to each other
            directly. False (the default), as the env counts them: a landmark is heard only
            through the swarm.
        aodv_hello_s: AODV's hello interval, s, in (0, 60].
        aodv_destination_only: AODV answers a route request at its destination only (no
            intermediate node's reply). False, RFC 3561's default; true keeps a swarm stacked on
            the BS routable (six UAVs at the BS all answering a landmark's request at once left
            it with no route: docs/netsim.md).
        olsr_hello_s: OLSR's hello interval, s, in (0, 60] (ns-3's default 2).
        olsr_tc_s: OLSR's topology-control interval, s, in (0, 60] (ns-3's default 5).
        dsdv_update_s: DSDV's periodic update interval, s, in (0, 600] (ns-3's default 15).
    """

    routing: str = "aodv"
    seconds_per_step: float = 1.0
    rate_bps: float = 64_000.0
    packet_bytes: int = 512
    telemetry_bps: float = 0.0
    settle_s: float = 10.0
    ns3_seed: int = 1
    wifi_rate_mbps: int = 6
    ground_links: bool = False
    aodv_hello_s: float = 1.0
    aodv_destination_only: bool = False
    olsr_hello_s: float = 2.0
    olsr_tc_s: float = 5.0
    dsdv_update_s: float = 15.0

    def check(self) -> NetsimOptions:
        """``self`` if every value is in its range, else a ``ValueError`` naming the key."""
        if self.routing not in ROUTING_PROTOCOLS:
            raise ValueError(
                f"routing must be one of {list(ROUTING_PROTOCOLS)}, got {self.routing!r}"
            )
        if self.wifi_rate_mbps not in WIFI_RATES_MBPS:
            raise ValueError(
                f"wifi_rate_mbps must be one of 802.11g's OFDM rates {list(WIFI_RATES_MBPS)}, "
                f"got {self.wifi_rate_mbps!r}"
            )
        for key in ("ground_links", "aodv_destination_only"):
            if not isinstance(getattr(self, key), bool):
                raise ValueError(f"{key} must be true or false, got {getattr(self, key)!r}")
        check_range("seconds_per_step", self.seconds_per_step, 0, 60, low_open=True)
        check_range("rate_bps", self.rate_bps, 0, 1e8, low_open=True)
        check_range("packet_bytes", self.packet_bytes, 12, 1472, integer=True)
        check_range("telemetry_bps", self.telemetry_bps, 0, 1e8)
        check_range("settle_s", self.settle_s, 0, 600)
        check_range("ns3_seed", self.ns3_seed, 1, integer=True)
        check_range("aodv_hello_s", self.aodv_hello_s, 0, 60, low_open=True)
        check_range("olsr_hello_s", self.olsr_hello_s, 0, 60, low_open=True)
        check_range("olsr_tc_s", self.olsr_tc_s, 0, 60, low_open=True)
        check_range("dsdv_update_s", self.dsdv_update_s, 0, 600, low_open=True)
        return self

    def simulation_options(self) -> NetsimOptions:
        """A plain copy (a subclass's extra keys dropped): what a worker process receives."""
        from dataclasses import fields

        return NetsimOptions(**{f.name: getattr(self, f.name) for f in fields(NetsimOptions)})
