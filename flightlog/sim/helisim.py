"""Padfield's Helisim BO 105 system matrices and their aerodynamic derivatives.

The tables (states u w q theta v p phi r, controls theta0 theta1s theta1c theta0tr, SI) are
system matrices: the u, v, w rows hold kinematic and gravity terms besides the aerodynamic
derivatives, and the p and r rows are in the inertia-coupled (primed) form. The trim
attitude is recovered from the gravity columns (u-theta = -g cos Theta_e,
w-theta = -g sin Theta_e cos Phi_e, w-phi = -g cos Theta_e sin Phi_e) and the kinematic
terms of the body-axis equations (see :mod:`flightlog.sim.rigid_body`) are subtracted:

.. math:: X_q = A_{uq} + W_e, \\quad X_r = A_{ur} - V_e, \\quad Y_p = A_{vp} - W_e, \\quad
          Y_r = A_{vr} + U_e, \\quad Z_p = A_{wp} + V_e, \\quad Z_q = A_{wq} - U_e.

References
----------
.. [1] G. D. Padfield, *Helicopter Flight Dynamics*, 2nd ed., 2007, pp. 287-291
   (BO 105 Helisim stability and control matrices, 0-140 kt).
"""

from __future__ import annotations

from importlib import resources

import numpy as np
import pandas as pd

from flightlog.sim.config import GRAVITY

HELISIM_STATES = ("u", "w", "q", "theta", "v", "p", "phi", "r")
HELISIM_CONTROLS = ("theta0", "theta1s", "theta1c", "theta0tr")
HELISIM_SPEEDS_KT = (0, 20, 40, 60, 80, 100, 120, 140)
_ROW_LOAD = {"u": "X", "v": "Y", "w": "Z", "p": "L", "q": "M", "r": "N"}


def _table(name: str) -> pd.DataFrame:
    path = resources.files("flightlog.sim").joinpath(f"data/bo105_helisim_{name}.csv")
    with path.open() as handle:
        return pd.read_csv(handle)


def helisim_matrices(speed_kt: int) -> tuple[pd.DataFrame, pd.DataFrame, float]:
    """System matrix A (8 x 8), control matrix B (8 x 4) and trim speed [m/s].

    Parameters
    ----------
    speed_kt : int
        One of 0, 20, ..., 140. [kt]

    Raises
    ------
    KeyError
        For a speed that is not tabulated.
    """
    if speed_kt not in HELISIM_SPEEDS_KT:
        raise KeyError(f"Helisim tables hold {HELISIM_SPEEDS_KT} kt, not {speed_kt}")
    matrices = []
    for name, columns in (("A", HELISIM_STATES), ("B", HELISIM_CONTROLS)):
        table = _table(name)
        table = table[table["speed_kt"] == speed_kt]
        matrices.append(
            table.pivot(index="equation", columns="variable", values="value").loc[
                list(HELISIM_STATES), list(columns)
            ]
        )
    speed = float(_table("A").query("speed_kt == @speed_kt")["speed_m_s"].iloc[0])
    return matrices[0], matrices[1], speed


def helisim_trim_attitude(a_matrix: pd.DataFrame) -> tuple[float, float]:
    """Trim pitch and roll attitude (Theta_e, Phi_e) [rad] from the gravity columns."""
    cos_theta = -a_matrix.loc["u", "theta"] / GRAVITY
    phi = np.arcsin(np.clip(-a_matrix.loc["w", "phi"] / (GRAVITY * cos_theta), -1.0, 1.0))
    theta = np.arcsin(np.clip(-a_matrix.loc["w", "theta"] / (GRAVITY * np.cos(phi)), -1.0, 1.0))
    return float(theta), float(phi)


def helisim_derivatives(speed_kt: int) -> dict[str, float]:
    """Aerodynamic derivatives of the Helisim BO 105 at one speed, kinematics removed.

    Forces per unit mass, moments primed (as tabulated), names as in
    :func:`flightlog.sim.linearize.derivatives` (``"X_u"``, ``"L_theta1c"``, ...). The
    attitude states theta, phi are not aerodynamic and are dropped.
    """
    a, b, speed = helisim_matrices(speed_kt)
    theta, phi = helisim_trim_attitude(a)
    u_e = speed * np.cos(theta)
    v_e = speed * np.sin(theta) * np.sin(phi)
    w_e = speed * np.sin(theta) * np.cos(phi)
    kinematic = {
        ("u", "q"): -w_e,
        ("u", "r"): v_e,
        ("v", "p"): w_e,
        ("v", "r"): -u_e,
        ("w", "p"): -v_e,
        ("w", "q"): u_e,
    }
    out = {}
    for row, load in _ROW_LOAD.items():
        for column in ("u", "v", "w", "p", "q", "r"):
            out[f"{load}_{column}"] = float(a.loc[row, column] - kinematic.get((row, column), 0.0))
        for column in HELISIM_CONTROLS:
            out[f"{load}_{column}"] = float(b.loc[row, column])
    return out
