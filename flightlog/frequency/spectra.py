"""Spectra, coherence, random error and frequency responses of sampled signals.

Conventions (Tischler & Remple [1], ch. 7-8; Bendat & Piersol [2], ch. 9 and 11):

- **Grid.** Everything is evaluated on an explicit frequency grid ``frequency`` [rad/s],
  returned beside every result; :func:`log_grid` makes the usual log-spaced one.
- **Windows.** Each window length ``T_w`` [s] cuts the record into segments of
  ``N = T_w rate`` samples that overlap by ``OVERLAP`` (80 %, as in CIFER [1, Sec. 7.6]);
  each segment has its mean removed and is tapered by a periodic Hann window ``w[n]``.
- **Transform.** The finite Fourier transform of a tapered segment at each grid frequency,
  ``X(omega) = sum_n w[n] x[n] exp(-j omega n dt)``. A chirp-z transform
  (``scipy.signal.CZT``) evaluates equally spaced frequencies only; a log-spaced grid is
  not such a contour, and at the grid sizes used here (100 frequencies) the transform as
  one matrix product is faster than a CZT per equally spaced band (measured 0.04 s against
  0.07 s per band for an hour at 100 Hz), so grids that are equally spaced go through
  ``scipy.signal.CZT`` and all others through the product; tests check both agree.
- **Power normalisation.** One-sided densities per unit circular frequency,
  ``G_xy = 2 / (2 pi rate sum w^2) mean(conj(X) Y)`` [unit_x unit_y / (rad/s)], so that the
  variance of a signal is the integral of its autospectrum over 0..pi rate rad/s.
- **Response and coherence.** ``H = G_xy / G_xx``, ``gamma^2 = |G_xy|^2 / (G_xx G_yy)``.
  With secondary inputs (conditioning, [2, ch. 7]) ``H`` is the primary row of
  ``G_xx^-1 G_xy`` at each frequency, the coherence the partial coherence of the primary
  input, and the multiple coherence ``G_yx G_xx^-1 G_xy / G_yy`` is given beside.
- **Random error** of the magnitude ratio, relative (the phase error in radians is the
  same number) [2, Eq. 9.73 and 9.90]::

      eps_r = sqrt(1 - gamma^2) / (|gamma| sqrt(2 (n_d - q + 1)))

  with ``q`` inputs and ``n_d`` the number of independent averages. Overlapped segments
  are not independent: after Welch [3], ``n_d = K / (1 + 2 sum_k (1 - k/K) rho_k^2)`` for
  ``K`` segments, ``rho_k = sum w[n] w[n + k D] / sum w^2`` at the segment step ``D``. For
  the Hann window at 80 % overlap ``1 + 2 sum rho_k^2`` is 2.41 (:data:`OVERLAP_FACTOR`):
  K overlapped segments are worth about K / 2.41 independent ones.
- **Which coherence.** In the random error ``gamma^2`` is the coherence the output's
  noise alone leaves, ``(1 - gamma^2) / gamma^2 = G_vv / (|H|^2 G_11)``, with ``G_vv`` the
  noise density of :mod:`flightlog.frequency.noise` and ``G_11`` the primary input's
  autospectrum (conditioned on the others): the scatter a repeat of the same input would
  show. The windows also lose coherence to leakage (the response, inside a window, to
  input flown before it opened): the same error on every repeat of one sweep, a different
  one for each random input or each pilot's sweep. The same form on the windows'
  coherence, which counts both, is the coherence error, what CIFER reports as random
  error. Where no noise density can be had (a record too short for the local fit) the
  random error is the coherence error.
- **Composite** [1, Sec. 8.6]: the spectral matrices of the window lengths are averaged at
  each frequency with weights ``1 / eps^2``, ``eps`` the coherence error of that window
  there, a window taking part only from two of its periods up (``omega >= 4 pi / T_w``)
  and with at least ``MIN_DEGREES`` degrees of freedom ``n_d - q + 1`` for its ``q``
  inputs. The composite response, coherences and errors follow from the averaged matrix
  (the random error with the record's noise density), with ``n_d`` the same
  weighted average of the windows' ``n_d``; the windows being cut from the same record,
  their errors are not independent and are not pooled as if they were.

References
----------
[1] M. B. Tischler, R. K. Remple, *Aircraft and Rotorcraft System Identification*, 2nd ed.,
    AIAA, 2012, ch. 7 (spectral functions, windows, random error) and 8 (MISO
    conditioning, composite windowing).
[2] J. S. Bendat, A. G. Piersol, *Random Data: Analysis and Measurement Procedures*, 4th
    ed., Wiley, 2010, ch. 7 (multiple-input systems) and 9 (statistical errors).
[3] P. D. Welch, The use of fast Fourier transform for the estimation of power spectra,
    *IEEE Trans. Audio Electroacoustics* AU-15 (1967) 70-73.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.signal

from flightlog.errors import FlightLogError
from flightlog.frequency.noise import noise_autospectrum

#: Overlap of consecutive segments, a fraction of the window length. [-]
OVERLAP = 0.8
#: Taper of each segment (``scipy.signal.get_window`` name, periodic).
TAPER = "hann"
#: Fewest periods of a frequency inside a window for the window to estimate it. [-]
PERIODS_PER_WINDOW = 2.0
#: Fewest degrees of freedom ``n_d - q + 1`` of a window for ``q`` inputs: a window with
#: fewer averages than inputs gives a spectral matrix of too low a rank, and a coherence of
#: one whatever the data. [-]
MIN_DEGREES = 2.0
#: Default number of window lengths of the composite. [-]
WINDOW_COUNT = 5


class SpectralError(FlightLogError, ValueError):
    """Signals or a grid from which no spectrum can be formed."""


def log_grid(omega_min: float, omega_max: float, points: int = 100) -> np.ndarray:
    """``points`` frequencies spaced evenly in log from ``omega_min`` to ``omega_max``. [rad/s]"""
    if not 0.0 < omega_min < omega_max:
        raise SpectralError(f"frequency range must have 0 < min < max, got {omega_min} to "
                            f"{omega_max} rad/s")
    return np.geomspace(omega_min, omega_max, points)


def window_lengths(duration: float, omega_min: float, count: int = WINDOW_COUNT) -> np.ndarray:
    """Window lengths chosen from a record [s], longest first.

    The longest is half the record [1, Sec. 7.6], but no longer than four periods of the
    lowest frequency of interest (``8 pi / omega_min``: longer windows add resolution
    there at the cost of averages); the others are spaced evenly in log down to an eighth
    of it.

    Parameters
    ----------
    duration : float
        Record length. [s]
    omega_min : float
        Lowest frequency of interest. [rad/s]
    count : int
        Number of windows.
    """
    longest = min(duration / 2.0, 4.0 * 2.0 * np.pi / omega_min)
    return np.geomspace(longest, longest / 8.0, count) if count > 1 else np.array([longest])


def overlap_factor(samples: int, step: int, taper: str = TAPER) -> float:
    """``1 + 2 sum_k rho_k^2`` of Welch [3] for segments ``step`` samples apart. [-]"""
    window = scipy.signal.get_window(taper, samples)
    power = float(window @ window)
    lags = np.arange(step, samples, step)
    rho = np.array([window[:-lag] @ window[lag:] / power for lag in lags])
    return 1.0 + 2.0 * float(np.sum(rho**2))


def effective_averages(segments: int, samples: int, step: int, taper: str = TAPER) -> float:
    """Independent averages ``n_d`` of ``segments`` overlapped segments (Welch [3]). [-]"""
    window = scipy.signal.get_window(taper, samples)
    power = float(window @ window)
    lags = np.arange(1, segments)
    rho = np.array([window[:-k * step] @ window[k * step:] / power if k * step < samples
                    else 0.0 for k in lags])
    return segments / (1.0 + 2.0 * float(np.sum((1.0 - lags / segments) * rho**2)))


def _equally_spaced(frequency: np.ndarray) -> bool:
    steps = np.diff(frequency)
    return frequency.size > 2 and bool(np.allclose(steps, steps[0], rtol=1e-9, atol=0.0))


def segment_transforms(signals: np.ndarray, rate: float, window: float,
                       frequency: np.ndarray, overlap: float = OVERLAP,
                       taper: str = TAPER) -> tuple[np.ndarray, float]:
    """Finite Fourier transforms of the overlapped tapered segments of each signal.

    Parameters
    ----------
    signals : array (n_signals, n_samples)
        Uniformly sampled signals.
    rate : float
        Sample rate. [Hz]
    window : float
        Window length. [s]
    frequency : array (n_f,)
        Grid. [rad/s]
    overlap : float
        Overlap of consecutive segments. [-]
    taper : str
        ``scipy.signal.get_window`` name.

    Returns
    -------
    transforms : array (n_signals, n_segments, n_f), complex
        ``sum_n w[n] (x[n] - mean x) exp(-j omega n / rate)`` per segment. [unit]
    averages : float
        Independent averages ``n_d`` of the segments. [-]
    """
    signals = np.atleast_2d(np.asarray(signals, dtype=float))
    samples = int(round(window * rate))
    if samples < 8 or samples > signals.shape[1]:
        raise SpectralError(f"window of {window:.3g} s ({samples} samples) does not fit a "
                            f"record of {signals.shape[1]} samples at {rate:g} Hz")
    step = max(1, int(round(samples * (1.0 - overlap))))
    taper_values = scipy.signal.get_window(taper, samples)
    cut = np.lib.stride_tricks.sliding_window_view(signals, samples, axis=1)[:, ::step]
    segments = cut.shape[1]
    flat = cut.reshape(-1, samples)
    if _equally_spaced(frequency):
        spacing = (frequency[1] - frequency[0]) / rate
        transform = scipy.signal.CZT(samples, frequency.size, w=np.exp(-1j * spacing),
                                     a=np.exp(1j * frequency[0] / rate))
        kernel_sum = transform(taper_values)
        transforms = transform(flat * taper_values)
    else:
        phase = np.outer(np.arange(samples) / rate, frequency)
        cosine, sine = taper_values[:, None] * np.cos(phase), taper_values[:, None] * np.sin(phase)
        kernel_sum = cosine.sum(axis=0) - 1j * sine.sum(axis=0)
        # two real products: the complex product would first copy the segments to complex
        transforms = flat @ cosine - 1j * (flat @ sine)
    transforms -= flat.mean(axis=1)[:, None] * kernel_sum
    transforms = transforms.reshape(signals.shape[0], segments, frequency.size)
    return transforms, effective_averages(segments, samples, step, taper)


def spectral_matrix(transforms: np.ndarray, rate: float, window: float,
                    taper: str = TAPER) -> np.ndarray:
    """Auto and cross spectra of every pair of signals, shape (n_f, n_signals, n_signals).

    ``G[f, i, j] = 2 / (2 pi rate sum w^2) mean_segments(conj(X_i) X_j)``, one-sided,
    per rad/s. [unit_i unit_j / (rad/s)]
    """
    taper_values = scipy.signal.get_window(taper, int(round(window * rate)))
    scale = 2.0 / (2.0 * np.pi * rate * float(taper_values @ taper_values))
    segments = transforms.shape[1]
    return scale / segments * np.einsum("isf,jsf->fij", transforms.conj(), transforms)


@dataclass(frozen=True)
class FrequencyResponse:
    """A frequency response with its coherence and random error on its grid.

    Attributes
    ----------
    frequency : array (n_f,)
        Grid. [rad/s]
    response : array (n_f,), complex
        Output over primary input. [output unit / input unit]
    coherence : array (n_f,)
        Ordinary coherence, or with secondary inputs the partial coherence of the primary
        input. [-]
    multiple_coherence : array (n_f,)
        Coherence of the output with all inputs together (the ordinary one for a single
        input). [-]
    random_error : array (n_f,)
        Relative random error of the magnitude from the output's noise; also the phase
        error in radians. [-]
    coherence_error : array (n_f,)
        The same from the windows' coherence: noise and window leakage. [-]
    averages : array (n_f,)
        Independent averages ``n_d`` behind each point. [-]
    input_autospectrum, output_autospectrum : array (n_f,)
        ``G_xx`` of the primary input and ``G_yy`` of the output. [unit^2 / (rad/s)]
    noise_autospectrum : array (n_f,)
        ``G_vv``, the output's noise density behind the random error. [unit^2 / (rad/s)]
    conditioned : bool
        Whether secondary inputs were conditioned out.
    windows : tuple of float
        Window lengths of the composite. [s]
    """

    frequency: np.ndarray
    response: np.ndarray
    coherence: np.ndarray
    multiple_coherence: np.ndarray
    random_error: np.ndarray
    coherence_error: np.ndarray
    averages: np.ndarray
    input_autospectrum: np.ndarray
    output_autospectrum: np.ndarray
    noise_autospectrum: np.ndarray
    conditioned: bool
    windows: tuple[float, ...]

    @property
    def magnitude_db(self) -> np.ndarray:
        """``20 log10 |H|``. [dB]"""
        return 20.0 * np.log10(np.abs(self.response))

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase, unwrapped along the grid from its lowest frequency, that one in
        (-180, 180]. [deg]"""
        return np.rad2deg(np.unwrap(np.angle(self.response)))


def _from_matrix(matrix: np.ndarray, averages: np.ndarray,
                 noise: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Response of the last signal to the first, conditioned on those between; the random
    error from the output's noise density ``noise`` where it is finite, else from the
    coherence."""
    inputs = matrix.shape[1] - 1
    gxx, gxy, gyy = matrix[:, :inputs, :inputs], matrix[:, :inputs, inputs], \
        matrix[:, inputs, inputs].real
    solved = np.linalg.solve(gxx, gxy[..., None])[..., 0]
    multiple = np.clip((gxy.conj() * solved).sum(axis=1).real / gyy, 0.0, 1.0)
    if inputs == 1:
        g11, g1y, gyy_rest = gxx[:, 0, 0].real, gxy[:, 0], gyy
    else:
        # spectra of the primary input and the output with the secondary inputs removed
        rest = gxx[:, 1:, 1:]
        to_rest = np.linalg.solve(rest, np.stack([gxx[:, 1:, 0], gxy[:, 1:]], axis=-1))
        g11 = (gxx[:, 0, 0] - np.einsum("fr,fr->f", gxx[:, 0, 1:], to_rest[..., 0])).real
        g1y = gxy[:, 0] - np.einsum("fr,fr->f", gxx[:, 0, 1:], to_rest[..., 1])
        gyy_rest = (gyy - np.einsum("fr,fr->f", gxy[:, 1:].conj(), to_rest[..., 1])).real
    partial = np.clip(np.abs(g1y) ** 2 / (g11 * gyy_rest), 1e-12, 1.0)
    degrees = np.maximum(averages - inputs + 1, 1.0)
    coherence_error = np.sqrt((1.0 - partial) / (2.0 * degrees * partial))
    random_error = coherence_error
    if noise is not None:
        signal = np.abs(solved[:, 0]) ** 2 * g11
        random_error = np.where(np.isfinite(noise),
                                np.sqrt(noise / (2.0 * degrees * signal)), coherence_error)
    return {"response": solved[:, 0], "coherence": partial, "multiple_coherence": multiple,
            "random_error": random_error, "coherence_error": coherence_error,
            "input_autospectrum": gxx[:, 0, 0].real, "output_autospectrum": gyy}


def frequency_responses(inputs: np.ndarray, outputs: np.ndarray, rate: float,
                        frequency: np.ndarray, windows: np.ndarray | None = None,
                        overlap: float = OVERLAP, taper: str = TAPER,
                        starts: Sequence[int] = ()) -> list[FrequencyResponse]:
    """Composite frequency responses of each output to the first input.

    Parameters
    ----------
    inputs : array (n_samples,) or (n_inputs, n_samples)
        The primary input first; any further rows are secondary inputs conditioned out.
    outputs : array (n_samples,) or (n_outputs, n_samples)
    rate : float
        Sample rate. [Hz]
    frequency : array (n_f,)
        Grid. [rad/s]
    windows : array, optional
        Window lengths [s]; default :func:`window_lengths` of the record.
    overlap : float
        Overlap of consecutive segments. [-]
    taper : str
        Segment taper.
    starts : sequence of int
        Samples at which further records joined end to end begin (for the noise density).

    Returns
    -------
    list of FrequencyResponse
        One per output.

    Raises
    ------
    SpectralError
        Signals of different lengths, non-finite samples, an input that does not move, a
        grid outside (0, Nyquist), or windows that do not fit the record.
    """
    inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
    outputs = np.atleast_2d(np.asarray(outputs, dtype=float))
    frequency = np.asarray(frequency, dtype=float)
    if inputs.shape[1] != outputs.shape[1]:
        raise SpectralError(f"inputs have {inputs.shape[1]} samples, outputs "
                            f"{outputs.shape[1]}")
    if not (np.isfinite(inputs).all() and np.isfinite(outputs).all()):
        raise SpectralError("signals hold non-finite samples (gaps must be cut out first)")
    if frequency.min() <= 0.0 or frequency.max() >= np.pi * rate:
        raise SpectralError(f"grid {frequency.min():.3g}-{frequency.max():.3g} rad/s must lie "
                            f"inside (0, {np.pi * rate:.4g}) rad/s, the Nyquist range")
    still = np.flatnonzero(np.ptp(inputs, axis=1) == 0.0)
    if still.size:
        raise SpectralError(f"input row {still[0]} does not move: nothing to condition on or "
                            "respond to")
    duration = inputs.shape[1] / rate
    windows = window_lengths(duration, frequency.min()) if windows is None else \
        np.asarray(windows, dtype=float)
    per_window = []
    for window in windows:
        transforms, averages = segment_transforms(np.vstack([inputs, outputs]), rate,
                                                  window, frequency, overlap, taper)
        per_window.append((spectral_matrix(transforms, rate, window, taper), averages,
                           frequency >= PERIODS_PER_WINDOW * 2.0 * np.pi / window))
    inputs_count = inputs.shape[0]
    responses = []
    for k in range(outputs.shape[0]):
        chosen = [*range(inputs_count), inputs_count + k]
        matrices, weights, averages = [], [], []
        enough = [n_d - inputs_count + 1 >= MIN_DEGREES for _, n_d, _ in per_window]
        for (matrix, n_d, valid), sufficient in zip(per_window, enough, strict=True):
            sub = matrix[:, chosen][:, :, chosen]
            error = _from_matrix(sub, np.full(frequency.size, n_d))["coherence_error"]
            matrices.append(sub)
            weights.append(np.where(valid & sufficient, 1.0 / np.maximum(error, 1e-12) ** 2,
                                    0.0))
            averages.append(n_d)
        weights = np.array(weights)
        # below every window's two periods the longest window with the degrees of freedom
        # (else the one with most averages) alone
        fallback = enough.index(True) if any(enough) else len(per_window) - 1
        weights[fallback, weights.sum(axis=0) == 0.0] = 1.0
        weights /= weights.sum(axis=0)
        matrix = np.einsum("wf,wfij->fij", weights, np.array(matrices))
        n_d = weights.T @ np.array(averages)
        noise = noise_autospectrum(inputs, outputs[k], rate, frequency, starts)
        parts = _from_matrix(matrix, n_d, noise)
        responses.append(FrequencyResponse(frequency=frequency, averages=n_d,
                                           noise_autospectrum=noise,
                                           conditioned=inputs_count > 1,
                                           windows=tuple(float(w) for w in windows), **parts))
    return responses


def frequency_response(inputs: np.ndarray, output: np.ndarray, rate: float,
                       frequency: np.ndarray, windows: np.ndarray | None = None,
                       overlap: float = OVERLAP, taper: str = TAPER,
                       starts: Sequence[int] = ()) -> FrequencyResponse:
    """The composite response of one output; see :func:`frequency_responses`."""
    return frequency_responses(inputs, output, rate, frequency, windows, overlap, taper,
                               starts)[0]


#: ``1 + 2 sum rho_k^2`` for the Hann taper at 80 % overlap (long records). [-]
OVERLAP_FACTOR = overlap_factor(1000, 200)
