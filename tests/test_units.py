"""Unit names to SI: every unit the readers promise, and the angle guard."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flightlog import UnitError
from flightlog.units import compatible, convert, parse_unit, to_si

# unit, SI unit, value of 1 unit in SI (from the definitions, not from pint)
CONVERSIONS = [
    ("s", "s", 1.0), ("ms", "s", 1e-3), ("us", "s", 1e-6), ("ns", "s", 1e-9),
    ("m/s", "m/s", 1.0), ("knot", "m/s", 1852.0 / 3600.0), ("ft/s", "m/s", 0.3048),
    ("km/h", "m/s", 1.0 / 3.6), ("rad", "rad", 1.0), ("deg", "rad", np.pi / 180),
    ("rad/s", "rad/s", 1.0), ("deg/s", "rad/s", np.pi / 180), ("m/s^2", "m/s^2", 1.0),
    ("ft/s^2", "m/s^2", 0.3048), ("g", "m/s^2", 9.80665), ("rad/s^2", "rad/s^2", 1.0),
    ("deg/s^2", "rad/s^2", np.pi / 180), ("N", "N", 1.0), ("lbf", "N", 4.4482216152605),
    ("N m", "N m", 1.0), ("kg", "kg", 1.0), ("percent", "1", 0.01),
]


@pytest.mark.parametrize(("unit", "si", "factor"), CONVERSIONS)
def test_to_si(unit, si, factor):
    values, name = to_si(np.array([0.0, 1.0, -2.5]), unit)
    assert name == si
    assert_allclose(values, np.array([0.0, 1.0, -2.5]) * factor, rtol=1e-12)


def test_percent_is_not_an_angle():
    assert not compatible(parse_unit("percent"), parse_unit("rad"))
    with pytest.raises(UnitError, match="one is an angle"):
        convert(np.ones(2), "percent", "rad")


@pytest.mark.parametrize(("source", "target", "message"), [
    ("furlong per fortnightly", "m/s", "unknown unit"),
    ("m/s", "rad/s", "does not convert"),
    ("deg", "m", "does not convert"),
])
def test_bad_units(source, target, message):
    with pytest.raises(UnitError, match=message):
        convert(np.ones(1), source, target)
