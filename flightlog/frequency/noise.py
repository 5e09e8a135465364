"""The noise on an output: what its inputs do not explain, by the local rational method.

The coherence of windowed spectra falls for two reasons: noise, which changes from one
flight to the next, and the windows themselves, which on a sweep see the response to input
flown before they open (leakage), the same on every flight. Only the first is random error.
This module estimates it from the discrete Fourier transform of the whole record, where a
system at rest before and after shows no leakage, only a transient that is smooth in
frequency (Pintelon et al. [1]; Pintelon & Schoukens [2, ch. 7]).

Around each bin ``k`` of the record's transform the output is fitted over the ``2 n + 1``
bins ``k + r`` by a local rational model in the offset ``r`` (McKelvey & Guerin [3]),
which follows a lightly damped or unstable pole where a polynomial cannot::

    Y(k + r) = (sum_i B_i(r) U_i(k + r) + T(r)) / A(r) + V(k + r)

with ``B_i``, ``T`` (the transient) and ``A`` (``A(0) = 1``) of degree :data:`DEGREE`. It
is solved by linearised least squares reweighted by ``1 / |A|`` (:data:`ITERATIONS`
times, after Sanathanan and Koerner). The residual ``V`` over its degrees of freedom is the
noise power at ``k``: measurement noise on the output, and the input's own noise through
the system, since ``U`` is the recorded input. As a one-sided density per rad/s it is
``G_vv = 2 / (2 pi rate N) sum |V|^2 / (2 n + 1 - p)`` for ``p`` parameters.

Each grid frequency takes the bins between the (log) midpoints to its neighbours, at
least :data:`DEGREES_OF_FREEDOM` more than the parameters, moved inwards where they would
pass the first bin or the last below Nyquist. Records joined end to end are
fitted one by one (a junction's transient is not smooth in frequency) and their estimates
pooled by degrees of freedom.

References
----------
[1] R. Pintelon, J. Schoukens, G. Vandersteen, K. Barbe, Estimation of nonparametric noise
    and FRF models for multivariable systems - Part I: Theory, *Mechanical Systems and
    Signal Processing* 24 (2010) 573-595.
[2] R. Pintelon, J. Schoukens, *System Identification: A Frequency Domain Approach*, 2nd
    ed., Wiley-IEEE Press, 2012.
[3] T. McKelvey, G. Guerin, Non-parametric frequency response estimation using a local
    rational model, *IFAC Proceedings* 45(16) (16th IFAC Symposium on System
    Identification, 2012) 49-54.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: Degree of the local numerators, transient and denominator in the bin offset. [-]
DEGREE = 2
#: Fewest residual degrees of freedom of a local fit. [-]
DEGREES_OF_FREEDOM = 8
#: Reweighted least-squares passes of the local rational fit. [-]
ITERATIONS = 3


def _band_edges(frequency: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper edge of each grid frequency's share: the log midpoints. [rad/s]"""
    if frequency.size == 1:
        return frequency.copy(), frequency.copy()
    middle = np.sqrt(frequency[1:] * frequency[:-1])
    lower = np.r_[frequency[0] ** 2 / middle[0], middle]
    upper = np.r_[middle, frequency[-1] ** 2 / middle[-1]]
    return lower, upper


def _local_residual(inputs: np.ndarray, output: np.ndarray) -> tuple[float, int]:
    """Residual power and its degrees of freedom of one local rational fit.

    ``inputs`` (n_inputs, n_bins) and ``output`` (n_bins,) are the transforms over the
    fit's bins, the offset ``r`` running from -1 at the first to 1 at the last.
    """
    bins = output.size
    offset = np.linspace(-1.0, 1.0, bins)
    powers = offset[:, None] ** np.arange(DEGREE + 1)
    numerators = np.hstack([u[:, None] * powers for u in inputs] + [powers])
    denominator = -output[:, None] * powers[:, 1:]
    design = np.hstack([numerators, denominator])
    degrees = bins - design.shape[1]
    denominator_value = np.ones(bins)
    for _ in range(ITERATIONS):
        weight = np.abs(denominator_value)[:, None]
        coefficients = np.linalg.lstsq(design / weight, output / weight[:, 0], rcond=None)[0]
        denominator_value = 1.0 + powers[:, 1:] @ coefficients[numerators.shape[1]:]
    residual = output - numerators @ coefficients[:numerators.shape[1]] / denominator_value
    return float(np.sum(np.abs(residual) ** 2)), degrees


def _one_record(inputs: np.ndarray, output: np.ndarray, rate: float,
                frequency: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Noise density [unit^2 / (rad/s)] and degrees of freedom at each grid frequency."""
    samples = output.size
    input_bins = np.fft.rfft(inputs - inputs.mean(axis=1, keepdims=True), axis=1)
    output_bins = np.fft.rfft(output - output.mean())
    spacing = 2.0 * np.pi * rate / samples
    parameters = (inputs.shape[0] + 2) * (DEGREE + 1) - 1
    least = (parameters + DEGREES_OF_FREEDOM + 1) // 2
    lower, upper = _band_edges(frequency)
    density, degrees = np.zeros(frequency.size), np.zeros(frequency.size)
    usable = output_bins.size - 2  # bins 1 .. size - 2: neither the mean nor Nyquist
    for i, omega in enumerate(frequency):
        covering = int(np.ceil((upper[i] - lower[i]) / (2.0 * spacing)))
        half = max(least, min(covering, (usable - 1) // 2))
        if 2 * half + 1 > usable:
            continue
        # centred on the frequency, moved inwards at the ends of the record's bins
        first = min(max(1, int(round(omega / spacing)) - half), usable - 2 * half)
        last = first + 2 * half + 1
        power, dof = _local_residual(input_bins[:, first:last], output_bins[first:last])
        density[i] = 2.0 / (2.0 * np.pi * rate * samples) * power / dof
        degrees[i] = dof
    return density, degrees


def noise_autospectrum(inputs: np.ndarray, output: np.ndarray, rate: float,
                       frequency: np.ndarray, starts: Sequence[int] = ()) -> np.ndarray:
    """One-sided density of the output noise the inputs do not explain, on a grid.

    Parameters
    ----------
    inputs : array (n_inputs, n_samples)
        Recorded inputs.
    output : array (n_samples,)
        Recorded output.
    rate : float
        Sample rate. [Hz]
    frequency : array (n_f,)
        Grid, increasing. [rad/s]
    starts : sequence of int
        Samples at which further records joined end to end begin.

    Returns
    -------
    array (n_f,)
        ``G_vv`` [output unit^2 / (rad/s)]; NaN where no record is long enough for a fit
        near that frequency.
    """
    inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
    output = np.asarray(output, dtype=float)
    frequency = np.asarray(frequency, dtype=float)
    bounds = [0, *sorted(int(s) for s in starts if 0 < s < output.size), output.size]
    pooled, degrees = np.zeros(frequency.size), np.zeros(frequency.size)
    for begin, end in zip(bounds[:-1], bounds[1:], strict=True):
        density, dof = _one_record(inputs[:, begin:end], output[begin:end], rate, frequency)
        pooled += density * dof
        degrees += dof
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(degrees > 0, pooled / degrees, np.nan)
