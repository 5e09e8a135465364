"""Level-1 BO 105: aerodynamic forces and moments at the CG and the state derivative.

Main rotor, tail rotor, fuselage, tailplane and fin loads are summed about the CG in body
axes. The main rotor shaft is tilted forward by the data's shaft tilt; the tail rotor disc
lies in the body x-z plane with its thrust along +y. Turbulence enters as an air velocity
in body axes that is subtracted from the aircraft velocity for the aerodynamics only.

References
----------
.. [1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., 2007, Ch. 3 and App. 4A/4B.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from flightlog.sim.config import RHO_SEA_LEVEL, Bo105Config
from flightlog.sim.empennage import fin_loads, tailplane_loads, wake_immersion
from flightlog.sim.fuselage import fuselage_loads
from flightlog.sim.rigid_body import rigid_body_derivative
from flightlog.sim.rotor import RotorLoads, rotor_loads
from flightlog.sim.vectors import cross

# Body axes to tail-rotor "shaft" axes: x forward, y down, z left, so the thrust (-z) is +y.
_BODY_TO_TAIL_ROTOR = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
_SMALLEST_WAKE_INFLOW = 1e-3  # [-] below this the wake is taken as swept clear of the tail


class AeroLoads(NamedTuple):
    """Aerodynamic loads of the whole aircraft about the CG in body axes."""

    force: np.ndarray  #: X, Y, Z (..., 3) [N]
    moment: np.ndarray  #: L, M, N (..., 3) [N m]
    main_rotor: RotorLoads  #: in shaft axes
    tail_rotor: RotorLoads  #: in tail-rotor axes


def _shaft_rotation(shaft_tilt: float) -> np.ndarray:
    """Rotation from body to shaft axes, a pitch of the shaft by ``shaft_tilt`` [rad]."""
    c, s = np.cos(shaft_tilt), np.sin(shaft_tilt)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def _transform(matrix, vectors):
    return np.einsum("ij,...j->...i", matrix, vectors)


def aero_loads(
    state: np.ndarray,
    controls: np.ndarray,
    config: Bo105Config,
    rho: float = RHO_SEA_LEVEL,
    air_velocity: np.ndarray | None = None,
) -> AeroLoads:
    """Aerodynamic force and moment about the CG.

    Parameters
    ----------
    state : array (..., 9)
        u, v, w [m/s]; p, q, r [rad/s]; phi, theta, psi [rad].
    controls : array (..., 4)
        theta0, theta1s, theta1c, theta0tr. [rad]
    config : Bo105Config
    rho : float
        Air density. [kg/m^3]
    air_velocity : array (..., 3), optional
        Velocity of the air (turbulence) in body axes. [m/s]

    Returns
    -------
    AeroLoads
    """
    state = np.asarray(state, dtype=float)
    controls = np.asarray(controls, dtype=float)
    velocity = state[..., 0:3]
    if air_velocity is not None:
        velocity = velocity - air_velocity
    rates = state[..., 3:6]
    shape = np.broadcast_shapes(velocity.shape, controls[..., :3].shape)
    velocity, rates = np.broadcast_to(velocity, shape), np.broadcast_to(rates, shape)

    to_shaft = _shaft_rotation(config.shaft_tilt)
    hub = np.asarray(config.hub_position)
    shaft_velocity = _transform(to_shaft, velocity + cross(rates, hub))
    main = rotor_loads(
        shaft_velocity,
        _transform(to_shaft, rates),
        controls[..., 0:3],
        config.main_rotor,
        rho,
        flapping="quasi_steady",
    )
    main_force = _transform(to_shaft.T, main.force)
    main_moment = _transform(to_shaft.T, main.moment) + cross(hub, main_force)

    tr_position = np.asarray(config.tail_rotor_position)
    tr_velocity = velocity + cross(rates, tr_position)
    tr_controls = np.stack(
        [controls[..., 3], np.zeros_like(controls[..., 3]), np.zeros_like(controls[..., 3])], -1
    )
    tail = rotor_loads(
        _transform(_BODY_TO_TAIL_ROTOR, tr_velocity),
        _transform(_BODY_TO_TAIL_ROTOR, rates),
        tr_controls,
        config.tail_rotor,
        rho,
        flapping="none",
    )
    tail_force = _transform(_BODY_TO_TAIL_ROTOR.T, tail.force)
    tail_moment = _transform(_BODY_TO_TAIL_ROTOR.T, tail.moment) + cross(tr_position, tail_force)

    mu = shaft_velocity / config.main_rotor.tip_speed
    wake_inflow = np.maximum(main.inflow - mu[..., 2], _SMALLEST_WAKE_INFLOW)
    skew_tangent = np.hypot(mu[..., 0], mu[..., 1]) / wake_inflow
    downwash = (
        2.0
        * main.inflow
        * config.main_rotor.tip_speed
        * wake_immersion(
            skew_tangent, config.hub_position, config.horizontal_tail, config.main_rotor.radius
        )
    )
    tp_force, tp_moment = tailplane_loads(velocity, rates, downwash, rho, config.horizontal_tail)
    fn_force, fn_moment = fin_loads(velocity, rates, rho, config.vertical_fin)
    fus_force, fus_moment = fuselage_loads(velocity, rho, config.fuselage)

    force = main_force + tail_force + tp_force + fn_force + fus_force
    moment = main_moment + tail_moment + tp_moment + fn_moment + fus_moment
    return AeroLoads(force, moment, main, tail)


def state_derivative(
    state: np.ndarray,
    controls: np.ndarray,
    config: Bo105Config,
    rho: float = RHO_SEA_LEVEL,
    air_velocity: np.ndarray | None = None,
) -> np.ndarray:
    """Time derivative of the state of the nonlinear level-1 model.

    Parameters
    ----------
    state : array (..., 9)
        u, v, w [m/s]; p, q, r [rad/s]; phi, theta, psi [rad].
    controls : array (..., 4)
        theta0, theta1s, theta1c, theta0tr. [rad]
    config : Bo105Config
    rho : float
        [kg/m^3]
    air_velocity : array (..., 3), optional
        Turbulence velocity in body axes. [m/s]

    Returns
    -------
    numpy.ndarray (..., 9)
    """
    loads = aero_loads(state, controls, config, rho, air_velocity)
    return rigid_body_derivative(state, loads.force, loads.moment, config)
