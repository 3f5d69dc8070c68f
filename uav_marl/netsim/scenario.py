"""One env episode as ns-3 is given it: nodes, their waypoints in metres, and the radio channel
matched to the env's link model.

Nodes, in ns-3's order (their IPv4 addresses ``10.1.0.1, 10.1.0.2, ...`` follow it): node 0 is
the BS (a ground node at the origin), nodes ``1..n`` the UAVs, nodes ``n+1..n+m`` the landmarks
(ground nodes at their places, each a traffic source the swarm serves).

The channel, matched to the env's link model (:mod:`uav_marl.envs.links`):

- ``unit_disc``: ns-3's ``RangePropagationLossModel`` at ``l_wave`` metres: every frame within
  the range arrives at the transmit power, none beyond (so the range is exactly the env's, and
  802.11's MAC, its collisions and its backoffs decide the rest).
- ``sinr``: ns-3's ``LogDistancePropagationLossModel`` with the env's exponent, its Friis loss
  at the reference distance ``d0``, the env's transmit power and noise figure, and a receiver
  sensitivity at the env's SINR threshold over the noise: without interference a frame is
  received exactly within the env's range, and ns-3's own interference (every frame on the air,
  not the env's expected ``activity``) and carrier sensing apply. The env's ``carrier_sense``
  must be 1 (802.11 defers to what it can decode: the env's default); another value is refused.
- ``a2g``: a ``MatrixPropagationLossModel`` set at every step to the env's own path loss of
  each pair (free space between UAVs, Al-Hourani's air-to-ground loss between a UAV and a ground
  node, :meth:`~uav_marl.envs.links.AirToGround.ground_distance`), held through the step, and
  the sensitivity at the env's loss budget ``PL_max``. ``activity`` must be 0 (ns-3 simulates
  the interference itself).

Ground nodes (the BS and the landmarks) reach each other only through the swarm unless
``ground_links`` (the env counts a landmark as heard only through its nearest UAV).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from uav_marl.envs.dynamics import on_ground
from uav_marl.envs.graph import node_positions, pairwise_distance
from uav_marl.envs.links import AirToGround, LinkModel, Sinr, UnitDisc
from uav_marl.netsim.options import NetsimOptions

BLOCKED_LOSS_DB = 1000.0  # a pair that never links (ns-3's own "no signal" is -1000 dBm)

# The SNR (dB) at which ns-3's 802.11g (YANS, its default error model, a 4 dB preamble
# detection threshold) delivers half of 512-byte UDP packets over one hop, per OFDM rate
# (Mbit/s): measured by docs/netsim/decode_snr.py. An env whose link threshold is below the
# rate's figure links where ns-3 cannot decode, so its replay is refused.
DECODE_SNR_DB = {6: 4.0, 9: 4.0, 12: 4.0, 18: 5.0, 24: 7.7, 36: 11.1, 48: 15.1, 54: 16.4}


@dataclass
class Channel:
    """The radio channel of a replay (module docstring).

    ``kind``: ``range`` | ``log_distance`` | ``matrix``; ``max_range_m`` (range);
    ``exponent``, ``reference_loss_db``, ``reference_distance_m`` (log_distance);
    ``tx_power_dbm``, ``noise_figure_db``; ``rx_sensitivity_dbm`` (None: ns-3's default,
    -101 dBm); ``frequency_hz``, the env's carrier for the Friis reference loss."""

    kind: str
    tx_power_dbm: float
    noise_figure_db: float
    frequency_hz: float
    rx_sensitivity_dbm: float | None = None
    max_range_m: float | None = None
    exponent: float | None = None
    reference_loss_db: float | None = None
    reference_distance_m: float | None = None


@dataclass
class Scenario:
    """One episode for ns-3.

    ``waypoints_m [T+1, N, 3]``: every node's position (metres, altitude last, 0 on the ground)
    at each env step, ``N = 1 + n + m`` in the module's node order (the BS and the landmarks do
    not move); ``loss_db [T+1, N, N]`` (``matrix`` channel only): each pair's path loss at each
    step; ``blocked [N, N]``: pairs that never link (ground pairs unless ``ground_links``);
    ``n_uavs``, ``n_landmarks``; ``channel``: :class:`Channel`."""

    waypoints_m: np.ndarray
    blocked: np.ndarray
    n_uavs: int
    n_landmarks: int
    channel: Channel
    loss_db: np.ndarray | None = None

    @property
    def steps(self) -> int:
        return self.waypoints_m.shape[0] - 1

    @property
    def n_nodes(self) -> int:
        return self.waypoints_m.shape[1]


def friis_reference_loss_db(link: LinkModel) -> float:
    """Friis' free-space loss at the link model's reference distance ``d0``, dB."""
    wavelength = 299_792_458.0 / link.frequency_hz
    return 20.0 * math.log10(4.0 * math.pi * link.reference_distance_m / wavelength)


def path_loss_db(link: LinkModel, distance: torch.Tensor) -> torch.Tensor:
    """The log-distance loss of the link model at ``distance`` (env units, any shape), dB:
    ``PL(d0) + 10 alpha log10(max(d, d0) / d0)``; under ``a2g`` pass the free-space equivalent
    distance (:meth:`~uav_marl.envs.links.AirToGround.ground_distance`)."""
    d0 = link.reference_distance_m / link.metres_per_unit
    ratio = distance.clamp(min=d0) / d0
    return friis_reference_loss_db(link) + 10.0 * link.path_loss_exponent * torch.log10(ratio)


def channel_of(link: LinkModel, wifi_rate_mbps: int = 6) -> Channel:
    """The ns-3 channel matched to ``link`` (module docstring) for frames sent at
    ``wifi_rate_mbps``, or a ``ValueError`` naming what is not matched."""
    common = dict(
        tx_power_dbm=link.tx_power_dbm,
        noise_figure_db=link.noise_figure_db,
        frequency_hz=link.frequency_hz,
    )
    if isinstance(link, UnitDisc):
        return Channel("range", max_range_m=link.range * link.metres_per_unit, **common)
    if not isinstance(link, Sinr):
        raise ValueError(
            f"env.link.name={link.name!r} has no ns-3 channel matched to it "
            "(unit_disc, sinr and a2g do)"
        )
    sensitivity = link.noise_dbm + link.threshold_db  # the power a frame has at the range
    decodes = DECODE_SNR_DB[wifi_rate_mbps]
    if link.threshold_db < decodes:
        shorter = link.range * 10 ** (
            (link.threshold_db - decodes) / (10 * link.path_loss_exponent)
        )
        raise ValueError(
            f"the env's link threshold ({link.threshold_db:.1f} dB over the noise at its range of "
            f"{link.range * link.metres_per_unit:.0f} m) is below what ns-3's 802.11g decodes at "
            f"wifi_rate_mbps={wifi_rate_mbps} ({decodes} dB): ns-3's range would be "
            f"{shorter * link.metres_per_unit:.0f} m. Raise env.link.tx_power_dbm or "
            "env.link.threshold_db, or lower env.link.metres_per_unit or wifi_rate_mbps"
        )
    if isinstance(link, AirToGround):
        if link.activity != 0:
            raise ValueError(
                f"env.link.activity={link.activity} is the env's expected interference; "
                "ns-3 simulates every frame's: replay a2g with env.link.activity=0"
            )
        return Channel("matrix", rx_sensitivity_dbm=sensitivity, **common)
    if link.carrier_sense != 1:
        raise ValueError(
            f"env.link.carrier_sense={link.carrier_sense} is not matched in ns-3: 802.11 defers "
            "to every frame it can decode, which is the env's carrier_sense=1"
        )
    return Channel(
        "log_distance",
        rx_sensitivity_dbm=sensitivity,
        exponent=link.path_loss_exponent,
        reference_loss_db=friis_reference_loss_db(link),
        reference_distance_m=link.reference_distance_m,
        **common,
    )


def scenario_of(
    uav_position: torch.Tensor,
    landmark_position: torch.Tensor,
    link: LinkModel,
    options: NetsimOptions,
) -> Scenario:
    """The scenario of one episode.

    Args:
        uav_position: ``[T+1, n, D]``, env units (``D = 2`` in the plane, 3 in the air): the
            UAVs at the reset and after each step.
        landmark_position: ``[m, 2]`` (on the ground).
        link: the env's link model; options: the replay's (``ground_links``).
    """
    if uav_position.dim() != 3 or uav_position.shape[-1] not in (2, 3):
        raise ValueError(f"uav_position must be [T+1, n, 2 or 3], got {list(uav_position.shape)}")
    if landmark_position.dim() != 2 or landmark_position.shape[-1] != 2:
        raise ValueError(f"landmark_position must be [m, 2], got {list(landmark_position.shape)}")
    channel = channel_of(link, options.wifi_rate_mbps)
    steps1, n, dims = uav_position.shape
    m = landmark_position.shape[0]
    uav = uav_position.double()
    ground = on_ground(landmark_position.double(), dims).expand(steps1, m, dims)
    nodes = torch.cat([node_positions(uav), ground], dim=1)  # [T+1, N, D]
    xyz = torch.nn.functional.pad(nodes, (0, 3 - dims)) * link.metres_per_unit
    is_ground = torch.ones(1 + n + m, dtype=torch.bool)
    is_ground[1 : 1 + n] = False
    blocked = torch.zeros(1 + n + m, 1 + n + m, dtype=torch.bool)
    if not options.ground_links:
        blocked = is_ground.unsqueeze(0) & is_ground.unsqueeze(1)
        blocked.fill_diagonal_(False)
    loss = None
    if channel.kind == "matrix":
        loss = matrix_loss_db(nodes, is_ground, link)
        loss = torch.where(blocked, torch.full_like(loss, BLOCKED_LOSS_DB), loss)
    return Scenario(
        waypoints_m=xyz.numpy(),
        blocked=blocked.numpy(),
        n_uavs=n,
        n_landmarks=m,
        channel=channel,
        loss_db=None if loss is None else loss.numpy(),
    )


def matrix_loss_db(nodes: torch.Tensor, is_ground: torch.Tensor, link: LinkModel) -> torch.Tensor:
    """Each pair's path loss under the env's link model, ``[*B, N, N]`` dB, from node
    positions ``[*B, N, D]`` and which nodes are on the ground ``[N]``: free space between two
    UAVs, the link's air-to-ground loss (its free-space equivalent distance) where one end is on
    the ground, and the same rule at the pair's height difference between ground nodes."""
    dist = pairwise_distance(nodes, nodes)
    if nodes.shape[-1] == 3:
        height = (nodes[..., 2].unsqueeze(-1) - nodes[..., 2].unsqueeze(-2)).abs()
    else:
        height = torch.zeros_like(dist)
    equivalent = dist
    if link.ground_aware:
        grounded = is_ground.unsqueeze(0) | is_ground.unsqueeze(1)
        equivalent = torch.where(grounded, link.ground_distance(dist, height), dist)
    return path_loss_db(link, equivalent)
