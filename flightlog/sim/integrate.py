"""Fixed-step fourth-order Runge-Kutta integration and the simulated flight table.

Controls and turbulence are sampled on the integration grid and held over each step
(a zero-order hold, as a digital flight-control computer would apply them). So is a loop
closed on the states: its command is computed from the state at the step's start and held
over the step, as a sampled controller does and as the recording holds one control value
per sample.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
import pandas as pd

from flightlog.sim.rigid_body import CONTROL_NAMES, STATE_NAMES

OUTPUT_COLUMNS = (
    ("time",)
    + STATE_NAMES
    + CONTROL_NAMES
    + ("ax", "ay", "az", "pdot", "qdot", "rdot", "X", "Y", "Z", "L", "M", "N")
)


def rk4(
    derivative: Callable[[np.ndarray, int, np.ndarray], np.ndarray],
    x0: np.ndarray,
    steps: int,
    dt: float,
) -> np.ndarray:
    """Integrate x' = f(x, k, x_k) with the classical RK4 scheme.

    Parameters
    ----------
    derivative : callable
        ``derivative(x, k, start)`` for the state x at a stage of step k, ``start`` the
        state at the step's start: inputs, and a feedback command computed from ``start``,
        are held over the step (the recorded control of sample k is the one applied).
    x0 : array (n,) or (batch, n)
        Initial state (a batch integrates together).
    steps : int
        Number of steps.
    dt : float
        Step. [s]

    Returns
    -------
    numpy.ndarray (steps + 1, n) or (steps + 1, batch, n)
    """
    states = np.empty((steps + 1, *np.shape(x0)))
    states[0] = x0
    x = np.asarray(x0, dtype=float)
    for k in range(steps):
        k1 = derivative(x, k, x)
        k2 = derivative(x + 0.5 * dt * k1, k, x)
        k3 = derivative(x + 0.5 * dt * k2, k, x)
        k4 = derivative(x + dt * k3, k, x)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        states[k + 1] = x
    return states


def time_grid(duration: float, dt: float, output_rate: float) -> tuple[np.ndarray, int]:
    """Integration time grid and the decimation factor to the output rate.

    Raises
    ------
    ValueError
        If the output rate does not divide the integration rate 1/dt.
    """
    decimation = round(1.0 / (dt * output_rate))
    if decimation < 1 or abs(decimation * dt * output_rate - 1.0) > 1e-9:
        raise ValueError(
            f"output_rate {output_rate} Hz must divide the integration rate {1.0 / dt:g} Hz"
        )
    steps = round(duration / dt)
    return dt * np.arange(steps + 1), decimation


def control_history(
    time: np.ndarray,
    trim_controls: np.ndarray,
    inputs: Mapping[str, Callable[[np.ndarray], np.ndarray]] | None,
) -> np.ndarray:
    """Trim controls plus input perturbations on a time grid, (n, 4) [rad].

    Parameters
    ----------
    time : array (n,)
        [s]
    trim_controls : array (4,)
        theta0, theta1s, theta1c, theta0tr at trim. [rad]
    inputs : mapping, optional
        Control name -> function of time [s] giving the perturbation [rad].

    Raises
    ------
    KeyError
        For a name that is not a control.
    """
    controls = np.tile(np.asarray(trim_controls, dtype=float), (len(time), 1))
    for name, signal in (inputs or {}).items():
        if name not in CONTROL_NAMES:
            raise KeyError(f"unknown control {name!r}; expected one of {CONTROL_NAMES}")
        controls[:, CONTROL_NAMES.index(name)] += signal(time)
    return controls


def flight_frame(
    time: np.ndarray,
    states: np.ndarray,
    controls: np.ndarray,
    force: np.ndarray,
    moment: np.ndarray,
    derivative: np.ndarray,
    mass: float,
    decimation: int,
) -> pd.DataFrame:
    """Assemble the simulated flight table at the output rate.

    Columns: time [s]; u v w [m/s]; p q r [rad/s]; phi theta psi [rad]; theta0 theta1s
    theta1c theta0tr [rad]; ax ay az, the specific force at the CG [m/s^2]; pdot qdot rdot
    [rad/s^2]; X Y Z [N] and L M N [N m], the aerodynamic loads.
    """
    columns = np.concatenate(
        [time[:, None], states, controls, force / mass, derivative[:, 3:6], force, moment],
        axis=1,
    )
    return pd.DataFrame(columns[::decimation], columns=list(OUTPUT_COLUMNS))
