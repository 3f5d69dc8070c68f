"""Al-Hourani et al. (2014)'s air-to-ground channel against the paper's published figures:
the elevation angle of the largest footprint per environment (and that it does not move with
the maximum path loss), P_LoS in degrees, free-space loss, and names refused by name."""

import math

import pytest
import torch

from uav_marl.envs.air_to_ground import (
    ENVIRONMENTS,
    coverage_radius,
    environment,
    free_space_loss_db,
    los_probability,
    mean_path_loss_db,
    optimal_elevation_deg,
)

# Al-Hourani, Kandeepan and Lardner 2014, the optimal elevation angle per environment.
PUBLISHED_DEG = {"suburban": 20.34, "urban": 42.44, "dense_urban": 54.62, "highrise": 75.52}
F = 2e9  # 2 GHz, the paper's figures


@pytest.mark.parametrize("name", sorted(PUBLISHED_DEG))
def test_the_optimal_elevation_is_the_published_one(name):
    assert optimal_elevation_deg(ENVIRONMENTS[name]) == pytest.approx(PUBLISHED_DEG[name], abs=0.5)


@pytest.mark.parametrize("name", sorted(PUBLISHED_DEG))
def test_the_footprint_maximised_over_altitude_peaks_at_that_angle_whatever_the_budget(name):
    """R(h) from the path loss itself (bisection per altitude), maximised over a fine altitude
    grid: the angle atan(h* / R(h*)) is the published one at two maximum path losses 10 dB
    apart (the footprint grows ~3x), so it does not move with the budget."""
    env = ENVIRONMENTS[name]
    angles = []
    for max_loss in (100.0, 110.0):
        altitude = torch.logspace(0, 4.5, 20001, dtype=torch.float64)  # 1 m .. 31.6 km
        radius = coverage_radius(altitude, max_loss, F, env)
        best = int(radius.argmax())
        assert 0 < best < len(altitude) - 1, "the optimum lies inside the grid"
        angles.append(math.degrees(math.atan2(altitude[best], radius[best])))
        # The footprint's edge is at the budget: the loss there is max_loss.
        edge = mean_path_loss_db(radius[best], altitude[best], F, env)
        assert float(edge) == pytest.approx(max_loss, abs=1e-6)
    assert angles[0] == pytest.approx(PUBLISHED_DEG[name], abs=0.5)
    assert angles[1] == pytest.approx(PUBLISHED_DEG[name], abs=0.5)
    assert abs(angles[0] - angles[1]) < 0.1


def test_los_probability_rises_with_the_angle_lies_in_0_1_and_takes_degrees():
    theta = torch.linspace(0, 90, 901, dtype=torch.float64)
    for env in ENVIRONMENTS.values():
        p = los_probability(theta, env)
        assert bool(((p > 0) & (p < 1)).all())
        assert bool((p.diff() >= 0).all())  # rising (flat only where float64 rounds to 1)
        assert bool((p[:300].diff() > 0).all())  # strictly up to 30 degrees
    urban = ENVIRONMENTS["urban"]
    # At theta = a (degrees) the exponent is 0: P = 1 / (1 + a); an angle taken in radians
    # (45 degrees = 0.785) would give P(45 degrees) = 1 / (1 + 9.61 e^{1.41}) = 0.025.
    assert float(los_probability(torch.tensor(urban.a), urban)) == pytest.approx(1 / (1 + urban.a))
    at_45 = 1 / (1 + 9.61 * math.exp(-0.16 * (45 - 9.61)))
    assert float(los_probability(torch.tensor(45.0), urban)) == pytest.approx(at_45)
    assert at_45 == pytest.approx(0.968, abs=1e-3)


def test_the_path_loss_is_free_space_plus_the_mean_excess_of_each_kind_of_path():
    # FSPL at 1 km and 2 GHz: 20 log10(1) + 20 log10(2000) + 32.45 = 98.47 dB.
    assert float(free_space_loss_db(torch.tensor(1000.0), F)) == pytest.approx(98.47, abs=0.01)
    env = ENVIRONMENTS["dense_urban"]
    h, r = torch.tensor(300.0), torch.tensor(400.0)  # slant 500 m, elevation 36.87 degrees
    p = los_probability(torch.tensor(math.degrees(math.atan2(300, 400))), env)
    want = free_space_loss_db(torch.tensor(500.0), F) + env.eta_los * p + env.eta_nlos * (1 - p)
    assert float(mean_path_loss_db(r, h, F, env)) == pytest.approx(float(want))
    # Straight below, almost always line of sight: the excess is near eta_LoS.
    below = mean_path_loss_db(torch.tensor(0.0), h, F, env) - free_space_loss_db(h, F)
    assert float(below) == pytest.approx(env.eta_los, abs=0.05)


def test_a_budget_below_the_loss_straight_down_has_no_footprint():
    env = ENVIRONMENTS["urban"]
    radius = coverage_radius(torch.tensor([10.0, 1e5]), 100.0, F, env)
    assert float(radius[0]) > 0 and float(radius[1]) == 0.0  # 100 km up: out of budget


def test_an_unknown_environment_is_refused_by_name_with_the_known_ones():
    with pytest.raises(ValueError, match=r"environment must be one of \['dense_urban', 'highrise'"):
        environment("rural")
    assert environment("suburban") is ENVIRONMENTS["suburban"]
