"""The true local derivatives of a nonlinear flight: the model linearized along its trajectory.

On a nonlinear aircraft a stability derivative is not one number: ``dX/du`` at each instant
depends on where the aircraft is. The truth a local estimate (the delta-method trace, seed
paper step 6) is scored against is the model's own Jacobian at each sample's state and
controls, by the central differences of :func:`flightlog.sim.linearize.load_jacobian` (steps
of the seed paper's Table 3), computed on a grid of ``rate`` and interpolated to the samples.
Forces are per unit mass and moments per axis inertia (L/Ixx, M/Iyy, N/Izz), as flightlog
estimates them.

References
----------
.. [1] Seed paper, Eq. 3 and Table 3 (``shared/seed/rbfn_rotorcraft_paper.txt``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from flightlog.schema import CANONICAL
from flightlog.sim.config import RHO_SEA_LEVEL, Bo105Config, load_bo105
from flightlog.sim.inputs import Manoeuvre
from flightlog.sim.linearize import derivative_names, load_jacobians, normalise
from flightlog.sim.rigid_body import CONTROL_NAMES, STATE_NAMES
from flightlog.units import derivative_unit

#: Rate of the grid the Jacobian is computed on. [Hz]
RATE = 50.0
#: Length of the stretch before a manoeuvre whose mean state and controls are its trim, as
#: ``flightlog.estimation.TRIM_WINDOW`` takes it for the estimate. [s]
TRIM_WINDOW = 1.0
#: Free response after a manoeuvre that belongs to its analysed span. [s]
FREE_RESPONSE = 5.0
_CHUNK = 2000  # samples per evaluation of the 20 perturbed models


def local_derivatives(frame: pd.DataFrame, config: Bo105Config | None = None,
                      rho: float = RHO_SEA_LEVEL, rate: float = RATE) -> pd.DataFrame:
    """The model's derivatives at every sample of a flight.

    Parameters
    ----------
    frame : pandas.DataFrame
        A flight of the nonlinear model without measurement noise (``time``, the states
        u..psi and the controls, SI), as :func:`flightlog.sim.simulate.simulate` gives it.
    config : Bo105Config, optional
    rho : float
        Air density. [kg/m^3]
    rate : float
        Rate of the grid the Jacobian is evaluated on before it is interpolated. [Hz]

    Returns
    -------
    pandas.DataFrame
        ``time`` [s] and one column per derivative (``X_u`` ... ``N_theta0tr``), forces per
        unit mass, moments per axis inertia; their units in ``attrs["units"]``.
    """
    config = config or load_bo105()
    time = frame["time"].to_numpy(dtype=float)
    grid = np.arange(time[0], time[-1] + 0.5 / rate, 1.0 / rate)
    variables = np.column_stack([np.interp(grid, time, frame[name].to_numpy(dtype=float))
                                 for name in STATE_NAMES + CONTROL_NAMES])
    values = np.concatenate([_jacobians(variables[rows], config, rho)
                             for rows in np.array_split(np.arange(len(grid)),
                                                        max(1, len(grid) // _CHUNK))])
    names = derivative_names()
    columns = {"time": time} | {name: np.interp(time, grid, values[:, k])
                                for k, name in enumerate(names)}
    traces = pd.DataFrame(columns)
    traces.attrs["units"] = {name: _unit(name) for name in names}
    return traces


def _unit(name: str) -> str:
    """SI unit of a derivative named ``{load}_{variable}``, per unit mass or axis inertia."""
    load, variable = name.split("_", 1)
    force = load in ("X", "Y", "Z")
    return derivative_unit("N" if force else "N m", "kg" if force else "kg m^2",
                           CANONICAL[variable].unit)


def _jacobians(variables: np.ndarray, config: Bo105Config, rho: float) -> np.ndarray:
    """Normalized load Jacobians (n, 60) at states and controls ``variables`` (n, 13)."""
    jacobian = load_jacobians(variables[:, :9], variables[:, 9:], config, rho)  # (n, 6, 10)
    rows = normalise(jacobian.transpose(1, 0, 2).reshape(6, -1), config, "axis")
    return rows.reshape(6, len(variables), 10).transpose(1, 0, 2).reshape(len(variables), 60)


def analysed_spans(manoeuvres: Sequence[Manoeuvre], end: float,
                   free_response: float = FREE_RESPONSE) -> list[tuple[float, float]]:
    """Per manoeuvre, its start and the end of its free response (at most ``end``). [s]"""
    return [(m.start, min(m.end + free_response, end)) for m in manoeuvres]


def local_truth(local: pd.DataFrame, frame: pd.DataFrame, manoeuvres: Sequence[Manoeuvre],
                config: Bo105Config | None = None, rho: float = RHO_SEA_LEVEL) -> dict:
    """What a truth file says of the local derivatives of a flight.

    Per derivative: the mean of its local value over the analysed spans (every manoeuvre
    from its start to 5 s after its end), and its value at the trim the manoeuvres depart
    from (the model's Jacobian at the mean state and controls of the ``TRIM_WINDOW`` before
    each manoeuvre, pooled); per manoeuvre the same two.

    Returns
    -------
    dict
        ``{"rate_hz", "trim_window_s", "free_response_s", "spans", "mean", "at_trim",
        "manoeuvres": [{"span", "mean", "at_trim"}, ...]}``.
    """
    config = config or load_bo105()
    time = local["time"].to_numpy()
    names = derivative_names()
    # a flight without inputs is all one span, its trim the first samples
    spans = analysed_spans(manoeuvres, float(time[-1])) or [(float(time[0]) + TRIM_WINDOW,
                                                             float(time[-1]))]

    def summary(chosen_spans):
        inside = np.zeros(time.size, dtype=bool)
        before = np.zeros(time.size, dtype=bool)
        for start, stop in chosen_spans:
            inside |= (time >= start) & (time <= stop)
            before |= (time >= start - TRIM_WINDOW) & (time < start)
        trim_point = frame.loc[before, list(STATE_NAMES + CONTROL_NAMES)].to_numpy().mean(axis=0)
        at_trim = _jacobians(trim_point[None], config, rho)[0]
        return ({name: float(local.loc[inside, name].mean()) for name in names},
                dict(zip(names, at_trim.tolist(), strict=True)))

    mean, at_trim = summary(spans)
    per_manoeuvre = []
    for span in spans:
        one_mean, one_trim = summary([span])
        per_manoeuvre.append({"span": list(span), "mean": one_mean, "at_trim": one_trim})
    return {"rate_hz": RATE, "trim_window_s": TRIM_WINDOW, "free_response_s": FREE_RESPONSE,
            "spans": [list(s) for s in spans], "mean": mean, "at_trim": at_trim,
            "manoeuvres": per_manoeuvre}
