"""Write a flight (SI signals on a time base) as a JSON-encoded MCAP recording and its channel map.

Each topic is sampled at its own rate and in its own units, as a flight-test logger would write
it, so that what is written goes back through :func:`flightlog.read_flight` like any recording.
"""

from __future__ import annotations

import json
import time as clock
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer

from flightlog.atomic import atomic_output
from flightlog.schema import CANONICAL
from flightlog.units import convert

_NS = 1_000_000_000
LIVE_CHUNK = 4096  # [bytes] of a chunk written at a pace: about 0.1 s of the logger layout


@dataclass(frozen=True)
class Topic:
    """One logger topic: its name, rate [Hz], and message fields as ``field: (signal, unit)``."""

    name: str
    rate_hz: float
    fields: Mapping[str, tuple[str, str]]


LOGGER_TOPICS = (
    Topic("/ahrs/rates", 100.0, {"roll_rate": ("p", "deg/s"), "pitch_rate": ("q", "deg/s"),
                                 "yaw_rate": ("r", "deg/s")}),
    Topic("/ahrs/attitude", 50.0, {"roll": ("phi", "deg"), "pitch": ("theta", "deg"),
                                   "heading": ("psi", "deg")}),
    Topic("/air_data/velocity", 50.0, {"u": ("u", "knot"), "v": ("v", "knot"),
                                       "w": ("w", "knot")}),
    Topic("/controls", 100.0, {"collective": ("theta0", "deg"), "cyclic_long": ("theta1s", "deg"),
                               "cyclic_lat": ("theta1c", "deg"), "pedal": ("theta0tr", "deg")}),
    Topic("/imu/accel", 200.0, {"x": ("ax", "m/s^2"), "y": ("ay", "m/s^2"), "z": ("az", "m/s^2")}),
    Topic("/imu/angular_accel", 200.0, {"x": ("pdot", "deg/s^2"), "y": ("qdot", "deg/s^2"),
                                        "z": ("rdot", "deg/s^2")}),
)

_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}


def write_mcap(
    time: np.ndarray,
    signals: Mapping[str, np.ndarray],
    path: str | Path,
    topics: Sequence[Topic] = LOGGER_TOPICS,
    start_time_ns: int = 1_700_000_000 * _NS,
    compression: str = "zstd",
    aircraft: str | None = "bo105",
    digits: int = 7,
    pace: float | None = None,
) -> Path:
    """Write ``signals`` (SI, sampled at ``time``) as JSON topics; write the map beside it.

    Parameters
    ----------
    time : numpy.ndarray
        Sample times of ``signals``, uniform and fine enough for the fastest topic. [s]
    signals : mapping of str to numpy.ndarray
        Flight-table columns in SI units; topics whose signals are missing are left out.
    path : str or Path
        The ``.mcap`` file to write; the channel map goes to ``<stem>.map.toml`` beside it.
    topics : sequence of Topic
        Logger layout: names, rates and units.
    start_time_ns : int
        Absolute time of ``time = 0``, nanoseconds since the Unix epoch; with ``pace``, the
        wall clock's when writing begins.
    compression : str
        ``"zstd"``, ``"lz4"`` or ``"none"``.
    aircraft : str, optional
        Aircraft named in the channel map.
    digits : int
        Significant digits written, as a logger's float32 carries about seven.
    pace : float, optional
        Write as a logger does, at ``pace`` times wall-clock speed (1: real time): the map
        first, then each message when its time has come, in time order, in small chunks
        flushed as they close, into the file itself (not atomically: it is read as it grows).

    Returns
    -------
    Path
        The channel map written.
    """
    path = Path(path)
    written = [t for t in topics if all(s in signals for s, _ in t.fields.values())]
    map_path = path.with_name(path.stem + ".map.toml")
    if pace is not None:  # the map first: whoever follows the recording needs it
        with atomic_output(map_path) as temporary:
            temporary.write_text(channel_map_toml(written, aircraft))
        with path.open("wb") as stream:
            _write(stream, time, signals, written, start_time_ns, compression, digits, pace)
        return map_path
    with atomic_output(path) as temporary, temporary.open("wb") as stream:
        _write(stream, time, signals, written, start_time_ns, compression, digits, None)
    with atomic_output(map_path) as temporary:
        temporary.write_text(channel_map_toml(written, aircraft))
    return map_path


def _write(stream, time: np.ndarray, signals: Mapping[str, np.ndarray],
           topics: Sequence[Topic], start_time_ns: int, compression: str, digits: int,
           pace: float | None) -> None:
    """The recording: topic after topic, or (``pace``) every message in time order, each
    written when the wall clock has reached its time (divided by ``pace``), in chunks of
    about LIVE_CHUNK bytes flushed as they close; then time 0 is the wall clock's when
    writing began, so that sample ``t`` is written at ``start + t / pace``."""
    writer = Writer(stream, compression=_COMPRESSION[compression],
                    chunk_size=LIVE_CHUNK if pace else 1024 * 1024)
    writer.start(profile="", library="flightlog")
    messages = []
    for topic in topics:
        schema_id = writer.register_schema(
            topic.name.strip("/").replace("/", "_"), "jsonschema",
            json.dumps({"type": "object", "properties": {
                name: {"type": "number"} for name in topic.fields}}).encode())
        channel_id = writer.register_channel(topic.name, "json", schema_id)
        stamps = np.arange(time[0], time[-1] + 1e-9, 1.0 / topic.rate_hz)
        columns = {
            name: convert(np.interp(stamps, time, signals[signal]), _si_unit(signal), unit)
            for name, (signal, unit) in topic.fields.items()
        }
        for index, stamp in enumerate(stamps):
            payload = ", ".join(f'"{name}": {values[index]:.{digits}g}'
                                for name, values in columns.items())
            messages.append((int(round(stamp * _NS)), channel_id, f"{{{payload}}}".encode()))
    if pace:
        messages.sort(key=lambda message: message[0])
        began, start_time_ns = clock.monotonic(), clock.time_ns()
    for offset, channel_id, data in messages:
        if pace:
            wait = began + offset / _NS / pace - clock.monotonic()
            if wait > 0:
                stream.flush()
                clock.sleep(wait)
        writer.add_message(channel_id, log_time=start_time_ns + offset,
                           publish_time=start_time_ns + offset, data=data)
    writer.finish()


def _si_unit(signal: str) -> str:
    return CANONICAL[signal].unit if signal in CANONICAL else "dimensionless"


def channel_map_toml(topics: Sequence[Topic], aircraft: str | None = None) -> str:
    """The channel map for a logger layout, as TOML text."""
    lines = [f'aircraft = "{aircraft}"', ""] if aircraft else []
    lines += ["[time]", 'source = "log_time"', ""]
    for topic in topics:
        for field, (signal, unit) in topic.fields.items():
            lines += [f"[signals.{signal}]", f'topic = "{topic.name}"', f'field = "{field}"',
                      f'unit = "{unit}"', ""]
    return "\n".join(lines)
