"""The campaign dataset on disk, as pandas, pyarrow and DuckDB read it.

::

    CAMPAIGN/
      flights/flight=<id>/part-0.parquet   flight tables, hive-partitioned by flight id
      segments.parquet                     `flightlog segment` columns + flight, source, segment
      derivatives.parquet                  `flightlog estimate` columns + flight, source,
                                           segment ("" for all manoeuvres together) and the
                                           flight condition: u, V [m/s], altitude [m],
                                           mass [kg], start_time [s]
      manifest.parquet                     one row per input recording

Every file is written whole or not at all (:mod:`flightlog.atomic`): the flight tables by the
workers as each recording completes; the three tables by the client when the first recording
is done, then at most every FLUSH_INTERVAL seconds and at the end, the manifest last. After an
interruption the manifest names exactly the flights whose rows are in the tables. A flight
partition the manifest does not name (its worker finished after the last write) is removed
when the dataset is next opened.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from flightlog.atomic import atomic_output
from flightlog.errors import FlightLogError
from flightlog.estimation import COLUMNS as DERIVATIVE_COLUMNS
from flightlog.segmentation import COLUMNS as SEGMENT_COLUMNS

FLIGHTS = "flights"
MANIFEST = "manifest.parquet"
SEGMENTS = "segments.parquet"
DERIVATIVES = "derivatives.parquet"
MANIFEST_COLUMNS = ["flight", "source", "sha256", "status", "message", "rows", "segments",
                    "seconds", "options", "version"]
KEYS = ["flight", "source", "segment"]
CONDITION_COLUMNS = ["u", "V", "altitude", "mass", "start_time"]
COLUMNS = {SEGMENTS: KEYS + SEGMENT_COLUMNS,
           DERIVATIVES: KEYS + DERIVATIVE_COLUMNS + CONDITION_COLUMNS}
FINISHED = ("ok", "partial")
FLUSH_INTERVAL = 10.0  # [s] between writes of the tables while a campaign runs


def flight_table_path(folder: Path, flight: str) -> Path:
    """Where the flight table of flight ``flight`` goes in the dataset ``folder``."""
    return folder / FLIGHTS / f"flight={flight}" / "part-0.parquet"


class Dataset:
    """The tables of a campaign in memory, written to its folder on :meth:`flush`."""

    def __init__(self, folder: Path, options: str, version: str) -> None:
        self.folder, self.options, self.version = folder, options, version
        self._rows: dict[str, dict] = {}  # manifest row by source
        self._tables: dict[str, dict[str, pd.DataFrame]] = {SEGMENTS: {}, DERIVATIVES: {}}
        self._dirty = False
        self._flushed = float("-inf")  # the first recording done is written at once

    @classmethod
    def open(cls, folder: str | Path, options: str, version: str, *,
             force: bool = False) -> Dataset:
        """The dataset in ``folder``: what an earlier run with the same options wrote, or
        a new one (with ``force``, an earlier run's files are removed).

        Raises
        ------
        FlightLogError
            ``folder`` is a file, or holds a campaign run with other options.
        """
        folder = Path(folder)
        if folder.exists() and not folder.is_dir():
            raise FlightLogError(f"{folder}: is a file, not a campaign folder")
        dataset = cls(folder, options, version)
        if force:
            for name in (MANIFEST, SEGMENTS, DERIVATIVES):
                (folder / name).unlink(missing_ok=True)
            shutil.rmtree(folder / FLIGHTS, ignore_errors=True)
        elif (folder / MANIFEST).is_file():
            dataset._load()
        (folder / FLIGHTS).mkdir(parents=True, exist_ok=True)
        dataset._remove_unlisted_flights()
        return dataset

    def _load(self) -> None:
        try:
            manifest = pd.read_parquet(self.folder / MANIFEST)
            tables = {name: pd.read_parquet(self.folder / name) for name in self._tables}
        except (OSError, pa.ArrowException) as exc:
            raise FlightLogError(f"{self.folder}: not a readable campaign ({exc}); "
                                 "use --force to start it again") from exc
        other = manifest[manifest["options"] != self.options]
        if len(other):
            changed = _differences(other["options"].iloc[0], self.options)
            raise FlightLogError(f"{self.folder}: made with other options ({changed}); "
                                 "use --force to redo it, or another folder")
        for row in manifest.to_dict("records"):
            self._rows[row["source"]] = row
        for name, frame in tables.items():
            for flight, part in frame.groupby("flight", sort=False):
                self._tables[name][flight] = part

    def _remove_unlisted_flights(self) -> None:
        listed = {row["flight"] for row in self._rows.values() if row["status"] in FINISHED}
        for partition in (self.folder / FLIGHTS).glob("flight=*"):
            if partition.name.removeprefix("flight=") not in listed:
                shutil.rmtree(partition, ignore_errors=True)

    def finished(self) -> dict[str, str]:
        """Flights already done (``ok`` or ``partial``), with their message."""
        return {row["flight"]: row["message"] for row in self._rows.values()
                if row["status"] in FINISHED}

    def add(self, outcome) -> str:
        """Take one recording's outcome; return its status (``skipped`` when it was done
        already and is left as it was)."""
        row = dict(outcome.row, version=self.version)
        if row["status"] == "skipped":
            return "skipped"
        previous = self._rows.get(row["source"])
        if previous is not None and previous["flight"] != row["flight"]:
            self._drop(previous["flight"])  # the file changed since the earlier run
        twin = next((r for r in self._rows.values() if r["flight"] == row["flight"]
                     and r["source"] != row["source"] and r["status"] in FINISHED), None)
        if twin is not None and row["status"] in FINISHED:
            row.update(message=f"same recording as {twin['source']} (flight "
                               f"{row['flight']}): its rows are not repeated")
        else:
            for name, frame in ((SEGMENTS, outcome.segments),
                                (DERIVATIVES, outcome.derivatives)):
                if len(frame):
                    self._tables[name][row["flight"]] = frame
        self._rows[row["source"]] = row
        self._dirty = True
        return row["status"]

    def _drop(self, flight: str) -> None:
        for tables in self._tables.values():
            tables.pop(flight, None)
        shutil.rmtree(flight_table_path(self.folder, flight).parent, ignore_errors=True)

    def flush(self, when_due: bool = False) -> None:
        """Write the tables, then the manifest; with ``when_due`` only if FLUSH_INTERVAL
        has passed since the last write."""
        if not self._dirty or (when_due and
                               time.monotonic() - self._flushed < FLUSH_INTERVAL):
            return
        for name, parts in self._tables.items():
            frames = [frame for frame in parts.values() if len(frame)]
            frame = (pd.concat(frames, ignore_index=True) if frames
                     else pd.DataFrame(columns=COLUMNS[name]))
            _write(frame, self.folder / name)
        _write(self.manifest(), self.folder / MANIFEST)
        self._dirty, self._flushed = False, time.monotonic()

    def manifest(self) -> pd.DataFrame:
        """One row per input recording (columns MANIFEST_COLUMNS)."""
        return pd.DataFrame(list(self._rows.values()), columns=MANIFEST_COLUMNS)


def _write(frame: pd.DataFrame, path: Path) -> None:
    with atomic_output(path) as temporary:
        pq.write_table(pa.Table.from_pandas(frame, preserve_index=False), temporary)


def _differences(old: str, new: str) -> str:
    before, after = json.loads(old), json.loads(new)
    return ", ".join(f"{key} {before.get(key)!r} then, {after.get(key)!r} now"
                     for key in sorted(set(before) | set(after))
                     if before.get(key) != after.get(key))
