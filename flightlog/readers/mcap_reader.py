"""MCAP recordings through the mcap library and its decoder factories (json, protobuf, ros2).

A recording with a summary goes through the columnar fast path
(:mod:`flightlog.readers.mcap_fast`) when it can; every other one, and every one the fast path
declines, is read front to back with :class:`mcap.reader.NonSeekingReader`, so a recording whose
writer died (no summary, no footer, a chunk cut short) still yields every message before the
damage; what was lost is reported as a :class:`~flightlog.errors.DataLossWarning`. The library
path is the reference: both give identical results.
"""

from __future__ import annotations

import json
import struct
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from mcap.decoder import DecoderFactory
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

from flightlog.channel_map import ChannelMap, SignalSpec, parse_field_path
from flightlog.errors import ChannelMapError, DataLossWarning, FlightLogError, RecordingError
from flightlog.readers.mcap_fast import NotFast, read_topics
from flightlog.readers.raw import RawRecording, RawSignal
from flightlog.units import convert

MAGIC = b"\x89MCAP0\r\n"
ENCODINGS = ("json", "protobuf", "cdr")
_NS = 1_000_000_000


class JsonDecoderFactory(DecoderFactory):
    """Decodes ``json`` message encoding (the mcap library ships none)."""

    def decoder_for(self, message_encoding: str, schema: Schema | None) -> Callable | None:
        return json.loads if message_encoding == "json" else None


def decoder_factories() -> tuple[DecoderFactory, ...]:
    """Fresh factories for one file: theirs cache decoders by schema id, which is per file."""
    return (JsonDecoderFactory(), ProtobufDecoderFactory(), Ros2DecoderFactory())


def field_value(message: Any, path: tuple[str | int, ...]) -> Any:
    """Follow a parsed field path into a decoded message (dict, protobuf or ROS 2 object)."""
    value = message
    for part in path:
        if isinstance(part, int) or isinstance(value, dict):
            value = value[part]
        else:
            value = getattr(value, part)
    return value


def stamp_ns(value: Any, unit: str | None, where: str) -> int:
    """A time field as integer nanoseconds: a ROS stamp (sec, nanosec) or a number in ``unit``."""
    seconds = _member(value, ("sec", "secs", "seconds"))
    if seconds is not None:
        nanoseconds = _member(value, ("nanosec", "nsec", "nsecs", "nanos")) or 0
        return int(seconds) * _NS + int(nanoseconds)
    if unit is None:
        raise ChannelMapError(f"{where}: time field is a plain number; give [time] unit")
    return int(round(float(convert(np.array(float(value)), unit, "ns"))))


def _member(value: Any, names: tuple[str, ...]) -> Any:
    for name in names:
        if isinstance(value, dict) and name in value:
            return value[name]
        if not isinstance(value, dict | int | float) and hasattr(value, name):
            return getattr(value, name)
    return None


class _TopicSamples:
    """Samples of the mapped signals of one topic, gathered message by message."""

    def __init__(self, topic: str, specs: list[SignalSpec]):
        self.topic = topic
        self.specs = specs
        self.paths = [parse_field_path(spec.field or "") for spec in specs]
        self.time_ns: list[int] = []
        self.values: list[list[float]] = [[] for _ in specs]

    def add(self, message: Any, time_ns: int) -> None:
        self.time_ns.append(time_ns)
        for spec, path, column in zip(self.specs, self.paths, self.values, strict=True):
            try:
                value = field_value(message, path)
            except (KeyError, IndexError, AttributeError, TypeError) as exc:
                raise ChannelMapError(
                    f"topic {self.topic}: field {spec.field!r} (signal {spec.name}) not in "
                    f"message{_fields_hint(message)}"
                ) from exc
            column.append(_number(value, self.topic, spec))


def _number(value: Any, topic: str, spec: SignalSpec) -> float:
    if value is None:
        return np.nan
    if isinstance(value, bool | int | float):
        return float(value)
    raise ChannelMapError(
        f"topic {topic}: field {spec.field!r} (signal {spec.name}) is "
        f"{type(value).__name__}, not a number"
    )


def _fields_hint(message: Any) -> str:
    if isinstance(message, dict):
        return f" (it has {', '.join(map(str, message))})"
    names = getattr(message, "__slots__", None) or [
        f.name for f in getattr(getattr(message, "DESCRIPTOR", None), "fields", [])
    ]
    return f" (it has {', '.join(names)})" if names else ""


def read_mcap(
    path: str | Path, mapping: ChannelMap, progress: Callable[[int], None] | None = None,
    *, fast: bool = True,
) -> RawRecording:
    """Read the mapped signals of an MCAP file.

    Parameters
    ----------
    path : str or Path
        The recording.
    mapping : ChannelMap
        Topics, fields and units of the signals; time from ``log_time``, ``publish_time``
        or a field.
    progress : callable, optional
        Called now and then with the number of bytes read so far.
    fast : bool
        Try the columnar fast path first (it gives the same result); ``False`` reads every
        message through the library's reader and decoders.

    Raises
    ------
    RecordingError
        Empty file, not an MCAP file, an unsupported encoding.
    ChannelMapError
        A mapped topic or field is not in the recording.
    """
    path = Path(path)
    if not mapping.signals:
        raise ChannelMapError(f"{path}: an MCAP recording needs a channel map (--map)")
    if fast:
        try:
            columns, found = read_topics(path, mapping, progress)
        except NotFast:
            pass
        else:
            _check_topics(path, columns, found)
            return _recording(path, columns, found, [])
    topics = {topic: _TopicSamples(topic, mapping.for_topic(topic)) for topic in mapping.topics()}
    counts: dict[str, int] = {}
    losses: list[dict[str, Any]] = []
    time_path = parse_field_path(mapping.time.source) if mapping.time.is_field else None
    with path.open("rb") as stream:
        _check_magic(stream, path)
        decoders: dict[int, Callable] = {}
        factories = decoder_factories()
        reader = NonSeekingReader(stream, validate_crcs=True)
        good_offset = 0
        try:
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                samples = topics.get(channel.topic)
                if samples is not None:
                    decoder = decoders.get(channel.id) or _decoder(path, factories, schema, channel)
                    decoders[channel.id] = decoder
                    decoded = decoder(message.data)
                    samples.add(decoded, _time_ns(mapping, time_path, decoded, message, channel))
                good_offset = stream.tell()
                if progress and counts[channel.topic] % 4096 == 0:
                    progress(good_offset)
        except (McapError, struct.error, ValueError, EOFError, OSError) as exc:
            if isinstance(exc, FlightLogError):
                raise
            size = path.stat().st_size
            losses.append(
                {
                    "what": "truncated or damaged",
                    "detail": str(exc) or type(exc).__name__,
                    "bytes_total": size,
                    "bytes_unread": max(size - good_offset, 0),
                    "messages_recovered": sum(counts.values()),
                }
            )
            warnings.warn(
                f"{path}: recording is truncated or damaged near byte {good_offset} of {size} "
                f"({exc or type(exc).__name__}); {sum(counts.values())} messages before it "
                f"recovered, {size - good_offset} bytes after it lost",
                DataLossWarning,
                stacklevel=2,
            )
        if progress:
            progress(path.stat().st_size)

    _check_topics(path, topics, counts)
    return _recording(path, topics, counts, losses)


def _check_topics(path: Path, topics: dict[str, Any], counts: dict[str, int]) -> None:
    missing = [topic for topic in topics if topic not in counts]
    if missing:
        raise ChannelMapError(
            f"{path}: topic {', '.join(missing)} not in recording "
            f"(it has: {', '.join(sorted(counts)) or 'no messages'})"
        )


def _check_magic(stream: Any, path: Path) -> None:
    head = stream.read(len(MAGIC))
    if not head:
        raise RecordingError(f"{path}: file is empty")
    if head != MAGIC:
        raise RecordingError(f"{path}: not an MCAP file (starts with {head[:8]!r})")
    stream.seek(0)


def _decoder(path: Path, factories: tuple[DecoderFactory, ...], schema: Schema | None,
             channel: Any) -> Callable:
    for factory in factories:
        decoder = factory.decoder_for(channel.message_encoding, schema)
        if decoder is not None:
            return decoder
    raise RecordingError(
        f"{path}: topic {channel.topic}: unsupported message encoding "
        f"{channel.message_encoding!r} with schema encoding "
        f"{schema.encoding if schema else 'none'!r} (supported: json, protobuf, ros2/cdr)"
    )


def _time_ns(mapping: ChannelMap, time_path: tuple | None, decoded: Any, message: Any,
             channel: Any) -> int:
    if time_path is None:
        return message.publish_time if mapping.time.source == "publish_time" else message.log_time
    try:
        value = field_value(decoded, time_path)
    except (KeyError, IndexError, AttributeError, TypeError) as exc:
        raise ChannelMapError(
            f"topic {channel.topic}: time field {mapping.time.source!r} not in message"
            f"{_fields_hint(decoded)}"
        ) from exc
    return stamp_ns(value, mapping.time.unit, f"topic {channel.topic}")


def _recording(path: Path, topics: dict[str, Any], counts: dict[str, int],
               losses: list[dict[str, Any]]) -> RawRecording:
    """The recording from per-topic samples (``_TopicSamples`` or fast-path ``TopicColumns``)."""
    first = [int(np.min(s.time_ns)) for s in topics.values() if len(s.time_ns)]
    start_ns = min(first) if first else 0
    signals = []
    for samples in topics.values():
        time = (np.asarray(samples.time_ns, dtype=np.int64) - start_ns) / _NS
        for spec, column in zip(samples.specs, samples.values, strict=True):
            values, unit = spec.to_si(np.asarray(column, dtype=np.float64))
            signals.append(RawSignal(spec.name, time, values, unit, spec.source, spec.unit))
    inventory = {
        topic: {"records": n, "used": topic in topics} for topic, n in sorted(counts.items())
    }
    return RawRecording(str(path), "mcap", signals, start_ns, inventory, losses)
