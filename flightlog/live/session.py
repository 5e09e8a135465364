"""A live session: the recording followed, its table kept, manoeuvres estimated as they close.

Each :meth:`LiveSession.step` reads what the logger appended (:mod:`flightlog.live.follow`),
decodes it into the mapped signals, and, at most every ``interval`` seconds of wall time,
rebuilds the flight table from every sample so far (the same alignment, loads and report as
``flightlog ingest``), segments it, and estimates every manoeuvre whose analysis window has
closed (the record has passed its ``analysis_end``, or has ended): once per manoeuvre, with the
RBFN delta method and least squares. Beside them a recursive estimate
(:class:`estimator.recursive.RecursiveFourier`) takes in every new sample of the table and is
solved at each rebuild. Events go to the sinks given (:mod:`flightlog.live.sinks`).
"""

from __future__ import annotations

import time as clock
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from estimator.recursive import RecursiveFourier
from flightlog.aircraft import Aircraft
from flightlog.channel_map import ChannelMap, parse_field_path
from flightlog.errors import ChannelMapError, FlightLogError, FlightLogWarning
from flightlog.estimation import (
    DEFAULT_OUTPUTS,
    LOWPASS,
    default_inputs,
    derivative_rows,
    estimate_flight,
)
from flightlog.ingest import flight_table
from flightlog.live.follow import McapFollower
from flightlog.readers import attitude
from flightlog.readers.mcap_fast import columns_decoder
from flightlog.readers.mcap_reader import (
    TopicSamples,
    decoder_factories,
    decoder_for,
    message_time_ns,
    recording_from_samples,
)
from flightlog.readers.payload_columns import NotFast, PayloadColumns

#: A manoeuvre's window is closed once the record is this far past its analysis end. [s]
CLOSING_MARGIN = 0.2
RECURSIVE = "recursive"


@dataclass
class Estimated:
    """The derivatives of one manoeuvre (or the recursive estimate), when they were made."""

    segment: str
    analysis_end: float  # [s] of record time
    derivatives: pd.DataFrame
    emitted_at: datetime = field(default_factory=lambda: datetime.now(UTC))


class _Samples:
    """The samples of one topic so far: blocks appended, joined when asked for."""

    def __init__(self, specs: list) -> None:
        self.specs = specs
        self.paths = [parse_field_path(spec.field or "") for spec in specs]
        self._time: list[np.ndarray] = []
        self._values: list[list[np.ndarray]] = [[] for _ in specs]

    def extend(self, time_ns: np.ndarray, values: list[np.ndarray]) -> None:
        self._time.append(np.asarray(time_ns, dtype=np.int64))
        for column, block in zip(self._values, values, strict=True):
            column.append(np.asarray(block, dtype=np.float64))

    @property
    def time_ns(self) -> np.ndarray:
        if len(self._time) != 1:
            self._time = [np.concatenate(self._time) if self._time else np.empty(0, np.int64)]
        return self._time[0]

    @property
    def values(self) -> list[np.ndarray]:
        for index, column in enumerate(self._values):
            if len(column) != 1:
                self._values[index] = [np.concatenate(column) if column else np.empty(0)]
        return [column[0] for column in self._values]


class LiveSession:
    """Follow ``path`` and estimate as it grows (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The MCAP file being written.
    mapping, aircraft :
        As for :func:`flightlog.read_flight`.
    kinds : tuple of str
        Manoeuvres to estimate on.
    method : {"rbfn", "ols", "both"}
        Per manoeuvre.
    interval : float
        Wall time between rebuilds of the table. [s]
    sinks : list
        Objects with ``estimated(Estimated)``, called with every estimate, and optionally
        ``table(table, segments)``, called at each rebuild (:mod:`flightlog.live.sinks`).
    """

    def __init__(self, path: str | Path, mapping: ChannelMap, aircraft: Aircraft | None, *,
                 rate: float | None = None, kinds: tuple[str, ...] = ("3211", "doublet",
                                                                      "sweep", "step"),
                 method: str = "both", interval: float = 0.5, lowpass: float | None = LOWPASS,
                 seed: int = 0, sinks: list | None = None) -> None:
        self.path, self.aircraft, self.rate = Path(path), aircraft, rate
        self.mapping = mapping
        self._components, self._quaternions = attitude.components(mapping)
        self.follower = McapFollower(path)
        self.topics = {topic: _Samples(self._components.for_topic(topic))
                       for topic in self._components.topics()}
        self._time_path = (parse_field_path(mapping.time.source) if mapping.time.is_field
                           else None)
        self._factories = decoder_factories()
        self._decoders: dict[int, Callable] = {}
        self.counts: dict[str, int] = {}
        self.undecodable = 0
        self.kinds, self.method, self.interval = kinds, method, interval
        self.options = {"lowpass": lowpass, "seed": seed}
        self.sinks = sinks or []
        self.reported: dict[str, Estimated] = {}
        self.table: pa.Table | None = None
        self.segments = pd.DataFrame()
        self._recursive: RecursiveFourier | None = None
        self._recursive_rows = 0
        self._rebuilt = float("-inf")
        self._ended = False

    @property
    def finished(self) -> bool:
        """The recording's footer has been read, or :meth:`finish` called: nothing more."""
        return self.follower.finished or self._ended

    def finish(self) -> None:
        """Take the record as complete (its writer stopped): the next :meth:`step` makes
        the last estimates, of every manoeuvre found, on the whole record."""
        self._ended = True

    def step(self) -> int:
        """Read what was appended; rebuild and estimate when due. Return messages read."""
        messages = self.follower.read()
        by_channel: dict[int, list] = {}
        for _, channel, message in messages:
            self.counts[channel.topic] = self.counts.get(channel.topic, 0) + 1
            if channel.topic in self.topics:
                by_channel.setdefault(channel.id, []).append(message)
        for channel_id, batch in by_channel.items():
            self._decode(self.follower.channels[channel_id], batch)
        due = clock.monotonic() - self._rebuilt >= self.interval
        if (messages and due) or (self.finished and self._rebuilt != float("inf")):
            self._rebuild()
            if self.finished:
                self._rebuilt = float("inf")  # the last rebuild, with the whole record
        return len(messages)

    def _decode(self, channel, batch: list) -> None:
        """One channel's new messages, decoded in bulk as the fast path decodes a chunk
        (:mod:`flightlog.readers.payload_columns`); where that declines, one by one."""
        topic = self.topics[channel.topic]
        schema = self.follower.schemas.get(channel.schema_id)
        decoder = self._decoders.get(channel.id)
        if decoder is None:
            try:
                decoder = columns_decoder(channel, schema, topic.paths, self._components.time)
            except NotFast:
                decoder = decoder_for(self.path, self._factories, schema, channel)
            self._decoders[channel.id] = decoder
        if isinstance(decoder, PayloadColumns):
            sizes = np.array([len(m.data) for m in batch], dtype=np.int64)
            starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
            try:
                values, time_ns = decoder.decode(b"".join(m.data for m in batch), starts,
                                                 sizes)
            except NotFast:
                self.undecodable += len(batch)
                return
            if time_ns is None:
                source = self._components.time.source
                time_ns = np.array([m.publish_time if source == "publish_time"
                                    else m.log_time for m in batch], dtype=np.int64)
            topic.extend(time_ns, values)
            return
        samples = TopicSamples(channel.topic, topic.specs)
        for message in batch:
            try:
                decoded = decoder(message.data)
                samples.add(decoded, message_time_ns(self._components, self._time_path,
                                                     decoded, message, channel))
            except ChannelMapError:
                raise
            except Exception:  # noqa: BLE001 - counted and reported in the summary
                self.undecodable += 1
        topic.extend(np.asarray(samples.time_ns, dtype=np.int64),
                     [np.asarray(v, dtype=np.float64) for v in samples.values])

    def _rebuild(self) -> None:
        if not all(samples.time_ns.size for samples in self.topics.values()):
            return  # a mapped topic has no message yet
        self._rebuilt = clock.monotonic()
        recording = recording_from_samples(self.path, self.topics, self.counts, [],
                                           self._quaternions)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FlightLogWarning)  # they are in the report
            self.table = flight_table(recording, self.mapping, self.aircraft, self.rate)
        from flightlog.segmentation import segment

        try:
            self.segments = segment(self.table)
        except FlightLogError:
            return  # too short to segment yet
        for sink in self.sinks:
            if hasattr(sink, "table"):
                sink.table(self.table, self.segments)
        self._update_recursive()
        end = float(self.table.column("time")[-1].as_py())
        chosen = self.segments[self.segments["kind"].astype(str).isin(self.kinds)]
        for row in chosen.itertuples():
            label = f"{row.kind}:{row.axis}@{row.t_start:.2f}"
            closed = row.analysis_end + CLOSING_MARGIN <= end or self.finished
            if label in self.reported or not closed:
                continue
            rows = estimate_flight(self.table, segments=chosen[chosen.index == row.Index],
                                   method=self.method, **self.options).derivatives
            self._emit(Estimated(label, float(row.analysis_end), rows))
            self.reported[label] = self._last

    def _update_recursive(self) -> None:
        inputs = [c for c in default_inputs(self.table) if c in self.table.column_names]
        outputs = [c for c in DEFAULT_OUTPUTS if c in self.table.column_names]
        if not inputs or not outputs:
            return
        if self._recursive is None:
            self._recursive = RecursiveFourier(len(inputs), len(outputs))
            self._recursive_names = (inputs, outputs)
        first = self._recursive_rows
        fresh = self.table.slice(first)  # the rows not yet taken in
        self._recursive_rows = self.table.num_rows
        columns = lambda names: np.column_stack(  # noqa: E731
            [fresh.column(n).to_numpy(zero_copy_only=False) for n in names])
        self._recursive.update(fresh.column("time").to_numpy(), columns(inputs),
                               columns(outputs))
        try:
            with np.errstate(invalid="ignore"):
                theta, std = self._recursive.solve()
        except np.linalg.LinAlgError:
            return  # not excited enough yet
        if not np.isfinite(std).all():
            return  # nor here: the inputs do not yet separate
        self._emit(Estimated(RECURSIVE, float(self.table.column("time")[-1].as_py()),
                             derivative_rows(self.table, inputs, outputs, theta, std,
                                             RECURSIVE)))

    def _emit(self, estimated: Estimated) -> None:
        self._last = estimated
        for sink in self.sinks:
            sink.estimated(estimated)
