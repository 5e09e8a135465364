"""Recovery from damaged recordings, case by case: what is intact is read, what is lost is
reported exactly (topics, message counts, time spans), ``strict`` turns any loss into an error;
and a table of broken files that each give a clean error or a reported recovery."""

from __future__ import annotations

import struct
import warnings
from pathlib import Path

import pytest

from flightlog import (
    DataLossWarning,
    FlightLogError,
    FlightLogWarning,
    RecordingError,
    ingest_report,
    load_channel_map,
    read_flight,
)
from flightlog.readers import mcap_fast
from flightlog.readers.mcap_inflate import Unreadable, inflate
from flightlog.readers.mcap_reader import read_mcap
from flightlog.readers.payload_columns import NotFast
from tools.corruption import UNGUARDED, layout, unguarded_byte, with_data_crc
from tools.recordings import START_NS, channel_map_text, write_recording

TOPIC = {1: "/ahrs/rates", 2: "/ahrs/attitude", 3: "/imu/accel"}


def read(path: Path, mapping: Path, **options):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        table = read_flight(path, mapping, **options)
    return table, ingest_report(table), caught


def damaged(tmp_path: Path, data: bytes, name: str = "damaged.mcap") -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


@pytest.fixture(params=["json", "protobuf", "ros2"])
def chunked(request, tmp_path):
    """A chunked recording with summary and message indexes, and where its chunks are."""
    path = tmp_path / f"{request.param}.mcap"
    mapping = write_recording(path, request.param, duration=1.0)
    original = layout(path.read_bytes())
    return path, mapping, original


def flip(data: bytes, at: int) -> bytes:
    return data[:at] + bytes([data[at] ^ 0x40]) + data[at + 1:]


def test_a_damaged_middle_chunk_loses_only_its_own_messages(tmp_path, chunked):
    path, mapping, original = chunked
    middle = original.spans[len(original.spans) // 2]
    broken = damaged(tmp_path, flip(original.data, (middle.start + middle.end) // 2))
    table, report, caught = read(broken, mapping)
    totals = original.totals()
    # every other chunk is read: the inventory is the file minus exactly that chunk
    assert {t: v["records"] for t, v in report.inventory.items()} == {
        TOPIC[c]: totals[c] - middle.counts[c] for c in totals}
    (loss,) = report.losses
    assert loss["what"] == "damaged chunk" and "CRC" in loss["detail"] or "decompress" in \
        loss["detail"]
    assert (loss["byte_from"], loss["byte_to"]) == (middle.start, middle.end)
    # the message indexes after the chunk say which messages it held, and when
    assert loss["messages_lost"] == {TOPIC[c]: n for c, n in middle.counts.items()}
    assert 0 < loss["t_from"] < loss["t_to"] < 1.0
    assert loss["log_time_from_ns"] == START_NS + round(loss["t_from"] * 1e9)
    assert any(issubclass(w.category, DataLossWarning) for w in caught)
    with pytest.raises(RecordingError, match="damaged chunk"):
        read_flight(broken, mapping, strict=True)


def test_a_wrong_chunk_length_is_overruled_by_its_crc(tmp_path, chunked):
    path, mapping, original = chunked
    second = original.spans[1]
    data = bytearray(original.data)
    data[second.start + 1:second.start + 9] = struct.pack("<Q", 2**62)  # a huge declared length
    _, report, _ = read(damaged(tmp_path, bytes(data)), mapping)
    # the chunk's own fields and its CRC say where it ends: nothing is lost
    assert sum(v["records"] for v in report.inventory.values()) == sum(original.totals().values())
    (loss,) = report.losses
    assert "record length" in loss["detail"] and loss["messages_lost"] == {}


def test_a_chunk_without_framing_is_skipped_to_the_next(tmp_path, chunked):
    path, mapping, original = chunked
    second = original.spans[1]
    data = bytearray(original.data)
    data[second.start + 1:second.start + 9] = struct.pack("<Q", 2**62)
    data[second.start + 9 + 28:second.start + 9 + 32] = struct.pack("<I", 2**31)  # name length
    _, report, _ = read(damaged(tmp_path, bytes(data)), mapping)
    totals = original.totals()
    assert {t: v["records"] for t, v in report.inventory.items()} == {
        TOPIC[c]: totals[c] - second.counts[c] for c in totals}
    # its message indexes were skipped with it; the summary's statistics count what it held
    lost = {}
    for loss in report.losses:
        for topic, n in (loss["messages_lost"] or {}).items():
            lost[topic] = lost.get(topic, 0) + n
    assert lost == {TOPIC[c]: n for c, n in second.counts.items()}


def test_garbage_between_chunks_loses_nothing(tmp_path, chunked):
    path, mapping, original = chunked
    at = original.spans[2].start
    data = original.data[:at] + bytes(range(256)) * 3 + original.data[at:]
    _, report, _ = read(damaged(tmp_path, data), mapping)
    assert sum(v["records"] for v in report.inventory.values()) == sum(original.totals().values())
    assert (report.losses[0]["byte_from"], report.losses[0]["bytes_unread"]) == (at, 768)


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_a_file_cut_inside_a_chunk_keeps_the_messages_at_its_start(tmp_path, compression):
    path = tmp_path / "flight.mcap"
    mapping = write_recording(path, "protobuf", compression, chunked=True, summary=False,
                              duration=1.0)
    original = layout(path.read_bytes())
    last = original.spans[-1]
    cut = last.start + (last.end - last.start) * 3 // 4
    _, report, _ = read(damaged(tmp_path, original.data[:cut]), mapping)
    before = sum(sum(s.counts.values()) for s in original.spans[:-1])
    recovered = sum(v["records"] for v in report.inventory.values())
    # records stored as they are come back up to the cut; a compressed chunk this small is one
    # zstd or lz4 block, which does not decompress in part
    if compression == "none":
        assert before < recovered < before + sum(last.counts.values())
    else:
        assert recovered == before
    assert report.losses[0]["what"] == "truncated"
    assert "read from its start" in report.losses[0]["detail"]


def test_unchunked_damage_skips_one_message(tmp_path):
    path = tmp_path / "flight.mcap"
    mapping = write_recording(path, "ros2", chunked=False, summary=False, duration=1.0)
    original = layout(path.read_bytes())
    victim = original.spans[100]
    data = bytearray(original.data)
    data[victim.start] = 0x00  # no opcode at all
    _, report, _ = read(damaged(tmp_path, bytes(data)), mapping)
    assert sum(v["records"] for v in report.inventory.values()) == len(original.spans) - 1
    assert (report.losses[0]["byte_from"], report.losses[0]["byte_to"]) == (victim.start,
                                                                            victim.end)
    assert report.losses[0]["t_from"] < report.losses[0]["t_to"]


def test_a_damaged_time_stamp_is_dropped_and_reported(tmp_path):
    path = tmp_path / "flight.mcap"
    mapping = write_recording(path, "json", chunked=False, summary=True, duration=1.0)
    original = layout(path.read_bytes())
    victim = original.spans[50]
    data = bytearray(original.data)
    data[victim.start + 9 + 2 + 4 + 7] ^= 0x10  # the top byte of log_time: some 146 years on
    for fast in (True, False):
        table, report, _ = read(damaged(tmp_path, bytes(data)), mapping, fast=fast)
        dropped = [loss for loss in report.losses if loss["what"] == "implausible time stamps"]
        assert len(dropped) == 1 and sum(dropped[0]["messages_lost"].values()) == 1
        assert table.num_rows == 200  # 1 s at 200 Hz, not 146 years


def test_a_channel_that_says_protobuf_but_holds_json(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "mislabelled.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start()
        schema = writer.register_schema("flightlog_test.Sample", "protobuf", b"\x0a\x05hello")
        channel = writer.register_channel("/ahrs/rates", "protobuf", schema)
        for i in range(20):
            writer.add_message(channel, log_time=i, publish_time=i, data=b'{"a": 1.0}')
        writer.finish()
    mapping = tmp_path / "m.toml"
    mapping.write_text(channel_map_text().split("[signals.phi]")[0])
    with pytest.raises(RecordingError, match=r"mislabelled.mcap: topic /ahrs/rates: none of "
                                             r"its 20 messages decode"):
        read_flight(path, mapping)


def test_declared_sizes_are_bounded():
    with pytest.raises(Unreadable, match="above the limit"):
        inflate("zstd", b"\x28\xb5\x2f\xfd", 2**40)
    import zstandard

    bomb = zstandard.ZstdCompressor().compress(bytes(10_000_000))
    with pytest.raises(Unreadable, match="declares 1000"):
        inflate("zstd", bomb, 1000)  # inflated only as far as declared, then refused


def test_the_fast_path_declines_damage_and_the_library_path_recovers(tmp_path, chunked):
    path, mapping, original = chunked
    middle = original.spans[1]
    broken = damaged(tmp_path, flip(original.data, middle.end - 20))
    with pytest.raises(NotFast):
        mcap_fast.read_topics(broken, load_channel_map(mapping))
    fast = read_mcap(broken, load_channel_map(mapping))
    library = read_mcap(broken, load_channel_map(mapping), fast=False)
    assert fast.inventory == library.inventory and fast.losses == library.losses


def test_an_intact_data_crc_reports_nothing(tmp_path, chunked):
    path, mapping, original = chunked
    path.write_bytes(with_data_crc(original.data))
    for fast in (True, False):
        _, report, caught = read(path, mapping, fast=fast)
        assert report.losses == [] and not caught
    assert read_flight(path, mapping, strict=True).num_rows > 0


@pytest.mark.parametrize("where", UNGUARDED)
def test_damage_only_the_data_crc_shows_is_reported(tmp_path, where):
    """A digit of a payload that still decodes, a byte of the header, a chunk's start time, a
    time in a message index: nothing else covers them, every message is still read."""
    path = tmp_path / "flight.mcap"
    mapping = write_recording(path, "json", chunked=where != "payload", duration=1.0)
    data = bytearray(with_data_crc(path.read_bytes()))
    data[unguarded_byte(layout(bytes(data)), where)] ^= 1
    broken = damaged(tmp_path, bytes(data))
    reports = []
    for fast in (True, False):
        _, report, caught = read(broken, mapping, fast=fast)
        reports.append(report)
        assert sum(v["records"] for v in report.inventory.values()) == 350
        (loss,) = report.losses
        assert loss["what"] == "damaged records"
        assert loss["detail"].startswith("data section CRC does not match: some of bytes 0-")
        # nothing unread and no time span to name: the altered byte could be anywhere
        assert (loss["messages_lost"], loss["bytes_unread"], loss["t_from"], loss["t_to"]) \
            == ({}, 0, None, None)
        (warning,) = [w for w in caught if issubclass(w.category, DataLossWarning)]
        assert "unread" not in str(warning.message) and " t = " not in str(warning.message)
    assert reports[0].losses == reports[1].losses
    with pytest.raises(RecordingError, match="data section CRC does not match") as error:
        read_flight(broken, mapping, strict=True)
    assert "\n" not in str(error.value) and str(broken) in str(error.value)


def test_a_damaged_opening_magic_is_still_read(tmp_path, chunked):
    path, mapping, original = chunked
    table, report, caught = read(damaged(tmp_path, b"\x89MCAP1\r\n" + original.data[8:]),
                                 mapping)
    assert sum(v["records"] for v in report.inventory.values()) == sum(original.totals().values())
    assert any("opening magic" in str(w.message) for w in caught)


# -- the table of broken files -------------------------------------------------------------------

def _recording(tmp_path: Path) -> tuple[bytes, Path]:
    path = tmp_path / "source.mcap"
    mapping = write_recording(path, "json", duration=1.0)
    return path.read_bytes(), mapping


CSV_HEAD = "time [s],p [deg/s],q [deg/s]\n"
BROKEN = [
    # (name, file name, content from (valid MCAP bytes) -> bytes, map?, error regex or None)
    ("truncated at half", "cut.mcap", lambda d: d[:len(d) // 2], True, None),
    ("truncated to the magic", "magic.mcap", lambda d: d[:8], True, "every message lost|not "
     "found|topic"),
    ("header only", "header.mcap", lambda d: d[:40], True, "topic"),
    ("random bytes", "random.mcap", lambda d: bytes((i * 7919) % 251 for i in range(5000)),
     True, "not an MCAP file"),
    ("random bytes after the magic", "noise.mcap",
     lambda d: d[:8] + bytes((i * 7919) % 251 for i in range(5000)), True, "topic"),
    ("empty", "empty.mcap", lambda d: b"", True, "file is empty"),
    ("empty csv", "empty.csv", lambda d: b"", False, "file is empty"),
    ("binary csv", "binary.csv", lambda d: bytes(range(256)) * 8, False, "binary.csv"),
    ("ragged csv", "ragged.csv", lambda d: (CSV_HEAD + "0,1,2\n1,2\n2,3,4,5\n").encode(), False,
     "not a readable CSV"),
    ("nan and inf csv", "nan.csv", lambda d: (CSV_HEAD + "0,1,nan\n0.1,inf,2\n0.2,3,4\n0.3,-inf"
                                              ",nan\n0.4,5,6\n").encode(), False, None),
    ("backwards time csv", "back.csv", lambda d: (CSV_HEAD + "0,1,2\n0.2,2,3\n0.1,3,4\n0.3,4,5\n"
                                                  "0.4,5,6\n").encode(), False, None),
    ("time without rows", "notime.csv", lambda d: (CSV_HEAD + "nan,1,2\n,2,3\n").encode(), False,
     "two samples at distinct times|no time|finite"),
    ("duplicate header", "dup.csv", lambda d: b"time [s],p [deg/s],p [deg/s]\n0,1,2\n1,2,3\n",
     False, "more than once"),
    ("damaged time stamp csv", "stamp.csv", lambda d: (CSV_HEAD + "".join(
        f"{t / 10},{t},{t}\n" for t in range(30)).replace("1.5,", "1e15,")).encode(), False, None),
    ("wrong map", "source.mcap", None, "wrong", "topic /nowhere not in recording"),
    ("missing file", "missing.mcap", "missing", True, "no such file"),
]


@pytest.mark.parametrize(("what", "name", "content", "with_map", "error"), BROKEN,
                         ids=[b[0] for b in BROKEN])
def test_broken_files_give_a_clean_error_or_a_reported_recovery(tmp_path, what, name, content,
                                                                  with_map, error):
    data, mapping = _recording(tmp_path)
    path = tmp_path / name
    if content not in (None, "missing"):
        path.write_bytes(content(data))
    if with_map == "wrong":
        mapping = tmp_path / "wrong.toml"
        mapping.write_text(channel_map_text().replace("/imu/accel", "/nowhere"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            table = read_flight(path, mapping if with_map else None)
        except FlightLogError as exc:
            message = str(exc)
            assert error is not None, f"{what}: unexpected error {message}"
            assert "\n" not in message and str(path) in message, message
            assert __import__("re").search(error, message), message
            return
    assert error is None, f"{what}: expected an error matching {error!r}"
    report = ingest_report(table)
    assert table.num_rows > 0
    # a recovery says what happened: losses, or the alignment's notes on bad samples
    assert report.losses or any(issubclass(w.category, FlightLogWarning) for w in caught)
