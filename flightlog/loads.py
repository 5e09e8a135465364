"""Forces and moments from accelerations: the physics that turns a recording into loads.

Forces from the specific force at the CG, ``[X, Y, Z] = m [ax, ay, az]`` (the accelerometer
senses every force but gravity). Moments from Euler's equations with the full body-axis inertia
tensor, Ixz included ([1], Eq. 3.57)::

    [L, M, N] = J omega_dot + omega x (J omega),   J = [[Ixx, 0, -Ixz], [0, Iyy, 0], [-Ixz, 0, Izz]]

An accelerometer away from the CG at ``r`` senses ``a_cg + omega_dot x r + omega x (omega x r)``;
that is taken off before the forces are formed.

When the recording has no angular accelerations they are derived from the rates by a
Savitzky-Golay differentiator ([2]): a quadratic fitted by least squares over a sliding window of
``window`` seconds, differentiated at its centre. It is exact for rates that are quadratic over
the window and attenuates content above about ``1 / window`` Hz; a step in a rate becomes a pulse
about one window wide whose area equals the step, instead of an impulse. Null samples stay null
and each run between them is differentiated on its own.

References
----------
[1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., Blackwell, 2007, Sec. 3.2.
[2] A. Savitzky, M. J. E. Golay, "Smoothing and differentiation of data by simplified least
    squares procedures", Analytical Chemistry 36(8), 1964.
"""

from __future__ import annotations

import numpy as np

from flightlog.aircraft import Aircraft

DERIVATIVE_WINDOW = 0.1  # [s]
RATES = ("p", "q", "r")
RATE_DERIVATIVES = ("pdot", "qdot", "rdot")
ACCELERATIONS = ("ax", "ay", "az")


def savgol_derivative(values: np.ndarray, rate: float, window: float = DERIVATIVE_WINDOW
                      ) -> np.ndarray:
    """Time derivative of uniformly sampled ``values`` by a quadratic Savitzky-Golay filter.

    Each run of finite samples is differentiated on its own, the fit at either end of a run
    taken one-sided over the run's first or last window; null samples stay null, and a run
    shorter than the window gives nulls.

    Parameters
    ----------
    values : numpy.ndarray
        Samples on a uniform time base, NaN where null.
    rate : float
        Sample rate. [Hz]
    window : float
        Width of the fitting window; widened to at least 5 samples, odd. [s]

    Returns
    -------
    numpy.ndarray
        The derivative, in ``values``' unit per second.
    """
    from scipy.signal import savgol_filter  # imported here: scipy.signal takes ~1 s to load

    length = max(5, int(round(window * rate)) | 1)
    out = np.full(values.size, np.nan)
    finite = np.concatenate([[False], np.isfinite(values), [False]])
    edges = np.flatnonzero(np.diff(finite.astype(np.int8)))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        if stop - start >= length:
            out[start:stop] = savgol_filter(values[start:stop], length, polyorder=2, deriv=1,
                                            delta=1.0 / rate, mode="interp")
    return out


def euler_moments(omega: np.ndarray, omega_dot: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    """Moments that produce the given rotation: ``J omega_dot + omega x (J omega)``.

    Parameters
    ----------
    omega : numpy.ndarray, shape (n, 3)
        Body rates p, q, r. [rad/s]
    omega_dot : numpy.ndarray, shape (n, 3)
        Angular accelerations. [rad/s^2]
    inertia : numpy.ndarray, shape (3, 3)
        Body-axis inertia tensor J. [kg m^2]

    Returns
    -------
    numpy.ndarray, shape (n, 3)
        L, M, N. [N m]
    """
    return omega_dot @ inertia.T + cross(omega, omega @ inertia.T)


def specific_force_at_cg(measured: np.ndarray, omega: np.ndarray, omega_dot: np.ndarray,
                         position: np.ndarray) -> np.ndarray:
    """Move accelerometer readings from ``position`` to the CG.

    Parameters
    ----------
    measured : numpy.ndarray, shape (n, 3)
        Specific force at the sensor, body axes. [m/s^2]
    omega, omega_dot : numpy.ndarray, shape (n, 3)
        Body rates [rad/s] and angular accelerations [rad/s^2].
    position : numpy.ndarray, shape (3,)
        Sensor position relative to the CG, body axes. [m]

    Returns
    -------
    numpy.ndarray, shape (n, 3)
        Specific force at the CG. [m/s^2]
    """
    r = np.broadcast_to(position, measured.shape)
    return measured - cross(omega_dot, r) - cross(omega, cross(omega, r))


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of two (n, 3) arrays: ``np.cross``, written out by component
    (``np.cross`` takes 10 times as long on 180 000 rows)."""
    (a1, a2, a3), (b1, b2, b3) = np.moveaxis(a, -1, 0), np.moveaxis(b, -1, 0)
    return np.stack([a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1], axis=-1)


def compute_loads(columns: dict[str, np.ndarray], rate: float, aircraft: Aircraft,
                  window: float = DERIVATIVE_WINDOW
                  ) -> tuple[dict[str, tuple[np.ndarray, str]], list[str]]:
    """Forces, moments and any derived columns they need, from the aligned signals.

    Parameters
    ----------
    columns : dict of str to numpy.ndarray
        Aligned flight-table columns in SI (``ax ay az``, ``p q r``, ``pdot qdot rdot``...).
    rate : float
        Sample rate of the columns. [Hz]
    aircraft : Aircraft
        Mass and inertia.
    window : float
        Differentiator window for angular accelerations not in the recording. [s]

    Returns
    -------
    columns : dict of str to (numpy.ndarray, str)
        New or replaced columns and how each was derived. Forces appear when ``ax ay az`` exist
        (and, for an offset accelerometer, the rates); moments when ``p q r`` exist.
    not_computed : list of str
        Why any force or moment is missing.
    """
    out: dict[str, tuple[np.ndarray, str]] = {}
    not_computed: list[str] = []
    omega = omega_dot = None
    if all(name in columns for name in RATES):
        omega = np.column_stack([columns[name] for name in RATES])
        if all(name in columns for name in RATE_DERIVATIVES):
            omega_dot = np.column_stack([columns[name] for name in RATE_DERIVATIVES])
        else:
            omega_dot = np.column_stack(
                [savgol_derivative(columns[name], rate, window) for name in RATES])
            for index, name in enumerate(RATE_DERIVATIVES):
                how = f"d/dt of {RATES[index]}: Savitzky-Golay, quadratic, {window} s window"
                out[name] = (omega_dot[:, index], how)
        moments = euler_moments(omega, omega_dot, aircraft.inertia_tensor)
        for index, name in enumerate(("L", "M", "N")):
            out[name] = (moments[:, index],
                         f"Euler's equations: J omega_dot + omega x J omega ({aircraft.name})")
    else:
        not_computed.append("L M N: the recording lacks one of p q r")

    if not all(name in columns for name in ACCELERATIONS):
        not_computed.append("X Y Z: the recording lacks one of ax ay az")
        return out, not_computed
    specific = np.column_stack([columns[name] for name in ACCELERATIONS])
    note = f"mass x specific force at the CG ({aircraft.name}, {aircraft.mass} kg)"
    if aircraft.accelerometer_position is not None and any(aircraft.accelerometer_position):
        if omega is None:
            not_computed.append("X Y Z: the accelerometer is off the CG and p q r are missing")
            return out, not_computed
        specific = specific_force_at_cg(specific, omega, omega_dot,
                                        np.asarray(aircraft.accelerometer_position))
        for index, name in enumerate(ACCELERATIONS):
            out[name] = (specific[:, index],
                         f"moved to the CG from {list(aircraft.accelerometer_position)} m")
    for index, name in enumerate(("X", "Y", "Z")):
        out[name] = (aircraft.mass * specific[:, index], note)
    return out, not_computed
