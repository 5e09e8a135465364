"""Trim of the level-1 BO 105 in straight and level flight.

At flight speed V the flight path is horizontal and along the heading (psi = 0), so the body
velocities are u = V cos theta, v = V sin theta sin phi, w = V sin theta cos phi. The six
unknowns theta0, theta1s, theta1c, theta0tr, theta and phi make the six body accelerations
zero (Padfield [1] Sec. 4.2). A sweep continues from the previous speed.

References
----------
.. [1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., 2007, Sec. 4.2.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.optimize import root

from flightlog.errors import SimulationError
from flightlog.sim.config import RHO_SEA_LEVEL, Bo105Config, load_bo105
from flightlog.sim.model import aero_loads, state_derivative
from flightlog.sim.rigid_body import CONTROL_NAMES, STATE_NAMES

_HOVER_GUESS = np.array([0.24, 0.0, 0.0, 0.1, 0.0, 0.0])
_STEP = 1e-6  # [rad] central-difference step of the trim Jacobian
_TOLERANCE = 1e-12


class TrimError(SimulationError):
    """The trim equations did not converge (for example a speed the model cannot reach)."""


@dataclass(frozen=True)
class TrimPoint:
    """A trimmed flight condition.

    speed [m/s]; state (u v w p q r phi theta psi) [m/s, rad/s, rad];
    controls (theta0 theta1s theta1c theta0tr) [rad]; residual: largest acceleration left
    [m/s^2 or rad/s^2].
    """

    speed: float
    state: np.ndarray
    controls: np.ndarray
    residual: float
    rho: float


def _state(speed: float, unknowns: np.ndarray) -> np.ndarray:
    theta, phi = unknowns[..., 4], unknowns[..., 5]
    zero = np.zeros_like(theta)
    return np.stack(
        [
            speed * np.cos(theta),
            speed * np.sin(theta) * np.sin(phi),
            speed * np.sin(theta) * np.cos(phi),
            zero,
            zero,
            zero,
            phi,
            theta,
            zero,
        ],
        -1,
    )


def _residual_and_jacobian(unknowns, speed, config, rho):
    perturbed = unknowns + np.concatenate([np.zeros((1, 6)), _STEP * np.eye(6), -_STEP * np.eye(6)])
    accel = state_derivative(_state(speed, perturbed), perturbed[:, :4], config, rho)[:, :6]
    jacobian = (accel[1:7] - accel[7:13]).T / (2.0 * _STEP)
    return accel[0], jacobian


def trim(
    speed: float,
    config: Bo105Config | None = None,
    rho: float = RHO_SEA_LEVEL,
    guess: Sequence[float] | None = None,
) -> TrimPoint:
    """Trim in straight and level flight.

    Parameters
    ----------
    speed : float
        Flight speed. [m/s]
    config : Bo105Config, optional
        Defaults to :func:`flightlog.sim.config.load_bo105`.
    rho : float
        Air density. [kg/m^3]
    guess : sequence of 6 floats, optional
        theta0, theta1s, theta1c, theta0tr, theta, phi [rad] to start from.

    Returns
    -------
    TrimPoint

    Raises
    ------
    TrimError
        If the accelerations cannot be driven below 1e-8.
    """
    config = config or load_bo105()
    start = _HOVER_GUESS if guess is None else np.asarray(guess, dtype=float)
    solution = root(
        _residual_and_jacobian,
        start,
        args=(speed, config, rho),
        jac=True,
        method="hybr",
        options={"xtol": _TOLERANCE},
    )
    unknowns = solution.x
    state = _state(speed, unknowns)
    residual = float(np.max(np.abs(state_derivative(state, unknowns[:4], config, rho)[:6])))
    if residual > 1e-8:
        raise TrimError(f"trim at {speed} m/s did not converge: residual {residual:.3g}")
    return TrimPoint(speed, state, unknowns[:4].copy(), residual, rho)


def trim_sweep(
    speeds: Sequence[float],
    config: Bo105Config | None = None,
    rho: float = RHO_SEA_LEVEL,
) -> pd.DataFrame:
    """Trim at each speed in turn, continuing from the previous solution.

    Parameters
    ----------
    speeds : sequence of float
        Flight speeds, best in increasing order. [m/s]
    config : Bo105Config, optional
    rho : float
        [kg/m^3]

    Returns
    -------
    pandas.DataFrame
        One row per speed: ``speed`` [m/s]; controls theta0 theta1s theta1c theta0tr [rad];
        attitudes theta phi [rad]; body velocities u v w [m/s]; aerodynamic loads at trim
        X Y Z [N], L M N [N m]; main rotor thrust [N], thrust_coefficient [-], inflow
        lambda_0 [-], flapping beta0 beta1c beta1s [rad], torque [N m], power [W]; tail rotor
        thrust_tr [N], inflow_tr [-]; residual [m/s^2].
    """
    config = config or load_bo105()
    return pd.DataFrame([trim_row(point, config) for point in trim_points(speeds, config, rho)])


def trim_points(
    speeds: Sequence[float],
    config: Bo105Config | None = None,
    rho: float = RHO_SEA_LEVEL,
) -> list[TrimPoint]:
    """Trim at each speed [m/s] in turn, each starting from the previous solution."""
    config = config or load_bo105()
    points = []
    guess = None
    for speed in speeds:
        point = trim(float(speed), config, rho, guess)
        guess = np.concatenate([point.controls, point.state[[7, 6]]])
        points.append(point)
    return points


def trim_row(point: TrimPoint, config: Bo105Config) -> dict[str, float]:
    """Flatten a trim point and its loads into one table row (see :func:`trim_sweep`)."""
    loads = aero_loads(point.state, point.controls, config, point.rho)
    main, tail = loads.main_rotor, loads.tail_rotor
    row = {"speed": point.speed}
    row |= dict(zip(CONTROL_NAMES, point.controls, strict=True))
    row |= {"theta": point.state[7], "phi": point.state[6]}
    row |= {name: point.state[i] for i, name in enumerate(STATE_NAMES[:3])}
    row |= dict(zip(("X", "Y", "Z"), loads.force, strict=True))
    row |= dict(zip(("L", "M", "N"), loads.moment, strict=True))
    row |= {
        "thrust": -float(main.force[2]),
        "thrust_coefficient": float(main.thrust_coefficient),
        "inflow": float(main.inflow),
        "beta0": main.flapping[0],
        "beta1c": main.flapping[1],
        "beta1s": main.flapping[2],
        "torque": float(main.torque),
        "power": float(main.torque) * config.main_rotor.omega,
        "thrust_tr": -float(tail.force[2]),
        "inflow_tr": float(tail.inflow),
        "residual": point.residual,
    }
    return {k: float(v) for k, v in row.items()}
