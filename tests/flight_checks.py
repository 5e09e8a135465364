"""Checks the reader tests make on real logs: attitude kinematics, and damaged copies."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

from flightlog import read_flight
from flightlog.errors import FlightLogError


def attitude_changes(frame: pd.DataFrame, starts, length: float) -> pd.DataFrame:
    """Per span of ``length`` [s] from each of ``starts`` and per Euler angle: the change
    the log records and the integral of the Euler rates from p q r and the attitude
    (Padfield Eq. 3.56). Columns ``start``, ``angle``, ``recorded``, ``integrated`` [rad];
    a recorded change is taken the short way round (a heading logged 0-360 deg)."""
    time, p, q, r = (frame[c].to_numpy() for c in ("time", "p", "q", "r"))
    phi, theta, psi = (frame[c].to_numpy() for c in ("phi", "theta", "psi"))
    rates = {
        "phi": p + np.tan(theta) * (q * np.sin(phi) + r * np.cos(phi)),
        "theta": q * np.cos(phi) - r * np.sin(phi),
        "psi": (q * np.sin(phi) + r * np.cos(phi)) / np.cos(theta),
    }
    rows = []
    for start in starts:
        span = (time >= start) & (time <= start + length)
        for name, angle in (("phi", phi), ("theta", theta), ("psi", psi)):
            change = angle[span][-1] - angle[span][0]
            rows.append({"start": start, "angle": name,
                         "recorded": (change + np.pi) % (2 * np.pi) - np.pi,
                         "integrated": np.trapezoid(rates[name][span], time[span])})
    return pd.DataFrame(rows)


def mutated(data: bytes, rng) -> bytes:
    """``data`` with bytes overwritten, a stretch cut out, or its end cut off."""
    data = bytearray(data)
    kind = rng.integers(3)
    if kind == 0:
        for where in rng.integers(len(data), size=rng.integers(1, 20)):
            data[int(where)] = int(rng.integers(256))
    elif kind == 1:
        start, stop = np.sort(rng.integers(len(data), size=2))
        del data[int(start):int(stop)]
    else:
        del data[int(rng.integers(len(data))):]
    return bytes(data)


def read_damaged_copies(source, mapping, folder, cases: int, rng) -> None:
    """Read ``cases`` damaged copies of ``source``: each gives a table or a
    :class:`FlightLogError` naming the file, nothing else."""
    data = source.read_bytes()
    for case in range(cases):
        path = folder / f"{source.stem}_{case}{source.suffix.lower()}"
        path.write_bytes(mutated(data, rng))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                read_flight(path, mapping)
            except FlightLogError as exc:
                assert str(path) in str(exc)
