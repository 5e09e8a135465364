"""Rigid-body equations of motion in body axes with the Ixz product of inertia.

.. math::
    \\dot u = -(w q - v r) + X/m - g \\sin\\theta \\\\
    \\dot v = -(u r - w p) + Y/m + g \\cos\\theta \\sin\\phi \\\\
    \\dot w = -(v p - u q) + Z/m + g \\cos\\theta \\cos\\phi \\\\
    I_{xx} \\dot p - I_{xz} \\dot r = (I_{yy} - I_{zz}) q r + I_{xz} p q + L \\\\
    I_{yy} \\dot q = (I_{zz} - I_{xx}) r p + I_{xz} (r^2 - p^2) + M \\\\
    I_{zz} \\dot r - I_{xz} \\dot p = (I_{xx} - I_{yy}) p q - I_{xz} q r + N

with Euler-angle kinematics phi, theta, psi (Padfield [1] Sec. 3.1).

References
----------
.. [1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., 2007, Sec. 3.1.
"""

from __future__ import annotations

import numpy as np

from flightlog.sim.config import GRAVITY, Bo105Config

STATE_NAMES = ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi")
CONTROL_NAMES = ("theta0", "theta1s", "theta1c", "theta0tr")


def angular_acceleration(rates: np.ndarray, moment: np.ndarray, config: Bo105Config) -> np.ndarray:
    """Solve Euler's equations for (pdot, qdot, rdot). [rad/s^2]

    Parameters
    ----------
    rates : array (..., 3)
        p, q, r. [rad/s]
    moment : array (..., 3)
        External moment L, M, N about the CG. [N m]
    config : Bo105Config
    """
    # by index into one preallocated array: the simulator calls this four times a 5 ms step
    # on single states, where np.stack's and np.moveaxis' overhead was most of its cost
    p, q, r = rates[..., 0], rates[..., 1], rates[..., 2]
    ixx, iyy, izz, ixz = config.Ixx, config.Iyy, config.Izz, config.Ixz
    rhs_l = moment[..., 0] + (iyy - izz) * q * r + ixz * p * q
    rhs_m = moment[..., 1] + (izz - ixx) * r * p + ixz * (r**2 - p**2)
    rhs_n = moment[..., 2] + (ixx - iyy) * p * q - ixz * q * r
    det = ixx * izz - ixz**2
    out = np.empty(np.broadcast_shapes(np.shape(rates), np.shape(moment)))
    out[..., 0] = (izz * rhs_l + ixz * rhs_n) / det
    out[..., 1] = rhs_m / iyy
    out[..., 2] = (ixz * rhs_l + ixx * rhs_n) / det
    return out


def rigid_body_derivative(
    state: np.ndarray, force: np.ndarray, moment: np.ndarray, config: Bo105Config
) -> np.ndarray:
    """Time derivative of the state (u v w p q r phi theta psi).

    Parameters
    ----------
    state : array (..., 9)
        u, v, w [m/s]; p, q, r [rad/s]; phi, theta, psi [rad].
    force : array (..., 3)
        External force without gravity X, Y, Z in body axes. [N]
    moment : array (..., 3)
        External moment L, M, N about the CG. [N m]
    config : Bo105Config

    Returns
    -------
    numpy.ndarray (..., 9)
        [m/s^2, rad/s^2, rad/s].
    """
    state = np.asarray(state, dtype=float)
    u, v, w, p, q, r, phi, theta = (state[..., k] for k in range(8))
    sphi, cphi, sth, cth = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    m = config.mass
    out = np.empty(np.broadcast_shapes(state.shape, np.shape(force)[:-1] + (9,),
                                       np.shape(moment)[:-1] + (9,)))
    out[..., 0] = -(w * q - v * r) + force[..., 0] / m - GRAVITY * sth
    out[..., 1] = -(u * r - w * p) + force[..., 1] / m + GRAVITY * cth * sphi
    out[..., 2] = -(v * p - u * q) + force[..., 2] / m + GRAVITY * cth * cphi
    out[..., 3:6] = angular_acceleration(state[..., 3:6], moment, config)
    out[..., 6] = p + (q * sphi + r * cphi) * sth / cth
    out[..., 7] = q * cphi - r * sphi
    out[..., 8] = (q * sphi + r * cphi) / cth
    return out
