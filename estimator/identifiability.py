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

Those are checks of a derivative's mean over the record. A *local* derivative (the
delta-method trace [3]) needs more: near each sample, the data must vary the input apart from
the others. :func:`hidden_motion` measures how much of a trace's motion the samples cannot
see: the part a smooth correction of the loads, invisible at every sample, can take away.

References
----------
.. [1] Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA 2015,
   sec. 6.7 (data collinearity) and ch. 2 (input design).
.. [2] Belsley, D. A., Kuh, E., Welsch, R. E., *Regression Diagnostics*, Wiley 1980, ch. 3.
.. [3] Seed paper, step 6 (the derivative at each sample; ``shared/seed``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from sklearn.cluster import KMeans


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


@dataclass(frozen=True)
class HiddenMotion:
    """Result of :func:`hidden_motion`.

    Attributes
    ----------
    removed : float
        Fraction of the trace's variance about its mean that the correction takes away. [-]
    trace : ndarray of shape (n_samples,)
        The derivative of the corrected loads at the samples. [trace units]
    rms : float
        RMS of the correction over the samples, in units of ``noise``. [-]
    shift : ndarray of shape (n_points,)
        The correction's derivative at the ``points`` asked for (added to the true
        derivative there, it is the corrected load's). [trace units]
    """

    removed: float
    trace: np.ndarray
    rms: float
    shift: np.ndarray


def hidden_motion(X: np.ndarray, trace: np.ndarray, column: int, noise: float, *,
                  width: float, allowed: float = 0.1, n_centres: int = 300,
                  every: int = 4, points: np.ndarray | None = None,
                  random_state: int = 0) -> HiddenMotion:
    """How much of a local derivative's motion along the flown samples the data cannot see.

    ``trace`` is a derivative ``dF/dx_j`` of a load ``F`` at each sample (the model's own,
    or an estimate's). A correction ``h`` of the loads, a sum of Gaussian units
    ``exp(-|z - c_k|^2 / width^2)`` on the standardized inputs ``z``, centred at
    ``n_centres`` k-means centres of the samples moved off them by half a width in random
    directions, is fitted so that its derivative cancels the trace's motion,
    ``dh/dx_j = mean(trace) - trace``, while it stays near zero at the samples:
    ``min |dh/dx_j - (mean(trace) - trace)|^2 / var(trace) + mu |h|^2 / noise^2``, with
    ``mu`` the smallest (by bisection) that keeps the RMS of ``h`` over the samples within
    ``allowed`` times ``noise``. ``F + h`` then fits the samples as well as ``F`` does, to a
    fraction of the noise, and its derivative moves only by what is left: a ``removed`` near
    1 says the data do not tell a moving derivative from a constant one, whatever fits them.

    Parameters
    ----------
    X : ndarray of shape (n_samples, n_inputs)
        The inputs at the samples. [input units]
    trace : ndarray of shape (n_samples,)
        The local derivative at the samples. [load units / input units]
    column : int
        Index of the input ``x_j`` the derivative is taken by.
    noise : float
        The load's noise level (standard deviation). [load units]
    width : float
        Width of the correction's units, in standardized inputs (an RBFN's ``widths_``
        are on the same scale). [-]
    allowed : float, default=0.1
        RMS of the correction over the samples, as a fraction of ``noise``. [-]
    n_centres : int, default=300
        Units of the correction.
    every : int, default=4
        The fit takes every ``every``-th sample; ``rms`` is over all of them.
    points : ndarray of shape (n_points, n_inputs), optional
        Further inputs (a trim point) at which the correction's derivative is wanted.
        [input units]
    random_state : int, default=0
        Seed of the k-means centres.

    Returns
    -------
    HiddenMotion
    """
    X = np.asarray(X, dtype=float)
    trace = np.asarray(trace, dtype=float)
    scale = X.std(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    z = (X - X.mean(axis=0)) / scale
    rng = np.random.default_rng(random_state)
    centres = KMeans(min(n_centres, len(z[::every])), n_init=1,
                     random_state=random_state).fit(z[::every]).cluster_centers_
    # off the samples by half a width: units centred on a line the samples lie on have no
    # slope across it there
    centres += rng.normal(0.0, 0.5 * width / np.sqrt(z.shape[1]), centres.shape)

    def units(points):
        value = np.empty((len(points), len(centres)))
        slope = np.empty_like(value)
        for rows in np.array_split(np.arange(len(points)), max(1, len(points) // 2000)):
            offset = points[rows, None, :] - centres[None]
            value[rows] = np.exp(-(offset**2).sum(axis=-1) / width**2)
            # d/dx_j of each unit: the chain rule through the standardization
            slope[rows] = -2.0 * offset[..., column] / width**2 * value[rows] / scale[column]
        return value, slope

    value, slope = units(z)
    spread = trace.std()
    fit = slice(None, None, every)
    target = (trace.mean() - trace[fit]) / spread
    # the normal equations (mu P + Q) w = r for every mu at once, from the pencil (Q, P): a
    # ridge of 1e-10 of P's mean diagonal keeps P definite and only makes h smoother
    penalty = value[fit].T @ value[fit] / noise**2
    penalty += 1e-10 * np.trace(penalty) / len(centres) * np.eye(len(centres))
    gains, basis = scipy.linalg.eigh(slope[fit].T @ slope[fit] / spread**2, penalty)
    projected = basis.T @ (slope[fit].T @ target / spread)
    low, high = -12.0, 12.0  # log10 mu
    kept = None
    for _ in range(40):
        mu = 0.5 * (low + high)
        coef = basis @ (projected / (gains + 10.0**mu))
        rms = float(np.sqrt(np.mean((value @ coef) ** 2)) / noise)
        if rms <= allowed:
            kept = coef, rms
            high = mu
        else:
            low = mu
    coef, rms = kept or (coef, rms)  # none within ``allowed``: the stiffest, its rms says so
    corrected = trace + slope @ coef
    at = np.empty((0, X.shape[1])) if points is None else np.atleast_2d(points)
    shift = units((at - X.mean(axis=0)) / scale)[1] @ coef
    return HiddenMotion(float(1.0 - corrected.var() / trace.var()), corrected, rms, shift)
