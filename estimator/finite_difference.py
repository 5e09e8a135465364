"""Finite differences along a trim sweep: the seed paper's reference derivatives.

On a sweep of trim points (e.g. 70 speeds from 0 to 70 m/s, seed paper "Generation of
Simulated Data"), the derivative of a trim force or moment with respect to the sweep variable
is the central difference between neighbouring trim points,

.. math::

    \\frac{dY}{du}\\bigg|_i \\approx \\frac{Y_{i+1} - Y_{i-1}}{u_{i+1} - u_{i-1}}

(second-order one-sided at the ends, non-uniform spacing allowed, via ``numpy.gradient``).
It is exact for noise-free data in the limit of dense points and amplifies noise in
proportion to ``1 / spacing`` (the seed paper's Tables 1-2).

References
----------
.. [1] Seed paper, Tables 1-2 and Figs. 5-11 (``shared/seed/rbfn_rotorcraft_paper.txt``).
.. [2] Fornberg, B., Generation of finite difference formulas on arbitrarily spaced grids,
   *Mathematics of Computation* 51 (1988) 699-706.
"""

from __future__ import annotations

import numpy as np


def trim_sweep_derivative(sweep, values) -> np.ndarray:
    """Derivative of trim values along a sweep variable by central differences.

    Parameters
    ----------
    sweep : array-like of shape (n_points,)
        Sweep variable at each trim point, e.g. forward speed. [m/s]
    values : array-like of shape (n_points,) or (n_points, n_outputs)
        Trim forces, moments or controls at those points. [output units]

    Returns
    -------
    ndarray, shape of ``values``
        dY/d(sweep) at each trim point, in the order given. [output units / sweep units]

    Raises
    ------
    ValueError
        If fewer than 3 points, lengths differ, or two points share a sweep value.
    """
    x = np.asarray(sweep, dtype=float)
    y = np.asarray(values, dtype=float)
    if x.ndim != 1 or len(x) < 3 or len(y) != len(x):
        raise ValueError(f"need >= 3 trim points with one value each, got sweep shape "
                         f"{x.shape} and values shape {y.shape}")
    order = np.argsort(x, kind="stable")
    if np.any(np.diff(x[order]) <= 0):
        raise ValueError("sweep values must be distinct")
    slope = np.gradient(y[order], x[order], axis=0, edge_order=2)
    out = np.empty_like(slope)
    out[order] = slope
    return out
