"""The air-to-ground channel of Al-Hourani, Kandeepan and Lardner, "Optimal LAP Altitude for
Maximum Coverage", IEEE Wireless Communications Letters 3(6), 2014: a UAV at altitude ``h``
sees a ground node at horizontal distance ``r`` under the elevation angle
``theta = atan(h / r)`` (in **degrees**, as the model's constants are), in line of sight with
probability

    P_LoS(theta) = 1 / (1 + a exp(-b (theta - a)))

and with mean path loss (dB) the free-space loss over the slant distance ``d = sqrt(h^2 + r^2)``
plus the environment's mean excess loss of each kind of path:

    PL = 20 log10(4 pi f d / c) + eta_LoS P_LoS + eta_NLoS (1 - P_LoS).

``ENVIRONMENTS`` holds the paper's ``(a, b, eta_LoS, eta_NLoS)`` per environment. The ground
footprint at a maximum path loss, ``coverage_radius``, is largest at one elevation angle per
environment whatever the maximum (``optimal_elevation_deg``: 20.34, 42.44, 54.62 and 75.52
degrees for suburban, urban, dense urban and high-rise urban): with ``d = R / cos(theta)`` the
footprint is ``R = cos(theta) 10^((PL_max - FSPL_1 - excess(theta)) / 20)``, and the maximum
loss only scales it. Pure tensor functions, batched over any leading dims; the env's link model
``a2g`` (:class:`~uav_marl.envs.links.AirToGround`) is built on them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch

SPEED_OF_LIGHT = 299_792_458.0  # m/s


class Environment(NamedTuple):
    """Al-Hourani et al.'s constants of one environment: the S-curve's ``a`` and ``b`` of
    ``P_LoS`` (theta in degrees) and the mean excess losses (dB) of line-of-sight and
    non-line-of-sight paths."""

    a: float
    b: float
    eta_los: float
    eta_nlos: float


ENVIRONMENTS = {
    "suburban": Environment(4.88, 0.43, 0.1, 21.0),
    "urban": Environment(9.61, 0.16, 1.0, 20.0),
    "dense_urban": Environment(12.08, 0.11, 1.6, 23.0),
    "highrise": Environment(27.23, 0.08, 2.3, 34.0),
}


def environment(name: str) -> Environment:
    """The constants of ``name``, refused by name when it is not one of :data:`ENVIRONMENTS`."""
    if name not in ENVIRONMENTS:
        raise ValueError(f"environment must be one of {sorted(ENVIRONMENTS)}, got {name!r}")
    return ENVIRONMENTS[name]


def elevation_deg(horizontal: torch.Tensor, altitude: torch.Tensor) -> torch.Tensor:
    """The elevation angle (degrees, in [0, 90]) of a UAV at ``altitude`` seen from a ground
    node ``horizontal`` away (any matching shapes, the same length unit)."""
    return torch.rad2deg(torch.atan2(altitude, horizontal))


def los_probability(theta_deg: torch.Tensor, env: Environment) -> torch.Tensor:
    """``P_LoS`` at elevation ``theta_deg`` (degrees), in (0, 1), rising with the angle."""
    return 1.0 / (1.0 + env.a * torch.exp(-env.b * (theta_deg - env.a)))


def excess_loss_db(theta_deg: torch.Tensor, env: Environment) -> torch.Tensor:
    """The mean excess loss over free space (dB) at elevation ``theta_deg``:
    ``eta_LoS P_LoS + eta_NLoS (1 - P_LoS)``."""
    p = los_probability(theta_deg, env)
    return env.eta_los * p + env.eta_nlos * (1.0 - p)


def free_space_loss_db(distance_m: torch.Tensor, frequency_hz: float) -> torch.Tensor:
    """Free-space path loss (dB) over ``distance_m`` metres at ``frequency_hz``."""
    return 20.0 * torch.log10(4.0 * math.pi * frequency_hz * distance_m / SPEED_OF_LIGHT)


def mean_path_loss_db(
    horizontal_m: torch.Tensor, altitude_m: torch.Tensor, frequency_hz: float, env: Environment
) -> torch.Tensor:
    """Al-Hourani's mean air-to-ground path loss (dB) of a UAV at ``altitude_m`` over a ground
    node ``horizontal_m`` away (metres, matching shapes), at ``frequency_hz``."""
    slant = torch.sqrt(horizontal_m**2 + altitude_m**2)
    theta = elevation_deg(horizontal_m, altitude_m)
    return free_space_loss_db(slant, frequency_hz) + excess_loss_db(theta, env)


def coverage_radius(
    altitude_m: torch.Tensor, max_path_loss_db: float, frequency_hz: float, env: Environment
) -> torch.Tensor:
    """The ground footprint (m) of a UAV at ``altitude_m`` ``[*A]``: the largest horizontal
    distance whose mean path loss is at most ``max_path_loss_db`` (0 where even the node
    below it is out of budget). Found per altitude on the elevation angle, where
    ``r = h / tan(theta)``: the loss falls as the angle rises, so the footprint's edge is the
    smallest angle in budget (bisection, 60 halvings)."""
    h = torch.as_tensor(altitude_m, dtype=torch.float64)
    low = torch.full_like(h, 1e-6)  # degrees: far away, the most loss
    high = torch.full_like(h, 90.0)  # straight below, the least loss

    def loss_at(theta):
        return free_space_loss_db(
            h / torch.sin(torch.deg2rad(theta)), frequency_hz
        ) + excess_loss_db(theta, env)

    in_budget = loss_at(high) <= max_path_loss_db
    for _ in range(60):
        mid = 0.5 * (low + high)
        ok = loss_at(mid) <= max_path_loss_db
        high = torch.where(ok, mid, high)
        low = torch.where(ok, low, mid)
    radius = h / torch.tan(torch.deg2rad(high))
    return torch.where(in_budget, radius, torch.zeros_like(radius))


def optimal_elevation_deg(env: Environment, resolution_deg: float = 1e-4) -> float:
    """The elevation angle (degrees) at which the footprint at any maximum path loss is
    largest: the maximiser of ``log cos(theta) - excess(theta) ln(10) / 20`` on a grid of
    ``resolution_deg``."""
    theta = torch.arange(resolution_deg, 90.0, resolution_deg, dtype=torch.float64)
    score = torch.log(torch.cos(torch.deg2rad(theta))) - excess_loss_db(theta, env) * (
        math.log(10.0) / 20.0
    )
    return float(theta[score.argmax()])


__all__ = [
    "ENVIRONMENTS",
    "Environment",
    "coverage_radius",
    "elevation_deg",
    "environment",
    "excess_loss_db",
    "free_space_loss_db",
    "los_probability",
    "mean_path_loss_db",
    "optimal_elevation_deg",
]
