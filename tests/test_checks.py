"""check_range: the one range check every constructor and entry point uses."""

import math

import pytest

from uav_marl.checks import check_range


@pytest.mark.parametrize(
    ("args", "kwargs", "message"),
    [
        (("l_wave", 0.0, 0), {"low_open": True}, "l_wave must be > 0, got 0.0"),
        (("bs_radius", -1, 0), {}, "bs_radius must be >= 0, got -1"),
        (
            ("velocity_decay", 1.5, 0, 1),
            {"low_open": True},
            "velocity_decay must be in (0, 1], got 1.5",
        ),
        (
            ("velocity_decay", 0, 0, 1),
            {"low_open": True},
            "velocity_decay must be in (0, 1], got 0",
        ),
        (
            ("beta", 1.0, 0, 1),
            {"low_open": True, "high_open": True},
            "beta must be in (0, 1), got 1.0",
        ),
        (("w_base", math.nan), {}, "w_base must be a finite number, got nan"),
        (("w_base", math.inf, 0), {}, "w_base must be a finite number >= 0, got inf"),
        (("w_base", "abc"), {}, "w_base must be a finite number, got 'abc'"),
        (("n_uavs", 0, 1), {"integer": True}, "n_uavs must be an integer >= 1, got 0"),
        (("n_uavs", 2.0, 1), {"integer": True}, "n_uavs must be an integer >= 1, got 2.0"),
        (("n_uavs", True, 1), {"integer": True}, "n_uavs must be an integer >= 1, got True"),
        (("lr", True, 0), {"low_open": True}, "lr must be a finite number > 0, got True"),
        (("x", 5, None, 3), {}, "x must be <= 3, got 5"),
    ],
)
def test_a_value_out_of_range_is_named_with_its_range(args, kwargs, message):
    with pytest.raises(ValueError) as err:
        check_range(*args, **kwargs)
    assert str(err.value) == message


def test_values_in_range_come_back_as_floats_or_integers():
    assert check_range("l_wave", 5, 0, low_open=True) == 5.0
    assert isinstance(check_range("l_wave", 5, 0, low_open=True), float)
    assert check_range("velocity_decay", 1, 0, 1, low_open=True) == 1.0  # closed at 1
    assert check_range("n_uavs", 40, 1, integer=True) == 40
    assert check_range("w_separation", -3.5) == -3.5  # no bounds: any finite number
