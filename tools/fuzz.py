"""The long fuzzing run of the readers: many mutated recordings, each read in a worker process
with a time limit, and the outcomes counted.

    python -m tools.fuzz --cases 10000 [--workers 2] [--seed 0] [--timeout 10]

Cases are spread over the MCAP layouts of ``tools/corruption.py`` (json, protobuf, ros2; zstd,
lz4, uncompressed chunks and unchunked; with and without summary; each with and without a data
section CRC) and every mutation kind, with a share of mutated CSV files. Printed: outcomes
(table / FlightLogError / other exception / hang, and failures of the message count check), per
format and per mutation kind, the recovered versus intact message totals, the damaged files read
without any loss reported (with a data CRC and without), and the first failures in full. Exit
code 1 if any case failed, or a damaged file with a data CRC was read with no loss reported.
"""

from __future__ import annotations

import argparse
import multiprocessing
import random
import shutil
import signal
import sys
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path

from tools.corruption import (
    ACCEPTED,
    CSV_KINDS,
    KINDS,
    Corpus,
    Outcome,
    check_csv_case,
    check_mcap_case,
    corpus,
)

CSV_SHARE = 0.15
_corpus: Corpus | None = None


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang


def _start_worker(timeout: float, folder: str) -> None:
    global _corpus
    _corpus = corpus(Path(tempfile.mkdtemp(dir=folder)))
    signal.signal(signal.SIGALRM, _alarm)
    _start_worker.timeout = timeout


def _run(case: tuple[str, str, int]) -> tuple[tuple[str, str, int], Outcome, float]:
    name, kind, seed = case
    started = time.perf_counter()
    signal.setitimer(signal.ITIMER_REAL, _start_worker.timeout)
    try:
        if name == "csv":
            outcome = check_csv_case(_corpus, kind, seed)
        else:
            outcome = check_mcap_case(_corpus, name, kind, seed)
    except _Hang:
        outcome = Outcome("hang", f"{name}: {kind} ({seed})")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    return case, outcome, time.perf_counter() - started


def cases(count: int, seed: int, names: list[str]) -> list[tuple[str, str, int]]:
    rng = random.Random(seed)
    chosen = []
    for _ in range(count):
        if rng.random() < CSV_SHARE:
            chosen.append(("csv", rng.choice(CSV_KINDS), rng.getrandbits(32)))
        else:
            chosen.append((rng.choice(names), rng.choice(KINDS), rng.getrandbits(32)))
    return chosen


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=10_000)
    parser.add_argument("--workers", type=int, default=multiprocessing.cpu_count())
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=10.0, help="per case [s]")
    args = parser.parse_args(argv)

    folder = tempfile.mkdtemp(prefix="flightlog-fuzz-")
    try:
        return _fuzz(args, folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _fuzz(args: argparse.Namespace, folder: str) -> int:
    names = sorted(corpus(Path(tempfile.mkdtemp(dir=folder))).files)
    todo = cases(args.cases, args.seed, names)
    outcomes: Counter[str] = Counter()
    by_format: dict[str, Counter[str]] = defaultdict(Counter)
    by_kind: dict[str, Counter[str]] = defaultdict(Counter)
    errors: Counter[str] = Counter()
    failures: list[Outcome] = []
    recovered: Counter[str] = Counter()  # per "exact" (CRC-checked chunks) and "bound" cases
    intact: Counter[str] = Counter()
    countable = inexact = 0
    tables: Counter[str] = Counter()  # MCAP tables, per "data CRC" and "no data CRC"
    unreported: Counter[str] = Counter()  # of those, damaged files read with no loss or warning
    unreported_cases: list[Outcome] = []  # of those with a data CRC, which should not be
    inexact_cases: list[Outcome] = []
    slowest = 0.0
    started = time.perf_counter()
    with multiprocessing.Pool(args.workers, _start_worker, (args.timeout, folder)) as pool:
        pending = [pool.apply_async(_run, (case,)) for case in todo]
        for number, (case, result) in enumerate(zip(todo, pending, strict=True), 1):
            try:
                _, outcome, seconds = result.get(timeout=args.timeout * 6 + 60)
            except multiprocessing.TimeoutError:  # stuck outside Python: the pool is lost
                outcome, seconds = Outcome("hang", f"{case}: no answer"), args.timeout
                failures.append(outcome)
                outcomes["hang"] += 1
                break
            slowest = max(slowest, seconds)
            fmt = "csv" if case[0] == "csv" else case[0].split("-")[0]
            outcomes[outcome.kind] += 1
            by_format[fmt][outcome.kind] += 1
            by_kind[case[1]][outcome.kind] += 1
            if outcome.kind == "error":
                errors[outcome.what.rsplit(": ", 1)[-1]] += 1
            if outcome.kind == "table" and outcome.intact is not None:
                exact = "-chunked-" in case[0] and "-none-" not in case[0]
                recovered["exact" if exact else "bound"] += outcome.recovered
                intact["exact" if exact else "bound"] += outcome.intact
                countable += outcome.countable
                if outcome.countable and not outcome.loss_report_exact:
                    inexact += 1
                    inexact_cases.append(outcome)
                crc = "data CRC" if case[0].endswith("-datacrc") else "no data CRC"
                tables[crc] += 1
                unreported[crc] += not outcome.reported
                if crc == "data CRC" and not outcome.reported:
                    unreported_cases.append(outcome)
            if outcome.kind not in ACCEPTED:
                failures.append(outcome)
            if number % 1000 == 0:
                print(f"  {number} cases, {time.perf_counter() - started:.0f} s", flush=True)

    total = sum(outcomes.values())
    print(f"\n{total} cases in {time.perf_counter() - started:.0f} s "
          f"({args.workers} workers, seed {args.seed}); slowest case {slowest:.2f} s")
    print("outcomes: " + ", ".join(f"{k} {outcomes[k]}" for k in
                                   ("table", "error", "other", "hang", "count", "bad message")))
    for fmt, counts in sorted(by_format.items()):
        print(f"  {fmt:9s} " + ", ".join(f"{k} {n}" for k, n in sorted(counts.items())))
    print("per mutation:")
    for kind, counts in sorted(by_kind.items()):
        print(f"  {kind:24s} " + ", ".join(f"{k} {n}" for k, n in sorted(counts.items())))
    print("FlightLogError types: " + ", ".join(f"{k} {n}" for k, n in errors.most_common()))
    print(f"MCAP tables, compressed chunks (CRC): {recovered['exact']} messages recovered, "
          f"{intact['exact']} intact (equal in every case, else a 'count' failure)")
    print(f"MCAP tables, unchunked or uncompressed chunks: {recovered['bound']} recovered, "
          f"{intact['bound']} intact (recovered >= intact in every case; more where damaged "
          "payloads without a CRC still decode)")
    print(f"damaged files read with no loss or warning: {unreported['data CRC']} of "
          f"{tables['data CRC']} MCAP tables from files with a data CRC, "
          f"{unreported['no data CRC']} of {tables['no data CRC']} from files without one "
          "(altered payloads that still decode, chunk header times, unused records)")
    for outcome in unreported_cases[:3]:
        print(f"  unreported with a data CRC: {outcome.what}")
    print(f"loss reports: {countable - inexact} of {countable} countable cases (summary "
          "statistics readable) give recovered + messages_lost == the file's messages exactly")
    for outcome in inexact_cases[:3]:
        print(f"  inexact: {outcome.what}: {outcome.detail}")
    for outcome in failures[:10]:
        print(f"\nFAILED {outcome.kind}: {outcome.what}\n{outcome.detail}")
    return 1 if failures or unreported_cases else 0


if __name__ == "__main__":
    sys.exit(main())
