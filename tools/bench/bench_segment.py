"""Segmentation speed: a one-hour record at 100 Hz (360 000 rows, four controls).

Baseline, in the same run: the textbook first step alone, a centred pandas rolling median of the
four controls with the same windows (``Series.rolling(...).median()``).

    python tools/bench/bench_segment.py [--minutes 60]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import pandas as pd

from flightlog.schema import CONTROLS
from flightlog.segment_thresholds import Thresholds
from flightlog.segmentation import segment
from flightlog.sim.schedule import RATE, random_control_flight


def best_of(repeats: int, job) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        job()
        times.append(time.perf_counter() - start)
    return min(times)


def one_hour(minutes: float) -> pd.DataFrame:
    """Schedules of random manoeuvres strung together to ``minutes`` of flight."""
    pieces, offset, seed = [], 0.0, 0
    while offset < minutes * 60.0:
        frame, _ = random_control_flight(seed, manoeuvres=10)
        frame["time"] += offset
        offset = frame["time"].iloc[-1] + 1.0 / RATE
        pieces.append(frame)
        seed += 1
    return pd.concat(pieces, ignore_index=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    frame = one_hour(args.minutes)
    thresholds = Thresholds()
    window = int(thresholds.reference_window * RATE) | 1
    smoothing = int(thresholds.smoothing * RATE) | 1

    def baseline() -> None:
        for axis in CONTROLS:
            smooth = frame[axis].rolling(smoothing, center=True, min_periods=1).median()
            smooth.rolling(window, center=True, min_periods=1).median()

    flightlog_s = best_of(args.repeats, lambda: segment(frame))
    baseline_s = best_of(args.repeats, baseline)
    found = segment(frame)
    print(f"machine: {platform.platform()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}")
    print(f"record: {len(frame)} rows at {RATE:g} Hz ({frame['time'].iloc[-1] / 60:.1f} min), "
          f"{(found['kind'] != 'trim').sum()} manoeuvres found")
    print(f"flightlog.segment:                     {flightlog_s:7.3f} s")
    print(f"baseline pandas rolling median only:   {baseline_s:7.3f} s")
    print(f"ratio baseline / flightlog:            {baseline_s / flightlog_s:7.2f}")


if __name__ == "__main__":
    main()
