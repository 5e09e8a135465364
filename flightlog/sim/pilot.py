"""A test pilot who holds attitude and damps yaw around the inputs.

Left alone, a helicopter at 80 kt drifts off trim within a few tens of seconds (the phugoid and
spiral modes; Padfield [1], Sec. 4.4). In flight tests the pilot re-trims between manoeuvres
and keeps the other axes steady during them. This pilot does the same with slow, low-gain
loops (0.8 rad/s), slower than the 3211s and doublets he flies, so the input's own response is left
almost untouched:

- longitudinal cyclic on pitch attitude and pitch rate,
- lateral cyclic on roll attitude and roll rate,
- pedals (tail rotor collective) on yaw rate (heading is let go: after a pedal input no
  pilot swings the nose back).

The collective is left alone: the heave mode is well damped by itself.

Each loop places the attitude mode at ``bandwidth`` with ``damping`` through the control's
own effectiveness (``delta = -(2 zeta w rate + w^2 angle) / M_theta1s`` and alike), so the same
pilot works for any derivative set. What the pilot adds is part of the recorded controls, as
for a real pilot: the inputs are then partly correlated with the states, as in flight data.

References
----------
[1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., Blackwell, 2007.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from flightlog.sim.config import Bo105Config
from flightlog.sim.linearize import linear_system

#: Loop bandwidths a pilot may fly with, lowest first. [rad/s]
BANDWIDTHS = (0.8, 1.2, 1.6, 2.4, 3.2, 4.0)
#: Growth rate of the slowest divergence a pilot lets run while he flies an input on that
#: axis (time to double 10 s: a 3211 with its free response takes under 10 s). [1/s]
TOLERATED_DIVERGENCE = 0.07


@dataclass(frozen=True)
class Pilot:
    """Gains of the holding pilot.

    Parameters
    ----------
    bandwidth : float
        Natural frequency of the attitude and heading loops. [rad/s]
    damping : float
        Damping ratio of those loops. [-]
    """

    bandwidth: float = 0.8
    damping: float = 0.8

    def gains(self, jacobian: np.ndarray, config: Bo105Config) -> np.ndarray:
        """Feedback matrix K (4, 9): control change [rad] = K (state - trim state).

        Parameters
        ----------
        jacobian : numpy.ndarray, shape (6, 10)
            d(X Y Z L M N)/d(u v w p q r theta0 theta1s theta1c theta0tr), dimensional.
        config : Bo105Config
            Mass and inertia.
        """
        w, zeta = self.bandwidth, self.damping
        gains = np.zeros((4, 9))
        # state order u v w p q r phi theta psi; control order theta0 theta1s theta1c theta0tr
        loops = ((1, 4, 7, jacobian[4, 7] / config.Iyy),   # theta1s: q, theta via M
                 (2, 3, 6, jacobian[3, 8] / config.Ixx))   # theta1c: p, phi via L
        for control, rate, angle, effectiveness in loops:
            gains[control, rate] = -2.0 * zeta * w / effectiveness
            gains[control, angle] = -w**2 / effectiveness
        gains[3, 5] = -2.0 * zeta * w / (jacobian[5, 9] / config.Izz)  # theta0tr: r via N
        return gains


def adapted_pilot(state_derivative: Callable[[np.ndarray, np.ndarray], np.ndarray],
                  trim_state: np.ndarray, trim_controls: np.ndarray, jacobian: np.ndarray,
                  config: Bo105Config) -> tuple[Pilot, np.ndarray]:
    """The pilot an aircraft needs, and the controls he can let go of during an input.

    A test pilot flies an unstable aircraft with tighter loops and keeps holding an axis
    whose divergence is too fast to let run for the length of an input (McRuer's crossover
    model: the pilot adapts his gain to the aircraft [2]). Of :data:`BANDWIDTHS` the lowest
    that makes the aircraft, linearized at the trim, stable is taken; a control is let go
    during its inputs only where the aircraft with that one loop open grows by less than
    :data:`TOLERATED_DIVERGENCE`.

    Parameters
    ----------
    state_derivative : callable
        ``f(states (..., 9), controls (..., 4)) -> (..., 9)`` of the aircraft model.
    trim_state : numpy.ndarray, shape (9,)
        u v w p q r phi theta psi at the trim. [m/s, rad/s, rad]
    trim_controls : numpy.ndarray, shape (4,)
        [rad]
    jacobian : numpy.ndarray, shape (6, 10)
        Dimensional load Jacobian at the trim (see :meth:`Pilot.gains`).
    config : Bo105Config

    Returns
    -------
    pilot : Pilot
    free : numpy.ndarray of bool, shape (4,)
        Per control, whether the pilot leaves it alone while he flies an input on it.

    References
    ----------
    [2] D. T. McRuer and H. R. Jex, A review of quasi-linear pilot models, *IEEE Trans.
        Human Factors in Electronics* HFE-8 (1967) 231-249.
    """
    a, b = linear_system(state_derivative, trim_state, trim_controls)

    def growth(pilot: Pilot, open_loop: int | None = None) -> float:
        gains = pilot.gains(jacobian, config)[:, :8]
        if open_loop is not None:
            gains[open_loop] = 0.0
        return float(np.linalg.eigvals(a + b @ gains).real.max())

    pilot = next((Pilot(bandwidth=w) for w in BANDWIDTHS if growth(Pilot(bandwidth=w)) < 0),
                 Pilot(bandwidth=BANDWIDTHS[-1]))
    free = np.array([growth(pilot, control) < TOLERATED_DIVERGENCE for control in range(4)])
    return pilot, free
