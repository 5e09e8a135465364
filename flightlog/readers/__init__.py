"""Readers: one per recording format, each returning signals in SI on their own time stamps.

The first bytes of each binary format, so that a recording is recognised without importing
its reader (and the library behind it) before it is needed.
"""

ULOG_MAGIC = b"ULog\x01\x12\x35"  # PX4 ULog: "ULog", then 0x01 0x12 0x35, then the version
DATAFLASH_HEAD = b"\xa3\x95"  # ArduPilot DataFlash: every message starts with these
