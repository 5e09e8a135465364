"""Where a live session's findings go: a CSV log appended as they come, and a Rerun stream.

The CSV (``--log-derivatives``) has the columns of ``flightlog estimate`` plus ``segment``
(``KIND:AXIS@T_START``, or ``recursive``), ``analysis_end`` (record time, s), ``stage``
(``first``: a manoeuvre's least-squares estimate as soon as its window closes; ``final``:
its estimate by every method asked a second of record later, the offline estimate of the
finished file; ``running``: the recursive estimate), ``record_end`` (the record time the
estimate was made at, s) and ``emitted_at`` (wall-clock UTC, ISO 8601); each estimate's rows
are written and flushed at once. The Rerun
stream uses the entity paths and the layout of ``flightlog review``
(:mod:`flightlog.review.paths`, :func:`flightlog.review.layout.blueprint`), so that a live
session and an offline review look alike: the signals as they arrive, the segment log, and each
derivative's estimates (``/derivatives/<output>/<name>/<method>``) at the record time they were
made, with their interval.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr

from flightlog import schema
from flightlog.aircraft import controls_of
from flightlog.estimation import COLUMNS
from flightlog.live.session import Estimated
from flightlog.review import paths
from flightlog.review.layout import Contents, blueprint
from flightlog.review.series import FLIGHT_TIME, Timebase, as_float_array, send_scalars

LOG_COLUMNS = [*COLUMNS, "segment", "analysis_end", "stage", "record_end", "emitted_at"]


class DerivativeLog:
    """``LIVE.csv``: a row per derivative each time an estimate is made."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file = self.path.open("w", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=LOG_COLUMNS, extrasaction="ignore")
        self._writer.writeheader()
        self._file.flush()
        self.rows = 0

    def estimated(self, estimate: Estimated) -> None:
        stamp = estimate.emitted_at.isoformat()
        for row in estimate.derivatives.to_dict("records"):
            self._writer.writerow({**row, "segment": estimate.segment,
                                   "analysis_end": estimate.analysis_end,
                                   "stage": estimate.stage,
                                   "record_end": estimate.record_end, "emitted_at": stamp})
        self._file.flush()
        self.rows += len(estimate.derivatives)

    def close(self) -> None:
        self._file.close()


class RerunStream:
    """The session as a Rerun recording stream (to a viewer, a gRPC server, or a file)."""

    def __init__(self, recording: rr.RecordingStream) -> None:
        self.recording = recording
        self._segments: set[str] = set()
        self._derivatives: dict[str, list[str]] = {}
        self._layout: tuple | None = None

    def flight_rows(self, fresh: pa.Table, segments) -> None:
        """Send the rows of the flight table added since the last call, and the new
        segments."""
        table = fresh
        start = schema.table_metadata(table).get(schema.META_START_TIME) or {}
        timebase = Timebase(start.get("unix_ns"))
        controls = controls_of(table)
        if fresh.num_rows:
            indexes = timebase.columns(fresh.column("time").to_numpy())
            for name in table.column_names[1:]:
                send_scalars(self.recording, paths.signal(name, controls), indexes,
                             as_float_array(fresh.column(name)))
        for row in segments.itertuples():
            label = f"{row.kind}:{row.axis}@{row.t_start:.2f}"
            if label in self._segments:
                continue
            self._segments.add(label)
            self.recording.set_time(FLIGHT_TIME, duration=float(row.t_start))
            self.recording.log(paths.SEGMENT_LOG, rr.TextLog(
                f"{row.kind} on {row.axis}: input {row.t_start:.2f}-{row.t_end:.2f} s, "
                f"analysed to {row.analysis_end:.2f} s", level="INFO"))
        self._send_layout(table)

    def estimated(self, estimate: Estimated) -> None:
        """Each derivative's estimate and interval at the record time it was made."""
        self.recording.set_time(FLIGHT_TIME, duration=estimate.analysis_end)
        for row in estimate.derivatives.itertuples():
            if not np.isfinite(row.value):
                continue
            entity = f"{paths.derivative(row.output, row.derivative)}/{paths.part(row.method)}"
            self.recording.log(entity, rr.Scalars([row.value]))
            self.recording.log(f"{entity}/ci", rr.Scalars([row.ci_low, row.ci_high]))
            names = self._derivatives.setdefault(row.output, [])
            if row.derivative not in names:
                names.append(row.derivative)

    def _send_layout(self, table: pa.Table) -> None:
        controls = {name: schema.unit_of(table, name) for name in controls_of(table)
                    if name in table.column_names}
        key = (tuple(table.column_names), tuple((o, len(n)) for o, n in
                                                self._derivatives.items()),
               bool(self._segments))
        if key == self._layout:
            return
        self._layout = key
        contents = Contents(signals=table.column_names[1:],
                            groups=paths.signal_groups(controls),
                            lanes=sorted({label.split("@")[0] for label in self._segments}),
                            derivatives=dict(self._derivatives))
        self.recording.send_blueprint(blueprint(contents))

    def close(self) -> None:
        self.recording.flush()
