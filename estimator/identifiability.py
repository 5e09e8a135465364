"""Which derivatives the data can determine: excitation and collinearity of the inputs.

A derivative with respect to an input that barely moves, or that moves only together with
other inputs, is not determined by the data: any model, OLS or RBFN, then returns a number
fixed by its regularization or its numerical tie-breaking, not by the aircraft. Such inputs
are marked instead of reported with confidence [1], [2].

Two checks per input j:

- excitation: ``std(x_j) > min_steps * delta_j`` -- the input moves more than a few
  perturbation steps, so the central difference of Eq. 3 is an interpolation;
- collinearity: the variance inflation factor ``VIF_j = 1 / (1 - R_j^2)``, with ``R_j^2`` of
  the least-squares fit of x_j on the other inputs, is at most ``vif_max``.

References
----------
.. [1] Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA 2015,
   sec. 6.7 (data collinearity) and ch. 2 (input design).
.. [2] Belsley, D. A., Kuh, E., Welsch, R. E., *Regression Diagnostics*, Wiley 1980, ch. 3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg


@dataclass(frozen=True)
class Identifiability:
    """Per-input verdict of :func:`assess_identifiability`.

    Attributes
    ----------
    identifiable : ndarray of bool, shape (n_inputs,)
    vif : ndarray of shape (n_inputs,)
        Variance inflation factor (inf for an exact duplicate, NaN for a constant input). [-]
    reason : tuple of str
        Why an input is not identifiable ("" if it is).
    """

    identifiable: np.ndarray
    vif: np.ndarray
    reason: tuple[str, ...]


def assess_identifiability(X: np.ndarray, deltas: np.ndarray, *,
                           input_names: tuple[str, ...], vif_max: float = 100.0,
                           min_steps: float = 10.0) -> Identifiability:
    """Mark inputs whose derivatives the data cannot determine.

    Parameters
    ----------
    X : ndarray of shape (n_samples, n_inputs)
        Inputs. [input units]
    deltas : ndarray of shape (n_inputs,)
        Perturbation step of each input (Eq. 3). [input units]
    input_names : tuple of str
        Names used in the reasons.
    vif_max : float, default=100.0
        Largest acceptable variance inflation factor (R^2 = 0.99 on the other inputs). [-]
    min_steps : float, default=10.0
        The input's standard deviation must exceed this many perturbation steps. [-]

    Returns
    -------
    Identifiability
    """
    std = X.std(axis=0)
    moving = std > min_steps * np.asarray(deltas)
    z = (X[:, moving] - X[:, moving].mean(axis=0)) / std[moving]
    corr = z.T @ z / len(z)
    vif = np.full(X.shape[1], np.nan)
    r2 = np.full(X.shape[1], np.nan)
    partner = [""] * X.shape[1]
    moving_idx = np.flatnonzero(moving)
    for k, j in enumerate(moving_idx):
        others = np.delete(np.arange(len(moving_idx)), k)
        if others.size == 0:
            vif[j], r2[j] = 1.0, 0.0
            continue
        # R^2 of x_j on the others from the correlation matrix; pinvh copes with duplicates.
        coef = scipy.linalg.pinvh(corr[np.ix_(others, others)]) @ corr[others, k]
        r2[j] = min(1.0, float(corr[k, others] @ coef))
        vif[j] = np.inf if r2[j] >= 1 - 1e-10 else 1.0 / (1.0 - r2[j])
        partner[j] = input_names[moving_idx[others[np.argmax(np.abs(corr[k, others]))]]]

    reasons = []
    for j, name in enumerate(input_names):
        if not moving[j]:
            reasons.append(f"input {name} barely moves: std {std[j]:.3g} <= {min_steps:g} "
                           f"perturbation steps of {deltas[j]:.3g}")
        elif vif[j] > vif_max:
            reasons.append(f"input {name} is nearly collinear with the other inputs "
                           f"(R^2 = {r2[j]:.6f}, VIF = {vif[j]:.3g} > {vif_max:g}; "
                           f"most correlated: {partner[j]})")
        else:
            reasons.append("")
    identifiable = np.array([r == "" for r in reasons])
    return Identifiability(identifiable, vif, tuple(reasons))
