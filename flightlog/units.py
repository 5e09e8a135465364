"""Units of recorded signals, converted to SI through pint.

Angles are a trap in pint: the radian is dimensionless there, so ``percent`` would convert to
``rad`` without complaint. Conversions here therefore also compare the power of the radian in
both units, so that a stick position in percent needs an explicit scale before it can become a
blade angle.

In flight-test recordings ``g`` means standard gravity, not the gram; it is read as ``g_0``.

Exports of flight-test tools write units in capitals (FVSysID's ``M/S**2``, ``DEG/S2``) and in
the airspeed's own words (``KTAS``, ``KIAS``). In capitals pint reads ``S`` as the siemens, ``M``
as the molar and ``PA`` as the petaampere, so a unit without a lower-case letter is read word by
word through :data:`EXPORT_SPELLINGS` only, a trailing digit as a power (``S2`` is s^2), and a
word in capitals that is not there is unknown (``MS`` would be pint's megasiemens); a mixed-case
unit pint does not know (``Kg/m3``) is tried the same way.
"""

from __future__ import annotations

import re
from functools import lru_cache

import numpy as np
import pint

from flightlog.errors import UnitError

try:  # the parsed definitions cached on disk (pint's cache folder): 0.02 s, not 0.25 s, to build
    UREG = pint.UnitRegistry(cache_folder=":auto:")
except OSError:  # no cache folder to write: parse them every time
    UREG = pint.UnitRegistry()

_ALIASES = {"g": "g_0", "G": "g_0", "-": "dimensionless", "": "dimensionless"}

# Words of exported units, by their spelling in capitals. Airspeeds true, indicated, calibrated
# and equivalent are all knots. Left out where capitals are ambiguous: NM (newton metre or
# nautical mile), KN (kilonewton or knot), MS (millisecond or m/s), H (hour or henry).
EXPORT_SPELLINGS = {
    "S": "s", "SEC": "s", "MIN": "min", "HZ": "Hz", "RPM": "rpm",
    "M": "m", "KM": "km", "CM": "cm", "MM": "mm", "FT": "ft", "IN": "inch", "NMI": "nmi",
    "DEG": "deg", "°": "deg", "RAD": "rad",
    "KT": "knot", "KTS": "knot", "KNOT": "knot", "KNOTS": "knot", "KTAS": "knot",
    "KIAS": "knot", "KCAS": "knot", "KEAS": "knot", "MPH": "mph", "FPM": "ft/min",
    "FPS": "ft/s", "KG": "kg", "LB": "lb", "LBS": "lb", "LBF": "lbf", "N": "N",
    "PA": "Pa", "HPA": "hPa", "KPA": "kPa", "MBAR": "mbar", "K": "K", "°K": "K", "G": "g_0",
    "PCT": "percent", "PERCENT": "percent", "W": "W", "V": "V", "A": "A", "J": "J",
}
_WORD = re.compile(r"(°?[A-Za-z]+|°)(\d*)")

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
    capitals = not any(c.islower() for c in name)
    try:
        return _pint_unit(_export_words(name, strict=True) if capitals else name)
    except UnitError:
        if capitals or _export_words(name) == name:
            raise UnitError(f"unknown unit {text!r}") from None
    try:
        return _pint_unit(_export_words(name))
    except UnitError:
        raise UnitError(f"unknown unit {text!r}") from None


def _pint_unit(name: str) -> pint.Unit:
    try:
        return UREG.parse_units(name)
    except (pint.errors.UndefinedUnitError, pint.errors.DefinitionSyntaxError, ValueError,
            AttributeError, TypeError) as exc:
        raise UnitError(f"unknown unit {name!r}") from exc


def _export_words(text: str, strict: bool = False) -> str:
    """``text`` with each word of :data:`EXPORT_SPELLINGS` in pint's spelling (``DEG/S2`` is
    ``deg/s**2``); other words as they are, or (``strict``) a :class:`UnitError`."""
    def word(match: re.Match) -> str:
        spelled = EXPORT_SPELLINGS.get(match.group(1).upper())
        if spelled is None and strict:
            raise UnitError(f"unknown unit word {match.group(1)!r}")
        if spelled is None:
            return match.group(0)
        power = match.group(2)
        return f"({spelled})**{power}" if power else f"({spelled})"

    return _WORD.sub(word, text)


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
