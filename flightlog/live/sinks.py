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
session and an offline review look alike: the signals as they arrive, the segment log and the
manoeuvre strip of each manoeuvre whose window has closed, and each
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
from flightlog.review.inputs import Manoeuvre, check_segments
from flightlog.review.layout import Contents, blueprint
from flightlog.review.segments import send_lanes, send_log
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
        self._manoeuvres: list[Manoeuvre] = []
        self._lanes: list[str] = []
        self._span: tuple[float, float] | None = None  # [s] of the rows sent
        self._derivatives: dict[str, list[str]] = {}
        self._layout: tuple | None = None

    def flight_rows(self, fresh: pa.Table, segments) -> None:
        """Send the rows of the flight table added since the last call, and the new
        segments: their entries in the segment log and the manoeuvre strip."""
        table = fresh
        start = schema.table_metadata(table).get(schema.META_START_TIME) or {}
        timebase = Timebase(start.get("unix_ns"))
        controls = controls_of(table)
        if fresh.num_rows:
            seconds = fresh.column("time").to_numpy()
            self._span = (seconds[0] if self._span is None else self._span[0], seconds[-1])
            indexes = timebase.columns(seconds)
            for name in table.column_names[1:]:
                send_scalars(self.recording, paths.signal(name, controls), indexes,
                             as_float_array(fresh.column(name)))
        labels = [f"{row.kind}:{row.axis}@{row.t_start:.2f}" for row in segments.itertuples()]
        new = [label not in self._segments for label in labels]
        if any(new) and self._span is not None:  # segments come after rows
            self._segments.update(labels)
            units = {name: schema.unit_of(table, name) for name in table.column_names[1:]}
            found = check_segments(segments[new], np.array(self._span), "live segments",
                                   controls, units)
            send_log(self.recording, found, timebase)
            self._manoeuvres += found
            # the strip to the latest analysis end: a manoeuvre reported later may start
            # before the end of the table sent so far
            span = (self._span[0], max(m.analysis_end for m in self._manoeuvres))
            self._lanes = send_lanes(self.recording, self._manoeuvres, timebase, span, controls)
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
               tuple(self._lanes))
        if key == self._layout:
            return
        self._layout = key
        contents = Contents(signals=table.column_names[1:],
                            groups=paths.signal_groups(controls),
                            lanes=self._lanes,
                            derivatives=dict(self._derivatives))
        self.recording.send_blueprint(blueprint(contents))

    def close(self) -> None:
        self.recording.flush()
