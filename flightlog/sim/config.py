"""BO 105 configuration data loaded into frozen dataclasses.

The numbers come from ``flightlog/data/bo105_padfield.toml`` (Padfield App. 4A, as transcribed
in the HEROES toolbox). Positions are returned in body axes about the centre of gravity
(x forward, y right, z down).

References
----------
.. [1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., Blackwell, 2007, App. 4A.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace
from importlib import resources

import numpy as np

GRAVITY = 9.81  # [m/s^2], the value behind Padfield's Helisim matrices [1]
RHO_SEA_LEVEL = 1.225  # [kg/m^3]


@dataclass(frozen=True)
class RotorConfig:
    """Blade-element data of one rotor.

    Attributes are SI: radius [m], chord [m], twist [rad] (root to tip), lift_slope [1/rad],
    profile_drag [-], omega [rad/s], flap_inertia [kg m^2], flap_spring [N m/rad].
    """

    radius: float
    blades: int
    chord: float
    twist: float
    lift_slope: float
    profile_drag: float
    omega: float
    flap_inertia: float
    flap_spring: float

    @property
    def solidity(self) -> float:
        """Blade area over disc area, N_b c / (pi R). [-]"""
        return self.blades * self.chord / (np.pi * self.radius)

    @property
    def tip_speed(self) -> float:
        """Omega R. [m/s]"""
        return self.omega * self.radius

    @property
    def disc_area(self) -> float:
        """pi R^2. [m^2]"""
        return np.pi * self.radius**2

    def lock_number(self, rho: float = RHO_SEA_LEVEL) -> float:
        """gamma = rho c a R^4 / I_beta. [-] (Padfield [1] Sec. 3.2.1)"""
        if self.flap_inertia == 0.0:
            return 0.0
        return rho * self.chord * self.lift_slope * self.radius**4 / self.flap_inertia

    @property
    def flap_frequency_ratio_squared(self) -> float:
        """lambda_beta^2 = 1 + K_beta / (I_beta Omega^2) of the centre-spring blade. [-]"""
        if self.flap_inertia == 0.0:
            return 1.0
        return 1.0 + self.flap_spring / (self.flap_inertia * self.omega**2)


@dataclass(frozen=True)
class SurfaceConfig:
    """A lifting surface (tailplane or fin).

    Attributes: area [m^2], position (x, y, z) about the CG in body axes [m], incidence [rad],
    lift_slope [1/rad], cl_max [-].
    """

    area: float
    position: tuple[float, float, float]
    incidence: float
    lift_slope: float
    cl_max: float = 2.0


@dataclass(frozen=True)
class FuselageConfig:
    """Padfield's cubic fuselage fits at a reference speed and sea-level density.

    Coefficients are for 1, x, x^2, x^3 with x the incidence (X, Z, M) or sideslip (Y, N)
    [rad]; they give [N] or [N m] at ``reference_speed`` [m/s] and ``reference_density``.
    The data have no rolling-moment fit, so the fuselage adds no L. ``moment_scale``
    multiplies the M and N fits (1 = as transcribed; see docs/sim/helisim_comparison.md
    for why 1/4 matches Helisim better).
    """

    reference_speed: float
    reference_density: float
    X: tuple[float, ...]
    Y: tuple[float, ...]
    Z: tuple[float, ...]
    M: tuple[float, ...]
    N: tuple[float, ...]
    angle_limit: float = np.deg2rad(20.0)
    moment_scale: float = 1.0


@dataclass(frozen=True)
class Bo105Config:
    """Everything the level-1 model needs, about the CG in body axes.

    mass [kg]; inertia Ixx, Iyy, Izz, Ixz [kg m^2]; hub / tail rotor positions [m];
    shaft_tilt [rad] (negative = forward).
    """

    name: str
    mass: float
    Ixx: float
    Iyy: float
    Izz: float
    Ixz: float
    main_rotor: RotorConfig
    hub_position: tuple[float, float, float]
    shaft_tilt: float
    tail_rotor: RotorConfig
    tail_rotor_position: tuple[float, float, float]
    horizontal_tail: SurfaceConfig
    vertical_fin: SurfaceConfig
    fuselage: FuselageConfig

    def with_fuselage_moment_scale(self, scale: float) -> Bo105Config:
        """Copy with the fuselage M and N fits multiplied by ``scale``. [-]"""
        return replace(self, fuselage=replace(self.fuselage, moment_scale=scale))


def load_bo105() -> Bo105Config:
    """Load the BO 105 data shipped in ``flightlog/data/bo105_padfield.toml``.

    Longitudinal arms of the tail rotor and empennage are taken from the CG and heights above
    the CG; with that reading the tail-rotor entries of Padfield's Helisim control matrix
    (Y, L', N' per theta0tr) are reproduced within 2 %. The hub lies ``xcg`` R behind and
    ``hub_height`` above the CG. The data give no tail-rotor twist or flap data, so the tail
    rotor is untwisted and does not flap.

    Returns
    -------
    Bo105Config

    References
    ----------
    .. [1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., 2007, App. 4A and
       Tables 4A.1-4A.4.
    """
    text = resources.files("flightlog").joinpath("data/bo105_padfield.toml").read_text()
    data = tomllib.loads(text)
    mp, mr, tr = data["mass_properties"], data["main_rotor"], data["tail_rotor"]
    ht, fn, fus = data["horizontal_tail"], data["vertical_fin"], data["fuselage"]
    main_rotor = RotorConfig(
        radius=mr["radius"],
        blades=mr["blades"],
        chord=mr["chord"],
        twist=mr["twist"],
        lift_slope=mr["lift_slope"],
        profile_drag=mr["profile_drag"],
        omega=mr["omega"],
        flap_inertia=mr["flap_inertia"],
        flap_spring=mr["flap_spring"],
    )
    tail_rotor = RotorConfig(
        radius=tr["radius"],
        blades=tr["blades"],
        chord=tr["chord"],
        twist=0.0,
        lift_slope=tr["lift_slope"],
        profile_drag=tr["profile_drag"],
        omega=tr["omega"],
        flap_inertia=0.0,
        flap_spring=0.0,
    )
    return Bo105Config(
        name=data["name"],
        mass=mp["mass"],
        Ixx=mp["Ixx"],
        Iyy=mp["Iyy"],
        Izz=mp["Izz"],
        Ixz=mp["Ixz"],
        main_rotor=main_rotor,
        hub_position=(-mr["xcg"] * mr["radius"], 0.0, -mr["hub_height"]),
        shaft_tilt=mr["shaft_tilt"],
        tail_rotor=tail_rotor,
        tail_rotor_position=(-tr["arm"], 0.0, -tr["height"]),
        horizontal_tail=SurfaceConfig(
            area=ht["area"],
            position=(-ht["arm"], 0.0, 0.0),
            incidence=ht["incidence"],
            lift_slope=ht["lift_slope"],
        ),
        vertical_fin=SurfaceConfig(
            area=fn["area"],
            position=(-fn["arm"], 0.0, -fn["height"]),
            incidence=fn["incidence"],
            lift_slope=fn["lift_slope"],
        ),
        fuselage=FuselageConfig(
            reference_speed=fus["reference_speed"],
            reference_density=RHO_SEA_LEVEL,
            X=tuple(fus["X"]),
            Y=tuple(fus["Y"]),
            Z=tuple(fus["Z"]),
            M=tuple(fus["M"]),
            N=tuple(fus["N"]),
        ),
    )
