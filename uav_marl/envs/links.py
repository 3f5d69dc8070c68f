"""Link models: which nodes of the swarm's network are linked, and how good each link is.

A link model maps the pairwise distances of the nodes ``[BS, u_1, ..., u_n]`` (the BS is
node 0; their positions beside them, for a model that sees elevation) to the adjacency
``[*B, N, N]`` (bool, symmetric, true diagonal) and to each link's quality: its SINR in dB
and its Shannon capacity in bit/s, ``[*B, N, N]`` each. Every
consumer (the connectivity term R_c, the separation term's preferred spacing, the scripted
relay's chain spacing, the routing metrics, the figures, both front doors) asks the env's
link model; none writes a distance rule itself. Three models, by name in :data:`LINK_MODELS`:

- ``unit_disc`` (the paper, the default): linked iff closer than ``l_wave``. Its link
  quality comes from the same radio budget as ``sinr``'s with no interference, so routing
  metrics mean the same under both.
- ``sinr``: log-distance path loss ``PL(d) = PL(d0) + 10 alpha log10(d / d0)`` (``PL(d0)``:
  Friis free space at the reference distance ``d0``), a transmit power, a bandwidth, thermal
  noise ``-174 dBm/Hz + 10 log10(bandwidth) + noise figure``, and interference from the
  other nodes that transmit at the same time: each other node transmits with probability
  ``activity``, so the expected interference at a receiver is ``activity`` times the sum of
  the powers it receives from them. Under carrier sensing (CSMA, as IEEE 802.11 does; the
  default ``carrier_sense = 1``) only the nodes at least ``carrier_sense * range`` from the
  transmitter can transmit at the same time: those nearer hear it and defer, the hidden ones
  interfere. ``carrier_sense = 0`` is pure ALOHA: every other node may transmit, and a swarm
  stacked at the BS (1 m apart, at ``d0``) drowns every link near it. A link needs the SINR
  of both directions at or above a threshold; by default the threshold is derived so that
  **with no interference the range is exactly** ``l_wave``: the paper's geometry is the
  limiting case.
- ``a2g`` (:class:`AirToGround`, for ``env.dims=3``): free space between UAVs, Al-Hourani et
  al.'s air-to-ground loss between a UAV and the ground, every ground pair counted at the
  free-space distance of the same loss (docs/three_d.md).

The default radio budget and where each figure comes from:

- ``tx_power_dbm = 20``: 100 mW, the EIRP limit of the 2.4 GHz ISM band in Europe (ETSI EN
  300 328) and a common Wi-Fi transmit power.
- ``frequency_hz = 2.4e9``: the 2.4 GHz ISM band (IEEE 802.11b/g/n, most small UAV links).
- ``bandwidth_hz = 20e6``: one IEEE 802.11 channel.
- ``noise_figure_db = 7``: a typical receiver noise figure (Wi-Fi front ends: 5-10 dB).
- thermal noise density ``-174 dBm/Hz``: ``kT`` at 290 K.
- ``path_loss_exponent = 2.5``: 2 is free space (air-to-air links in clear line of sight);
  measured air-to-air and air-to-ground exponents lie between about 2 and 3.5 (Khawaja et
  al., IEEE Commun. Surveys & Tutorials 2019, "A survey of air-to-ground propagation channel
  modeling for unmanned aerial vehicles").
- ``metres_per_unit = 100``: one env unit is 100 m, so ``l_wave = 5`` is 500 m and the
  paper's ``limit = 13`` is 1.3 km.
- ``reference_distance_m = 1``: ``d0`` of the log-distance model; nodes closer than ``d0``
  receive what they would at ``d0`` (no near-field gain, no division by zero for UAVs
  stacked at the BS).

With these, the derived threshold is 6.5 dB (about what IEEE 802.11's lowest rates need)
and a link at the full range carries 48.7 Mbit/s.

Every function is batched over leading dimensions ``*B`` and written as tensor code: no
Python loop over environments or nodes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple

import torch

from uav_marl.checks import check_range
from uav_marl.envs import air_to_ground

SPEED_OF_LIGHT = 299_792_458.0  # m/s
THERMAL_NOISE_DBM_PER_HZ = -174.0  # kT at 290 K


class LinkQuality(NamedTuple):
    """Each link's quality, ``[*B, N, N]`` each (node 0 the BS).

    ``sinr_db``: the SINR of the worse of the link's two directions, in dB (computed for
    every pair, linked or not; ``+inf`` on the diagonal). ``capacity``: the Shannon capacity
    ``bandwidth log2(1 + SINR)`` in bit/s of every link, 0 between nodes that are not linked,
    ``+inf`` on the diagonal (a node is no bottleneck to itself).
    """

    sinr_db: torch.Tensor
    capacity: torch.Tensor


def _db(x: torch.Tensor) -> torch.Tensor:
    return 10.0 * torch.log10(x)


class LinkModel:
    """The radio budget every link model shares, and the interface the env's consumers ask.

    A subclass says which links exist (:meth:`adjacency`) and how good they are
    (:meth:`quality`), both from the pairwise node distances ``[*B, N, N]`` in env units; it
    has a :attr:`range`, the distance below which two nodes link when nothing interferes
    (what the relay spaces its chain by and what the separation term keeps).

    Args:
        l_wave: the env's radio range L_wave (> 0), in env units.
        tx_power_dbm: transmit power of every node, dBm, in [-30, 40].
        frequency_hz: carrier frequency, Hz, in [1e8, 1e11].
        bandwidth_hz: channel bandwidth, Hz, in [1e3, 1e10].
        noise_figure_db: receiver noise figure, dB, in [0, 30].
        path_loss_exponent: alpha of the log-distance model, in [1.5, 6].
        metres_per_unit: metres in one env unit (> 0).
        reference_distance_m: ``d0`` of the log-distance model, m (> 0); the range must be
            longer.
    """

    name = "base"

    def __init__(
        self,
        l_wave: float,
        *,
        tx_power_dbm: float = 20.0,
        frequency_hz: float = 2.4e9,
        bandwidth_hz: float = 20e6,
        noise_figure_db: float = 7.0,
        path_loss_exponent: float = 2.5,
        metres_per_unit: float = 100.0,
        reference_distance_m: float = 1.0,
    ):
        self.l_wave = check_range("l_wave", l_wave, 0, low_open=True)
        self.tx_power_dbm = check_range("link.tx_power_dbm", tx_power_dbm, -30, 40)
        self.frequency_hz = check_range(
            "link.frequency_hz", frequency_hz, 100_000_000, 100_000_000_000
        )
        self.bandwidth_hz = check_range("link.bandwidth_hz", bandwidth_hz, 1_000, 10_000_000_000)
        self.noise_figure_db = check_range("link.noise_figure_db", noise_figure_db, 0, 30)
        self.path_loss_exponent = check_range("link.path_loss_exponent", path_loss_exponent, 1.5, 6)
        self.metres_per_unit = check_range(
            "link.metres_per_unit", metres_per_unit, 0, low_open=True
        )
        self.reference_distance_m = check_range(
            "link.reference_distance_m", reference_distance_m, 0, low_open=True
        )
        self._d0 = self.reference_distance_m / self.metres_per_unit  # d0 in env units

    # ------------------------------------------------------------------ the radio budget
    @property
    def noise_dbm(self) -> float:
        """Thermal noise power over the channel plus the noise figure, dBm."""
        return (
            THERMAL_NOISE_DBM_PER_HZ + 10.0 * math.log10(self.bandwidth_hz) + self.noise_figure_db
        )

    @property
    def reference_snr_db(self) -> float:
        """SNR at the reference distance ``d0``: transmit power minus Friis' free-space loss
        ``20 log10(4 pi d0 f / c)`` minus the noise, dB."""
        friis = 20.0 * math.log10(
            4.0 * math.pi * self.reference_distance_m * self.frequency_hz / SPEED_OF_LIGHT
        )
        return self.tx_power_dbm - friis - self.noise_dbm

    def snr_db_at(self, distance: float) -> float:
        """SNR (no interference) at ``distance`` env units, dB."""
        d = max(distance, self._d0)
        return self.reference_snr_db - 10.0 * self.path_loss_exponent * math.log10(d / self._d0)

    def received_snr(self, node_dist: torch.Tensor) -> torch.Tensor:
        """Linear SNR of every pair with no interference (what each node receives from each
        other over the noise): ``[*B, N, N]`` from distances ``[*B, N, N]``, 0 on the diagonal
        (a node does not receive itself)."""
        reference = 10.0 ** (self.reference_snr_db / 10.0)
        ratio = node_dist.clamp(min=self._d0) / self._d0
        snr = reference * ratio.pow(-self.path_loss_exponent)
        eye = torch.eye(node_dist.shape[-1], dtype=torch.bool, device=node_dist.device)
        return snr.masked_fill(eye, 0.0)

    def capacity_of(self, sinr_db: torch.Tensor) -> torch.Tensor:
        """Shannon capacity ``bandwidth log2(1 + SINR)``, bit/s, of SINRs in dB."""
        return self.bandwidth_hz * torch.log2(1.0 + 10.0 ** (sinr_db / 10.0))

    def capacity_at(self, distance: torch.Tensor) -> torch.Tensor:
        """Capacity (bit/s) of a link of each length in ``distance`` (env units, any shape)
        with no interference, 0 at or beyond :attr:`range`: e.g. a ground node's access
        link to a UAV."""
        ratio = distance.clamp(min=self._d0) / self._d0
        snr_db = self.reference_snr_db - 10.0 * self.path_loss_exponent * torch.log10(ratio)
        return torch.where(distance < self.range, self.capacity_of(snr_db), 0.0)

    def _quality(self, sinr_lin: torch.Tensor, adj: torch.Tensor) -> LinkQuality:
        """Directional linear SINRs ``[*B, N, N]`` (``[i, j]``: received at ``j`` from ``i``)
        and the adjacency -> :class:`LinkQuality` of the worse direction."""
        worse = torch.minimum(sinr_lin, sinr_lin.transpose(-1, -2))
        eye = torch.eye(adj.shape[-1], dtype=torch.bool, device=adj.device)
        sinr_db = _db(worse).masked_fill(eye, math.inf)
        capacity = torch.where(adj, self.capacity_of(sinr_db), 0.0).masked_fill(eye, math.inf)
        return LinkQuality(sinr_db, capacity)

    # ------------------------------------------------------------------ the interface
    # Whether a pair's altitude matters (its ground pairs need the nodes' positions, not only
    # their distances): False for the models that see distances only.
    ground_aware = False

    @property
    def range(self) -> float:
        """The distance (env units) below which two nodes link when nothing interferes."""
        raise NotImplementedError

    def adjacency(self, node_dist: torch.Tensor, nodes: torch.Tensor | None = None) -> torch.Tensor:
        """``[*B, N, N]`` node distances -> bool adjacency (symmetric, true diagonal).

        ``nodes``: the nodes' positions ``[*B, N, D]`` (node 0 the BS, on the ground), which a
        :attr:`ground_aware` model needs for the elevation of its ground pairs; the others
        ignore it."""
        raise NotImplementedError

    def quality(
        self,
        node_dist: torch.Tensor,
        adj: torch.Tensor | None = None,
        nodes: torch.Tensor | None = None,
    ) -> LinkQuality:
        """``[*B, N, N]`` node distances (and their :meth:`adjacency`, if computed already;
        ``nodes`` as :meth:`adjacency` takes them) -> :class:`LinkQuality`."""
        raise NotImplementedError

    def ground_distance(self, distance: torch.Tensor, height: torch.Tensor) -> torch.Tensor:
        """The distance a ground node's link to a UAV counts as: the slant ``distance`` and
        the UAV's ``height`` above the node (env units, matching shapes) -> the same shape.
        The distance itself here; a :attr:`ground_aware` model returns the free-space
        distance of the same path loss, so that every distance rule of the env (a visit
        within ``visit_reach``, a link below :attr:`range`, :meth:`capacity_at`) applies to
        air-to-ground links unchanged."""
        return distance

    def visit_reach(self, visit_radius: float) -> float:
        """The :meth:`ground_distance` within which a UAV visits a landmark, for the env's
        ``visit_radius``: the radius itself here."""
        return visit_radius

    def best_altitude(self, visit_radius: float, z_min: float, z_max: float) -> float:
        """The altitude in ``[z_min, z_max]`` whose ground footprint (the landmarks a UAV
        visits) is widest: ``z_min`` where the footprint is a disc of the slant distance."""
        return z_min

    def chain_range(self, n_uavs: int, resolution: int = 2000, altitude: float = 0.0) -> float:
        """The spacing (env units) below which a straight chain of ``k`` UAVs from the BS
        keeps every one of its ``k`` links, for every ``k`` in ``1..n_uavs``: the spacing a
        relay chain can count on (:class:`~uav_marl.envs.heuristics.RelayPolicy`).
        :attr:`range` when nothing interferes (the unit disc, ``sinr`` at activity 0);
        under interference the chain's own nodes shorten it (``sinr`` at activity 0.5 with
        carrier sensing: half the range, where nodes two hops apart hear each other and
        defer); 0 when no chain holds at any spacing.

        The first failing spacing of ``resolution`` spacings ``range * i / resolution``,
        from the model's own :meth:`adjacency` (cached per ``n_uavs``). ``altitude`` (env
        units, >= 0): the chain flies at that height above the BS (the spacing is then the
        horizontal one; the BS's link to the first UAV is a slant one)."""
        check_range("n_uavs", n_uavs, 1, integer=True)
        check_range("altitude", altitude, 0)
        cache = self.__dict__.setdefault("_chain_ranges", {})
        key = (n_uavs, resolution) if altitude == 0 else (n_uavs, resolution, altitude)
        if key not in cache:
            spacing = torch.linspace(self.range / resolution, self.range, resolution)
            offsets = torch.arange(n_uavs + 1, dtype=spacing.dtype)  # the BS, then the chain
            line = spacing.view(-1, 1) * offsets  # [S, N] along one axis
            nodes = None
            if altitude == 0 and not self.ground_aware:
                node_dist = (line.unsqueeze(-1) - line.unsqueeze(-2)).abs()
            else:  # [S, N, 3]: the BS on the ground, the chain at the altitude
                height = torch.full_like(line, altitude)
                height[:, 0] = 0.0
                nodes = torch.stack([line, torch.zeros_like(line), height], dim=-1)
                node_dist = (nodes.unsqueeze(-2) - nodes.unsqueeze(-3)).norm(dim=-1)
            ok = torch.ones(resolution, dtype=torch.bool)
            for k in range(1, n_uavs + 1):  # chains of k UAVs: n_uavs calls, not per step
                sub = None if nodes is None else nodes[:, : k + 1]
                adj = self.adjacency(node_dist[:, : k + 1, : k + 1], sub)
                ok &= adj.diagonal(offset=1, dim1=-2, dim2=-1).all(-1)
            bad = (~ok).nonzero()
            first = None if len(bad) == 0 else int(bad[0, 0])
            cache[key] = (
                self.range if first in (None, resolution - 1)  # only the range itself fails
                else 0.0 if first == 0
                else float(spacing[first])
            )  # fmt: skip
        return cache[key]

    def config(self) -> dict:
        """The keyword arguments that rebuild this model with :func:`make_link` (its ``name``
        included, ``l_wave`` not)."""
        keys = (
            "tx_power_dbm",
            "frequency_hz",
            "bandwidth_hz",
            "noise_figure_db",
            "path_loss_exponent",
            "metres_per_unit",
            "reference_distance_m",
        )
        return {"name": self.name, **{k: getattr(self, k) for k in keys}}

    def __repr__(self) -> str:
        keys = ", ".join(f"{k}={v!r}" for k, v in self.config().items() if k != "name")
        return f"{type(self).__name__}(l_wave={self.l_wave!r}, {keys})"


class UnitDisc(LinkModel):
    """The paper's rule: two nodes are linked iff their distance is below ``l_wave``.

    The adjacency is ``node_dist < l_wave`` (and the diagonal), bit for bit what the env
    computed before link models existed; each link's quality is the radio budget's SNR at
    its length (no interference). Arguments: :class:`LinkModel`'s.
    """

    name = "unit_disc"

    @property
    def range(self) -> float:
        return self.l_wave

    def adjacency(self, node_dist: torch.Tensor, nodes: torch.Tensor | None = None) -> torch.Tensor:
        eye = torch.eye(node_dist.shape[-1], dtype=torch.bool, device=node_dist.device)
        return (node_dist < self.l_wave) | eye

    def quality(
        self,
        node_dist: torch.Tensor,
        adj: torch.Tensor | None = None,
        nodes: torch.Tensor | None = None,
    ) -> LinkQuality:
        adj = self.adjacency(node_dist) if adj is None else adj
        return self._quality(self.received_snr(node_dist), adj)


class Sinr(LinkModel):
    """Path loss with interference: linked iff the SINR of both directions reaches a
    threshold (see the module docstring).

    The expected interference at receiver ``j`` of a transmission from ``i`` is
    ``activity * sum_k P(k -> j)`` over the other nodes ``k`` (not ``i`` or ``j``); with
    ``carrier_sense > 0`` only over those at least ``carrier_sense * range`` away from ``i``.
    The adjacency is computed in the distance domain, ``d < range * (N / (N + I))^(1 /
    alpha)`` with ``N`` the noise and ``I`` the larger interference of the two directions,
    which is the SINR rule solved for the distance: with ``activity = 0`` it is exactly
    ``d < range``.

    Args:
        l_wave: the env's L_wave; with ``threshold_db=None`` the range without interference.
        activity: the probability that a node transmits at a given time, in [0, 1].
        carrier_sense: nodes closer than ``carrier_sense * range`` to a transmitter hear it
            and stay silent (CSMA); default 1 (they hear it where it could link to them);
            0: every other node may interfere (ALOHA). >= 0.
        threshold_db: the SINR a link needs, dB; None (the default) derives it from the
            budget so that the range without interference is ``l_wave``. In [-20, 60].
        **budget: the radio budget, :class:`LinkModel`'s keywords.
    """

    name = "sinr"

    def __init__(
        self,
        l_wave: float,
        *,
        activity: float = 0.1,
        carrier_sense: float = 1.0,
        threshold_db: float | None = None,
        **budget,
    ):
        super().__init__(l_wave, **budget)
        self.activity = check_range("link.activity", activity, 0, 1)
        self.carrier_sense = check_range("link.carrier_sense", carrier_sense, 0)
        if threshold_db is None:
            self.threshold_db = self.snr_db_at(self.l_wave)
            self._range = self.l_wave
        else:
            self.threshold_db = check_range("link.threshold_db", threshold_db, -20, 60)
            exponent = (self.reference_snr_db - self.threshold_db) / (10 * self.path_loss_exponent)
            self._range = self._d0 * 10.0**exponent
        self.derived_threshold = threshold_db is None
        if self._range <= self._d0:
            raise ValueError(
                f"the link range ({self._range * self.metres_per_unit:.3g} m) must be longer "
                f"than link.reference_distance_m ({self.reference_distance_m} m): raise "
                "link.tx_power_dbm or l_wave, or lower link.threshold_db"
            )

    @property
    def range(self) -> float:
        return self._range

    def interference(self, node_dist: torch.Tensor, snr: torch.Tensor) -> torch.Tensor:
        """Expected interference over the noise, ``[*B, N, N]``: entry ``[i, j]`` at receiver
        ``j`` while ``i`` transmits, from distances and :meth:`received_snr` ``snr``."""
        n_nodes = node_dist.shape[-1]
        eye = torch.eye(n_nodes, dtype=torch.bool, device=node_dist.device)
        # interferer[i, k]: k may transmit while i does (k is not i; hidden from i's sensing).
        interferer = (
            ~eye if self.carrier_sense == 0 else node_dist >= self.carrier_sense * self._range
        )
        interferer = interferer & ~eye
        # sum_k interferer[i, k] P(k -> j), less k = j (P(j -> j) = 0 on snr's diagonal).
        return self.activity * (interferer.to(snr.dtype) @ snr)

    def _snr_and_interference(
        self, node_dist: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """:meth:`received_snr` and :meth:`interference` (None with ``activity = 0``)."""
        snr = self.received_snr(node_dist)
        return snr, None if self.activity == 0 else self.interference(node_dist, snr)

    def _adjacency_from(
        self, node_dist: torch.Tensor, interference: torch.Tensor | None
    ) -> torch.Tensor:
        eye = torch.eye(node_dist.shape[-1], dtype=torch.bool, device=node_dist.device)
        if interference is None:
            reach = self._range
        else:
            worse = torch.maximum(interference, interference.transpose(-1, -2))
            reach = self._range * (1.0 + worse).pow(-1.0 / self.path_loss_exponent)
        return (node_dist.clamp(min=self._d0) < reach) | eye

    def adjacency(self, node_dist: torch.Tensor, nodes: torch.Tensor | None = None) -> torch.Tensor:
        if self.activity == 0:  # no interference: the SNRs are not needed
            return self._adjacency_from(node_dist, None)
        return self._adjacency_from(node_dist, self._snr_and_interference(node_dist)[1])

    def quality(
        self,
        node_dist: torch.Tensor,
        adj: torch.Tensor | None = None,
        nodes: torch.Tensor | None = None,
    ) -> LinkQuality:
        snr, interference = self._snr_and_interference(node_dist)  # once, for both
        adj = self._adjacency_from(node_dist, interference) if adj is None else adj
        sinr = snr if interference is None else snr / (1.0 + interference)
        return self._quality(sinr, adj)

    def config(self) -> dict:
        extra = {
            "activity": self.activity,
            "carrier_sense": self.carrier_sense,
            "threshold_db": None if self.derived_threshold else self.threshold_db,
        }
        return {**super().config(), **extra}


class AirToGround(Sinr):
    """Links in the air (``env.dims=3``): free-space path loss between UAVs, Al-Hourani et
    al.'s mean air-to-ground path loss (:mod:`uav_marl.envs.air_to_ground`) between a UAV and
    a ground node (the BS, node 0, and the landmarks), and with ``activity > 0`` ``sinr``'s
    expected interference on top (this is :class:`Sinr` over the pairs' free-space
    equivalent distances; ``activity = 0``, the default, has none).

    Every link needs its path loss at most one budget, ``PL_max``, derived as ``sinr``
    derives its threshold: **the UAV-UAV range in free space is exactly** ``l_wave``. A
    UAV-BS link has the same budget, so its slant range is ``l_wave`` shortened by the
    environment's mean excess loss at its elevation angle (``10^(-excess / 20)``: 0.89 of
    ``l_wave`` straight above the BS in urban, 0.1 of it on the horizon). Each ground pair
    is counted at its *free-space equivalent distance* ``d 10^(excess(theta) / 20)``
    (:meth:`ground_distance`), the distance whose free-space loss equals its air-to-ground
    loss, so every distance rule of the env applies to it as it is: linked below
    ``l_wave``, a landmark's access capacity (:meth:`capacity_at`), its visit.

    A UAV visits a landmark when their path loss is at most the visit budget, derived so
    that **at the optimal altitude the ground footprint's radius is exactly the env's**
    ``visit_radius`` (:meth:`visit_reach`): the optimal altitude is
    ``visit_radius tan(theta*)``, ``theta*`` Al-Hourani's optimal elevation of the
    environment (urban: 42.44 degrees, so 0.457 ``visit_radius``), where the footprint is
    widest; lower or higher, it is narrower (:meth:`best_altitude`).

    Args:
        l_wave: the env's L_wave: the UAV-UAV range.
        environment: one of :data:`~uav_marl.envs.air_to_ground.ENVIRONMENTS`
            (``suburban``, ``urban``, ``dense_urban``, ``highrise``).
        path_loss_exponent: 2 (free space, the only value: Al-Hourani's loss is free space
            plus the excess).
        activity, carrier_sense, threshold_db: :class:`Sinr`'s (default ``activity = 0``: no
            interference; ``threshold_db = None``: the budget derived from ``l_wave``).
        **budget: the rest of :class:`LinkModel`'s radio budget (``metres_per_unit`` makes
            the elevation's length scale irrelevant, but sets the loss's and the
            capacities' figures).
    """

    name = "a2g"
    ground_aware = True

    def __init__(
        self,
        l_wave: float,
        *,
        environment: str = "urban",
        path_loss_exponent=2.0,
        activity: float = 0.0,
        **budget,
    ):
        if path_loss_exponent != 2.0:
            raise ValueError(
                f"link.path_loss_exponent must be 2 under a2g (free space between UAVs, "
                f"Al-Hourani's free-space loss plus excess to the ground), got {path_loss_exponent}"
            )
        super().__init__(l_wave, path_loss_exponent=2.0, activity=activity, **budget)
        if environment not in air_to_ground.ENVIRONMENTS:
            raise ValueError(
                f"link.environment must be one of {sorted(air_to_ground.ENVIRONMENTS)} "
                f"(Al-Hourani et al.'s four), got {environment!r}"
            )
        self.environment = str(environment)
        self.channel = air_to_ground.ENVIRONMENTS[self.environment]
        self.optimal_elevation_deg = air_to_ground.optimal_elevation_deg(self.channel)
        theta = torch.tensor(self.optimal_elevation_deg, dtype=torch.float64)
        self._excess_at_optimum = float(air_to_ground.excess_loss_db(theta, self.channel))
        self._tan_optimum = math.tan(math.radians(self.optimal_elevation_deg))
        self._cos_optimum = math.cos(math.radians(self.optimal_elevation_deg))

    @property
    def max_path_loss_db(self) -> float:
        """``PL_max``: the loss a link may have, dB (the free-space loss over ``l_wave`` with
        the derived threshold)."""
        return self.tx_power_dbm - self.noise_dbm - self.threshold_db

    def ground_distance(self, distance: torch.Tensor, height: torch.Tensor) -> torch.Tensor:
        horizontal = (distance.square() - height.square()).clamp(min=0.0).sqrt()
        theta = air_to_ground.elevation_deg(horizontal, height.clamp(min=0.0))
        excess = air_to_ground.excess_loss_db(theta, self.channel)
        return distance.clamp(min=self._d0) * 10.0 ** (excess / 20.0)

    def visit_reach(self, visit_radius: float) -> float:
        return visit_radius / self._cos_optimum * 10.0 ** (self._excess_at_optimum / 20.0)

    def best_altitude(self, visit_radius: float, z_min: float, z_max: float) -> float:
        return min(max(visit_radius * self._tan_optimum, z_min), z_max)

    def _equivalent(self, node_dist: torch.Tensor, nodes: torch.Tensor | None) -> torch.Tensor:
        """``node_dist`` with the BS's row and column at their :meth:`ground_distance`."""
        if nodes is None:
            raise ValueError(
                "link 'a2g' needs the nodes' positions (nodes=[*B, N, D], node 0 the BS on the "
                "ground) to see each link's elevation, not only its distance"
            )
        ground_dist = node_dist[..., 0, :]  # [*B, N]
        if nodes.shape[-1] == 3:
            height = nodes[..., 2] - nodes[..., :1, 2]
        else:  # in the plane every UAV is on the ground
            height = torch.zeros_like(ground_dist)
        ground = self.ground_distance(ground_dist, height)
        bs = torch.arange(node_dist.shape[-1], device=node_dist.device) == 0
        equivalent = torch.where(bs.unsqueeze(-1), ground.unsqueeze(-2), node_dist)
        return torch.where(bs, ground.unsqueeze(-1), equivalent)

    def adjacency(self, node_dist: torch.Tensor, nodes: torch.Tensor | None = None) -> torch.Tensor:
        return super().adjacency(self._equivalent(node_dist, nodes))

    def quality(
        self,
        node_dist: torch.Tensor,
        adj: torch.Tensor | None = None,
        nodes: torch.Tensor | None = None,
    ) -> LinkQuality:
        return super().quality(self._equivalent(node_dist, nodes), adj)

    def config(self) -> dict:
        return {**super().config(), "environment": self.environment}


LINK_MODELS: dict[str, type[LinkModel]] = {"unit_disc": UnitDisc, "sinr": Sinr, "a2g": AirToGround}


def make_link(l_wave: float, link: str | Mapping | LinkModel | None = None) -> LinkModel:
    """A link model for an env of radio range ``l_wave``.

    Args:
        l_wave: the env's L_wave.
        link: a model (returned as is, if its ``l_wave`` matches), a name of
            :data:`LINK_MODELS`, or a mapping ``{"name": ..., **keywords}`` (a config's
            ``env.link``); None: ``unit_disc``.
    """
    if isinstance(link, LinkModel):
        if link.l_wave != l_wave:
            raise ValueError(f"the link model's l_wave ({link.l_wave}) is not the env's ({l_wave})")
        return link
    keys = (
        {"name": "unit_disc"}
        if link is None
        else {"name": link}
        if isinstance(link, str)
        else dict(link)
    )
    name = keys.pop("name", "unit_disc")
    if name not in LINK_MODELS:
        raise ValueError(f"link must be one of {sorted(LINK_MODELS)}, got {name!r}")
    try:
        return LINK_MODELS[name](l_wave, **keys)
    except TypeError as err:
        raise ValueError(f"link={name!r}: {err}") from None


__all__ = [
    "LINK_MODELS",
    "AirToGround",
    "LinkModel",
    "LinkQuality",
    "Sinr",
    "UnitDisc",
    "make_link",
]
