"""Level-1 rotor: quasi-steady flapping, uniform inflow, disc-averaged blade-element loads.

The rotor turns anticlockwise seen from above its disc; blade azimuth psi is zero over the
tail (shaft -x) and 90 deg on the right. In shaft axes the blade flaps as
beta = beta_0 + beta_1c cos psi + beta_1s sin psi and is pitched as
theta = theta_0 + theta_tw r + theta_1s sin psi + theta_1c cos psi (Padfield [1] Sec. 3.2.1).
The hingeless blade is a rigid blade on a centre spring K_beta, so its flap equation is

.. math:: \\beta'' + \\lambda_\\beta^2 \\beta = \\frac{\\gamma}{2} \\int_0^1
          (\\bar U_T^2 \\theta - \\bar U_P \\bar U_T) \\bar r \\, d\\bar r
          + 2 (\\bar p \\cos\\psi - \\bar q \\sin\\psi)

with U_T = Omega r + u sin psi + v cos psi and
U_P = v_i - w + beta (u cos psi - v sin psi) + r beta' Omega - r (p sin psi + q cos psi)
in shaft axes. As in Padfield's level 1 the shaft yaw rate is left out of U_T, so the rotor
speed relative to the air does not change with yaw rate. The quasi-steady flapping is the
harmonic balance of the constant and first harmonics. Every integrand is a polynomial in r
and a trigonometric polynomial in psi of order below six, so Gauss-Legendre in r (6 nodes)
and the rectangle rule in psi (16 points) integrate the small-angle blade-element model
exactly; Padfield's closed forms are the same integrals written out, with some higher-order
terms dropped.

References
----------
.. [1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., 2007, Sec. 3.2.1
   (flapping, thrust, in-plane forces, torque, hub moment (N_b/2) K_beta beta_1c/1s).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from flightlog.sim.config import RotorConfig
from flightlog.sim.inflow import glauert_inflow

_AZIMUTHS = 16
_RADIAL_NODES = 6
_PSI = 2.0 * np.pi * np.arange(_AZIMUTHS) / _AZIMUTHS
_SIN = np.sin(_PSI)[:, None]
_COS = np.cos(_PSI)[:, None]
_x, _w = np.polynomial.legendre.leggauss(_RADIAL_NODES)
_R = (0.5 * (_x + 1.0))[None, :]
_WEIGHTS = 0.5 * _w


class RotorLoads(NamedTuple):
    """Disc-averaged loads of a rotor in its shaft axes (x forward, y right, z down)."""

    force: np.ndarray  #: force on the hub (..., 3) [N]
    moment: np.ndarray  #: moment on the hub about its centre (..., 3) [N m]
    thrust_coefficient: np.ndarray  #: C_T = T / (rho pi R^2 (Omega R)^2) [-]
    inflow: np.ndarray  #: uniform induced inflow lambda_0 [-]
    flapping: np.ndarray  #: (beta_0, beta_1c, beta_1s) (..., 3) [rad]
    torque: np.ndarray  #: shaft torque Q [N m]


def _blade_velocities(mu, rates_bar, flapping, inflow):
    """Normalised U_T and U_P on the (psi, r) grid, shape (..., psi, r)."""
    e = (Ellipsis, None, None)
    mux, muy, muz = mu[..., 0][e], mu[..., 1][e], mu[..., 2][e]
    pb, qb = rates_bar[..., 0][e], rates_bar[..., 1][e]
    b0, b1c, b1s = flapping[..., 0][e], flapping[..., 1][e], flapping[..., 2][e]
    beta = b0 + b1c * _COS + b1s * _SIN
    dbeta = -b1c * _SIN + b1s * _COS
    u_t = _R + mux * _SIN + muy * _COS
    u_p = (
        inflow[e]
        - muz
        + beta * (mux * _COS - muy * _SIN)
        + _R * dbeta
        - _R * (pb * _SIN + qb * _COS)
    )
    return u_t, u_p, beta


def _blade_pitch(controls, twist):
    """theta(psi, r) [rad] from (theta_0, theta_1s, theta_1c), shape (..., psi, r)."""
    e = (Ellipsis, None, None)
    return (
        controls[..., 0][e] + twist * _R + controls[..., 1][e] * _SIN + controls[..., 2][e] * _COS
    )


def _azimuth_mean(values: np.ndarray) -> np.ndarray:
    """Mean over the last axis, the azimuths: ``np.mean``'s sum and division without its
    argument handling, which on single states costs more than the sum."""
    return values.sum(-1) / _AZIMUTHS


def _flap_residual(mu, rates_bar, theta, flapping, inflow, lock, lambda_beta_sq):
    """Harmonics (mean, 2 cos, 2 sin) of the flap equation residual and the thrust integral."""
    u_t, u_p, beta = _blade_velocities(mu, rates_bar, flapping, inflow)
    normal = u_t**2 * theta - u_p * u_t
    flap_moment = 0.5 * lock * (normal * _R) @ _WEIGHTS
    b1c, b1s = flapping[..., 1][..., None], flapping[..., 2][..., None]
    pb, qb = rates_bar[..., 0][..., None], rates_bar[..., 1][..., None]
    beta_psi = beta[..., 0]
    accel = -b1c * _COS[:, 0] - b1s * _SIN[:, 0]
    residual = (
        accel + lambda_beta_sq * beta_psi - flap_moment - 2.0 * (pb * _COS[:, 0] - qb * _SIN[:, 0])
    )
    harmonics = np.stack(
        [
            _azimuth_mean(residual),
            2.0 * _azimuth_mean(residual * _COS[:, 0]),
            2.0 * _azimuth_mean(residual * _SIN[:, 0]),
        ],
        axis=-1,
    )
    thrust_integral = _azimuth_mean(normal @ _WEIGHTS)
    return harmonics, thrust_integral


def rotor_loads(
    velocity: np.ndarray,
    rates: np.ndarray,
    controls: np.ndarray,
    rotor: RotorConfig,
    rho: float,
    flapping: str = "quasi_steady",
) -> RotorLoads:
    """Disc-averaged forces and moments of a level-1 rotor.

    Parameters
    ----------
    velocity : array (..., 3)
        Hub velocity relative to the air in shaft axes. [m/s]
    rates : array (..., 3)
        Angular velocity of the shaft (p, q, r) in shaft axes. [rad/s]
    controls : array (..., 3)
        Collective theta_0 (at the blade root), cyclic theta_1s and theta_1c. [rad]
    rotor : RotorConfig
    rho : float
        Air density. [kg/m^3]
    flapping : {"quasi_steady", "none"}
        "quasi_steady" solves the multiblade flap harmonics of the centre-spring blade;
        "none" keeps the blades in the shaft plane (tail rotor).

    Returns
    -------
    RotorLoads
        Force on the hub and moment about the hub centre in shaft axes; the moment holds the
        spring hub moment L = -(N_b/2) K_beta beta_1s, M = -(N_b/2) K_beta beta_1c and the
        torque reaction N = Q.

    References
    ----------
    .. [1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., 2007, Sec. 3.2.1.
    """
    if flapping not in ("quasi_steady", "none"):
        raise ValueError(f"flapping must be 'quasi_steady' or 'none', got {flapping!r}")
    velocity = np.asarray(velocity, dtype=float)
    rates = np.asarray(rates, dtype=float)
    controls = np.asarray(controls, dtype=float)
    shape = np.broadcast_shapes(velocity.shape, rates.shape, controls.shape)
    mu = np.broadcast_to(velocity / rotor.tip_speed, shape)
    rates_bar = np.broadcast_to(rates / rotor.omega, shape)
    theta = _blade_pitch(np.broadcast_to(controls, shape), rotor.twist)
    lock = rotor.lock_number(rho)
    lambda_beta_sq = rotor.flap_frequency_ratio_squared

    # Flap harmonics and thrust are affine in (beta_0, beta_1c, beta_1s, lambda_0): evaluate
    # at the origin and the four unit vectors at once, then solve exactly.
    basis = np.zeros((5, 4))
    basis[1:, :] = np.eye(4)
    ext = (slice(None),) + (None,) * (len(shape) - 1)
    flap_basis = np.broadcast_to(basis[:, :3][ext], (5,) + shape)
    inflow_basis = np.broadcast_to(basis[:, 3][ext], (5,) + shape[:-1])
    harmonics, thrust = _flap_residual(
        mu, rates_bar, theta[None], flap_basis, inflow_basis, lock, lambda_beta_sq
    )
    thrust_factor = rotor.solidity * rotor.lift_slope / 2.0
    ct0 = thrust_factor * thrust[0]
    ct_lam = thrust_factor * (thrust[4] - thrust[0])
    if flapping == "quasi_steady":
        jac = np.moveaxis(harmonics[1:4] - harmonics[0], 0, -1)
        rhs = np.stack([harmonics[0], harmonics[4] - harmonics[0]], axis=-1)
        sol = -np.linalg.solve(jac, rhs)
        beta_at_zero, beta_per_inflow = sol[..., 0], sol[..., 1]
        ct_beta = thrust_factor * np.moveaxis(thrust[1:4] - thrust[0], 0, -1)
        ct0 = ct0 + np.sum(ct_beta * beta_at_zero, axis=-1)
        ct_lam = ct_lam + np.sum(ct_beta * beta_per_inflow, axis=-1)
    inflow = glauert_inflow(ct0, ct_lam, np.hypot(mu[..., 0], mu[..., 1]), mu[..., 2])
    if flapping == "quasi_steady":
        beta = beta_at_zero + beta_per_inflow * inflow[..., None]
    else:
        beta = np.zeros(shape)

    u_t, u_p, beta_psi = _blade_velocities(mu, rates_bar, beta, inflow)
    normal = rotor.lift_slope * (u_t**2 * theta - u_p * u_t)
    tangential = -(rotor.profile_drag * u_t**2 + rotor.lift_slope * (u_t * u_p * theta - u_p**2))
    per_blade = 0.5 * rho * rotor.chord * rotor.tip_speed**2 * rotor.radius
    fx = normal * beta_psi * _COS + tangential * _SIN
    fy = -normal * beta_psi * _SIN + tangential * _COS
    force = (
        rotor.blades
        * per_blade
        * np.stack([_azimuth_mean(f @ _WEIGHTS) for f in (fx, fy, -normal)], axis=-1)
    )
    torque = -rotor.blades * per_blade * rotor.radius * _azimuth_mean((tangential * _R) @ _WEIGHTS)
    hub_stiffness = 0.5 * rotor.blades * rotor.flap_spring
    moment = np.stack([-hub_stiffness * beta[..., 2], -hub_stiffness * beta[..., 1], torque], -1)
    thrust_coefficient = -force[..., 2] / (rho * rotor.disc_area * rotor.tip_speed**2)
    return RotorLoads(force, moment, thrust_coefficient, inflow, beta, torque)
