"""Campaigns on Dask: a LocalCluster, and a separate `dask scheduler` with two `dask worker`
processes, one of them killed mid-campaign; damaged recordings, resuming, the dataset as
pandas, pyarrow and DuckDB read it."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import duckdb
import numpy as np
import pandas as pd
import pyarrow.dataset as ds
import pytest

from flightlog.campaign import batch
from flightlog.campaign.dataset import FLIGHTS
from flightlog.errors import FlightLogError

FIXTURES = Path(__file__).resolve().parent.parent / "fixtures"
FLIGHT = FIXTURES / "bo105_80kt_3211"
BIN = Path(sys.executable).parent
#: Least squares' pooled estimate on the 3211s of the bundled flight against its truth:
#: measured 0.13 % (median) and 1.4 % (largest) over the primary derivatives.
PRIMARY_CHECKED = ("X_u", "Z_w", "L_p", "M_q", "N_r", "M_theta1s", "L_theta1c", "Z_theta0")


def make_inputs(folder: Path, copies: int = 2) -> Path:
    """``copies`` recordings of the bundled flight (different files, same map beside them),
    a truncated copy, and a file that is not a recording."""
    folder.mkdir(parents=True)
    shutil.copy(FLIGHT.with_suffix(".map.toml"), folder / "flights.map.toml")
    data = FLIGHT.with_suffix(".mcap").read_bytes()
    for index in range(copies):  # the same bytes: flight ids differ by the file stem
        (folder / f"flight{index}.mcap").write_bytes(data)
    (folder / "damaged").mkdir()
    shutil.copy(folder / "flights.map.toml", folder / "damaged" / "cut.map.toml")
    (folder / "damaged" / "cut.mcap").write_bytes(data[: len(data) * 9 // 10])
    (folder / "damaged" / "notes.csv").write_text("not a recording\n")
    return folder


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    root = tmp_path_factory.mktemp("campaign")
    inputs = make_inputs(root / "in")
    out = root / "out"
    manifest = batch([inputs], out, aircraft="bo105", method="ols", workers=2)
    return inputs, out, manifest


def test_local_cluster_campaign_holds_every_input_once(campaign):
    inputs, out, manifest = campaign
    by_name = manifest.assign(name=manifest["source"].map(lambda s: Path(s).name)) \
        .set_index("name")
    assert sorted(by_name.index) == ["cut.mcap", "flight0.mcap", "flight1.mcap", "notes.csv"]
    assert list(by_name.loc[["flight0.mcap", "flight1.mcap"], "status"]) == ["ok", "ok"]
    assert by_name.loc["cut.mcap", "status"] == "partial"
    assert "truncated" in by_name.loc["cut.mcap", "message"]
    assert by_name.loc["notes.csv", "status"] == "error"
    assert by_name.loc["notes.csv", "message"].startswith(str(inputs / "damaged" / "notes.csv"))
    assert set(by_name.loc[["flight0.mcap", "flight1.mcap"], "rows"]) == {14001}
    assert manifest["flight"].str.fullmatch(r"[A-Za-z0-9._-]+-[0-9a-f]{10}").all()
    assert json.loads(manifest["options"].iloc[0])["method"] == "ols"


def test_derivatives_of_each_flight_are_the_single_file_estimate(campaign):
    _, out, manifest = campaign
    truth = json.loads(FLIGHT.with_suffix(".truth.json").read_text())["derivatives"]
    rows = pd.read_parquet(out / "derivatives.parquet")
    done = manifest[manifest["status"] != "error"]
    assert set(rows["flight"]) == set(done["flight"])
    pooled = rows[rows["segment"] == ""].set_index(["flight", "derivative"])["value"]
    for flight in done["flight"]:
        errors = [abs(pooled[flight, d] / truth[d] - 1) for d in PRIMARY_CHECKED]
        assert max(errors) < 0.02, (flight, errors)
    # four 3211s per flight, each alone beside all together: 5 row sets of 60 derivatives
    assert rows.groupby("flight").size().tolist() == [300] * len(done)
    # trimmed at 80 kt (41.16 m/s); over the 3211s the speed is 40.38 m/s on average, 36.97
    # over the longitudinal cyclic one alone
    pooled_speed = rows.loc[rows["segment"] == "", "V"]
    assert np.allclose(pooled_speed, 40.38, atol=0.05)
    assert rows["V"].between(36.9, 43.0).all()
    assert (rows["mass"] == 2200.0).all() and rows["altitude"].isna().all()
    assert sorted(rows.loc[rows["segment"] != "", "segment"].str.split("@").str[0].unique()) \
        == ["3211:theta0", "3211:theta0tr", "3211:theta1c", "3211:theta1s"]


def test_dataset_reads_in_pandas_pyarrow_and_duckdb(campaign):
    _, out, manifest = campaign
    done = manifest[manifest["status"] != "error"]
    flights = ds.dataset(out / FLIGHTS, format="parquet", partitioning="hive").to_table()
    assert sorted(set(flights.column("flight").to_pylist())) == sorted(done["flight"])
    assert flights.num_rows == done["rows"].sum()
    assert len(pd.read_parquet(out / "segments.parquet").query("kind == '3211'")) == 3 * 4
    query = duckdb.sql(
        f"select flight, avg(value) as m_q from '{out / 'derivatives.parquet'}' "
        "where derivative = 'M_q' and segment = '' group by flight order by flight").df()
    assert len(query) == 3
    assert np.allclose(query["m_q"], -4.00, rtol=0.01)  # truth -3.996 /s


def test_rerun_skips_what_is_done_and_refuses_other_options(campaign, tmp_path):
    inputs, out, _ = campaign
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    table = next((copy / FLIGHTS).glob("*/part-0.parquet"))
    written = table.stat().st_mtime_ns
    before = pd.read_parquet(copy / "manifest.parquet")
    again = batch([inputs], copy, aircraft="bo105", method="ols", workers=1)
    assert table.stat().st_mtime_ns == written  # not redone
    done = before["status"] != "error"
    assert again.loc[done, "seconds"].tolist() == before.loc[done, "seconds"].tolist()
    assert len(again) == len(before)
    with pytest.raises(FlightLogError, match="other options .*method 'ols' then, 'rbfn' now"):
        batch([inputs], copy, aircraft="bo105", method="rbfn", workers=1)


def test_interrupted_campaign_is_consistent_and_a_rerun_finishes_it(tmp_path):
    inputs = make_inputs(tmp_path / "in", copies=5)
    shutil.rmtree(inputs / "damaged")
    out = tmp_path / "out"
    command = [str(BIN / "flightlog"), "batch", str(inputs), "-o", str(out), "--aircraft",
               "bo105", "--method", "ols", "--pooled-only", "--workers", "1"]
    # Ctrl-C as in a terminal: a job started in the background begins with SIGINT ignored,
    # and the batch would inherit that (it then ran to its end and exited 0)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    finally:
        signal.signal(signal.SIGINT, previous)
    deadline = time.monotonic() + 120
    while not (out / "manifest.parquet").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err.decode()
    manifest = pd.read_parquet(out / "manifest.parquet")
    assert 1 <= len(manifest) < 5
    partitions = {p.name.removeprefix("flight=") for p in (out / FLIGHTS).iterdir()}
    assert set(manifest["flight"]) <= partitions
    assert set(pd.read_parquet(out / "derivatives.parquet")["flight"]) == set(manifest["flight"])
    finished = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert finished.returncode == 0, finished.stderr
    assert f"({len(manifest)} done before, skipped)" in finished.stdout
    manifest = pd.read_parquet(out / "manifest.parquet")
    assert sorted(Path(s).name for s in manifest["source"]) == \
        [f"flight{i}.mcap" for i in range(5)]
    assert (manifest["status"] == "ok").all()
    assert {p.name.removeprefix("flight=") for p in (out / FLIGHTS).iterdir()} == \
        set(manifest["flight"])


@pytest.fixture
def cluster(tmp_path):
    """A `dask scheduler` and two `dask worker` processes on loopback, stopped after."""
    address_file = tmp_path / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL,
             "start_new_session": True}
    processes = [subprocess.Popen(
        [str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
         "--no-dashboard", "--scheduler-file", str(address_file)], **quiet)]
    deadline = time.monotonic() + 60
    while not address_file.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    for _ in range(2):
        processes.append(subprocess.Popen(
            [str(BIN / "dask"), "worker", "--scheduler-file", str(address_file),
             "--nthreads", "1", "--nworkers", "1", "--no-dashboard"], **quiet))
    try:
        yield json.loads(address_file.read_text())["address"], processes[1:]
    finally:
        for process in processes:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
            process.wait()


def test_campaign_on_a_running_cluster_survives_a_killed_worker(cluster, tmp_path):
    from distributed import Client

    address, workers = cluster
    inputs = make_inputs(tmp_path / "in", copies=6)
    shutil.rmtree(inputs / "damaged")
    killed = []
    with Client(address, timeout="30s") as client:
        client.wait_for_workers(2, timeout=60)
        group_of = client.run(lambda: os.getpgid(os.getpid()))  # worker address -> group

        def kill_a_busy_worker(row, counts):
            if killed:
                return
            busy = [address for address, tasks in client.processing().items() if tasks]
            victim = next(w for w in workers if w.pid in {group_of[a] for a in busy})
            os.killpg(victim.pid, signal.SIGKILL)
            killed.append(victim.pid)

        manifest = batch([inputs], tmp_path / "out", aircraft="bo105", method="ols",
                         per_segment=False, client=client, progress=kill_a_busy_worker)
        assert len(client.scheduler_info()["workers"]) == 1
    assert killed
    assert sorted(Path(s).name for s in manifest["source"]) == \
        [f"flight{i}.mcap" for i in range(6)]
    assert (manifest["status"] == "ok").all(), manifest["message"].tolist()
    assert manifest["flight"].is_unique
    rows = pd.read_parquet(tmp_path / "out" / "derivatives.parquet")
    assert rows.groupby("flight").size().tolist() == [60] * 6


def test_recordings_found_with_the_map_beside_them(tmp_path):
    from flightlog.campaign.recordings import find_recordings

    inputs = make_inputs(tmp_path / "in")
    found = {Path(r.source).name: r for r in find_recordings([inputs])}
    assert sorted(found) == ["cut.mcap", "flight0.mcap", "flight1.mcap", "notes.csv"]
    assert Path(found["flight0.mcap"].mapping).name == "flights.map.toml"  # the only one
    assert Path(found["cut.mcap"].mapping).name == "cut.map.toml"  # named after it
    shutil.copy(inputs / "flights.map.toml", inputs / "other.map.toml")
    ambiguous = {Path(r.source).name: r for r in find_recordings([inputs / "*.mcap"])}
    assert "2 channel maps beside it" in ambiguous["flight0.mcap"].mapping_error
    with pytest.raises(FlightLogError, match="no such file or directory"):
        find_recordings([tmp_path / "missing"])
    with pytest.raises(FlightLogError, match=r"no recording found .*\.ulg"):
        find_recordings([tmp_path / "in" / "*.ulg"])


def test_a_flight_the_manifest_does_not_name_is_removed_on_opening(campaign, tmp_path):
    from flightlog.campaign.dataset import Dataset

    _, out, manifest = campaign
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    orphan = copy / FLIGHTS / "flight=late-0123456789"
    orphan.mkdir()
    (orphan / "part-0.parquet").write_bytes(b"")
    Dataset.open(copy, manifest["options"].iloc[0], "0")
    assert not orphan.exists()
    assert len(list((copy / FLIGHTS).iterdir())) == 3
