"""Derivative traces as files: ``time`` and one float64 column per derivative, with units.

A trace is a derivative at every sample (the delta method's step 6, or a simulator's local
linearization); the file is Parquet with the unit of each column in its field metadata, as in
a flight table. The DataFrame form carries the units in ``frame.attrs["units"]``.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from flightlog.atomic import atomic_output
from flightlog.errors import FlightLogError


def traces_table(frame: pd.DataFrame) -> pa.Table:
    """The Arrow form of a traces DataFrame (``time`` first, every column float64 with
    ``unit`` metadata from ``frame.attrs["units"]``)."""
    units = {"time": "s"} | dict(frame.attrs.get("units", {}))
    missing = [name for name in frame.columns if name not in units]
    if missing:
        raise FlightLogError(f"traces without a unit: {', '.join(missing)}")
    fields = [pa.field(name, pa.float64(), metadata={"unit": units[name]})
              for name in frame.columns]
    return pa.Table.from_pandas(frame.astype(float), schema=pa.schema(fields),
                                preserve_index=False)


def write_traces(frame: pd.DataFrame, path: str | Path) -> Path:
    """Write a traces DataFrame as Parquet, atomically."""
    path = Path(path)
    table = traces_table(frame)
    with atomic_output(path) as temporary:
        pq.write_table(table, temporary)
    return path


def read_traces(path: str | Path) -> pd.DataFrame:
    """Read a traces file; the units come back in ``attrs["units"]``."""
    table = pq.read_table(path)
    frame = table.to_pandas()
    frame.attrs["units"] = {f.name: (f.metadata or {}).get(b"unit", b"").decode()
                            for f in table.schema if f.name != "time"}
    return frame
