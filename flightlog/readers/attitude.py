"""Quaternion attitude as the Euler angles of the flight table (``phi theta psi``).

A map entry with ``attitude = "quaternion"`` names four components ``[w, x, y, z]``: a Hamilton
quaternion, scalar first, that rotates vectors from body axes to the local NED earth frame, as
PX4 logs it (``vehicle_attitude.q``) and ArduPilot's EKF (``XKQ``/``NKQ`` ``Q1..Q4``). The Euler
angles are the aerospace yaw-pitch-roll sequence, ``R_nb = R_z(psi) R_y(theta) R_x(phi)``
(Padfield, *Helicopter Flight Dynamics*, 2nd ed., Sec. 3.2), computed by
:class:`scipy.spatial.transform.Rotation` as intrinsic ``"ZYX"`` angles of that rotation:

    phi   = atan2(2 (w x + y z), 1 - 2 (x^2 + y^2))
    theta = asin(2 (w y - x z))
    psi   = atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))

``psi`` is unwrapped (no jump of 2 pi where the heading passes south), so that the alignment
interpolates between neighbouring headings, not across the circle.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from flightlog.channel_map import SignalSpec
from flightlog.readers.raw import RawSignal

EULER = ("phi", "theta", "psi")


def quaternion_to_euler(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll, pitch and heading of body-to-NED quaternions ``[w, x, y, z]``.

    Parameters
    ----------
    q : numpy.ndarray
        Quaternions, shape ``(n, 4)``, scalar first; normalised here. A row that is not
        finite or has zero norm gives NaN. [-]

    Returns
    -------
    phi, theta, psi : numpy.ndarray
        Euler angles of the yaw-pitch-roll sequence; ``psi`` unwrapped. [rad]
    """
    q = np.asarray(q, dtype=np.float64).reshape(-1, 4)
    valid = np.isfinite(q).all(axis=1) & (np.linalg.norm(q, axis=1) > 0)
    angles = np.full((q.shape[0], 3), np.nan)
    if valid.any():
        # scipy takes the scalar last
        rotation = Rotation.from_quat(q[valid][:, [1, 2, 3, 0]])
        angles[valid] = rotation.as_euler("ZYX")[:, ::-1]
    psi = angles[:, 2]
    psi[valid] = np.unwrap(psi[valid])
    return angles[:, 0], angles[:, 1], psi


def euler_signals(spec: SignalSpec, time: np.ndarray, q: np.ndarray) -> list[RawSignal]:
    """``phi theta psi`` signals from the quaternion samples ``q`` (shape ``(n, 4)``) of the map
    entry ``spec``, on the sample times ``time``. [s]"""
    source = f"{spec.source} (quaternion)"
    return [RawSignal(name, time, values, "rad", source, "1")
            for name, values in zip(EULER, quaternion_to_euler(q), strict=True)]
