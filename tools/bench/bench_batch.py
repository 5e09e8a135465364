"""Campaign throughput: `flightlog batch` on 1 and 2 Dask workers against a shell loop of the
single-file commands, the scheduler's overhead per recording, and peak memory per worker.

The campaign: ``--recordings`` copies (default 100) of one 60 s BO 105 recording at 100 Hz
(CSV, a 3211 on each control, 1 % noise), each ingested, segmented and estimated on its 3211s
all together and each alone (``--method``, default ols). Baseline, in the same run: a shell
loop running ``flightlog ingest``, ``segment`` and ``estimate`` (pooled and ``--per-segment``)
per recording, as many loops in parallel as the campaign has workers, on ``--shell-recordings``
of the copies (a rate, recordings per minute, is compared).

    python -m tools.bench.bench_batch [--recordings 100] [--method ols] [--quick]
"""

from __future__ import annotations

import argparse
import logging
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from flightlog.campaign import batch
from flightlog.sim.flights import AMPLITUDE, fly
from flightlog.sim.inputs import Manoeuvre
from flightlog.sim.recording import write_csv_recording
from tools.bench.machine import machine

DURATION = 60.0  # [s]
CONTROLS = ("theta0", "theta1s", "theta1c", "theta0tr")
BIN = Path(sys.executable).parent


def make_recordings(folder: Path, count: int) -> list[Path]:
    """``count`` copies of one 60 s recording at 100 Hz, a 3211 on each control."""
    manoeuvres = [Manoeuvre(control, "3211", 5.0 + 13.5 * index, AMPLITUDE[control],
                            pulse_width=0.5, ramp_time=0.1)
                  for index, control in enumerate(CONTROLS)]
    frame, _ = fly(manoeuvres, DURATION, model="helisim", speed=41.2, noise=0.01, seed=0)
    first = write_csv_recording(frame.iloc[::2], folder / "flight000.csv")  # 200 -> 100 Hz
    copies = [first]
    for index in range(1, count):
        copies.append(folder / f"flight{index:03d}.csv")
        shutil.copy(first, copies[-1])
    return copies


def campaign(inputs: Path, out: Path, workers: int, method: str) -> dict:
    """One batch run on a fresh LocalCluster: its time, the task times, worker memory."""
    from distributed import Client, LocalCluster

    started = time.perf_counter()
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=":0", silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        ready = time.perf_counter()
        manifest = batch([inputs], out, aircraft="bo105", method=method, client=client,
                         force=True)
        finished = time.perf_counter()
        peak_mb = client.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
    if not (manifest["status"] == "ok").all():
        raise SystemExit(f"campaign failed: {manifest['message'].iloc[0]}")
    return {"startup_s": ready - started, "campaign_s": finished - ready,
            "task_s": manifest["seconds"].to_numpy(), "peak_mb": max(peak_mb.values()),
            "count": len(manifest)}


def shell_loop(recordings: list[Path], work: Path, streams: int, method: str) -> float:
    """Seconds for ``streams`` parallel shell loops of the single-file commands."""
    script = work / "one.sh"
    flightlog = BIN / "flightlog"
    script.write_text(
        "set -e\nf=$1\nb=${f%.csv}\n"
        f"{flightlog} ingest $f --aircraft bo105 -o $b.parquet --quiet\n"
        f"{flightlog} segment $b.parquet -o $b.segments.csv > /dev/null\n"
        f"{flightlog} estimate $b.parquet --segments $b.segments.csv --kind 3211 "
        f"--method {method} -o $b.derivatives.csv > /dev/null\n"
        f"{flightlog} estimate $b.parquet --segments $b.segments.csv --kind 3211 "
        f"--method {method} --per-segment -o $b.each.csv > /dev/null\n")
    names = "\n".join(str(p) for p in recordings).encode()
    started = time.perf_counter()
    subprocess.run(["xargs", "-P", str(streams), "-n", "1", "sh", str(script)], input=names,
                   check=True)
    return time.perf_counter() - started


def scheduler_overhead(workers: int, tasks: int = 2000) -> float:
    """Seconds per task, elapsed, for tasks that do nothing: the rate the scheduler and
    ``workers`` workers keep up without work."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=":0", silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        client.gather(client.map(_nothing, range(100), pure=False))  # warm up
        started = time.perf_counter()
        client.gather(client.map(_nothing, range(tasks), pure=False))
        return (time.perf_counter() - started) / tasks


def _nothing(value: int) -> int:
    return value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recordings", type=int, default=100)
    parser.add_argument("--shell-recordings", type=int, default=20)
    parser.add_argument("--method", default="ols", choices=("ols", "rbfn", "both"))
    parser.add_argument("--quick", action="store_true", help="20 recordings, 6 in the shell")
    args = parser.parse_args()
    if args.quick:
        args.recordings, args.shell_recordings = 20, 6
    print(machine(), flush=True)
    with tempfile.TemporaryDirectory() as folder:
        work = Path(folder)
        (work / "in").mkdir()
        recordings = make_recordings(work / "in", args.recordings)
        size_mb = recordings[0].stat().st_size / 1e6
        print(f"{args.recordings} recordings of {DURATION:.0f} s at 100 Hz ({size_mb:.1f} MB "
              f"CSV each), method {args.method}, 3211s pooled and each alone", flush=True)
        runs = {n: campaign(work / "in", work / f"out{n}", n, args.method) for n in (1, 2)}
        single = campaign(work / "in" / "flight000.csv", work / "one", 1, args.method)
        shell_work = work / "shell"
        shell_work.mkdir()
        sample = [shutil.copy(p, shell_work / p.name) for p in recordings[:args.shell_recordings]]
        shell = {n: shell_loop([Path(p) for p in sample], shell_work, n, args.method)
                 for n in (1, 2)}
        idle = scheduler_overhead(2)
    rate = {n: 60 * run["count"] / run["campaign_s"] for n, run in runs.items()}
    shell_rate = {n: 60 * len(sample) / seconds for n, seconds in shell.items()}
    rows = [{"run": f"batch, {n} worker{'s' * (n > 1)}", "recordings": runs[n]["count"],
             "seconds": runs[n]["campaign_s"], "per minute": rate[n],
             "cluster start [s]": runs[n]["startup_s"]} for n in (1, 2)]
    rows += [{"run": f"shell loop, {n} in parallel", "recordings": len(sample),
              "seconds": shell[n], "per minute": shell_rate[n], "cluster start [s]": np.nan}
             for n in (1, 2)]
    print(pd.DataFrame(rows).to_string(index=False, float_format=lambda v: f"{v:.2f}"))
    print(f"scaling 1 -> 2 workers: {rate[2] / rate[1]:.2f}x")
    print(f"batch against the shell loop: {rate[1] / shell_rate[1]:.2f}x on 1 core, "
          f"{rate[2] / shell_rate[2]:.2f}x on 2")
    task = float(np.median(runs[2]["task_s"]))
    overhead = (runs[2]["campaign_s"] * 2 - runs[2]["task_s"].sum()) / runs[2]["count"]
    print(f"per recording: task {task:.3f} s (median on the worker); scheduler and client "
          f"{overhead:.3f} s of worker time besides (campaign); tasks that do nothing: "
          f"{idle * 1e3:.2f} ms each, {1 / idle:.0f} per second")
    print(f"peak memory per worker: {single['peak_mb']:.0f} MB after 1 recording, "
          f"{runs[1]['peak_mb']:.0f} MB after {runs[1]['count']} on one worker")
    print("on paper (task time and the campaign's overhead per recording, N workers, one "
          "scheduler):")
    for count in (10_000, 1_000_000):
        for workers in (2, 16, 128):
            hours = count * (task + overhead) / workers / 3600
            floor = count * idle / 3600  # no faster than the scheduler's own rate
            print(f"  {count:>9,} recordings on {workers:>3} workers: "
                  f"{max(hours, floor):8.2f} h")


if __name__ == "__main__":
    main()
