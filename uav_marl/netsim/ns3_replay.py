"""One episode replayed in ns-3: IEEE 802.11g ad hoc, a routing protocol, UDP from every landmark
to the BS, and what the protocol stack delivered (:func:`simulate`).

ns-3 is imported here only (:func:`import_ns`, about 13-30 s the first time in a process: cling
parses its headers), so the rest of the package never pays for it, and only the worker
processes of :mod:`uav_marl.netsim.replay` import it. ns-3 has one simulator per process;
:func:`simulate` destroys it after each episode, so one process replays many in turn.

The simulation runs in segments of one env step (``Simulator::Stop`` then ``Run`` again): at
the end of step ``t`` it reads FlowMonitor's cumulative counters (so each step's sent and
delivered packets and delays are their differences), sets an ``a2g`` channel's losses to the
state step ``t + 1`` ends in before that step's segment runs (the matrix holds the env's path
loss of the state each step ends in), and reads the nodes' positions when asked. Routing control
packets (AODV port 654, OLSR 698, DSDV 269) are counted at every IPv4 transmission of every
node, forwarded ones included, by a C++ trace sink compiled once per process (FlowMonitor does
not see broadcast).
"""

from __future__ import annotations

import time

import numpy as np

from uav_marl.netsim.options import NetsimOptions
from uav_marl.netsim.scenario import BLOCKED_LOSS_DB, Scenario

DATA_PORT = 9  # landmark -> BS
TELEMETRY_PORT = 10  # UAV -> BS
ROUTING_PORTS = {"aodv": 654, "olsr": 698, "dsdv": 269}
DRAIN_S = 1.0  # simulated after the traffic stops, so that packets in flight arrive
DELAY_BIN_S = 0.001  # FlowMonitor's delay histogram bins: the p95's resolution

EXTRA = "ns3"
MISSING_NS3 = (
    "uav-marl-netsim needs ns-3's Python bindings, which are not installed: "
    f'pip install -e ".[{EXTRA}]" (or pip install "uav-marl[{EXTRA}]"; the ns3 package '
    "compiles one C++ extension, about 5 minutes)"
)

_COUNTER = r"""
#include "ns3/config.h"
#include "ns3/ipv4-l3-protocol.h"
#include "ns3/udp-header.h"
namespace uav_marl_netsim {
uint64_t control_packets = 0;
uint64_t control_bytes = 0;
uint16_t control_port = 0;
void OnIpv4Tx(ns3::Ptr<const ns3::Packet> packet, ns3::Ptr<ns3::Ipv4>, uint32_t) {
  ns3::Ptr<ns3::Packet> copy = packet->Copy();
  ns3::Ipv4Header ip;
  copy->RemoveHeader(ip);
  if (ip.GetProtocol() != 17) return;
  ns3::UdpHeader udp;
  copy->PeekHeader(udp);
  if (udp.GetDestinationPort() == control_port) {
    control_packets++;
    control_bytes += packet->GetSize();
  }
}
void CountControl(uint16_t port) {
  control_packets = 0;
  control_bytes = 0;
  control_port = port;
  ns3::Config::ConnectWithoutContext("/NodeList/*/$ns3::Ipv4L3Protocol/Tx",
                                     ns3::MakeCallback(&OnIpv4Tx));
}
}
"""

_ns = None


class NetsimError(RuntimeError):
    """A replay that ns-3 could not finish (the episode and ns-3's message in the text)."""


def ns3_missing() -> str | None:
    """:data:`MISSING_NS3` if ns-3's Python bindings (the ``ns`` package) are not installed,
    else None. Looks without importing (importing takes seconds)."""
    import importlib.util

    try:
        found = importlib.util.find_spec("ns") is not None
    except (ImportError, ValueError):
        found = False
    return None if found else MISSING_NS3


def import_ns():
    """ns-3's flat namespace (``from ns import ns``), with the control-packet counter compiled;
    once per process. Raises ``ImportError`` with :data:`MISSING_NS3` without the extra."""
    global _ns
    if _ns is None:
        try:
            from ns import ns
        except ImportError as error:
            raise ImportError(MISSING_NS3) from error
        import cppyy

        cppyy.cppdef(_COUNTER)
        _ns = ns
    return _ns


def _channel(ns, scenario: Scenario, mobility: list):
    """The ``YansWifiChannel`` of ``scenario.channel`` (and the matrix a2g updates, or None)."""
    spec = scenario.channel
    channel = ns.CreateObject[ns.YansWifiChannel]()
    channel.SetPropagationDelayModel(ns.CreateObject[ns.ConstantSpeedPropagationDelayModel]())
    matrix = None
    if spec.kind == "range":
        base = ns.CreateObject[ns.RangePropagationLossModel]()
        base.SetAttribute("MaxRange", ns.DoubleValue(spec.max_range_m))
    elif spec.kind == "log_distance":
        base = ns.CreateObject[ns.LogDistancePropagationLossModel]()
        base.SetAttribute("Exponent", ns.DoubleValue(spec.exponent))
        base.SetAttribute("ReferenceDistance", ns.DoubleValue(spec.reference_distance_m))
        base.SetAttribute("ReferenceLoss", ns.DoubleValue(spec.reference_loss_db))
    elif spec.kind == "matrix":
        base = matrix = ns.CreateObject[ns.MatrixPropagationLossModel]()
        matrix.SetDefaultLoss(BLOCKED_LOSS_DB)
    else:
        raise ValueError(f"unknown channel kind {spec.kind!r}")
    if matrix is None and scenario.blocked.any():  # ground pairs gated off
        gate = ns.CreateObject[ns.MatrixPropagationLossModel]()
        gate.SetDefaultLoss(0.0)
        for i, j in zip(*np.nonzero(np.triu(scenario.blocked)), strict=True):
            gate.SetLoss(mobility[i], mobility[j], BLOCKED_LOSS_DB, True)
        base.SetNext(gate)
    channel.SetPropagationLossModel(base)
    return channel, matrix


def _set_losses(matrix, mobility: list, loss: np.ndarray, previous: np.ndarray | None) -> None:
    """The pairs of ``loss [N, N]`` that changed by more than 0.01 dB since ``previous``."""
    changed = np.ones_like(loss, dtype=bool) if previous is None else np.abs(loss - previous) > 0.01
    for i, j in zip(*np.nonzero(np.triu(changed, k=1)), strict=True):
        matrix.SetLoss(mobility[i], mobility[j], float(loss[i, j]), True)


def _routing(ns, options: NetsimOptions):
    if options.routing == "aodv":
        helper = ns.AodvHelper()
        helper.Set("HelloInterval", ns.TimeValue(ns.Seconds(options.aodv_hello_s)))
        helper.Set("DestinationOnly", ns.BooleanValue(options.aodv_destination_only))
    elif options.routing == "olsr":
        helper = ns.OlsrHelper()
        helper.Set("HelloInterval", ns.TimeValue(ns.Seconds(options.olsr_hello_s)))
        helper.Set("TcInterval", ns.TimeValue(ns.Seconds(options.olsr_tc_s)))
    else:
        helper = ns.DsdvHelper()
        helper.Set("PeriodicUpdateInterval", ns.TimeValue(ns.Seconds(options.dsdv_update_s)))
    return helper


def simulate(
    scenario: Scenario,
    options: NetsimOptions,
    *,
    run: int = 1,
    record_positions: bool = False,
) -> dict:
    """Replay ``scenario`` in ns-3 under ``options``.

    Args:
        run: ns-3's run number beside ``options.ns3_seed`` (the episode's index + 1 in a
            replay), so episodes draw independent streams.
        record_positions: also return every node's ns-3 position at the end of each step.

    Returns:
        ``{"tx": [m], "rx": [m], "rx_bytes": [m], "delay_sum_s": [m]`` (each landmark's data
        packets sent by its application, routed or not, delivered, delivered bytes and summed
        delay), ``"delay_histogram": [m]``
        (``{bin: count}``, bins of :data:`DELAY_BIN_S`), ``"step_tx" / "step_rx" /
        "step_delay_sum_s": [T][m]`` (each step's share: sent in the step, delivered in it),
        ``"telemetry_tx" / "telemetry_rx"`` (totals over the UAVs, 0 without telemetry),
        ``"control_packets"``, ``"control_bytes"``, ``"duration_s"`` (the traffic's),
        ``"wall_s"`` and with ``record_positions`` ``"positions_m": [T+1][N][3]``.
    """
    ns = import_ns()
    import cppyy

    started = time.perf_counter()
    n, m, steps = scenario.n_uavs, scenario.n_landmarks, scenario.steps
    sps, settle = options.seconds_per_step, options.settle_s
    ns.RngSeedManager.SetSeed(options.ns3_seed)
    ns.RngSeedManager.SetRun(run)
    try:
        nodes = ns.NodeContainer()
        nodes.Create(scenario.n_nodes)
        mobility_helper = ns.MobilityHelper()
        mobility_helper.SetMobilityModel("ns3::WaypointMobilityModel")
        mobility_helper.Install(nodes)
        mobility = [nodes.Get(k).GetObject[ns.MobilityModel]() for k in range(scenario.n_nodes)]
        for k in range(scenario.n_nodes):
            waypoints = nodes.Get(k).GetObject[ns.WaypointMobilityModel]()
            times = [0.0, settle] if settle > 0 else [0.0]
            points = [scenario.waypoints_m[0, k]] * len(times)
            if k in range(1, 1 + n):  # the UAVs move; ground nodes hold their place
                times += [settle + t * sps for t in range(1, steps + 1)]
                points += list(scenario.waypoints_m[1:, k])
            for at, (x, y, z) in zip(times, points, strict=True):
                waypoints.AddWaypoint(
                    ns.Waypoint(ns.Seconds(at), ns.Vector(float(x), float(y), float(z)))
                )

        wifi = ns.WifiHelper()
        wifi.SetStandard(ns.WIFI_STANDARD_80211g)
        wifi.SetRemoteStationManager(
            "ns3::ConstantRateWifiManager",
            "DataMode",
            ns.StringValue(f"ErpOfdmRate{options.wifi_rate_mbps}Mbps"),
            "ControlMode",
            ns.StringValue("ErpOfdmRate6Mbps"),
        )
        phy = ns.YansWifiPhyHelper()
        spec = scenario.channel
        phy.Set("TxPowerStart", ns.DoubleValue(spec.tx_power_dbm))
        phy.Set("TxPowerEnd", ns.DoubleValue(spec.tx_power_dbm))
        phy.Set("RxNoiseFigure", ns.DoubleValue(spec.noise_figure_db))
        if spec.rx_sensitivity_dbm is not None:
            # A frame is received iff its preamble is detected at or above the sensitivity, and
            # a node defers to such a frame (CCA). The PHY's own RxSensitivity stays at ns-3's
            # -101 dBm: set to the same value it cut frames 0.4 dB above it (0.965 l_wave
            # under sinr, docs/netsim.md), and weaker frames still count as interference.
            sensitivity = ns.DoubleValue(spec.rx_sensitivity_dbm)
            phy.Set("CcaSensitivity", sensitivity)
            phy.SetPreambleDetectionModel(
                "ns3::ThresholdPreambleDetectionModel", "MinimumRssi", sensitivity
            )
        channel, matrix = _channel(ns, scenario, mobility)
        phy.SetChannel(channel)
        mac = ns.WifiMacHelper()
        mac.SetType("ns3::AdhocWifiMac")
        devices = wifi.Install(phy, mac, nodes)

        stack = ns.InternetStackHelper()
        routing = _routing(ns, options)
        stack.SetRoutingHelper(routing)
        stack.Install(nodes)
        addresses = ns.Ipv4AddressHelper()
        addresses.SetBase(ns.Ipv4Address("10.1.0.0"), ns.Ipv4Mask("255.255.0.0"))
        interfaces = addresses.Assign(devices)
        node_of = {str(interfaces.GetAddress(k)): k for k in range(scenario.n_nodes)}
        # Fixed stream numbers: ns-3 numbers the streams it assigns itself by a counter that
        # lives as long as the process, so without these the second episode a worker replays
        # would draw other numbers than the same episode replayed first.
        stream = wifi.AssignStreams(devices, 0)
        stream += stack.AssignStreams(nodes, 10_000 + stream)
        if options.routing == "dsdv":  # DsdvHelper has no AssignStreams: each protocol's own
            for k in range(scenario.n_nodes):
                ipv4 = nodes.Get(k).GetObject[ns.Ipv4]()
                protocol = ns.DynamicCast[ns.dsdv.RoutingProtocol](ipv4.GetRoutingProtocol())
                protocol.AssignStreams(30_000 + k)
        else:
            routing.AssignStreams(nodes, 30_000)

        bs = interfaces.GetAddress(0)
        end = settle + steps * sps
        for port in (DATA_PORT, TELEMETRY_PORT):
            any_address = ns.InetSocketAddress(ns.Ipv4Address.GetAny(), port).ConvertTo()
            sink = ns.PacketSinkHelper("ns3::UdpSocketFactory", any_address).Install(nodes.Get(0))
            sink.Start(ns.Seconds(0.0))
        sources = [(1 + n + j, DATA_PORT, options.rate_bps) for j in range(m)]
        if options.telemetry_bps > 0:
            sources += [(1 + i, TELEMETRY_PORT, options.telemetry_bps) for i in range(n)]
        for node, port, rate in sources:
            onoff = ns.OnOffHelper(
                "ns3::UdpSocketFactory", ns.InetSocketAddress(bs, port).ConvertTo()
            )
            onoff.SetConstantRate(ns.DataRate(int(round(rate))), options.packet_bytes)
            app = onoff.Install(nodes.Get(node))
            onoff.AssignStreams(ns.NodeContainer(nodes.Get(node)), 20_000 + node)
            app.Start(ns.Seconds(settle))
            app.Stop(ns.Seconds(end))

        flow_helper = ns.FlowMonitorHelper()
        monitor = flow_helper.InstallAll()
        monitor.SetAttribute("DelayBinWidth", ns.DoubleValue(DELAY_BIN_S))
        classifier = ns.DynamicCast[ns.Ipv4FlowClassifier](flow_helper.GetClassifier())
        cppyy.gbl.uav_marl_netsim.CountControl(ROUTING_PORTS[options.routing])

        flow_source: dict[int, tuple[int, int]] = {}  # flow id -> (node, port)

        def counters() -> dict[int, tuple]:
            """(node, port) -> (rx, rx_bytes, delay_sum_s) of the data flows so far (what was
            sent comes from the schedule, :func:`offered_per_step`)."""
            out = {}
            for entry in monitor.GetFlowStats():
                flow = int(entry.first)
                if flow not in flow_source:
                    five = classifier.FindFlow(entry.first)
                    flow_source[flow] = (
                        node_of.get(str(five.sourceAddress), -1),
                        int(five.destinationPort),
                    )
                source = flow_source[flow]
                if source[1] in (DATA_PORT, TELEMETRY_PORT):
                    stats = entry.second
                    out[source] = (
                        int(stats.rxPackets),
                        int(stats.rxBytes),
                        float(stats.delaySum.GetSeconds()),
                    )
            return out

        def landmark_counts(now: dict) -> np.ndarray:
            """[m, 3] of the landmarks' flows (zeros before a flow's first packet)."""
            return np.array([now.get((1 + n + j, DATA_PORT), (0, 0, 0.0)) for j in range(m)])

        positions = []

        def record() -> None:
            if record_positions:
                positions.append([list(_xyz(mob.GetPosition())) for mob in mobility])

        previous_loss = None
        if matrix is not None:
            _set_losses(matrix, mobility, scenario.loss_db[0], None)
            previous_loss = scenario.loss_db[0]
        if settle > 0:
            ns.Simulator.Stop(ns.Seconds(settle))
            ns.Simulator.Run()
        record()
        last = landmark_counts(counters())
        step_counts = []
        for t in range(1, steps + 1):
            if matrix is not None:  # the state step t ends in, held through its segment
                _set_losses(matrix, mobility, scenario.loss_db[t], previous_loss)
                previous_loss = scenario.loss_db[t]
            ns.Simulator.Stop(ns.Seconds(settle + t * sps) - ns.Simulator.Now())
            ns.Simulator.Run()
            record()
            if t == steps:  # the packets still in flight when the traffic stops
                ns.Simulator.Stop(ns.Seconds(DRAIN_S))
                ns.Simulator.Run()
            now = landmark_counts(counters())
            step_counts.append(now - last)
            last = now
        sent = offered_per_step(options, steps)  # [T], each source's
        monitor.CheckForLostPackets()
        final = counters()
        histograms: list[dict[int, int]] = [{} for _ in range(m)]
        for entry in monitor.GetFlowStats():  # one pass: each landmark's data flows
            node, port = flow_source.get(int(entry.first), (-1, -1))
            if port == DATA_PORT and 1 + n <= node < 1 + n + m:
                histogram = histograms[node - 1 - n]
                delays = entry.second.delayHistogram
                for b in range(delays.GetNBins()):
                    count = int(delays.GetBinCount(b))
                    if count:
                        histogram[b] = histogram.get(b, 0) + count
        counts = landmark_counts(final)  # [m, 3]: rx, rx_bytes, delay_sum_s
        telemetry_rx = sum(final.get((1 + i, TELEMETRY_PORT), (0, 0, 0.0))[0] for i in range(n))
        per_step = np.stack(step_counts) if step_counts else np.zeros((0, m, 3))
        result = {
            "tx": [int(sent.sum())] * m,
            "rx": counts[:, 0].astype(int).tolist(),
            "rx_bytes": counts[:, 1].astype(int).tolist(),
            "delay_sum_s": counts[:, 2].tolist(),
            "delay_histogram": histograms,
            "step_tx": np.repeat(sent[:, None], m, axis=1).tolist(),
            "step_rx": per_step[..., 0].astype(int).tolist(),
            "step_delay_sum_s": per_step[..., 2].tolist(),
            "telemetry_tx": (
                n * int(offered_per_step(options, steps, options.telemetry_bps).sum())
                if options.telemetry_bps > 0
                else 0
            ),
            "telemetry_rx": int(telemetry_rx),
            "control_packets": int(cppyy.gbl.uav_marl_netsim.control_packets),
            "control_bytes": int(cppyy.gbl.uav_marl_netsim.control_bytes),
            "duration_s": steps * sps,
        }
        if record_positions:
            result["positions_m"] = positions
    except Exception as error:  # cppyy turns ns-3's C++ exceptions into Python ones
        raise NetsimError(f"ns-3 failed: {type(error).__name__}: {error}") from error
    finally:
        ns.Simulator.Destroy()
    result["wall_s"] = time.perf_counter() - started
    return result


def offered_per_step(
    options: NetsimOptions, steps: int, rate_bps: float | None = None
) -> np.ndarray:
    """The packets a constant-rate source offers in each env step, ``[steps]`` int: ns-3's
    OnOff application sends packet ``k >= 1`` at ``settle_s + k * interval`` (``interval`` =
    ``8 packet_bytes / rate``) while that is before the traffic's end. Counted from the
    schedule, not from a trace: a source with no route (OLSR, DSDV) fails the send before any
    trace sees the packet, and that packet is still one the landmark wanted delivered."""
    rate = options.rate_bps if rate_bps is None else rate_bps
    interval = round(8 * options.packet_bytes / rate * 1e9)  # ns, as ns-3 rounds a Time
    duration = round(steps * options.seconds_per_step * 1e9)
    k = np.arange(1, (duration - 1) // interval + 1, dtype=np.int64)  # k * interval < duration
    step = np.ceil(k * interval / (options.seconds_per_step * 1e9)).astype(int) - 1
    return np.bincount(step, minlength=steps)[:steps]


def _xyz(vector) -> tuple[float, float, float]:
    return float(vector.x), float(vector.y), float(vector.z)
