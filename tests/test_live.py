"""Live: an MCAP followed while it is written (chunked, unchunked, cut mid-record), and
`flightlog watch` on a flight a writer thread is still flying: each manoeuvre estimated once,
as the offline estimate of the finished file, the CSV log and the Rerun recording written."""

from __future__ import annotations

import io
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from rerun.chunk import RrdReader

from flightlog import read_flight
from flightlog.estimation import estimate_per_segment
from flightlog.live.follow import McapFollower
from flightlog.mcap_writer import write_mcap
from flightlog.segmentation import segment
from flightlog.sim.flights import AMPLITUDE, fly
from flightlog.sim.inputs import Manoeuvre

BIN = Path(sys.executable).parent


def small_mcap(chunked: bool) -> bytes:
    """Three channels of 200 messages each, interleaved."""
    buffer = io.BytesIO()
    writer = Writer(buffer, chunk_size=700, use_chunking=chunked,
                    compression=CompressionType.ZSTD if chunked else CompressionType.NONE)
    writer.start()
    schema = writer.register_schema("s", "jsonschema", b"{}")
    channels = [writer.register_channel(f"/t{i}", "json", schema) for i in range(3)]
    for index in range(600):
        writer.add_message(channels[index % 3], log_time=index, publish_time=index,
                           data=f'{{"i": {index}}}'.encode())
    writer.finish()
    return buffer.getvalue()


@pytest.mark.parametrize("chunked", [True, False])
def test_follower_reads_every_message_once_as_the_file_grows_in_cut_pieces(tmp_path,
                                                                           chunked):
    data = small_mcap(chunked)
    path = tmp_path / "growing.mcap"
    follower = McapFollower(path)
    assert follower.read() == []  # not there yet
    rng = np.random.default_rng(1)
    cuts = np.sort(rng.integers(1, len(data), 40))  # most of them inside a record
    got = []
    with path.open("wb") as stream:
        for start, end in zip([0, *cuts], [*cuts, len(data)], strict=True):
            stream.write(data[start:end])
            stream.flush()
            got += [(channel.topic, message.log_time) for _, channel, message in follower.read()]
    assert follower.finished
    expected = [(channel.topic, message.log_time)
                for _, channel, message in make_reader(io.BytesIO(data)).iter_messages()]
    assert got == expected and len(got) == 600


def flight(path: Path) -> None:
    """A 36 s flight of two 3211s (longitudinal, then lateral cyclic), 1 % noise."""
    manoeuvres = [Manoeuvre(control, "3211", start, AMPLITUDE[control], pulse_width=0.5,
                            ramp_time=0.1)
                  for control, start in (("theta1s", 5.0), ("theta1c", 20.5))]
    frame, _ = fly(manoeuvres, 36.0, model="helisim", speed=41.2, noise=0.01, seed=3)
    return frame


def test_watch_estimates_each_manoeuvre_of_a_flight_being_written(tmp_path):
    frame = flight(tmp_path)
    path = tmp_path / "live.mcap"
    signals = {name: frame[name].to_numpy() for name in frame.columns if name != "time"}
    write_mcap(frame["time"].to_numpy(), signals, tmp_path / "offline.mcap")  # the map
    whole = tmp_path / "whole.mcap"  # in time order and small chunks, as a logger writes
    write_mcap(frame["time"].to_numpy(), signals, whole, pace=1e6)
    data = whole.read_bytes()
    log, rrd = tmp_path / "live.csv", tmp_path / "live.rrd"
    watch = subprocess.Popen(
        [str(BIN / "flightlog"), "watch", str(path), "--map",
         str(tmp_path / "offline.map.toml"), "--log-derivatives", str(log), "-o", str(rrd),
         "--method", "both"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert watch.stderr.readline().startswith("watching")  # set up, waiting for the file
        # the first 25 s of the 36 s flight: the longitudinal 3211's window closes at 13.8 s
        with path.open("wb") as stream:
            stream.write(data[: len(data) * 25 // 36])
            stream.flush()
            deadline = time.monotonic() + 240
            while not (log.exists() and "3211:theta1s" in log.read_text()):
                assert time.monotonic() < deadline and watch.poll() is None, "not live"
                time.sleep(0.2)
            stream.write(data[len(data) * 25 // 36:])  # the rest, footer and all
        out, err = watch.communicate(timeout=300)
    finally:
        watch.kill()  # on a failure above, not left following the file
    assert watch.returncode == 0, err
    rows = pd.read_csv(log)
    per_manoeuvre = rows[rows["method"] != "recursive"].copy()
    per_manoeuvre["input"] = per_manoeuvre["segment"].str.split("@").str[0]
    assert sorted(per_manoeuvre["input"].unique()) == ["3211:theta1c", "3211:theta1s"]
    assert per_manoeuvre.groupby(["segment", "method"]).size().tolist() == [60] * 4
    # as the offline estimate of the finished file, each segment alone
    table = read_flight(path, tmp_path / "offline.map.toml")
    found = segment(table)
    offline = estimate_per_segment(table, found[found["kind"] == "3211"], method="both")
    offline["input"] = "3211:" + offline["axis"]
    both = per_manoeuvre.merge(offline, on=["input", "derivative", "method"],
                               suffixes=("_live", ""))
    assert len(both) == 240
    inside = (both["value_live"] - both["value"]).abs() <= 2 * both["std"]
    assert inside.all(), both.loc[~inside, ["segment", "derivative", "method"]]
    assert "3211:theta1c" not in per_manoeuvre["input"].iloc[:120].tolist()  # theta1s first
    assert rrd.exists() and not rrd.with_name(".live.rrd.part").exists()
    entities = {str(e) for e in RrdReader(rrd).stream().collect().schema().entity_paths()}
    assert "/signals/states/q" in entities
    assert "/derivatives/M/M_q/rbfn" in entities and "/derivatives/M/M_q/ols" in entities


