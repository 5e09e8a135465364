"""The aircraft: mass and inertia that turn accelerations into forces and moments.

An aircraft file is TOML::

    name = "BO 105"
    mass = 2200.0                            # [kg]
    Ixx = 1433.0                             # [kg m^2]
    Iyy = 4973.0
    Izz = 4099.0
    Ixz = 660.0                              # product of inertia [kg m^2]
    accelerometer_position = [0.5, 0.0, 0.2] # from the CG, body axes [m] (optional)

The same keys may sit in a ``[mass_properties]`` table, as in Padfield-style configuration files.
The built-in ``bo105`` is the BO 105 of Padfield [1], App. 4A.

References
----------
[1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., Blackwell, 2007, App. 4A.
"""

from __future__ import annotations

import tomllib
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from flightlog.errors import AircraftError

BUILTIN = {"bo105": "bo105_padfield.toml"}


@dataclass(frozen=True)
class Aircraft:
    """Mass properties of an aircraft, body axes (x forward, y right, z down).

    Parameters
    ----------
    name : str
        What the aircraft is.
    mass : float
        Mass. [kg]
    Ixx, Iyy, Izz : float
        Moments of inertia about the body axes through the CG. [kg m^2]
    Ixz : float
        Product of inertia, ``Ixz = integral of x z dm``. [kg m^2]
    accelerometer_position : tuple of float, optional
        Position of the accelerometer relative to the CG, body axes. [m]
    """

    name: str
    mass: float
    Ixx: float
    Iyy: float
    Izz: float
    Ixz: float = 0.0
    accelerometer_position: tuple[float, float, float] | None = field(default=None)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.mass) and self.mass > 0):
            raise AircraftError(f"aircraft {self.name!r}: mass must be positive, found {self.mass}")
        eigenvalues = np.linalg.eigvalsh(self.inertia_tensor)
        if not (np.all(np.isfinite(eigenvalues)) and eigenvalues.min() > 0):
            raise AircraftError(
                f"aircraft {self.name!r}: inertia tensor is not positive definite "
                f"(Ixx={self.Ixx}, Iyy={self.Iyy}, Izz={self.Izz}, Ixz={self.Ixz}; "
                f"eigenvalues {np.round(eigenvalues, 3).tolist()})"
            )

    @property
    def inertia_tensor(self) -> np.ndarray:
        """The body-axis inertia tensor J, symmetric about the x-z plane. [kg m^2]"""
        return np.array(
            [[self.Ixx, 0.0, -self.Ixz], [0.0, self.Iyy, 0.0], [-self.Ixz, 0.0, self.Izz]]
        )

    def to_dict(self) -> dict[str, Any]:
        """The aircraft as plain data (for the flight table's metadata)."""
        return asdict(self)


def load_aircraft(source: str | Path) -> Aircraft:
    """Load an aircraft from a TOML file, or a built-in by name (``bo105``).

    Raises
    ------
    AircraftError
        If the file is missing, malformed or not physical.
    """
    name = str(source)
    if name.lower() in BUILTIN:
        text = resources.files("flightlog.data").joinpath(BUILTIN[name.lower()]).read_text()
        return aircraft_from_dict(tomllib.loads(text), where=f"built-in aircraft {name!r}")
    path = Path(source)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise AircraftError(
            f"{path}: no such aircraft file (built-ins: {', '.join(BUILTIN)})"
        ) from exc
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise AircraftError(f"{path}: aircraft file is not valid TOML: {exc}") from exc
    return aircraft_from_dict(data, where=str(path))


def aircraft_from_dict(data: dict[str, Any], where: str = "aircraft") -> Aircraft:
    """Build an :class:`Aircraft` from parsed TOML (top level or ``[mass_properties]``)."""
    values = dict(data.get("mass_properties", data))
    required = ("mass", "Ixx", "Iyy", "Izz")
    missing = [key for key in required if key not in values]
    if missing:
        raise AircraftError(f"{where}: missing {', '.join(missing)} (needs {', '.join(required)})")
    try:
        numbers = {key: float(values[key]) for key in (*required, "Ixz") if key in values}
        position = values.get("accelerometer_position", data.get("accelerometer_position"))
        if position is not None:
            position = tuple(float(x) for x in position)
            if len(position) != 3:
                raise ValueError("accelerometer_position needs three numbers [x, y, z]")
    except (TypeError, ValueError) as exc:
        raise AircraftError(f"{where}: {exc}") from exc
    try:
        return Aircraft(
            name=str(data.get("name", where)), accelerometer_position=position, **numbers
        )
    except AircraftError as exc:
        raise AircraftError(f"{where}: {exc}") from exc
