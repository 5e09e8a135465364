"""Error measures for derivatives and fits: seed paper Eq. 7, Theil's U, R^2.

References
----------
.. [1] Seed paper, Eq. 7 (``shared/seed/rbfn_rotorcraft_paper.txt``).
.. [2] Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA 2015,
   sec. 11.3 (Theil's inequality coefficient for model validation).
"""

from __future__ import annotations

import numpy as np
from sklearn.metrics import r2_score

__all__ = ["error_norm", "r2_score", "theil_inequality"]


def error_norm(estimate, reference) -> float:
    """Seed paper Eq. 7: ``sqrt(||estimate - reference|| / ||reference||)``.

    Parameters
    ----------
    estimate : array-like
        Derivative estimates, e.g. along a trim sweep. [derivative units]
    reference : array-like
        Reference derivative (noise-free finite differences in the paper). [same]

    Returns
    -------
    float
        Error norm (0 for a perfect estimate). [-]
    """
    est = np.asarray(estimate, dtype=float)
    ref = np.asarray(reference, dtype=float)
    if est.shape != ref.shape:
        raise ValueError(f"estimate shape {est.shape} differs from reference {ref.shape}")
    return float(np.sqrt(np.linalg.norm(est - ref) / np.linalg.norm(ref)))


def theil_inequality(measured, predicted) -> float:
    """Theil's inequality coefficient ``U = rms(z - y) / (rms(z) + rms(y))``.

    Parameters
    ----------
    measured, predicted : array-like of the same shape
        Measured and model outputs. [output units]

    Returns
    -------
    float
        0 for a perfect match, 1 for the worst (e.g. ``predicted = -measured``). [-]
    """
    z = np.asarray(measured, dtype=float)
    y = np.asarray(predicted, dtype=float)
    if z.shape != y.shape:
        raise ValueError(f"measured shape {z.shape} differs from predicted {y.shape}")

    def rms(a):
        return np.sqrt(np.mean(a**2))

    return float(rms(z - y) / (rms(z) + rms(y)))
