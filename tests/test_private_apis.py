"""The two private names flightlog uses from mcap-ros2-support (pinned to the tested minor
releases in pyproject.toml): the decoder's own ROS 2 message-definition parser, which the
columnar CDR path reads schemas with, and its serializer, which writes the test recordings.
Each is checked here for what flightlog relies on, so that a release that changes them fails
this file first."""

from __future__ import annotations

from mcap.records import Schema
from mcap_ros2._dynamic import TimeDefinition, _for_each_msgdef, serialize_dynamic
from mcap_ros2.decoder import DecoderFactory

SCHEMA = """float64[3] xyz
builtin_interfaces/Time stamp
Inner inner
================================================================================
MSG: t/Inner
int32 a
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""


def test_message_definitions_parse_to_named_typed_fields():
    found = {}
    _for_each_msgdef("t/M", SCHEMA, lambda name, short, msgdef: found.update({name: msgdef}))
    assert list(found) == ["t/M", "t/Inner", "builtin_interfaces/Time"]
    fields = [(f.name, f.type.type, f.type.is_array, f.type.array_size)
              for f in found["t/M"].fields]
    assert fields == [("xyz", "float64", True, 3), ("stamp", "Time", False, None),
                      ("inner", "Inner", False, None)]
    assert [f.name for f in TimeDefinition.fields] == ["sec", "nanosec"]


def test_serialized_message_decodes_through_the_public_decoder():
    encode = serialize_dynamic("t/M", SCHEMA)["t/M"]
    data = encode({"xyz": [1.0, 2.0, 3.0], "stamp": {"sec": 7, "nanosec": 5},
                   "inner": {"a": -4}})
    schema = Schema(id=1, name="t/M", encoding="ros2msg", data=SCHEMA.encode())
    decoded = DecoderFactory().decoder_for("cdr", schema)(data)
    assert list(decoded.xyz) == [1.0, 2.0, 3.0]
    assert (decoded.stamp.sec, decoded.stamp.nanosec, decoded.inner.a) == (7, 5, -4)
