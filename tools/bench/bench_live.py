"""Live estimation: latency of each manoeuvre's derivatives, throughput, CPU and memory.

A BO 105 flight with a 3211 on each of two controls is written as a logger writes it
(``flightlog.mcap_writer.write_mcap(..., pace=N)``: time 0 is the wall clock when writing
begins, so record time ``t`` is written at ``start + t / N``) while ``flightlog watch`` follows
it in its own process. Latency: ``emitted_at`` of a manoeuvre's rows in ``LIVE.csv`` (RBFN and
least squares, made ``SPAN_PAD`` of record after the window) less the moment the last sample of
its analysis window was written; at 1x and ``--speedup`` real time. It counts from when the
sample was due (``start + t / N``): a writer that falls behind its pace (on a loaded machine;
by ``writer_behind_s`` at the end) adds its delay to it.
Throughput: the logger layout (700 messages/s) at the pace that makes ``--rate`` messages/s,
over ``--minutes`` of flight; the watcher's CPU time while it follows the file (from the
first write to its exit: its start-up, the imports, is ``startup_cpu_s`` beside) over that
wall time, and its resident memory: at its peak, halfway through and at the end
(:func:`follow_memory`).

    python -m tools.bench.bench_live [--speedup 10] [--rate 5000] [--minutes 5] [--quick]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd

from flightlog.mcap_writer import LOGGER_TOPICS, write_mcap
from flightlog.sim.flights import AMPLITUDE, fly
from flightlog.sim.inputs import Manoeuvre
from tools.bench.machine import machine

FLIGHTLOG = Path(sys.executable).with_name("flightlog")


def flight(minutes: float | None = None) -> pd.DataFrame:
    """Two 3211s (longitudinal, lateral cyclic) 15.5 s apart, repeated to ``minutes``."""
    duration = 36.0 if minutes is None else minutes * 60.0
    starts = np.arange(5.0, duration - 15.0, 15.5)
    controls = ("theta1s", "theta1c")
    manoeuvres = [Manoeuvre(controls[i % 2], "3211", start, AMPLITUDE[controls[i % 2]],
                            pulse_width=0.5, ramp_time=0.1) for i, start in enumerate(starts)]
    frame, _ = fly(manoeuvres, duration, model="helisim", speed=41.2, noise=0.01, seed=0)
    return frame


def watched(frame: pd.DataFrame, folder: Path, pace: float) -> dict:
    """Write ``frame`` at ``pace`` while ``flightlog watch`` follows it; what it measured."""
    path = folder / f"live_{pace:g}x.mcap"
    signals = {n: frame[n].to_numpy() for n in frame.columns if n != "time"}
    write_mcap(frame["time"].to_numpy()[:400], {n: v[:400] for n, v in signals.items()},
               folder / "map.mcap")  # the channel map, written ahead
    log = folder / f"live_{pace:g}x.csv"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    watch = subprocess.Popen([str(FLIGHTLOG), "watch", str(path), "--map",
                              str(folder / "map.map.toml"), "--log-derivatives", str(log)],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    watch.stderr.readline()  # "watching ...": set up, waiting for the file
    started = time.time()
    startup = process_cpu(watch.pid)
    rss: list[tuple[float, float]] = []
    memory = threading.Thread(target=follow_memory, args=(watch, rss), daemon=True)
    memory.start()
    write_mcap(frame["time"].to_numpy(), signals, path, pace=pace)
    written = time.time()
    watch.wait(timeout=600)
    finished = time.time()
    memory.join()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    rows = pd.read_csv(log)
    made = rows[rows["method"] != "recursive"].groupby("segment").first()
    emitted = made["emitted_at"].map(lambda s: datetime.fromisoformat(s).timestamp())
    latencies = emitted - (started + made["analysis_end"] / pace)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime) - startup
    return {"pace": pace, "messages_per_s": sum(t.rate_hz for t in LOGGER_TOPICS) * pace,
            "flight_s": float(frame["time"].iloc[-1]), "manoeuvres": len(latencies),
            "latency_median_s": float(latencies.median()),
            "latency_max_s": float(latencies.max()),
            "startup_cpu_s": startup, "cpu_cores": cpu / (finished - started),
            "after_last_write_s": finished - written,
            "writer_behind_s": written - started - float(frame["time"].iloc[-1]) / pace,
            "peak_mb": rss[-1][1], "rss_half_mb": rss[len(rss) // 2][0],
            "rss_end_mb": rss[-1][0]}


def follow_memory(process: subprocess.Popen, rss: list) -> None:
    """Append (resident, peak resident) of ``process``, MB, every 0.1 s until it exits.

    From ``/proc/PID/status`` (VmRSS, VmHWM: the process's own image since its exec), not
    ``getrusage``: a child's ``ru_maxrss`` keeps the peak of the parent it was forked from,
    here the benchmark holding the whole simulated flight (1.1 GB for an hour)."""
    while process.poll() is None:
        try:
            fields = dict(line.split(":", 1) for line in
                          Path(f"/proc/{process.pid}/status").read_text().splitlines())
            rss.append((int(fields["VmRSS"].split()[0]) / 1024,
                        int(fields["VmHWM"].split()[0]) / 1024))
        except (OSError, KeyError, ValueError):
            break  # gone, or exited and not yet reaped (no memory lines)
        time.sleep(0.1)


def process_cpu(pid: int) -> float:
    """CPU time a running process has used so far (user and system, Linux). [s]"""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speedup", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=5000.0, help="messages/s of input")
    parser.add_argument("--minutes", type=float, default=5.0)
    parser.add_argument("--quick", action="store_true", help="no 1x run; 1 minute")
    args = parser.parse_args()
    print(machine(), flush=True)
    print("load average over the last 1, 5, 15 minutes at the start: "
          + ", ".join(f"{load:.2f}" for load in os.getloadavg()), flush=True)
    layout = sum(t.rate_hz for t in LOGGER_TOPICS)
    results = []
    with tempfile.TemporaryDirectory() as folder:
        short = flight()
        for pace in ([] if args.quick else [1.0]) + [args.speedup]:
            results.append(watched(short, Path(folder), pace))
        long = flight(1.0 if args.quick else args.minutes)
        results.append(watched(long, Path(folder), args.rate / layout))
    print(pd.DataFrame(results).to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    print("load average over the last 1, 5, 15 minutes at the end: "
          + ", ".join(f"{load:.2f}" for load in os.getloadavg()))


if __name__ == "__main__":
    main()
