"""Unit names to SI: every unit the readers promise, and the angle guard."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flightlog import UnitError
from flightlog.units import COMMON_SI, compatible, convert, parse_unit, registry, si_unit_of, to_si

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


@pytest.mark.parametrize("unit", sorted(COMMON_SI))
def test_the_units_converted_without_pint_convert_as_pint_does(unit):
    si, factor = COMMON_SI[unit]
    pint_unit = parse_unit(unit)
    assert si_unit_of(pint_unit) == si
    in_si = registry().Quantity(1.0, pint_unit).to(parse_unit(
        "dimensionless" if si == "1" else si)).magnitude
    assert float(factor) == pytest.approx(in_si, rel=1e-15, abs=0)
    values, name = to_si(np.array([1.0, -2.5]), unit)
    assert name == si and values.tolist() == [float(factor), -2.5 * float(factor)]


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
