"""Horizontal tailplane and vertical fin with rotor-wake downwash on the tailplane.

Each surface produces a normal force with the lift slope of the data and a smooth stall
limit, C_N = C_N,max tanh(a alpha / C_N,max) (slope a at small angle, +-C_N,max = 2 at large
angle, as the data limit C_L to +-2), at the local velocity
V_local = V + omega x r (Padfield [1] Sec. 3.2.4):

.. math:: Z_{tp} = -\\tfrac12 \\rho (u^2 + w^2) S_{tp} C_N(\\alpha_{tp0} + \\tan^{-1}(w/u)),
          \\quad Y_{fn} = \\tfrac12 \\rho (u^2 + v^2) S_{fn} C_N(\\beta_{fn0} - \\tan^{-1}(v/u)).

The tailplane sits in the fully developed main-rotor wake (downwash 2 v_i) while the wake,
skewed by chi with tan chi = mu / lambda, has not been swept past it; the immersion factor
falls smoothly from 1 to 0 as the wake centre passes R behind the tail. The fin sees no
sidewash.

References
----------
.. [1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., 2007, Sec. 3.2.4.
"""

from __future__ import annotations

import numpy as np

from flightlog.sim.config import SurfaceConfig
from flightlog.sim.vectors import cross

_WAKE_EDGE_WIDTH = 2.5  # [m] width of the smooth wake edge at the tailplane (about R/2)


def normal_force_coefficient(angle: np.ndarray, surface: SurfaceConfig) -> np.ndarray:
    """C_N = C_N,max tanh(a angle / C_N,max). [-]"""
    return surface.cl_max * np.tanh(surface.lift_slope * angle / surface.cl_max)


def _local_velocity(velocity, rates, position):
    return velocity + cross(rates, position)


def wake_immersion(
    skew_tangent: np.ndarray, hub_position: tuple, surface: SurfaceConfig, radius: float
) -> np.ndarray:
    """Fraction of the fully developed rotor downwash felt by a surface. [-]

    Parameters
    ----------
    skew_tangent : array
        tan chi = mu / (lambda_0 - mu_z) of the main-rotor wake. [-]
    hub_position, surface.position : tuple
        Hub and surface positions about the CG, body axes. [m]
    radius : float
        Main-rotor radius. [m]
    """
    depth = surface.position[2] - hub_position[2]
    wake_centre_aft = depth * skew_tangent
    surface_aft = hub_position[0] - surface.position[0]
    return 0.5 * (1.0 - np.tanh((wake_centre_aft - surface_aft - radius) / _WAKE_EDGE_WIDTH))


def tailplane_loads(
    velocity: np.ndarray,
    rates: np.ndarray,
    downwash: np.ndarray,
    rho: float,
    surface: SurfaceConfig,
) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal tailplane force and moment about the CG, body axes.

    Parameters
    ----------
    velocity : array (..., 3)
        CG velocity relative to the air, body axes. [m/s]
    rates : array (..., 3)
        p, q, r. [rad/s]
    downwash : array (...)
        Rotor-wake velocity at the tail, positive down. [m/s]
    rho : float
        [kg/m^3]
    surface : SurfaceConfig

    Returns
    -------
    force [N], moment [N m] : numpy.ndarray (..., 3)
    """
    local = _local_velocity(velocity, rates, surface.position)
    u, w = local[..., 0], local[..., 2] - downwash
    coefficient = normal_force_coefficient(surface.incidence + np.arctan2(w, u), surface)
    z_force = -0.5 * rho * (u**2 + w**2) * surface.area * coefficient
    zero = np.zeros_like(z_force)
    force = np.stack([zero, zero, z_force], -1)
    return force, cross(surface.position, force)


def fin_loads(
    velocity: np.ndarray, rates: np.ndarray, rho: float, surface: SurfaceConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Vertical fin force and moment about the CG, body axes.

    Parameters
    ----------
    velocity : array (..., 3)
        CG velocity relative to the air, body axes. [m/s]
    rates : array (..., 3)
        p, q, r. [rad/s]
    rho : float
        [kg/m^3]
    surface : SurfaceConfig

    Returns
    -------
    force [N], moment [N m] : numpy.ndarray (..., 3)
    """
    local = _local_velocity(velocity, rates, surface.position)
    u, v = local[..., 0], local[..., 1]
    coefficient = normal_force_coefficient(surface.incidence - np.arctan2(v, u), surface)
    y_force = 0.5 * rho * (u**2 + v**2) * surface.area * coefficient
    zero = np.zeros_like(y_force)
    force = np.stack([zero, y_force, zero], -1)
    return force, cross(surface.position, force)
