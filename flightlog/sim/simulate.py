"""Nonlinear time simulation of the level-1 BO 105 from trim.

References
----------
.. [1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., 2007, Ch. 3.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
import pandas as pd

from flightlog.sim.config import RHO_SEA_LEVEL, Bo105Config, load_bo105
from flightlog.sim.integrate import control_history, flight_frame, rk4, time_grid
from flightlog.sim.model import aero_loads
from flightlog.sim.rigid_body import rigid_body_derivative
from flightlog.sim.trim import TrimPoint, trim


def simulate(
    speed: float,
    inputs: Mapping[str, Callable[[np.ndarray], np.ndarray]] | None,
    duration: float,
    *,
    config: Bo105Config | None = None,
    rho: float = RHO_SEA_LEVEL,
    dt: float = 1.0 / 200.0,
    output_rate: float = 100.0,
    air_velocity: Callable[[np.ndarray], np.ndarray] | None = None,
    initial: TrimPoint | None = None,
) -> pd.DataFrame:
    """Trim in level flight and fly control inputs with the nonlinear model.

    Parameters
    ----------
    speed : float
        Trim flight speed. [m/s]
    inputs : mapping, optional
        Control name (theta0, theta1s, theta1c, theta0tr) -> function of time [s] giving the
        perturbation from trim [rad]; see :mod:`flightlog.sim.inputs`.
    duration : float
        [s]
    config : Bo105Config, optional
    rho : float
        Air density. [kg/m^3]
    dt : float
        RK4 step, 1/200 s or finer. [s]
    output_rate : float
        Rate of the returned table; must divide 1/dt. [Hz]
    air_velocity : callable, optional
        Function of time [s] returning turbulence velocities (n, 3) in body axes [m/s]
        (e.g. :func:`flightlog.sim.noise.dryden_turbulence`); it acts on the aerodynamics
        only, the states stay inertial.
    initial : TrimPoint, optional
        Start from this trim instead of trimming at ``speed`` (e.g. one trimmed at another
        density); its state and controls are used as given.

    Returns
    -------
    pandas.DataFrame
        Columns of :func:`flightlog.sim.integrate.flight_frame`.
    """
    config = config or load_bo105()
    point = initial if initial is not None else trim(speed, config, rho)
    time, decimation = time_grid(duration, dt, output_rate)
    controls = control_history(time, point.controls, inputs)
    gusts = np.zeros((len(time), 3)) if air_velocity is None else air_velocity(time)

    def derivative(x, k):
        loads = aero_loads(x, controls[k], config, rho, gusts[k])
        return rigid_body_derivative(x, loads.force, loads.moment, config)

    states = rk4(derivative, point.state, len(time) - 1, dt)
    loads = aero_loads(states, controls, config, rho, gusts)
    xdot = rigid_body_derivative(states, loads.force, loads.moment, config)
    return flight_frame(
        time, states, controls, loads.force, loads.moment, xdot, config.mass, decimation
    )
