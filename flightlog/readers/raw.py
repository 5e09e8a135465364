"""What a reader hands on: signals in SI on their own time stamps, not yet aligned."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class RawSignal:
    """One signal as recorded, converted to SI.

    Parameters
    ----------
    name : str
        Flight-table name of the signal.
    time : numpy.ndarray
        Sample times since the recording's first mapped sample, in recording order. [s]
    values : numpy.ndarray
        Samples in ``unit``, NaN where the recording held no number.
    unit : str
        SI unit of ``values``.
    source : str
        Topic and field, or column, it came from.
    source_unit : str
        Unit it was recorded in.
    """

    name: str
    time: np.ndarray
    values: np.ndarray
    unit: str
    source: str
    source_unit: str


@dataclass
class RawRecording:
    """Everything a reader found in one file."""

    path: str
    format: str
    signals: list[RawSignal]
    start_time_ns: int | None = None
    # what went in: per topic or column, how many records, and whether anything used them
    inventory: dict[str, dict[str, Any]] = field(default_factory=dict)
    losses: list[dict[str, Any]] = field(default_factory=list)
