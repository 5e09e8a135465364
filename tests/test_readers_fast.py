"""The columnar MCAP fast path against the library path: identical flight tables (values, report,
metadata) on every layout of the test corpus (with and without a data section CRC), on truncated
files, on damage only the data section CRC shows, on edge-case payloads; and the same errors."""

from __future__ import annotations

import json
import tracemalloc
import warnings
from pathlib import Path

import lz4.frame
import numpy as np
import pyarrow as pa
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.writer import Writer
from mcap_ros2._dynamic import serialize_dynamic

from flightlog import (
    ChannelMapError,
    RecordingError,
    ingest_report,
    load_channel_map,
    read_flight,
)
from flightlog.channel_map import TimeSpec, channel_map_from_dict, parse_field_path
from flightlog.readers import mcap_fast
from flightlog.readers.cdr_columns import CdrColumns
from flightlog.readers.mcap_reader import read_mcap
from flightlog.readers.payload_columns import JsonColumns, NotFast
from tools.corruption import UNGUARDED, layout, unguarded_byte, with_data_crc
from tools.recordings import channel_map_text, write_recording

LAYOUTS = [
    (encoding, compression, chunked, summary, data_crc)
    for encoding in ("json", "protobuf", "ros2")
    for compression in ("zstd", "lz4", "none")
    for chunked, summary in ((True, True), (False, True), (True, False), (False, False))
    for data_crc in ((False, True) if summary else (False,))  # without a summary: library path
    if chunked or compression == "zstd"
]


def both_paths(path: Path, mapping, **options) -> tuple[pa.Table, pa.Table, list, list]:
    """The flight table through the fast path and through the library path, with warnings."""
    tables, caught = [], []
    for fast in (True, False):
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            tables.append(read_flight(path, mapping, fast=fast, **options))
        caught.append([(item.category, str(item.message)) for item in w])
    return tables[0], tables[1], caught[0], caught[1]


def assert_identical(fast: pa.Table, library: pa.Table) -> None:
    assert fast.schema.equals(library.schema, check_metadata=True)
    assert fast.equals(library, check_metadata=True)


def takes_fast_path(path: Path, mapping) -> bool:
    try:
        mcap_fast.read_topics(path, mapping)
    except NotFast:
        return False
    return True


@pytest.mark.parametrize(("encoding", "compression", "chunked", "summary", "data_crc"), LAYOUTS)
def test_every_layout_gives_the_library_table(tmp_path, encoding, compression, chunked, summary,
                                              data_crc):
    path = tmp_path / f"flight_{encoding}.mcap"
    mapping = load_channel_map(write_recording(path, encoding, compression, chunked, summary))
    if data_crc:
        path.write_bytes(with_data_crc(path.read_bytes()))
    # without a summary: the library path
    assert takes_fast_path(path, mapping) == summary
    fast, library, _, _ = both_paths(path, mapping, aircraft="bo105")
    assert_identical(fast, library)


@pytest.mark.parametrize("source", ["log_time", "publish_time", "header.stamp"])
@pytest.mark.parametrize("encoding", ["json", "protobuf", "ros2"])
def test_time_sources(tmp_path, encoding, source):
    path = tmp_path / "flight.mcap"
    write_recording(path, encoding)
    mapping = channel_map_from_dict(_toml(channel_map_text(source)))
    assert takes_fast_path(path, mapping)
    fast, library, _, _ = both_paths(path, mapping)
    assert_identical(fast, library)


@pytest.mark.parametrize("fraction", [0.05, 0.3, 0.5, 0.7, 0.97, 0.9999])
@pytest.mark.parametrize(("encoding", "chunked"), [("json", False), ("protobuf", True),
                                                   ("ros2", True), ("json", True)])
def test_truncated_files_recover_the_same(tmp_path, encoding, chunked, fraction):
    path = tmp_path / "flight.mcap"
    mapping = load_channel_map(write_recording(path, encoding, chunked=chunked))
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * fraction)])
    assert not takes_fast_path(cut, mapping)
    fast, library, fast_warnings, library_warnings = both_paths(cut, mapping)
    assert_identical(fast, library)
    assert fast_warnings == library_warnings and fast_warnings


@pytest.mark.parametrize(("encoding", "where"), [
    (encoding, where) for encoding in ("json", "protobuf", "ros2") for where in UNGUARDED
    if where != "payload" or encoding == "json"  # a payload byte that still decodes: json text
])
def test_damage_only_the_data_crc_shows_gives_the_library_result(tmp_path, encoding, where):
    path = tmp_path / "flight.mcap"
    mapping = load_channel_map(write_recording(path, encoding, chunked=where != "payload"))
    data = bytearray(with_data_crc(path.read_bytes()))
    data[unguarded_byte(layout(bytes(data)), where)] ^= 1
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(data)
    assert not takes_fast_path(damaged, mapping)
    fast, library, fast_warnings, library_warnings = both_paths(damaged, mapping)
    assert_identical(fast, library)
    assert fast_warnings == library_warnings
    assert any("data section CRC does not match" in text for _, text in fast_warnings)


def test_data_crcs_are_those_the_mcap_writer_writes(tmp_path):
    payloads = [json.dumps({"a": float(i)}).encode() for i in range(300)]
    files = []
    for data_crcs in (False, True):
        files.append(tmp_path / f"crc_{data_crcs}.mcap")
        _write(files[-1], [("/a", "json", "jsonschema", b"{}", payloads)], data_crcs=data_crcs)
    without, written = (f.read_bytes() for f in files)
    assert written != without and with_data_crc(without) == written


def test_progress_is_driven_by_bytes(tmp_path):
    path = tmp_path / "flight.mcap"
    mapping = load_channel_map(write_recording(path, "ros2"))
    seen: list[int] = []
    read_mcap(path, mapping, progress=seen.append)
    assert len(seen) > 10 and seen == sorted(seen) and seen[-1] == path.stat().st_size



BOMB = 32 << 20  # [bytes] of zeros behind the hostile chunk's records: some 130 KB as lz4


def _write_with_hostile_lz4_chunk(path: Path, monkeypatch, hostile: int) -> Path:
    """The test recording in lz4 chunks, the ``hostile``-th (from 0) compressed as its records
    and :data:`BOMB` zero bytes behind them, with no content size in the frame header: the
    chunk declares its records' size and CRC, its frame inflates to 32 MB more."""
    compress, calls = lz4.frame.compress, []

    def compress_one(data: bytes) -> bytes:
        calls.append(len(data))
        if len(calls) - 1 == hostile:
            return compress(data + bytes(BOMB), store_size=False)
        return compress(data)

    with monkeypatch.context() as patch:  # mcap's Writer compresses each chunk with this
        patch.setattr(lz4.frame, "compress", compress_one)
        return write_recording(path, "json", "lz4", duration=1.0)


def test_an_lz4_chunk_inflating_past_its_declared_size_is_a_damaged_chunk(tmp_path, monkeypatch):
    clean = tmp_path / "clean.mcap"
    write_recording(clean, "json", "lz4", duration=1.0)
    hostile = layout(clean.read_bytes()).spans[2]  # the chunks are cut as in the clean copy
    path = tmp_path / "hostile.mcap"
    mapping = load_channel_map(_write_with_hostile_lz4_chunk(path, monkeypatch, hostile=2))
    assert path.stat().st_size < clean.stat().st_size + BOMB // 100
    tracemalloc.start()
    try:  # the fast path declines it, having inflated no more than the chunk declares
        with pytest.raises(NotFast, match="inflates to more than the .* bytes the chunk declares"):
            mcap_fast.read_topics(path, mapping)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < BOMB / 8
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        table = read_flight(path, mapping)
    report = ingest_report(table)
    (loss,) = report.losses
    assert loss["what"] == "damaged chunk"
    assert "inflates to more than" in loss["detail"]
    assert loss["messages_lost"] == {layout(clean.read_bytes()).topics[c]: n
                                     for c, n in hostile.counts.items()}
    read = {topic: v["records"] for topic, v in report.inventory.items()}
    assert sum(read.values()) == sum(layout(clean.read_bytes()).totals().values()) - sum(
        hostile.counts.values())


# -- recordings written here -------------------------------------------------------------------


def _toml(text: str) -> dict:
    import tomllib

    return tomllib.loads(text)


def _write(path: Path, channels: list[tuple[str, str, str, bytes, list[bytes]]],
           chunk_size: int = 2048, interleave: bool = True, data_crcs: bool = False) -> None:
    """Write channels ``(topic, message encoding, schema encoding, schema, payloads)``."""
    with path.open("wb") as stream:
        writer = Writer(stream, chunk_size=chunk_size, enable_data_crcs=data_crcs)
        writer.start()
        ids = []
        for number, (topic, encoding, schema_encoding, schema, _) in enumerate(channels):
            schema_id = writer.register_schema(f"test/Msg{number}", schema_encoding, schema)
            ids.append(writer.register_channel(topic, encoding, schema_id))
        queue = [(i * 10_000_000 + number, number, payload)
                 for number, (*_, payloads) in enumerate(channels)
                 for i, payload in enumerate(payloads)]
        if interleave:
            queue.sort()
        for stamp, number, payload in queue:
            writer.add_message(ids[number], log_time=stamp + 1, publish_time=stamp, data=payload)
        writer.finish()


def _mapping(signals: dict[str, tuple[str, str]], time: str = "log_time"):
    return channel_map_from_dict({
        "time": {"source": time, **({"unit": "s"} if time == "t" else {})},
        "signals": {name: {"topic": topic, "field": field, "unit": "1"}
                    for name, (topic, field) in signals.items()}})


def test_several_channels_on_one_topic_keep_file_order(tmp_path):
    path = tmp_path / "two.mcap"
    payloads = [[json.dumps({"a": float(i * 3 + k)}).encode() for i in range(300)]
                for k in range(2)]
    _write(path, [("/a", "json", "jsonschema", b"{}", payloads[0]),
                  ("/a", "json", "jsonschema", b"{}", payloads[1]),
                  ("/b", "json", "jsonschema", b"{}", payloads[0])])
    mapping = _mapping({"x": ("/a", "a")})
    assert takes_fast_path(path, mapping)
    fast, library = read_mcap(path, mapping), read_mcap(path, mapping, fast=False)
    _assert_same_recording(fast, library)
    assert fast.inventory == {"/a": {"records": 600, "used": True},
                              "/b": {"records": 300, "used": False}}


@pytest.mark.parametrize(("payload", "message"), [
    (b'{"b": 1.0}', r"field 'a' .* not in message"),
    (b'{"a": "fast"}', "is str, not a number"),
    (b'{"a": [1.0]}', "is list, not a number"),
])
def test_errors_are_the_library_paths(tmp_path, payload, message):
    path = tmp_path / "bad.mcap"
    good = [json.dumps({"a": float(i)}).encode() for i in range(50)]
    _write(path, [("/a", "json", "jsonschema", b"{}", [*good, payload, *good])])
    mapping = _mapping({"x": ("/a", "a")})
    for fast in (True, False):
        with pytest.raises(ChannelMapError, match=message):
            read_mcap(path, mapping, fast=fast)


def test_a_mapped_topic_without_messages(tmp_path):
    path = tmp_path / "empty_topic.mcap"
    _write(path, [("/a", "json", "jsonschema", b"{}", [b'{"a": 1}'] * 20),
                  ("/b", "json", "jsonschema", b"{}", [])])
    mapping = _mapping({"x": ("/a", "a"), "y": ("/b", "a")})
    for fast in (True, False):
        with pytest.raises(ChannelMapError, match="topic /b not in recording"):
            read_mcap(path, mapping, fast=fast)


def test_unsupported_encoding_is_the_library_error(tmp_path):
    path = tmp_path / "cbor.mcap"
    _write(path, [("/a", "cbor", "cbor-schema", b"", [b"\xa0"] * 5)])
    with pytest.raises(RecordingError, match="unsupported message encoding 'cbor'"):
        read_mcap(path, _mapping({"x": ("/a", "a")}))


def _assert_same_recording(fast, library) -> None:
    assert [s.name for s in fast.signals] == [s.name for s in library.signals]
    for a, b in zip(fast.signals, library.signals, strict=True):
        np.testing.assert_array_equal(a.time, b.time)
        np.testing.assert_array_equal(a.values, b.values)
        assert (a.unit, a.source, a.source_unit) == (b.unit, b.source, b.source_unit)
    assert fast.start_time_ns == library.start_time_ns
    assert fast.inventory == library.inventory
    assert fast.losses == library.losses


# -- json numbers: msgspec reads what json.loads reads -----------------------------------------

numbers = st.one_of(st.floats(allow_nan=False, allow_infinity=False), st.booleans(), st.none(),
                    st.integers(min_value=-(2**70), max_value=2**70))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(numbers, st.lists(numbers, min_size=2, max_size=4)), min_size=1,
                max_size=40))
def test_json_numbers_are_read_as_json_loads_reads_them(rows):
    texts = [json.dumps({"z": "skip me", "a": a, "v": v, "n": {"deep": [1, {"x": 2}]}}).encode()
             for a, v in rows]
    records = b"".join(b"\x00" * 3 + t for t in texts)
    starts = np.cumsum([3] + [len(t) + 3 for t in texts[:-1]])
    sizes = np.array([len(t) for t in texts])
    decoder = JsonColumns([("a",), ("v", 1)], TimeSpec())
    (a, v), _ = decoder.decode(records, starts, sizes)
    expected_a = [np.nan if x is None else float(x) for x, _ in rows]
    expected_v = [np.nan if y[1] is None else float(y[1]) for _, y in rows]
    np.testing.assert_array_equal(a, expected_a)
    np.testing.assert_array_equal(v, expected_v)


def test_json_numeric_time_field(tmp_path):
    path = tmp_path / "t.mcap"
    payloads = [json.dumps({"t": 1000.0 + i * 0.01, "a": i}).encode() for i in range(500)]
    _write(path, [("/a", "json", "jsonschema", b"{}", payloads)])
    mapping = _mapping({"x": ("/a", "a")}, time="t")
    assert takes_fast_path(path, mapping)
    _assert_same_recording(read_mcap(path, mapping), read_mcap(path, mapping, fast=False))


# -- ROS 2 CDR layouts -------------------------------------------------------------------------

TIME = """================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""
CDR_CASES = [
    # schema, message builder, mapped fields: fast path taken?
    ("float32 a\nint8 b\nfloat64 c\nuint16 d\n",
     lambda i: {"a": i / 3, "b": -i % 100, "c": i * 1e-3, "d": i}, ["a", "b", "c", "d"], True),
    ("string name\nbool flag\nint64 big\nfloat64[] values\nuint8 tail\n",
     lambda i: {"name": "x" * (i % 7), "flag": i % 2 == 0, "big": 2**40 + i,
                "values": [float(i)] * (2 + i % 3), "tail": i % 256},
     ["flag", "big", "values[1]", "tail"], True),
    ("uint8[] blob\nfloat32[3] vec\nint32[<=5] bounded\nfloat64 x\n",
     lambda i: {"blob": bytes(i % 5), "vec": [1.5, float(i), -2.0], "bounded": [i] * (1 + i % 4),
                "x": -float(i)},
     ["vec[1]", "bounded[0]", "x", "blob[0]"], False),  # blob can be empty: the library errors
    ("uint8[] blob\nfloat32[3] vec\nint32[<=5] bounded\nfloat64 x\n",
     lambda i: {"blob": bytes(i % 5), "vec": [1.5, float(i), -2.0], "bounded": [i] * (1 + i % 4),
                "x": -float(i)},
     ["vec[2]", "bounded[0]", "x"], True),
    ("builtin_interfaces/Time stamp\nstring[] labels\nfloat64 after\n",
     lambda i: {"stamp": {"sec": i, "nanosec": 7}, "labels": ["a", "bc"], "after": i * 2.0},
     ["stamp.sec", "stamp.nanosec", "after"], True),
    ("builtin_interfaces/Time[2] stamps\nchar c\nbyte b\nfloat64 after\n" ,
     lambda i: {"stamps": [{"sec": i, "nanosec": 1}, {"sec": -i, "nanosec": 2}], "c": -3,
                "b": 200, "after": i * 2.0},
     ["stamps[1].sec", "c", "b", "after"], True),
    ("string[] labels\nfloat64 after\n",  # string sequences of varying length before the field
     lambda i: {"labels": ["a"] * (i % 3), "after": float(i)}, ["after"], False),
]


@pytest.mark.parametrize(("schema", "build", "fields", "fast_expected"), CDR_CASES)
def test_cdr_layouts(tmp_path, schema, build, fields, fast_expected):
    text = schema + TIME
    encode = serialize_dynamic("test/Msg0", text)["test/Msg0"]
    path = tmp_path / "cdr.mcap"
    _write(path, [("/m", "cdr", "ros2msg", text.encode(), [encode(build(i)) for i in range(200)])])
    mapping = _mapping({f"s{k}": ("/m", f) for k, f in enumerate(fields)})
    assert takes_fast_path(path, mapping) == fast_expected
    outcomes = []
    for fast in (True, False):
        try:
            outcomes.append(read_mcap(path, mapping, fast=fast))
        except ChannelMapError as exc:
            outcomes.append(str(exc))
    if isinstance(outcomes[0], str):
        assert outcomes[0] == outcomes[1]
    else:
        _assert_same_recording(*outcomes)


def test_cdr_walk_matches_the_decoder_on_random_layouts():
    from mcap.records import Schema

    rng = np.random.default_rng(3)
    kinds = ["bool", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64",
             "float32", "float64", "string", "float64[]", "int16[2]"]
    for _ in range(40):
        members = [(f"f{k}", kinds[rng.integers(len(kinds))]) for k in range(6)]
        members.append(("last", "float32"))
        text = "".join(f"{kind} {name}\n" for name, kind in members)
        encode = serialize_dynamic("t/M", text)["t/M"]
        from mcap_ros2._dynamic import generate_dynamic

        decode = generate_dynamic("t/M", text)["t/M"]
        messages = [encode({name: _value(kind, rng) for name, kind in members})
                    for _ in range(30)]
        scalars = [n for n, k in members if k not in ("string", "float64[]", "int16[2]")]
        paths = [parse_field_path(n) for n in scalars]
        columns = CdrColumns(Schema(id=1, name="t/M", encoding="ros2msg", data=text.encode()),
                             paths, TimeSpec())
        records = b"".join(b"\xff" * 5 + m for m in messages)
        sizes = np.array([len(m) for m in messages])
        starts = np.cumsum([5] + [s + 5 for s in sizes[:-1]])
        values, _ = columns.decode(records, starts, sizes)
        for name, column in zip(scalars, values, strict=True):
            expected = [float(getattr(decode(m), name)) for m in messages]
            np.testing.assert_array_equal(column, expected, err_msg=text)


def _value(kind: str, rng: np.random.Generator):
    if kind == "string":
        return "s" * int(rng.integers(0, 9))
    if kind == "float64[]":
        return [float(x) for x in rng.normal(size=int(rng.integers(0, 4)))]
    if kind == "int16[2]":
        return [int(x) for x in rng.integers(-100, 100, 2)]
    if kind == "bool":
        return bool(rng.integers(2))
    if kind.startswith("float"):
        return float(rng.normal())
    bits = int(kind.lstrip("uint"))
    low, high = (0, 2**bits - 1) if kind.startswith("u") else (-(2 ** (bits - 1)),
                                                               2 ** (bits - 1) - 1)
    return int(rng.integers(low, high, dtype=np.int64 if bits < 64 else np.uint64)
               if bits < 64 else rng.integers(0, 2**62))


def test_decoders_are_not_shared_between_files(tmp_path):
    """mcap's factories cache decoders by schema id; each file gets its own factories."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    first = tmp_path / "first.mcap"
    write_recording(first, "protobuf")
    proto = descriptor_pb2.FileDescriptorProto(name="other.proto", package="other")
    message = proto.message_type.add(name="Msg")
    message.field.add(name="a", number=1, type=descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE,
                      label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL)
    pool = descriptor_pool.DescriptorPool()
    pool.Add(proto)
    other = message_factory.GetMessageClass(pool.FindMessageTypeByName("other.Msg"))
    second = tmp_path / "second.mcap"
    files = descriptor_pb2.FileDescriptorSet(file=[proto]).SerializeToString()
    with second.open("wb") as stream:
        writer = Writer(stream)
        writer.start()
        schema_id = writer.register_schema("other.Msg", "protobuf", files)  # id 1, as in first
        channel = writer.register_channel("/a", "protobuf", schema_id)
        for i in range(10):
            writer.add_message(channel, log_time=i, publish_time=i,
                               data=other(a=i + 0.5).SerializeToString())
        writer.finish()
    mapping = _mapping({"x": ("/a", "a")})
    for fast in (True, False):
        read_mcap(first, load_channel_map(first.with_suffix(".map.toml")), fast=fast)
        values = read_mcap(second, mapping, fast=fast).signals[0].values
        np.testing.assert_array_equal(values, np.arange(10) + 0.5)


FIXTURES = sorted((Path(__file__).resolve().parents[1] / "fixtures").glob("*.mcap"))


@pytest.mark.parametrize("path", FIXTURES, ids=[p.name for p in FIXTURES])
def test_bundled_fixtures_give_the_library_table(path):
    map_path = path.with_name(path.stem + ".map.toml")
    if not map_path.exists():
        pytest.skip(f"{path.name} has no channel map beside it")
    fast, library, _, _ = both_paths(path, load_channel_map(map_path))
    assert_identical(fast, library)
