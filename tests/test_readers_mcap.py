"""MCAP round trips: every encoding, compression, chunking and summary layout; time sources;
truncated files; the map's errors."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flightlog import (
    ChannelMapError,
    DataLossWarning,
    RecordingError,
    ingest_report,
    load_channel_map,
    read_flight,
)
from flightlog.schema import table_metadata, unit_of
from tools.recordings import (
    PUBLISH_LAG,
    STAMP_LEAD,
    START_NS,
    TOPICS,
    channel_map_text,
    max_second_derivative,
    truth,
    write_recording,
)

LAYOUTS = [
    (encoding, compression, chunked, summary)
    for encoding in ("json", "protobuf", "ros2")
    for compression in ("zstd", "lz4", "none")
    for chunked, summary in ((True, True), (False, True), (True, False), (False, False))
    if chunked or compression == "zstd"  # compression applies to chunks only
]


@pytest.mark.parametrize(("encoding", "compression", "chunked", "summary"), LAYOUTS)
def test_round_trip_values_units_and_timing(tmp_path, encoding, compression, chunked, summary):
    path = tmp_path / f"flight_{encoding}.mcap"
    mapping = write_recording(path, encoding, compression, chunked, summary)
    table = read_flight(path, mapping)
    frame = table.to_pandas()

    # 200 Hz is the fastest topic; time starts at the first message
    assert_allclose(np.diff(frame["time"]), 0.005, rtol=0, atol=1e-12)
    assert frame["time"].iloc[0] == 0.0
    for topic in TOPICS:
        for signal in topic.signals:
            values = frame[signal].to_numpy()
            on_source = np.isclose((frame["time"] * topic.rate_hz) % 1, 0, atol=1e-6)
            expected = truth(signal, frame["time"].to_numpy())
            scale = np.pi / 180 if topic.unit.startswith("deg") else 1.0
            expected *= scale
            valid = np.isfinite(values)
            # samples exactly where the topic has messages are the recorded numbers
            assert_allclose(values[on_source & valid], expected[on_source & valid], atol=1e-12)
            # in between, linear interpolation of a smooth signal: error <= h^2/8 max|f''|
            bound = max_second_derivative(signal) * scale / (8 * topic.rate_hz**2)
            assert_allclose(values[valid], expected[valid], rtol=0, atol=bound)
            assert unit_of(table, signal) == {"deg/s": "rad/s", "deg": "rad"}.get(topic.unit,
                                                                                   topic.unit)
    # the 50 Hz topic ends 15 ms before the 200 Hz one: no extrapolation past its last sample
    assert frame["phi"].isna().sum() == 3
    report = ingest_report(table)
    assert {s.name: s.samples_in for s in report.signals}["ax"] == 800
    assert {s.name: round(s.source_rate_hz) for s in report.signals} == {
        "p": 100, "q": 100, "r": 100, "phi": 50, "theta": 50, "ax": 200, "ay": 200, "az": 200}


@pytest.mark.parametrize(("source", "offset"), [
    ("log_time", 0.0), ("publish_time", -PUBLISH_LAG), ("header.stamp", STAMP_LEAD)])
@pytest.mark.parametrize("encoding", ["json", "protobuf", "ros2"])
def test_time_source(tmp_path, encoding, source, offset):
    path = tmp_path / "flight.mcap"
    write_recording(path, encoding)
    map_path = tmp_path / "time.map.toml"
    map_path.write_text(channel_map_text(source))
    table = read_flight(path, map_path)
    start = table_metadata(table)["flightlog.start_time"]
    # every topic shifts together, so the flight starts at the shifted first message
    assert start["unix_ns"] == START_NS + round(offset * 1e9)
    assert start["iso"].startswith("2023-11-14T22:13:")
    assert table.num_rows == 800


def test_truncated_recording_keeps_every_complete_message(tmp_path):
    path = tmp_path / "flight.mcap"
    mapping = write_recording(path, "json", chunked=False, summary=True)
    full = read_flight(path, mapping)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.warns(DataLossWarning, match="truncated or damaged"):
        table = read_flight(cut, mapping)
    report = ingest_report(table)
    assert report.losses[0]["bytes_total"] == len(data) // 2
    recovered = report.losses[0]["messages_recovered"]
    assert 0.45 * 1400 < recovered < 0.55 * 1400  # 1400 messages in all, cut at half the bytes
    # what was recovered equals the undamaged file over the same span
    frame, reference = table.to_pandas(), full.to_pandas().iloc[: table.num_rows]
    assert_allclose(frame["p"].dropna(), reference["p"].iloc[: frame["p"].notna().sum()])
    with pytest.raises(RecordingError, match="truncated"):
        read_flight(cut, mapping, strict=True)


def test_truncated_chunked_recording_loses_only_the_cut_chunk(tmp_path):
    path = tmp_path / "flight.mcap"
    mapping = write_recording(path, "protobuf", chunked=True)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.7)])
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        table = read_flight(cut, mapping)
    report = ingest_report(table)
    assert report.losses and 0 < report.losses[0]["messages_recovered"] < 1400
    assert report.warnings and "truncated" in report.warnings[0]


@pytest.mark.parametrize(("content", "message"), [
    (b"", "file is empty"),
    (b"not an mcap file at all", "not an MCAP file"),
])
def test_not_an_mcap(tmp_path, content, message):
    path = tmp_path / "bad.mcap"
    path.write_bytes(content)
    with pytest.raises(RecordingError, match=message):
        read_flight(path, load_channel_map_from_text(tmp_path, channel_map_text()))


def load_channel_map_from_text(tmp_path, text):
    path = tmp_path / "m.toml"
    path.write_text(text)
    return load_channel_map(path)


@pytest.mark.parametrize(("edit", "message"), [
    (lambda m: m.replace('"/imu/accel"', '"/imu/acc"'), r"topic /imu/acc not in recording"),
    (lambda m: m.replace('"values[1]"', '"values[7]"'), r"field 'values\[7\]' .* not in message"),
    (lambda m: m.replace('field = "a"', 'field = "b"', 1), r"field 'b' .* not in message"),
    (lambda m: m.replace('"header.stamp"', '"header.frame_id"').replace(
        '"log_time"', '"header.frame_id"'), "time field is a plain number|not"),
])
def test_map_does_not_match_recording(tmp_path, edit, message):
    path = tmp_path / "flight.mcap"
    write_recording(path, "json")
    mapping = load_channel_map_from_text(tmp_path, edit(channel_map_text()))
    with pytest.raises(ChannelMapError, match=message):
        read_flight(path, mapping)


def test_unsupported_encoding(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "cbor.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start()
        schema = writer.register_schema("S", "cbor-schema", b"")
        channel = writer.register_channel("/ahrs/rates", "cbor", schema)
        writer.add_message(channel, log_time=1, publish_time=1, data=b"\xa0")
        writer.finish()
    mapping = load_channel_map_from_text(tmp_path, channel_map_text())
    with pytest.raises(RecordingError, match="unsupported message encoding 'cbor'"):
        read_flight(path, mapping)


def test_unmapped_topics_are_counted(tmp_path):
    path = tmp_path / "flight.mcap"
    write_recording(path, "ros2")
    text = channel_map_text().split("[signals.phi]")[0]  # rates only
    table = read_flight(path, load_channel_map_from_text(tmp_path, text))
    inventory = ingest_report(table).inventory
    assert inventory["/ahrs/attitude"] == {"records": 200, "used": False}
    assert inventory["/imu/accel"] == {"records": 800, "used": False}
    assert inventory["/ahrs/rates"] == {"records": 400, "used": True}
    assert table.column_names == ["time", "p", "q", "r"]
