"""Fuselage forces and moments from Padfield's BO 105 fits.

The fits give forces and moments at a reference speed; they are scaled with dynamic pressure,

.. math:: F(\\alpha_f, \\beta_f) = \\frac{\\rho V^2}{\\rho_{ref} V_{ref}^2} F_{fit}(\\alpha_f,
          \\beta_f), \\quad \\alpha_f = \\tan^{-1}(w/u), \\quad \\beta_f = \\sin^{-1}(v/V),

with incidence and sideslip held inside the fits' range of validity (+-20 deg). Rotor
downwash on the fuselage is not modelled.

References
----------
.. [1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., 2007, Sec. 3.2.3 and App. 4A.
"""

from __future__ import annotations

import numpy as np

from flightlog.sim.config import FuselageConfig


def fuselage_loads(
    velocity: np.ndarray, rho: float, fuselage: FuselageConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Fuselage aerodynamic force and moment about the CG.

    Parameters
    ----------
    velocity : array (..., 3)
        Velocity of the CG relative to the air, body axes. [m/s]
    rho : float
        Air density. [kg/m^3]
    fuselage : FuselageConfig

    Returns
    -------
    force : numpy.ndarray (..., 3)
        [N], body axes.
    moment : numpy.ndarray (..., 3)
        [N m] about the CG, body axes.
    """
    u, v, w = np.moveaxis(np.asarray(velocity, dtype=float), -1, 0)
    speed_sq = u**2 + v**2 + w**2
    speed = np.sqrt(speed_sq)
    limit = fuselage.angle_limit
    alpha = np.clip(np.arctan2(w, u), -limit, limit)
    sideslip = np.arcsin(np.divide(v, speed, out=np.zeros_like(v), where=speed > 0))
    beta = np.clip(sideslip, -limit, limit)
    scale = rho * speed_sq / (fuselage.reference_density * fuselage.reference_speed**2)

    def fit(coefficients, angle):
        return scale * np.polynomial.polynomial.polyval(angle, coefficients)

    zero = np.zeros_like(u)
    force = np.stack([fit(fuselage.X, alpha), fit(fuselage.Y, beta), fit(fuselage.Z, alpha)], -1)
    moment = fuselage.moment_scale * np.stack(
        [zero, fit(fuselage.M, alpha), fit(fuselage.N, beta)], -1
    )
    return force, moment
