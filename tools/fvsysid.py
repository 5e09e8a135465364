"""Jategaonkar's FVSysID ATTAS aileron/rudder records as flight-table frames.

``fAttasAilRud1.mat`` and ``fAttasAilRud2.mat`` (shared/flight-data/fvsysid; channels of its
README.txt, 1-based: T, PRGX, RRGZ, BECG, PDOT, RDOT, DAIL_L, DAIL_R, DRUD [s, deg, deg/s,
deg/s^2]) as the lateral-directional columns ``p r beta pdot rdot aileron rudder`` in SI,
the aileron the mean of the left and the negated right deflection.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import scipy.io

RECORDS = ("fAttasAilRud1", "fAttasAilRud2")
UNITS = {"beta": "rad", "aileron": "rad", "rudder": "rad"}
#: Columns by their 1-based channel number in the .mat matrix (degrees there).
_CHANNELS = [("p", 7), ("r", 9), ("beta", 14), ("pdot", 17), ("rdot", 19), ("rudder", 30)]


def attas_aileron_rudder(folder: Path, gap: float = 100.0) -> list[pd.DataFrame]:
    """The two records, laid on one time axis ``gap`` seconds apart, each with
    ``attrs["units"]`` for the columns that are not states. [SI]"""
    frames, offset = [], 0.0
    for name in RECORDS:
        data = scipy.io.loadmat(Path(folder) / f"{name}.mat")[name]
        column = {"time": data[:, 0] - data[0, 0] + offset}
        for label, number in _CHANNELS:
            column[label] = np.deg2rad(data[:, number - 1])
        column["aileron"] = np.deg2rad(data[:, 27] - data[:, 28]) / 2
        frame = pd.DataFrame(column)
        frame.attrs["units"] = dict(UNITS)
        frames.append(frame)
        offset = column["time"][-1] + gap
    return frames


def joined(frames: list[pd.DataFrame]) -> pd.DataFrame:
    """The records as one frame (its time gaps part them), with their units."""
    frame = pd.concat(frames, ignore_index=True)
    frame.attrs["units"] = dict(UNITS)
    return frame
