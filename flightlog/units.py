"""Units of recorded signals, converted to SI through pint.

Angles are a trap in pint: the radian is dimensionless there, so ``percent`` would convert to
``rad`` without complaint. Conversions here therefore also compare the power of the radian in
both units, so that a stick position in percent needs an explicit scale before it can become a
blade angle.

In flight-test recordings ``g`` means standard gravity, not the gram; it is read as ``g_0``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pint

from flightlog.errors import UnitError

UREG = pint.UnitRegistry()

_ALIASES = {"g": "g_0", "G": "g_0", "-": "dimensionless", "": "dimensionless"}

# Names for the SI unit of a dimension, where the base-unit form reads badly (kg m^2/s^2).
_PREFERRED = ("N", "N m", "Pa", "W")


@lru_cache(maxsize=256)
def parse_unit(text: str) -> pint.Unit:
    """Parse a unit name such as ``deg/s``, ``knot``, ``N m`` or ``g``.

    Raises
    ------
    UnitError
        If pint does not know the unit.
    """
    name = _ALIASES.get(text.strip(), text.strip())
    try:
        return UREG.parse_units(name)
    except (pint.errors.UndefinedUnitError, pint.errors.DefinitionSyntaxError, ValueError,
            AttributeError, TypeError) as exc:
        raise UnitError(f"unknown unit {text!r}") from exc


def _radian_power(unit: pint.Unit) -> float:
    return dict(UREG.Quantity(1.0, unit).to_base_units().unit_items()).get("radian", 0.0)


def compatible(source: pint.Unit, target: pint.Unit) -> bool:
    """Whether ``source`` converts to ``target``, angles counted as a dimension of their own."""
    return source.dimensionality == target.dimensionality and np.isclose(
        _radian_power(source), _radian_power(target)
    )


def si_unit_of(unit: pint.Unit) -> str:
    """The SI unit a value in ``unit`` is stored in, as a short name (``rad/s``, ``N m``)."""
    for name in _PREFERRED:
        if compatible(unit, parse_unit(name)):
            return name
    base = UREG.Quantity(1.0, unit).to_base_units().units
    text = f"{base:~}".replace(" ** ", "^").replace(" * ", " ").replace(" / ", "/")
    return text or "1"


def convert(values: np.ndarray, source: str | pint.Unit, target: str | pint.Unit) -> np.ndarray:
    """Convert ``values`` from ``source`` to ``target`` units.

    Raises
    ------
    UnitError
        If the units are unknown or of different dimensions (angles included).
    """
    source_unit = parse_unit(source) if isinstance(source, str) else source
    target_unit = parse_unit(target) if isinstance(target, str) else target
    if not compatible(source_unit, target_unit):
        if source_unit.dimensionality == target_unit.dimensionality:
            why = ("one is an angle and the other is not; "
                   "a scale such as '0.1 deg/percent' bridges them")
        else:
            why = f"{source_unit.dimensionality} is not {target_unit.dimensionality}"
        raise UnitError(f"unit {source!s} does not convert to {target!s} ({why})")
    array = np.asarray(values, dtype=np.float64)
    if source_unit == target_unit:
        return array
    return UREG.Quantity(array, source_unit).to(target_unit).magnitude


def to_si(values: np.ndarray, source: str | pint.Unit) -> tuple[np.ndarray, str]:
    """Convert ``values`` in ``source`` units to SI; return the values and the SI unit name."""
    source_unit = parse_unit(source) if isinstance(source, str) else source
    target = si_unit_of(source_unit)
    return convert(values, source_unit, _si_parse(target)), target


def _si_parse(name: str) -> pint.Unit:
    return parse_unit("dimensionless" if name == "1" else name)


def derivative_unit(output_unit: str, normalizer: str, input_unit: str) -> str:
    """SI unit of d(output / normalizer) / d(input), radians dropped (``1/s``, ``m/s^2``)."""
    quantity = UREG.Quantity(1.0, parse_unit(output_unit) / parse_unit(normalizer)
                             / parse_unit(input_unit)).to_base_units()
    powers = {UREG.get_symbol(n): p for n, p in quantity.unit_items() if n != "radian"}

    def product(items):
        return " ".join(n if abs(p) == 1 else f"{n}^{abs(p):g}" for n, p in items)

    numerator = product((n, p) for n, p in powers.items() if p > 0) or "1"
    below = [(n, p) for n, p in powers.items() if p < 0]
    if not below:
        return numerator
    denominator = product(below)
    return f"{numerator}/({denominator})" if len(below) > 1 else f"{numerator}/{denominator}"
