"""Quasi-static stability and control derivatives by central differences at trim.

Each state u v w p q r and control theta0 theta1s theta1c theta0tr is perturbed about the
trim with the others held, and the aerodynamic loads of the nonlinear model are differenced
(the perturbation method behind the seed paper's "finite difference" derivatives and
Padfield's Helisim tables). Forces are divided by the mass, X_u = (1/m) dX/du [1/s].
Moments are given two ways: per axis inertia, L_p = (1/Ixx) dL/dp, and in the
inertia-coupled "primed" form that folds in Ixz, as in Padfield's Helisim tables:

.. math:: L'_x = \\frac{I_{zz} L_x + I_{xz} N_x}{I_{xx} I_{zz} - I_{xz}^2}, \\quad
          N'_x = \\frac{I_{xz} L_x + I_{xx} N_x}{I_{xx} I_{zz} - I_{xz}^2}, \\quad
          M'_x = M_x / I_{yy}.

References
----------
.. [1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., 2007, Sec. 4.3 and
   App. 4B (BO 105 Helisim derivatives).
.. [2] Seed paper, "Rotorcraft Parameter Identification from Real Time Flight Data",
   section "Generation of Simulated Data".
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from flightlog.sim.config import Bo105Config, load_bo105
from flightlog.sim.model import aero_loads, state_derivative
from flightlog.sim.rigid_body import CONTROL_NAMES, STATE_NAMES
from flightlog.sim.trim import TrimPoint, trim_points

MOTION_NAMES = STATE_NAMES[:6]
FORCE_NAMES = ("X", "Y", "Z", "L", "M", "N")
# perturbations of the seed paper's Table 3: 0.001 m/s, 0.0001 rad/s, 0.0001 rad
STEPS = {"u": 1e-3, "v": 1e-3, "w": 1e-3, "p": 1e-4, "q": 1e-4, "r": 1e-4}
CONTROL_STEP = 1e-4  # [rad]


def load_jacobian(point: TrimPoint, config: Bo105Config) -> np.ndarray:
    """d(X Y Z L M N)/d(u v w p q r theta0 theta1s theta1c theta0tr) at a trim, (6, 10).

    Units [N/(m/s)], [N/(rad/s)], [N/rad] and the same with [N m] for the moment rows.
    """
    return load_jacobians(point.state[None], point.controls[None], config, point.rho)[0]


def load_jacobians(states: np.ndarray, controls: np.ndarray, config: Bo105Config,
                   rho: float) -> np.ndarray:
    """:func:`load_jacobian` at any states (n, 9) and controls (n, 4), (n, 6, 10)."""
    steps = np.array([STEPS[name] for name in MOTION_NAMES] + [CONTROL_STEP] * 4)
    where = [STATE_NAMES.index(name) for name in MOTION_NAMES] + [9, 10, 11, 12]
    delta = np.zeros((10, 13))
    delta[np.arange(10), where] = steps
    variables = np.concatenate([states, controls], axis=-1)[:, None]
    both = np.concatenate([variables + delta, variables - delta], axis=1)  # (n, 20, 13)
    loads = aero_loads(both[..., :9], both[..., 9:], config, rho)
    values = np.concatenate([loads.force, loads.moment], axis=-1)  # (n, 20, 6)
    return ((values[:, :10] - values[:, 10:]) / (2.0 * steps[None, :, None])).transpose(0, 2, 1)


def normalise(jacobian: np.ndarray, config: Bo105Config, moments: str = "primed") -> np.ndarray:
    """Divide a load Jacobian by mass and inertia.

    Parameters
    ----------
    jacobian : array (6, n)
        Rows X Y Z L M N.
    config : Bo105Config
    moments : {"primed", "axis"}
        "primed" folds Ixz into the L and N rows (Padfield's L', N'); "axis" divides each
        moment by its own axis inertia.
    """
    out = np.array(jacobian, dtype=float)
    out[:3] /= config.mass
    if moments == "primed":
        det = config.Ixx * config.Izz - config.Ixz**2
        roll, yaw = jacobian[3].copy(), jacobian[5].copy()
        out[3] = (config.Izz * roll + config.Ixz * yaw) / det
        out[5] = (config.Ixz * roll + config.Ixx * yaw) / det
    elif moments == "axis":
        out[3] /= config.Ixx
        out[5] /= config.Izz
    else:
        raise ValueError(f"moments must be 'primed' or 'axis', got {moments!r}")
    out[4] /= config.Iyy
    return out


def derivative_names() -> list[str]:
    """Names ``X_u`` ... ``N_theta0tr`` in row-major (load, variable) order."""
    return [f"{f}_{v}" for f in FORCE_NAMES for v in MOTION_NAMES + CONTROL_NAMES]


def derivatives(
    point: TrimPoint, config: Bo105Config | None = None, moments: str = "primed"
) -> dict[str, float]:
    """Stability and control derivatives at one trim point.

    Parameters
    ----------
    point : TrimPoint
    config : Bo105Config, optional
    moments : {"primed", "axis"}
        See :func:`normalise`.

    Returns
    -------
    dict
        ``{"X_u": ..., "M_q": ..., "N_theta0tr": ...}``: forces per unit mass
        [1/s, m/(s rad), m/(s^2 rad)], moments per inertia [1/(m s), 1/s, 1/s^2].
    """
    config = config or load_bo105()
    values = normalise(load_jacobian(point, config), config, moments)
    return dict(zip(derivative_names(), values.ravel().tolist(), strict=True))


def derivative_sweep(
    speeds: Sequence[float], config: Bo105Config | None = None, moments: str = "primed"
) -> pd.DataFrame:
    """Trim at each speed and linearise; one row per speed with ``speed`` [m/s] and the
    derivatives of :func:`derivatives`."""
    config = config or load_bo105()
    rows = [
        {"speed": point.speed} | derivatives(point, config, moments)
        for point in trim_points(speeds, config)
    ]
    return pd.DataFrame(rows)


def system_matrices(
    point: TrimPoint, config: Bo105Config | None = None
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Full linear system x' = A x + B u at a trim, in Helisim's state order.

    States u w q theta v p phi r and controls theta0 theta1s theta1c theta0tr, so the
    result can be set beside :func:`flightlog.sim.helisim.helisim_matrices` including the
    kinematic and gravity terms.

    Returns
    -------
    A : pandas.DataFrame (8 x 8)
    B : pandas.DataFrame (8 x 4)
    """
    config = config or load_bo105()
    order = ("u", "w", "q", "theta", "v", "p", "phi", "r")
    a, b = linear_system(lambda x, u: state_derivative(x, u, config, point.rho), point.state,
                         point.controls, order)
    return (pd.DataFrame(a, index=list(order), columns=list(order)),
            pd.DataFrame(b, index=list(order), columns=list(CONTROL_NAMES)))


def linear_system(state_derivative, state: np.ndarray, controls: np.ndarray,
                  order: Sequence[str] = STATE_NAMES[:8]) -> tuple[np.ndarray, np.ndarray]:
    """A and B of any model ``state_derivative(states (..., 9), controls (..., 4))`` by
    central differences (steps of the seed paper's Table 3), states in ``order``.

    Returns
    -------
    A : numpy.ndarray (len(order), len(order))
    B : numpy.ndarray (len(order), 4)
    """
    index = [STATE_NAMES.index(name) for name in order]
    steps = np.array([STEPS.get(name, 1e-4) for name in order] + [CONTROL_STEP] * 4)
    base = np.concatenate([state, controls])
    columns = index + [9, 10, 11, 12]
    delta = np.zeros((len(columns), 13))
    delta[np.arange(len(columns)), columns] = steps
    both = np.concatenate([base + delta, base - delta])
    xdot = state_derivative(both[:, :9], both[:, 9:])[:, index]
    jacobian = ((xdot[:len(columns)] - xdot[len(columns):]) / (2.0 * steps[:, None])).T
    return jacobian[:, :len(order)], jacobian[:, len(order):]
