"""Scalar series in columns: time columns, gap-preserving decimation, one chunk per entity.

Every series goes to Rerun as one ``send_columns`` call (never one ``log`` per sample). A null or
non-finite sample becomes an empty ``Scalars`` batch at its time, which the time series view
draws as a break in the line (``PlotSeriesKind::Clear`` in ``re_view_time_series``), so gaps
stay gaps instead of being bridged or zeroed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import rerun as rr

from flightlog.timebase import GAP_FACTOR

#: Timeline of the time since the first sample; the viewer opens on it.
FLIGHT_TIME = "flight_time"
#: Timeline of absolute time, present when the flight table knows its start time.
UTC_TIME = "utc_time"


@dataclass(frozen=True)
class Timebase:
    """Where a series' sample times go: ``flight_time`` and, when known, ``utc_time``.

    Attributes
    ----------
    start_ns : int or None
        Absolute time of ``flight_time == 0`` (``flightlog.start_time.unix_ns``). [ns since
        the Unix epoch]
    """

    start_ns: int | None = None

    def columns(self, seconds: np.ndarray) -> list[rr.TimeColumn]:
        """Time columns for samples at ``seconds`` since the first sample of the flight. [s]"""
        nanoseconds = np.round(np.asarray(seconds, dtype=np.float64) * 1e9).astype(np.int64)
        columns = [rr.TimeColumn(FLIGHT_TIME, duration=nanoseconds.astype("timedelta64[ns]"))]
        if self.start_ns is not None:
            absolute = (nanoseconds + np.int64(self.start_ns)).astype("datetime64[ns]")
            columns.append(rr.TimeColumn(UTC_TIME, timestamp=absolute))
        return columns


def as_float_array(values: pa.ChunkedArray | pa.Array | np.ndarray | list) -> np.ndarray:
    """A float64 array with nulls as NaN."""
    if isinstance(values, (pa.ChunkedArray, pa.Array)):
        return values.to_numpy(zero_copy_only=False).astype(np.float64, copy=False)
    return np.asarray(values, dtype=np.float64)


def decimate(seconds: np.ndarray, values: np.ndarray, step: int | None
             ) -> tuple[np.ndarray, np.ndarray]:
    """Keep every ``step``-th sample; a kept sample is NaN if any sample it stands for is.

    A plain stride (no anti-alias filter): the review shows recorded values, not filtered
    ones. Taking the gap over the whole block keeps a short dropout visible after decimation.
    ``values`` may be 1-D or have one column per series.
    """
    if step is None or step <= 1 or seconds.size == 0:
        return seconds, values
    starts = np.arange(0, seconds.size, step)
    finite = np.isfinite(values)
    whole = np.logical_and.reduceat(finite, starts, axis=0)
    kept = values[starts].copy()
    kept[~whole] = np.nan
    return seconds[starts], kept


def break_at_jumps(seconds: np.ndarray, values: np.ndarray, factor: float = GAP_FACTOR
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Insert a gap one typical step after every sample followed by a jump in time.

    A series on a subset of the flight's samples (say, the segments an estimate pooled) would
    otherwise be drawn as lines bridging the time between its parts. A jump is a step longer
    than ``factor`` times the median step, as in the ingest's gap rule.
    """
    if seconds.size < 3:
        return seconds, values
    steps = np.diff(seconds)
    typical = float(np.median(steps))
    after = np.flatnonzero(steps > factor * typical)
    if after.size == 0:
        return seconds, values
    gap_times = seconds[after] + typical
    return (np.insert(seconds, after + 1, gap_times),
            np.insert(np.asarray(values, dtype=np.float64), after + 1, np.nan, axis=0))


def send_scalars(recording: rr.RecordingStream, entity: str, indexes: list[rr.TimeColumn],
                 values: np.ndarray) -> None:
    """Send a series (1-D ``values``) or a bundle of series (one column each) in one chunk.

    ``indexes`` are the time columns of the samples (:meth:`Timebase.columns`); series on one
    time base can share them. A row with any non-finite value is sent as an empty batch: a gap
    in every series of it.
    """
    values = np.asarray(values, dtype=np.float64)
    rows = values.reshape(values.shape[0], -1)
    finite = np.isfinite(rows).all(axis=1)
    if values.ndim == 1 and finite.all():
        column = rr.Scalars.columns(scalars=values)
    else:
        column = rr.Scalars.columns(scalars=rows[finite].ravel()).partition(
            np.where(finite, rows.shape[1], 0).astype(np.int32))
    recording.send_columns(entity, indexes=indexes, columns=column, strict=True)
