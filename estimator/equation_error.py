"""Equation-error ordinary least squares: the classical baseline for the delta method.

Each output is regressed on all inputs plus a bias,

.. math::

    y = \\theta_0 + \\sum_j \\theta_j x_j + e, \\qquad
    \\hat\\theta = (A^T A)^{-1} A^T y, \\qquad
    \\operatorname{cov}\\hat\\theta = \\hat s^2 (A^T A)^{-1}, \\quad
    \\hat s^2 = \\frac{\\lVert y - A\\hat\\theta \\rVert^2}{n - n_\\theta}

with ``A = [1, X]``; the coefficients are the derivatives and their standard errors come
from the residual variance [1]. These standard errors assume white residuals; flight-test
residuals are coloured, so they are optimistic, typically by a factor of 2-5 [1, sec. 6.8].

References
----------
.. [1] Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA 2015, ch. 6
   (equation error method, least squares, accuracy of the estimates).
.. [2] Klein, V., Morelli, E. A., *Aircraft System Identification*, AIAA 2006, ch. 5.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg
import scipy.stats
from sklearn.utils.validation import check_array

from estimator.delta import resolve_deltas
from estimator.identifiability import assess_identifiability
from estimator.result import DerivativeTable


def equation_error(
    X,
    y,
    *,
    input_names: Sequence[str] | None = None,
    output_names: Sequence[str] | None = None,
    confidence_level: float = 0.95,
    output_scale: Sequence[float] | None = None,
    vif_max: float = 100.0,
) -> DerivativeTable:
    """Derivatives by equation-error OLS with bias, standard errors from the residual variance.

    Parameters
    ----------
    X : array-like of shape (n_samples, n_inputs)
        Regressors, e.g. p r [rad/s], beta [rad], controls [rad].
    y : array-like of shape (n_samples,) or (n_samples, n_outputs)
        Outputs, e.g. pdot rdot [rad/s^2].
    input_names, output_names : sequence of str or None
        Names for the table (default ``x0, ...`` and ``y0, ...``).
    confidence_level : float, default=0.95
        Coverage of the Student-t interval. [-]
    output_scale : sequence of float or None
        Factor per output applied to every reported number. [-]
    vif_max : float, default=100.0
        Collinearity limit, see :func:`estimator.identifiability.assess_identifiability`.

    Returns
    -------
    DerivativeTable
        Method ``"ols"``; ``median`` and ``spread`` are NaN, ``traces`` None.
    """
    X = check_array(X, dtype=float)
    y = check_array(y, ensure_2d=False, dtype=float)
    if len(y) != len(X):
        raise ValueError(f"X has {len(X)} samples but y has {len(y)}")
    Y = y.reshape(len(y), -1)
    n, n_in = X.shape
    n_out = Y.shape[1]
    if n <= n_in + 1:
        raise ValueError(f"OLS needs more samples than parameters ({n_in + 1}), got {n}")
    input_names = tuple(input_names or [f"x{j}" for j in range(n_in)])
    output_names = tuple(output_names or ([f"y{k}" for k in range(n_out)] if n_out > 1
                                          else ["y"]))
    if len(input_names) != n_in or len(output_names) != n_out:
        raise ValueError(f"need {n_in} input and {n_out} output names, got "
                         f"{len(input_names)} and {len(output_names)}")
    scale = np.ones(n_out) if output_scale is None else np.asarray(output_scale, float)

    design = np.column_stack([np.ones(n), X])
    theta, _, rank, _ = scipy.linalg.lstsq(design, Y)
    resid = Y - design @ theta
    dof = n - rank
    s2 = (resid**2).sum(axis=0) / dof
    cov_unit = scipy.linalg.pinvh(design.T @ design)
    se = np.sqrt(np.outer(np.diag(cov_unit)[1:], s2))
    half = scipy.stats.t.ppf(0.5 + confidence_level / 2, dof) * se
    value = (theta[1:] * scale).T
    std = (se * scale).T

    ident = assess_identifiability(X, resolve_deltas(X, input_names), input_names=input_names,
                                   vif_max=vif_max)
    nan = np.full(n_out * n_in, np.nan)
    return DerivativeTable(
        output=tuple(o for o in output_names for _ in range(n_in)),
        input=input_names * n_out,
        value=value.ravel(), std=std.ravel(),
        ci_low=(value - (half * scale).T).ravel(), ci_high=(value + (half * scale).T).ravel(),
        method="ols", identifiable=np.tile(ident.identifiable, n_out),
        note=tuple(ident.reason) * n_out, median=nan, spread=nan,
        confidence_level=confidence_level,
    )
