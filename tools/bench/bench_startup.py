"""Startup and end-to-end ingest, each a whole process from its start to its exit.

- ``flightlog --help`` against ``python -c pass`` (the interpreter alone);
- ``flightlog ingest`` of a 15-minute JSON MCAP (the logger layout of ``bench_ingest``: six
  topics at 50-200 Hz) to Parquet, against ``tools/bench/plain_mcap_json.py`` (``mcap``
  ``iter_messages`` + ``json.loads`` + pandas, writing nothing);
- the imports ``flightlog ingest`` does before it reads the first byte (``-X importtime``).

Best of ``--repeat`` runs each, in one run. Every process may write its bytecode cache
(``PYTHONDONTWRITEBYTECODE`` is cleared), so from the second run on flightlog starts from
compiled modules, as an installed program does (pip compiles them on install).

    python -m tools.bench.bench_startup [--repeat 5] [--minutes 15] [--cache DIR]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tools.bench.bench_ingest import recording
from tools.bench.machine import machine

HERE = Path(__file__).resolve().parent
FLIGHTLOG = Path(sys.executable).with_name("flightlog")
CACHING = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def best_of(repeat: int, command: list[str]) -> float:
    """Shortest wall time of ``repeat`` runs of ``command`` as a process. [s]"""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL, env=CACHING)
        times.append(time.perf_counter() - start)
    return min(times)


def import_seconds(command: list[str]) -> float:
    """Cumulative import time of the modules ``command`` (a flightlog CLI call) loads. [s]"""
    found = subprocess.run([sys.executable, "-X", "importtime", "-m", "flightlog.cli",
                            *command], capture_output=True, text=True, check=True,
                           env=CACHING).stderr
    total = 0
    for line in found.splitlines():  # "import time: self | cumulative | <indent>module"
        parts = line.split("|")
        if len(parts) == 3 and parts[1].strip().isdigit() and parts[2][:2] == " " + \
                parts[2].strip()[:1]:
            total += int(parts[1])  # top-level imports only: their cumulative times add up
    return total / 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--minutes", type=float, default=15.0)
    parser.add_argument("--cache", type=Path, default=Path("/tmp/flightlog-bench"))
    args = parser.parse_args()
    print(machine(), flush=True)
    args.cache.mkdir(parents=True, exist_ok=True)
    path, map_path = recording(args.cache, "json", args.minutes)
    interpreter = best_of(args.repeat, [sys.executable, "-c", "pass"])
    help_s = best_of(args.repeat, [str(FLIGHTLOG), "--help"])
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "flight.parquet"
        ingest = [str(FLIGHTLOG), "ingest", str(path), "--map", str(map_path), "-o", str(out),
                  "--quiet"]
        flightlog_s = best_of(args.repeat, ingest)
        plain_s = best_of(args.repeat, [sys.executable, str(HERE / "plain_mcap_json.py"),
                                        str(path)])
        imports = import_seconds(ingest[1:])
    print(f"python -c pass:        {interpreter:.3f} s")
    print(f"flightlog --help:      {help_s:.3f} s")
    print(f"ingest, {args.minutes:g} min JSON MCAP ({path.stat().st_size / 1e6:.0f} MB) "
          f"to Parquet, whole process: flightlog {flightlog_s:.2f} s, plain script "
          f"{plain_s:.2f} s: {plain_s / flightlog_s:.1f}x")
    print(f"imports of flightlog ingest: {imports:.2f} s")


if __name__ == "__main__":
    main()
