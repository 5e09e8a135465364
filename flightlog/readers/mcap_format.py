"""The MCAP format's framing, from its specification (https://mcap.dev/spec), in one place.

The magic at both ends of a file, a record's header (opcode and content length), the footer
and the data end record; the record kinds are the mcap library's :class:`mcap.opcode.Opcode`.
"""

from __future__ import annotations

import struct

from mcap.opcode import Opcode

MAGIC = b"\x89MCAP0\r\n"
RECORD_HEAD = struct.Struct("<BQ")  # opcode, content length
#: opcode, content length, summary start, summary offset start, summary CRC
FOOTER = struct.Struct("<BQQQI")
DATA_END = struct.Struct("<BQI")  # opcode, content length, data section CRC

__all__ = ["DATA_END", "FOOTER", "MAGIC", "RECORD_HEAD", "Opcode"]
