"""CSV recordings through :func:`pyarrow.csv.read_csv`.

Headers of the form ``name [unit]`` (``time [s]``, ``p [deg/s]``, ``u [knot]``) need no map; a
channel map with ``column = "..."`` entries reads any other header. The time column is the one
named ``time`` (or ``t``) with a unit, or the map's ``[time] column``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv

from flightlog.channel_map import ChannelMap, SignalSpec
from flightlog.errors import ChannelMapError, RecordingError, UnitError
from flightlog.readers.raw import RawRecording, RawSignal, check_alignable, isolated_times
from flightlog.units import convert

_HEADER = re.compile(r"^\s*(?P<name>[^\[\]]*?)\s*\[(?P<unit>[^\[\]]*)\]\s*$")
TIME_NAMES = ("time", "t")


def parse_header(header: str) -> tuple[str, str | None]:
    """Split ``"p [deg/s]"`` into ``("p", "deg/s")``; without a unit, ``(header, None)``."""
    match = _HEADER.match(header)
    if match is None:
        return header.strip(), None
    return match.group("name"), match.group("unit").strip()


def read_csv(path: str | Path, mapping: ChannelMap | None = None) -> RawRecording:
    """Read a CSV recording: every column with a unit, and every column the map names.

    Raises
    ------
    RecordingError
        Empty file, not parseable as CSV, non-numeric data, no time column.
    ChannelMapError
        A mapped column is not in the file.
    UnitError
        A header unit pint does not know, or that does not fit the signal.
    """
    path = Path(path)
    mapping = mapping or ChannelMap()
    if path.stat().st_size == 0:
        raise RecordingError(f"{path}: file is empty")
    try:
        table = pacsv.read_csv(path, read_options=pacsv.ReadOptions(use_threads=True))
    except (pa.ArrowInvalid, UnicodeDecodeError) as exc:
        raise RecordingError(f"{path}: not a readable CSV file: {_first_line(exc)}") from exc
    try:
        names = table.column_names
    except UnicodeDecodeError as exc:
        raise RecordingError(f"{path}: the CSV header is not UTF-8 text ({exc})") from exc
    if table.num_rows == 0:
        raise RecordingError(f"{path}: CSV has a header but no data rows")
    repeated = sorted({c for c in names if names.count(c) > 1})
    if repeated:
        raise RecordingError(f"{path}: column {', '.join(map(repr, repeated))} appears more "
                             "than once in the header")

    specs = _specs(path, table.column_names, mapping)
    time_header, time_unit = _time_column(path, table.column_names, mapping)
    time_s = convert(_numbers(path, table, time_header), time_unit, "s")
    finite_time = np.isfinite(time_s)
    implausible = np.zeros_like(finite_time)
    implausible[finite_time] = isolated_times(time_s[finite_time])
    finite_time &= ~implausible
    start = np.min(time_s[finite_time]) if finite_time.any() else 0.0
    time = time_s - start
    every_row = bool(finite_time.all())  # then no signal needs a masked copy
    kept_time = time if every_row else time[finite_time]  # shared, as MCAP topics share theirs
    signals = []
    for spec in specs:
        try:
            values, unit = spec.to_si(_numbers(path, table, spec.column))
        except UnitError as exc:
            raise UnitError(f"{path}: {exc}") from exc
        signals.append(
            RawSignal(spec.name, kept_time, values if every_row else values[finite_time], unit,
                      spec.column, spec.unit)
        )
    used = {spec.column for spec in specs} | {time_header}
    inventory = {
        header: {"records": table.num_rows, "used": header in used} for header in table.column_names
    }
    losses = []
    if not np.isfinite(time_s).all():
        losses.append({"what": "rows without a time", "rows": int((~np.isfinite(time_s)).sum())})
    if implausible.any():
        rows = np.flatnonzero(implausible) + 2  # line numbers, after the header
        losses.append({"what": "implausible time stamps", "rows": int(rows.size),
                       "detail": f"time far from both neighbouring rows on line(s) "
                                 f"{', '.join(map(str, rows[:10]))}: dropped"})
    check_alignable(str(path), signals)
    return RawRecording(str(path), "csv", signals, None, inventory, losses)


def _specs(path: Path, columns: list[str], mapping: ChannelMap) -> list[SignalSpec]:
    mapped = {spec.column: spec for spec in mapping.signals.values()}
    absent = [c for c in mapped if c not in columns]
    if absent:
        raise ChannelMapError(
            f"{path}: column {', '.join(map(repr, absent))} not in file "
            f"(it has: {', '.join(columns)})"
        )
    if any(spec.topic for spec in mapping.signals.values()):
        raise ChannelMapError(f"{path}: a CSV map names columns, not topic/field")
    specs = []
    for header in columns:
        if header in mapped:
            specs.append(mapped[header])
            continue
        name, unit = parse_header(header)
        if unit is None or name.lower() in TIME_NAMES or header == mapping.time.column:
            continue
        try:
            spec = SignalSpec(name=name, unit=unit, column=header)
            spec.to_si(np.zeros(1))
        except UnitError as exc:
            raise UnitError(f"{path}: column {header!r}: {exc}") from exc
        specs.append(spec)
    names = [spec.name for spec in specs]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ChannelMapError(f"{path}: more than one column gives {', '.join(repeated)}")
    return specs


def _time_column(path: Path, columns: list[str], mapping: ChannelMap) -> tuple[str, str]:
    if mapping.time.column is not None:
        if mapping.time.column not in columns:
            raise ChannelMapError(f"{path}: time column {mapping.time.column!r} not in file")
        name, unit = parse_header(mapping.time.column)
        unit = mapping.time.unit or unit
        if unit is None:
            raise ChannelMapError(f"{path}: time column {mapping.time.column!r} has no unit")
        return mapping.time.column, unit
    for header in columns:
        name, unit = parse_header(header)
        if name.lower() in TIME_NAMES and unit is not None:
            return header, unit
    raise RecordingError(
        f"{path}: no time column (expected a header like 'time [s]', or [time] column in a map)"
    )


def _numbers(path: Path, table: pa.Table, column: str) -> np.ndarray:
    data = table.column(column)
    if not (pa.types.is_integer(data.type) or pa.types.is_floating(data.type)
            or pa.types.is_null(data.type)):
        raise RecordingError(
            f"{path}: column {column!r} holds {data.type}, not numbers "
            f"(first value {data[0].as_py()!r})"
        )
    return pc.cast(data, pa.float64()).to_numpy(zero_copy_only=False)


def _first_line(exc: Exception) -> str:
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
