"""Benchmark the review export against one ``rr.log`` call per sample.

flightlog sends each flight-table column as one columnar chunk (``rr.send_columns``). The
baseline logs the same kind of data the plain way, setting the time and calling ``rr.log`` for
every sample of every signal, on a shorter record (it is slow); both are reported in samples
per second, and the target (10 million samples in under 6 s) is checked by extrapolation.

Usage::

    python tools/bench/bench_review.py            # 360000 rows x 30 signals = 10.8 M samples
    python tools/bench/bench_review.py --quick    # 36000 rows, for CI
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr

from flightlog import schema
from flightlog.review import write_review

TARGET_SAMPLES = 10_000_000
TARGET_SECONDS = 6.0
RATE_HZ = 100.0
OTHER_SIGNALS = ("rotor_speed", "engine_torque", "altitude", "airspeed", "outside_temperature")


def flight_table(rows: int, seed: int = 0) -> pa.Table:
    """A flight table of the 25 canonical signals and 5 pass-through ones, a few nulls each."""
    rng = np.random.default_rng(seed)
    time_s = np.arange(rows) / RATE_HZ
    fields = [schema.field("time", "s", schema.CANONICAL["time"].description)]
    arrays = [pa.array(time_s)]
    names = [n for n in schema.CANONICAL if n != "time"] + list(OTHER_SIGNALS)
    for name in names:
        values = np.cumsum(rng.standard_normal(rows)) * 1e-3
        values[rng.integers(0, rows, size=max(1, rows // 10_000))] = np.nan
        signal = schema.CANONICAL.get(name)
        fields.append(schema.field(name, signal.unit if signal else "1",
                                   signal.description if signal else f"recorded signal {name}"))
        arrays.append(pa.array(values, mask=np.isnan(values)))
    start = {"iso": "2023-11-14T22:13:20+00:00", "unix_ns": 1_700_000_000_000_000_000}
    metadata = {schema.META_START_TIME: json.dumps(start)}  # adds the utc_time timeline
    return pa.table(arrays, schema=pa.schema(fields, metadata=metadata))


def bench_flightlog(table: pa.Table, folder: Path) -> float:
    """Seconds for :func:`write_review` of ``table``, file closed and renamed."""
    start = time.perf_counter()
    write_review(table, folder / "review.rrd")
    return time.perf_counter() - start


def bench_per_sample_log(table: pa.Table, folder: Path) -> float:
    """Seconds to log ``table`` with one ``rr.log`` per sample, file flushed and closed."""
    names = [n for n in table.column_names if n != "time"]
    columns = [table.column(n).to_numpy(zero_copy_only=False) for n in names]
    entities = [f"/signals/{n}" for n in names]
    time_s = table.column("time").to_numpy()
    start = time.perf_counter()
    recording = rr.RecordingStream(application_id="flightlog_baseline")
    recording.save(folder / "baseline.rrd")
    for row, t in enumerate(time_s):
        recording.set_time("flight_time", duration=float(t))
        for entity, values in zip(entities, columns, strict=True):
            recording.log(entity, rr.Scalars(values[row]))
    recording.flush()
    recording.disconnect()
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="36000 rows for flightlog and 300 for the baseline")
    parser.add_argument("--rows", type=int, help="rows for flightlog (default 360000)")
    parser.add_argument("--baseline-rows", type=int, help="rows for the baseline (default 2000)")
    args = parser.parse_args(argv)
    rows = args.rows or (36_000 if args.quick else 360_000)
    baseline_rows = args.baseline_rows or (300 if args.quick else 2_000)

    print(f"machine: {platform.platform()}, {platform.machine()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}, rerun-sdk {rr.__version__}")
    table = flight_table(rows)
    signals = table.num_columns - 1
    with tempfile.TemporaryDirectory() as folder:
        seconds = bench_flightlog(table, Path(folder))
        size = (Path(folder) / "review.rrd").stat().st_size
        baseline = bench_per_sample_log(table.slice(0, baseline_rows), Path(folder))
    ours = rows * signals / seconds
    theirs = baseline_rows * signals / baseline
    print(f"flightlog write_review: {rows} rows x {signals} signals = {rows * signals} samples "
          f"in {seconds:.2f} s: {ours:,.0f} samples/s ({size / 1e6:.0f} MB)")
    print(f"baseline rr.log per sample: {baseline_rows} rows x {signals} signals = "
          f"{baseline_rows * signals} samples in {baseline:.2f} s: {theirs:,.0f} samples/s")
    print(f"ratio: {ours / theirs:.0f}x")
    projected = TARGET_SAMPLES / ours
    print(f"10 M samples: flightlog {projected:.2f} s, baseline {TARGET_SAMPLES / theirs:.0f} s "
          f"(extrapolated per sample); target < {TARGET_SECONDS:g} s: "
          f"{'met' if projected < TARGET_SECONDS else 'MISSED'}")
    return 0 if projected < TARGET_SECONDS else 1


if __name__ == "__main__":
    sys.exit(main())
