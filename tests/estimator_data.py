"""Simulated flight data with known derivatives, for the estimator tests.

The aircraft is the Helisim BO 105 linear model at 80 kt (Padfield, *Helicopter Flight
Dynamics*, 2nd ed., 2007, pp. 287-291, through :func:`flightlog.sim.helisim.helisim_matrices`),
driven by a 3211 on each control in turn plus a little band-limited pilot remnant, so the
inputs are correlated and band-limited like flight data. The outputs are the six force and
moment rows of ``[A | B]`` applied to the ten inputs u v w p q r theta0 theta1s theta1c theta0tr
(gravity columns left out), so their partial derivatives are known exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from flightlog.sim.helisim import helisim_matrices

STATES = ("u", "w", "q", "theta", "v", "p", "phi", "r")
CONTROLS = ("theta0", "theta1s", "theta1c", "theta0tr")
INPUTS = ("u", "v", "w", "p", "q", "r") + CONTROLS
OUTPUTS = ("X", "Y", "Z", "L", "M", "N")
_OUTPUT_ROW = {"X": "u", "Y": "v", "Z": "w", "L": "p", "M": "q", "N": "r"}

# Padfield 2007, pp. 287-291, 80 kt; rows and columns in STATES order.
_A, _B, _ = helisim_matrices(80)
A_80KT = _A.loc[list(STATES), list(STATES)].to_numpy()
B_80KT = _B.loc[list(STATES), list(CONTROLS)].to_numpy()


@dataclass(frozen=True)
class FlightRecord:
    """Inputs, outputs and the true derivative matrix of a simulated record."""

    time: np.ndarray
    inputs: np.ndarray
    outputs: np.ndarray
    derivatives: np.ndarray
    input_names: tuple[str, ...] = INPUTS
    output_names: tuple[str, ...] = OUTPUTS

    def true(self, output: str, input_: str) -> float:
        return float(self.derivatives[self.output_names.index(output),
                                      self.input_names.index(input_)])


def signal_3211(t: np.ndarray, start: float, unit: float, amplitude: float) -> np.ndarray:
    """Modified 3211 input: +A for 3 units, -A for 2, +A for 1, -A for 1. [rad]"""
    edges = start + unit * np.cumsum([0, 3, 2, 1, 1])
    levels = amplitude * np.array([1.0, -1.0, 1.0, -1.0])
    out = np.zeros_like(t)
    for lo, hi, level in zip(edges[:-1], edges[1:], levels, strict=True):
        out[(t >= lo) & (t < hi)] = level
    return out


def eq6_noise(values: np.ndarray, level: float, rng: np.random.Generator) -> np.ndarray:
    """Seed paper Eq. 6: ``Y (1 + 2 alpha R - alpha)``, R uniform on [0, 1)."""
    return values * (1.0 + 2.0 * level * rng.random(values.shape) - level)


def true_derivatives() -> np.ndarray:
    """d(output)/d(input) of the simulated outputs, shape (6, 10)."""
    ab = np.hstack([A_80KT, B_80KT])
    columns = [STATES.index(name) for name in INPUTS[:6]] + [8 + i for i in range(4)]
    rows = [STATES.index(_OUTPUT_ROW[name]) for name in OUTPUTS]
    return ab[np.ix_(rows, columns)]


def simulate_bo105(seed: int = 0, *, duration: float = 60.0, rate: float = 100.0,
                   noise: float = 0.05, amplitude: float = 0.01,
                   remnant: float = 0.002) -> FlightRecord:
    """Simulated 3211 record of the BO 105 at 80 kt with Eq. 6 noise on inputs and outputs.

    Parameters
    ----------
    seed : int
        Seed of the pilot remnant and the measurement noise.
    duration, rate : float
        Record length [s] and sample rate [Hz].
    noise : float
        Eq. 6 noise level alpha on every input and output channel. [-]
    amplitude : float
        3211 amplitude on each control. [rad]
    remnant : float
        Standard deviation of the band-limited (1 Hz) pilot remnant on each control. [rad]
    """
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 1.0 / rate)
    slot = duration / 4
    controls = np.column_stack([
        signal_3211(t, 1.0 + k * slot, min(0.6, slot / 9), amplitude) for k in range(4)])
    b, a = scipy.signal.butter(2, 1.0, fs=rate)
    white = rng.standard_normal(controls.shape)
    controls = controls + remnant * scipy.signal.lfilter(b, a, white, axis=0) / 0.1
    system = scipy.signal.StateSpace(A_80KT, B_80KT, np.eye(8), np.zeros((8, 4)))
    _, _, states = scipy.signal.lsim(system, controls, t)
    inputs = np.column_stack(
        [states[:, STATES.index(name)] for name in INPUTS[:6]] + [controls])
    derivatives = true_derivatives()
    outputs = inputs @ derivatives.T
    return FlightRecord(t, eq6_noise(inputs, noise, rng), eq6_noise(outputs, noise, rng),
                        derivatives)


def mildly_nonlinear(seed: int = 2, *, rate: float = 50.0, noise: float = 0.02):
    """Output ``2 z_p - 3 z_r + 0.5 z_c + 0.4 z_p^2`` of standardized simulated p, r, theta1c.

    Returns the inputs p r theta1c (noise-free, from :func:`simulate_bo105`), the output
    with Eq. 6 noise plus white noise of ``noise`` times its standard deviation, and the true
    partial derivatives at every sample, shape (n_samples, 3). [output units / input units]
    """
    record = simulate_bo105(seed, rate=rate, noise=0.0)
    inputs = record.inputs[:, [INPUTS.index("p"), INPUTS.index("r"), INPUTS.index("theta1c")]]
    std = inputs.std(axis=0)
    z = (inputs - inputs.mean(axis=0)) / std
    output = 2 * z[:, 0] - 3 * z[:, 1] + 0.5 * z[:, 2] + 0.4 * z[:, 0] ** 2
    rng = np.random.default_rng(seed)
    noisy = eq6_noise(output, noise, rng) + noise * output.std() * rng.standard_normal(len(z))
    ones = np.ones(len(z))
    gradient = np.column_stack([2 + 0.8 * z[:, 0], -3 * ones, 0.5 * ones]) / std
    return inputs, noisy, gradient
