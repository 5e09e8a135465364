"""Measurement noise and Dryden turbulence, seeded through numpy Generators.

References
----------
.. [1] Seed paper, "Rotorcraft Parameter Identification from Real Time Flight Data",
   Eq. 6: Y_noise = Y (1 + 2 alpha R - alpha), R uniform in [0, 1].
.. [2] MIL-F-8785C, *Flying Qualities of Piloted Airplanes*, 1980, Sec. 3.7 (Dryden forms).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy import signal


def proportional_noise(
    y: np.ndarray, alpha: float, random_state: int | np.random.Generator | None = None
) -> np.ndarray:
    """Seed paper Eq. 6 [1]: Y (1 + 2 alpha R - alpha), R ~ U[0, 1].

    Parameters
    ----------
    y : array
        Clean signal (any unit).
    alpha : float
        Noise level, e.g. 0.01 for 1 %. [-]
    random_state : int or numpy.random.Generator, optional

    Returns
    -------
    numpy.ndarray
        Noisy signal, same unit; the relative error is uniform in [-alpha, alpha].
    """
    rng = np.random.default_rng(random_state)
    y = np.asarray(y, dtype=float)
    return y * (1.0 + 2.0 * alpha * rng.uniform(0.0, 1.0, y.shape) - alpha)


def gaussian_noise(
    y: np.ndarray, level: float, random_state: int | np.random.Generator | None = None
) -> np.ndarray:
    """Add white Gaussian noise with standard deviation ``level`` times the signal's own.

    Parameters
    ----------
    y : array (n,) or (n, k)
        Clean signal(s), one per column.
    level : float
        Noise standard deviation relative to each column's standard deviation. [-]
    random_state : int or numpy.random.Generator, optional
    """
    rng = np.random.default_rng(random_state)
    y = np.asarray(y, dtype=float)
    return y + level * np.std(y, axis=0) * rng.standard_normal(y.shape)


def add_measurement_noise(
    frame: pd.DataFrame,
    columns: Sequence[str],
    level: float,
    model: str = "gaussian",
    random_state: int | np.random.Generator | None = None,
) -> pd.DataFrame:
    """Copy of a flight table with noise on the named columns.

    Parameters
    ----------
    frame : pandas.DataFrame
    columns : sequence of str
    level : float
        alpha of Eq. 6 for ``"proportional"``, relative standard deviation for
        ``"gaussian"``. [-]
    model : {"gaussian", "proportional"}
    random_state : int or numpy.random.Generator, optional
    """
    noisers = {"gaussian": gaussian_noise, "proportional": proportional_noise}
    if model not in noisers:
        raise ValueError(f"model must be one of {sorted(noisers)}, got {model!r}")
    rng = np.random.default_rng(random_state)
    out = frame.copy()
    out[list(columns)] = noisers[model](frame[list(columns)].to_numpy(), level, rng)
    return out


def dryden_turbulence(
    speed: float,
    sigma: Sequence[float] = (1.0, 1.0, 1.0),
    length_scale: Sequence[float] = (200.0, 200.0, 50.0),
    dt: float = 1.0 / 200.0,
    random_state: int | np.random.Generator | None = None,
):
    """Dryden turbulence in body axes u_g, v_g, w_g [2].

    Unit-intensity white noise is shaped by

    .. math:: H_u(s) = \\sigma_u \\sqrt{\\frac{2 L_u}{V}} \\frac{1}{1 + \\frac{L_u}{V} s},
              \\quad H_{v,w}(s) = \\sigma \\sqrt{\\frac{L}{V}}
              \\frac{1 + \\sqrt{3} \\frac{L}{V} s}{(1 + \\frac{L}{V} s)^2},

    discretised with the bilinear transform at ``dt``, so each component has standard
    deviation sigma.

    Parameters
    ----------
    speed : float
        Airspeed V, at least 1 m/s (the filters are frozen-field forms). [m/s]
    sigma : 3 floats
        RMS of u_g, v_g, w_g. [m/s]
    length_scale : 3 floats
        L_u, L_v, L_w. [m]
    dt : float
        Sample interval of the time grid the result is asked on. [s]
    random_state : int or numpy.random.Generator, optional

    Returns
    -------
    callable
        ``gusts(t) -> array (len(t), 3)`` [m/s] for a uniform grid t with step dt.
    """
    rng = np.random.default_rng(random_state)
    speed = max(float(speed), 1.0)

    # filter through five of the longest time constants first so the record is stationary
    warm_up = int(np.ceil(5.0 * max(length_scale) / speed / dt))

    def gusts(t: np.ndarray) -> np.ndarray:
        n = len(t) + warm_up
        white = rng.standard_normal((n, 3)) / np.sqrt(dt)
        out = np.empty((n, 3))
        for axis in range(3):
            tau = length_scale[axis] / speed
            if axis == 0:
                num = [sigma[0] * np.sqrt(2.0 * tau)]
                den = [tau, 1.0]
            else:
                gain = sigma[axis] * np.sqrt(tau)
                num = [gain * np.sqrt(3.0) * tau, gain]
                den = [tau**2, 2.0 * tau, 1.0]
            b, a = signal.bilinear(num, den, fs=1.0 / dt)
            out[:, axis] = signal.lfilter(b, a, white[:, axis])
        return out[warm_up:]

    return gusts
