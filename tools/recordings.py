"""Recordings with known contents, written in every MCAP encoding the readers support.

Three topics at different rates carry analytic signals in degrees and m/s^2. Each message has a
header stamp, a scalar and a list, so that field paths ``a``, ``values[1]`` and
``header.stamp`` are all exercised. The header stamp runs ``STAMP_LEAD`` ahead of ``log_time``
and ``publish_time`` runs ``PUBLISH_LAG`` behind it, so the time source chosen is visible.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.writer import CompressionType, IndexType, Writer
from mcap_ros2._dynamic import serialize_dynamic

START_NS = 1_700_000_000_000_000_000
STAMP_LEAD = 0.005  # [s]
PUBLISH_LAG = 0.002  # [s]
DURATION = 4.0  # [s]


@dataclass(frozen=True)
class TestTopic:
    name: str
    rate_hz: float
    signals: tuple[str, ...]  # first in field "a", the rest in "values[i]"
    unit: str


TOPICS = (
    TestTopic("/ahrs/rates", 100.0, ("p", "q", "r"), "deg/s"),
    TestTopic("/ahrs/attitude", 50.0, ("phi", "theta"), "deg"),
    TestTopic("/imu/accel", 200.0, ("ax", "ay", "az"), "m/s^2"),
)


def truth(name: str, t: np.ndarray) -> np.ndarray:
    """The analytic signal ``name`` at ``t`` [s], in its recorded unit (deg, deg/s, m/s^2)."""
    index = "p q r phi theta ax ay az".split().index(name)
    return 10.0 * np.sin(2 * np.pi * 0.25 * (index + 1) * t + index) + index


def max_second_derivative(name: str) -> float:
    """The largest ``|d^2 truth / dt^2|`` of signal ``name``, in its recorded unit per s^2."""
    index = "p q r phi theta ax ay az".split().index(name)
    return 10.0 * (2 * np.pi * 0.25 * (index + 1)) ** 2


def sample_times(topic: TestTopic, duration: float = DURATION) -> np.ndarray:
    return np.arange(int(round(duration * topic.rate_hz))) / topic.rate_hz


def channel_map_text(time_source: str = "log_time") -> str:
    lines = ["[time]", f'source = "{time_source}"', ""]
    for topic in TOPICS:
        for position, signal in enumerate(topic.signals):
            field = "a" if position == 0 else f"values[{position - 1}]"
            lines += [f"[signals.{signal}]", f'topic = "{topic.name}"', f'field = "{field}"',
                      f'unit = "{topic.unit}"', ""]
    return "\n".join(lines)


#: The definitions a ROS 2 message with a header depends on, to append to its own.
_RULE = "=" * 80 + "\n"
ROS2_HEADER_DEFINITIONS = (
    f"{_RULE}MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
    f"{_RULE}MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")
ROS2_MSGDEF = "std_msgs/Header header\nfloat64 a\nfloat64[] values\n" + ROS2_HEADER_DEFINITIONS


def _protobuf_file() -> descriptor_pb2.FileDescriptorProto:
    proto = descriptor_pb2.FileDescriptorProto(name="flightlog_test.proto",
                                               package="flightlog_test", syntax="proto3")
    F = descriptor_pb2.FieldDescriptorProto
    time = proto.message_type.add(name="Time")
    time.field.add(name="sec", number=1, type=F.TYPE_INT64, label=F.LABEL_OPTIONAL)
    time.field.add(name="nanosec", number=2, type=F.TYPE_UINT32, label=F.LABEL_OPTIONAL)
    header = proto.message_type.add(name="Header")
    header.field.add(name="stamp", number=1, type=F.TYPE_MESSAGE, label=F.LABEL_OPTIONAL,
                     type_name=".flightlog_test.Time")
    header.field.add(name="frame_id", number=2, type=F.TYPE_STRING, label=F.LABEL_OPTIONAL)
    sample = proto.message_type.add(name="Sample")
    sample.field.add(name="header", number=1, type=F.TYPE_MESSAGE, label=F.LABEL_OPTIONAL,
                     type_name=".flightlog_test.Header")
    sample.field.add(name="a", number=2, type=F.TYPE_DOUBLE, label=F.LABEL_OPTIONAL)
    sample.field.add(name="values", number=3, type=F.TYPE_DOUBLE, label=F.LABEL_REPEATED)
    return proto


_POOL = descriptor_pool.DescriptorPool()
_PROTO_FILE = _protobuf_file()
_POOL.Add(_PROTO_FILE)
ProtobufSample = message_factory.GetMessageClass(
    _POOL.FindMessageTypeByName("flightlog_test.Sample"))
_ROS2_ENCODE = serialize_dynamic("flightlog_test/Sample", ROS2_MSGDEF)["flightlog_test/Sample"]


def _payload(encoding: str, stamp_ns: int, values: list[float]) -> bytes:
    stamp = {"sec": stamp_ns // 1_000_000_000, "nanosec": stamp_ns % 1_000_000_000}
    if encoding == "json":
        return json.dumps({"header": {"stamp": stamp, "frame_id": "cg"}, "a": values[0],
                           "values": values[1:]}).encode()
    if encoding == "protobuf":
        message = ProtobufSample(a=values[0], values=values[1:])
        message.header.stamp.sec = stamp["sec"]
        message.header.stamp.nanosec = stamp["nanosec"]
        message.header.frame_id = "cg"
        return message.SerializeToString()
    return _ROS2_ENCODE({"header": {"stamp": stamp, "frame_id": "cg"}, "a": values[0],
                         "values": values[1:]})


def _schema(encoding: str) -> tuple[str, str, bytes, str]:
    """Schema name, schema encoding, schema data and message encoding."""
    if encoding == "json":
        return "Sample", "jsonschema", b'{"type": "object"}', "json"
    if encoding == "protobuf":
        files = descriptor_pb2.FileDescriptorSet(file=[_PROTO_FILE])
        return "flightlog_test.Sample", "protobuf", files.SerializeToString(), "protobuf"
    return "flightlog_test/Sample", "ros2msg", ROS2_MSGDEF.encode(), "cdr"


def write_recording(path: Path, encoding: str = "json", compression: str = "zstd",
                    chunked: bool = True, summary: bool = True,
                    duration: float = DURATION) -> Path:
    """Write the test recording; return the path of its channel map (log_time)."""
    compressions = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                    "none": CompressionType.NONE}
    options = {} if summary else {
        "index_types": IndexType.NONE, "repeat_channels": False, "repeat_schemas": False,
        "use_statistics": False, "use_summary_offsets": False}
    with path.open("wb") as stream:
        writer = Writer(stream, compression=compressions[compression], use_chunking=chunked,
                        chunk_size=4096, **options)
        writer.start(profile="", library="flightlog tests")
        schema_name, schema_encoding, schema_data, message_encoding = _schema(encoding)
        schema_id = writer.register_schema(schema_name, schema_encoding, schema_data)
        messages = []
        for topic in TOPICS:
            channel = writer.register_channel(topic.name, message_encoding, schema_id)
            t = sample_times(topic, duration)
            columns = [truth(s, t) for s in topic.signals]
            for i, ti in enumerate(t):
                messages.append((int(round(ti * 1e9)), channel, [float(c[i]) for c in columns]))
        for offset_ns, channel, values in sorted(messages, key=lambda m: m[0]):
            log_time = START_NS + offset_ns
            stamp = log_time + int(STAMP_LEAD * 1e9)
            writer.add_message(channel, log_time=log_time,
                               publish_time=log_time - int(PUBLISH_LAG * 1e9),
                               data=_payload(encoding, stamp, values))
        writer.finish()
    map_path = path.with_suffix(".map.toml")
    map_path.write_text(channel_map_text())
    return map_path
