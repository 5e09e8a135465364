"""Benchmark recordings: the six-topic logger layout of :data:`flightlog.mcap_writer.LOGGER_TOPICS`
(50-200 Hz, 700 messages per second) in json, ros2 (CDR) or protobuf, messages interleaved in
time order as a logger writes them, zstd chunks of the mcap writer's default size.

ROS 2 and protobuf messages carry a ``std_msgs/Header``-like header (stamp and ``frame_id``)
before the numbers, as real sensor messages do; the map reads ``log_time``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.writer import CompressionType, Writer
from mcap_ros2._dynamic import serialize_dynamic

from flightlog.mcap_writer import LOGGER_TOPICS, Topic, channel_map_toml
from tools.recordings import ROS2_HEADER_DEFINITIONS

START_NS = 1_700_000_000 * 1_000_000_000
ENCODINGS = ("json", "ros2", "protobuf")



def messages_per_second(topics: tuple[Topic, ...] = LOGGER_TOPICS) -> float:
    """Messages the layout writes per second of flight."""
    return sum(t.rate_hz for t in topics)


def write_logger_mcap(path: Path, encoding: str, duration: float,
                      compression: str = "zstd") -> Path:
    """Write ``duration`` seconds of the logger layout; return the channel map written beside."""
    rng = np.random.default_rng(5)
    with path.open("wb") as stream:
        writer = Writer(stream, compression=CompressionType[compression.upper()])
        writer.start(profile="", library="flightlog bench")
        streams = []
        for number, topic in enumerate(LOGGER_TOPICS):
            channel, encode = _channel(writer, encoding, topic, number)
            n = int(round(duration * topic.rate_hz))
            stamps = START_NS + np.round(np.arange(n) * 1e9 / topic.rate_hz).astype(np.int64)
            t = np.arange(n) / topic.rate_hz
            values = [np.sin(2 * np.pi * 0.1 * (k + 1) * t + number) + rng.normal(0, 0.01, n)
                      for k in range(len(topic.fields))]
            streams.append((stamps, channel, encode, values))
        stamps = np.concatenate([s[0] for s in streams])
        owner = np.concatenate([np.full(s[0].size, i) for i, s in enumerate(streams)])
        position = np.concatenate([np.arange(s[0].size) for s in streams])
        order = np.lexsort((owner, stamps))
        rows = [np.column_stack(s[3]).tolist() for s in streams]
        for stamp, i, k in zip(stamps[order].tolist(), owner[order].tolist(),
                               position[order].tolist(), strict=True):
            _, channel, encode, _ = streams[i]
            writer.add_message(channel, log_time=stamp, publish_time=stamp,
                               data=encode(stamp, rows[i][k]))
        writer.finish()
    map_path = path.with_name(path.stem + ".map.toml")
    map_path.write_text(channel_map_toml(LOGGER_TOPICS, aircraft="bo105"))
    return map_path


def _channel(writer: Writer, encoding: str, topic: Topic, number: int
             ) -> tuple[int, Callable[[int, list[float]], bytes]]:
    names = list(topic.fields)
    type_name = "".join(p.title() for p in topic.name.strip("/").replace("/", "_").split("_"))
    if encoding == "json":
        schema = writer.register_schema(type_name, "jsonschema", json.dumps(
            {"type": "object", "properties": {n: {"type": "number"} for n in names}}).encode())

        def encode_json(stamp: int, row: list[float]) -> bytes:
            return json.dumps(dict(zip(names, row, strict=True))).encode()

        return writer.register_channel(topic.name, "json", schema), encode_json
    if encoding == "ros2":
        text = ("std_msgs/Header header\n" + "".join(f"float64 {n}\n" for n in names)
                + ROS2_HEADER_DEFINITIONS)
        full = f"flightlog_bench/{type_name}"
        encoder = serialize_dynamic(full, text)[full]
        schema = writer.register_schema(full, "ros2msg", text.encode())

        def encode_ros2(stamp: int, row: list[float]) -> bytes:
            header = {"stamp": {"sec": stamp // 1_000_000_000, "nanosec": stamp % 1_000_000_000},
                      "frame_id": "base_link"}
            return encoder({"header": header, **dict(zip(names, row, strict=True))})

        return writer.register_channel(topic.name, "cdr", schema), encode_ros2
    if encoding == "protobuf":
        message_class, files = _protobuf_class(type_name, names)
        schema = writer.register_schema(f"flightlog_bench.{type_name}", "protobuf", files)

        def encode_protobuf(stamp: int, row: list[float]) -> bytes:
            message = message_class(**dict(zip(names, row, strict=True)))
            message.header.stamp.sec = stamp // 1_000_000_000
            message.header.stamp.nanosec = stamp % 1_000_000_000
            message.header.frame_id = "base_link"
            return message.SerializeToString()

        return writer.register_channel(topic.name, "protobuf", schema), encode_protobuf
    raise ValueError(f"encoding {encoding!r} (expected one of {', '.join(ENCODINGS)})")


def _protobuf_class(type_name: str, names: list[str]) -> tuple[type, bytes]:
    F = descriptor_pb2.FieldDescriptorProto  # noqa: N806 - protobuf's own name
    proto = descriptor_pb2.FileDescriptorProto(name=f"{type_name}.proto",
                                               package="flightlog_bench", syntax="proto3")
    time = proto.message_type.add(name="Time")
    time.field.add(name="sec", number=1, type=F.TYPE_INT64, label=F.LABEL_OPTIONAL)
    time.field.add(name="nanosec", number=2, type=F.TYPE_UINT32, label=F.LABEL_OPTIONAL)
    header = proto.message_type.add(name="Header")
    header.field.add(name="stamp", number=1, type=F.TYPE_MESSAGE, label=F.LABEL_OPTIONAL,
                     type_name=".flightlog_bench.Time")
    header.field.add(name="frame_id", number=2, type=F.TYPE_STRING, label=F.LABEL_OPTIONAL)
    sample = proto.message_type.add(name=type_name)
    sample.field.add(name="header", number=1, type=F.TYPE_MESSAGE, label=F.LABEL_OPTIONAL,
                     type_name=".flightlog_bench.Header")
    for number, name in enumerate(names, start=2):
        sample.field.add(name=name, number=number, type=F.TYPE_DOUBLE, label=F.LABEL_OPTIONAL)
    pool = descriptor_pool.DescriptorPool()
    pool.Add(proto)
    message_class = message_factory.GetMessageClass(
        pool.FindMessageTypeByName(f"flightlog_bench.{type_name}"))
    files = descriptor_pb2.FileDescriptorSet(file=[proto]).SerializeToString()
    return message_class, files
