"""Tischler's cost of a model's frequency response against a measured one.

.. math::

    J = \\frac{20}{n} \\sum_{k=1}^{n} W_\\gamma(\\omega_k) \\left[ W_g
        (|T_c| - |T|)^2 + W_p (\\angle T_c - \\angle T)^2 \\right],
    \\qquad W_\\gamma = \\left[1.58 \\left(1 - e^{-\\gamma^2}\\right)\\right]^2

with magnitudes in dB, phases in degrees, ``W_g = 1``, ``W_p = 0.01745`` and ``n = 20``
frequencies spaced evenly in log over the coherent range (first to last point with coherence
at least 0.6), of which those less coherent are left out (``n`` counts those kept) [1, Eq.
10.17-10.19]. ``J <= 100`` is an acceptable fit, ``J <= 50`` a close one [1, Sec. 10.6].
The coherence enters squared in the exponent, ``exp(-gamma^2)``, as published.

References
----------
[1] M. B. Tischler, R. K. Remple, *Aircraft and Rotorcraft System Identification*, 2nd ed.,
    AIAA, 2012, ch. 10.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from flightlog.errors import FlightLogError

GAIN_WEIGHT = 1.0       # W_g [1/dB^2]
PHASE_WEIGHT = 0.01745  # W_p [1/deg^2]
COST_POINTS = 20
#: Least coherence of a point taken into the cost and the handling-qualities metrics. [-]
MIN_COHERENCE = 0.6
ACCEPTABLE = 100.0
CLOSE = 50.0


class CostError(FlightLogError, ValueError):
    """A measured response with no coherent range to compare a model on."""


def coherence_weight(coherence: np.ndarray) -> np.ndarray:
    """``W_gamma = [1.58 (1 - exp(-gamma^2))]^2``: 1.0 at gamma^2 = 1, 0.56 at 0.6. [-]"""
    return (1.58 * (1.0 - np.exp(-np.asarray(coherence, dtype=float)))) ** 2


def coherent_range(frequency: np.ndarray, coherence: np.ndarray,
                   minimum: float = MIN_COHERENCE) -> tuple[float, float]:
    """First and last grid frequency whose coherence is at least ``minimum``. [rad/s]"""
    coherent = np.flatnonzero(np.asarray(coherence) >= minimum)
    if coherent.size < 2:
        raise CostError(f"no coherent range: {coherent.size} of {len(coherence)} points have "
                        f"coherence >= {minimum}")
    return float(frequency[coherent[0]]), float(frequency[coherent[-1]])


def tischler_cost(frequency: np.ndarray, measured: np.ndarray, coherence: np.ndarray,
                  model: Callable[[np.ndarray], np.ndarray],
                  band: tuple[float, float] | None = None, points: int = COST_POINTS) -> float:
    """J of ``model`` against a measured response.

    Parameters
    ----------
    frequency : array (n_f,)
        Grid of the measured response. [rad/s]
    measured : array (n_f,), complex
        Measured response. [output / input]
    coherence : array (n_f,)
        Its coherence (partial, for a conditioned response). [-]
    model : callable
        ``model(omega [rad/s]) -> complex response`` in the same units.
    band : (float, float), optional
        Range of the cost [rad/s]; default the coherent range.
    points : int
        Frequencies of the cost, log-spaced over the band.

    Returns
    -------
    float
        J. [-]
    """
    frequency = np.asarray(frequency, dtype=float)
    low, high = band or coherent_range(frequency, coherence)
    omega = np.geomspace(low, high, points)
    at = np.log(omega)
    grid = np.log(frequency)
    magnitude = np.interp(at, grid, 20.0 * np.log10(np.abs(measured)))
    phase = np.interp(at, grid, np.unwrap(np.angle(measured)))
    coherent = np.interp(at, grid, coherence)
    keep = coherent >= MIN_COHERENCE
    if not keep.any():
        raise CostError(f"no cost frequency of {low:.3g}-{high:.3g} rad/s is coherent")
    weight = coherence_weight(coherent)
    predicted = np.asarray(model(omega))
    gain_error = 20.0 * np.log10(np.abs(predicted)) - magnitude
    phase_error = np.rad2deg(np.angle(predicted * np.exp(-1j * phase)))
    terms = weight * (GAIN_WEIGHT * gain_error**2 + PHASE_WEIGHT * phase_error**2)
    return float(20.0 / keep.sum() * np.sum(terms[keep]))
