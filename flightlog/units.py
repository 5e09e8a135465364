"""Units of recorded signals, converted to SI through pint (the common ones without it).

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

import math
import re
from fractions import Fraction
from functools import cache, lru_cache
from typing import TYPE_CHECKING

import numpy as np

from flightlog.errors import UnitError

if TYPE_CHECKING:
    import pint

#: Units most recordings are in, each with the SI unit it is stored in and its factor to that
#: unit. Conversions between them need no pint, whose import is some 0.3 s of a command's
#: start; every other unit, a scale or an offset goes through pint. ``tests/test_units.py``
#: checks each entry against pint.
COMMON_SI: dict[str, tuple[str, Fraction]] = {
    "1": ("1", Fraction(1)), "dimensionless": ("1", Fraction(1)), "-": ("1", Fraction(1)),
    "s": ("s", Fraction(1)), "ms": ("s", Fraction(1, 10**3)), "us": ("s", Fraction(1, 10**6)),
    "ns": ("s", Fraction(1, 10**9)),
    "m": ("m", Fraction(1)), "ft": ("m", Fraction("0.3048")),
    "m/s": ("m/s", Fraction(1)), "knot": ("m/s", Fraction(1852, 3600)),
    "ft/s": ("m/s", Fraction("0.3048")),
    "m/s^2": ("m/s^2", Fraction(1)), "g": ("m/s^2", Fraction("9.80665")),
    "rad": ("rad", Fraction(1)), "deg": ("rad", Fraction(math.pi / 180)),
    "rad/s": ("rad/s", Fraction(1)), "deg/s": ("rad/s", Fraction(math.pi / 180)),
    "rad/s^2": ("rad/s^2", Fraction(1)), "deg/s^2": ("rad/s^2", Fraction(math.pi / 180)),
    "kg": ("kg", Fraction(1)), "N": ("N", Fraction(1)), "N m": ("N m", Fraction(1)),
    "Pa": ("Pa", Fraction(1)), "hPa": ("Pa", Fraction(100)), "K": ("K", Fraction(1)),
}


def common_factor(source: str, target: str | None = None) -> tuple[float, str] | None:
    """The factor from ``source`` to ``target`` (default: the SI unit) and the target's name,
    when both are in :data:`COMMON_SI` and share an SI unit; None when pint has to decide."""
    found = COMMON_SI.get(source.strip())
    if found is None:
        return None
    target = found[0] if target is None else target.strip()
    wanted = COMMON_SI.get(target)
    if wanted is None or found[0] != wanted[0]:
        return None
    return float(found[1] / wanted[1]), target


def check_unit(text: str) -> None:
    """Raise :class:`UnitError` unless ``text`` is a unit (a common one without loading pint)."""
    if text.strip() not in COMMON_SI:
        parse_unit(text)


@cache
def registry() -> pint.UnitRegistry:
    """pint's unit registry, built the first time a unit outside :data:`COMMON_SI` is met."""
    import pint

    try:  # the parsed definitions cached on disk (pint's cache folder): 0.02 s, not 0.25 s
        return pint.UnitRegistry(cache_folder=":auto:")
    except OSError:  # no cache folder to write: parse them every time
        return pint.UnitRegistry()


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
    from pint.errors import DefinitionSyntaxError, UndefinedUnitError

    try:
        return registry().parse_units(name)
    except (UndefinedUnitError, DefinitionSyntaxError, ValueError, AttributeError,
            TypeError) as exc:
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
    return dict(registry().Quantity(1.0, unit).to_base_units().unit_items()).get("radian", 0.0)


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
    base = registry().Quantity(1.0, unit).to_base_units().units
    text = f"{base:~}".replace(" ** ", "^").replace(" * ", " ").replace(" / ", "/")
    return text or "1"


def convert(values: np.ndarray, source: str | pint.Unit, target: str | pint.Unit) -> np.ndarray:
    """Convert ``values`` from ``source`` to ``target`` units.

    Raises
    ------
    UnitError
        If the units are unknown or of different dimensions (angles included).
    """
    quick = common_factor(source, target) if isinstance(source, str) and isinstance(
        target, str) else None
    if quick is not None:
        return _times(np.asarray(values, dtype=np.float64), quick[0])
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
    return registry().Quantity(array, source_unit).to(target_unit).magnitude


def to_si(values: np.ndarray, source: str | pint.Unit) -> tuple[np.ndarray, str]:
    """Convert ``values`` in ``source`` units to SI; return the values and the SI unit name."""
    quick = common_factor(source) if isinstance(source, str) else None
    if quick is not None:
        return _times(np.asarray(values, dtype=np.float64), quick[0]), quick[1]
    source_unit = parse_unit(source) if isinstance(source, str) else source
    target = si_unit_of(source_unit)
    return convert(values, source_unit, _si_parse(target)), target


def scaled_to_si(raw: np.ndarray, unit: str, scale: float | str = 1.0,
                 offset: float | str = 0.0, target: str | None = None) -> tuple[np.ndarray, str]:
    """``raw * scale + offset`` in ``unit``, converted to ``target`` (default SI); the values and
    the target's name.

    ``scale`` and ``offset`` are numbers or texts with units (``"0.1 deg/percent"``, ``"-3 deg"``;
    a number's offset is in ``unit`` times the scale's unit).

    Raises
    ------
    UnitError
        If a unit is unknown, a scale or offset does not parse or does not add up, or the result
        does not convert to ``target``.
    """
    values = np.asarray(raw, dtype=np.float64)
    plain = not isinstance(scale, str) and not isinstance(offset, str)
    quick = common_factor(unit, target) if plain else None
    if quick is not None:
        values = values * float(scale) if float(scale) != 1 else values
        values = values + float(offset) if float(offset) != 0 else values
        return _times(values, quick[0]), quick[1]
    from pint.errors import PintError

    try:
        scale_q = _quantity(scale)
        scaled_unit = parse_unit(unit) * scale_q.units
        if scale_q.magnitude != 1:
            values = values * scale_q.magnitude
        shift = _quantity(offset, default_unit=scaled_unit).to(scaled_unit).magnitude
        if shift != 0:
            values = values + shift
        target = target or si_unit_of(scaled_unit)
        return convert(values, scaled_unit, "dimensionless" if target == "1" else target), target
    except PintError as exc:  # a scale or offset that does not parse or does not add up
        raise UnitError(str(exc)) from exc


def _quantity(value: float | str, default_unit: pint.Unit | None = None) -> pint.Quantity:
    if isinstance(value, str):
        return registry().Quantity(value)
    return registry().Quantity(float(value), default_unit or "dimensionless")


def _times(values: np.ndarray, factor: float) -> np.ndarray:
    return values if factor == 1 else values * factor


def _si_parse(name: str) -> pint.Unit:
    return parse_unit("dimensionless" if name == "1" else name)


@lru_cache(maxsize=1024)
def derivative_unit(output_unit: str, normalizer: str, input_unit: str) -> str:
    """SI unit of d(output / normalizer) / d(input), radians dropped (``1/s``, ``m/s^2``, and
    ``N m`` for a moment per radian rather than ``kg m^2/s^2``)."""
    quantity = registry().Quantity(1.0, parse_unit(output_unit) / parse_unit(normalizer)
                                   / parse_unit(input_unit)).to_base_units()
    for name in _PREFERRED:
        if quantity.dimensionality == parse_unit(name).dimensionality:
            return name
    powers = {registry().get_symbol(n): p for n, p in quantity.unit_items() if n != "radian"}

    def product(items):
        return " ".join(n if abs(p) == 1 else f"{n}^{abs(p):g}" for n, p in items)

    numerator = product((n, p) for n, p in powers.items() if p > 0) or "1"
    below = [(n, p) for n, p in powers.items() if p < 0]
    if not below:
        return numerator
    denominator = product(below)
    return f"{numerator}/({denominator})" if len(below) > 1 else f"{numerator}/{denominator}"
