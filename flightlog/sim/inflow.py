"""Uniform rotor inflow from momentum theory (Glauert's forward-flight formula).

References
----------
.. [1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., 2007, Sec. 3.2.1
   (uniform inflow, Glauert).
"""

from __future__ import annotations

import numpy as np

_MAX_ITERATIONS = 50
_TOLERANCE = 1e-13


def glauert_inflow(
    ct_at_zero: np.ndarray,
    ct_slope: np.ndarray,
    mu: np.ndarray,
    mu_z: np.ndarray,
) -> np.ndarray:
    """Solve the uniform inflow when blade-element thrust is affine in the inflow.

    The blade-element thrust of the level-1 rotor is exactly affine in the uniform inflow,
    C_T = c_0 + c_1 lambda_0, so the momentum balance is one scalar equation per rotor,

    .. math:: c_0 + c_1 \\lambda_0 = 2 \\lambda_0 \\sqrt{\\mu^2 + (\\lambda_0 - \\mu_z)^2},

    solved by Newton's method, vectorised over any leading shape.

    Parameters
    ----------
    ct_at_zero : array
        c_0, thrust coefficient at zero inflow. [-]
    ct_slope : array
        c_1 = dC_T / d lambda_0 (negative). [-]
    mu : array
        In-plane advance ratio. [-]
    mu_z : array
        Normal velocity of the hub along the shaft (positive down, i.e. descent). [-]

    Returns
    -------
    numpy.ndarray
        lambda_0, induced inflow normalised by the tip speed (positive down through the
        disc). [-]
    """
    # start from the hover value at zero inflow thrust, above the root for positive thrust
    hover = np.sign(ct_at_zero) * np.sqrt(np.abs(ct_at_zero) / 2.0)
    lam = np.broadcast_arrays(hover, mu)[0].astype(float)
    for _ in range(_MAX_ITERATIONS):
        root = np.sqrt(mu**2 + (lam - mu_z) ** 2)
        residual = ct_at_zero + ct_slope * lam - 2.0 * lam * root
        slope = ct_slope - 2.0 * root - 2.0 * lam * (lam - mu_z) / np.maximum(root, 1e-12)
        step = residual / slope
        lam = lam - step
        if np.all(np.abs(step) < _TOLERANCE):
            break
    return lam
