"""Chunk decompression with a bound: no chunk inflates beyond the size it declares.

``zstandard.decompress`` and ``lz4.frame.decompress`` allocate what a frame header claims; in a
damaged file that can be anything. Here the data is streamed out in steps and stops at the
chunk's declared size (itself capped by ``limit``), so a damaged size or a decompression bomb
costs at most that.
"""

from __future__ import annotations

from typing import Any

import lz4.frame
import zstandard

RECORD_SIZE_LIMIT = 1 << 30  # [bytes] no record or inflated chunk beyond this is loaded
_INFLATE_STEP = 1 << 20


class Unreadable(Exception):  # noqa: N818 - internal signal: this record is damaged
    """A record (or chunk) that cannot be read as it declares itself."""


def inflate(compression: str, data: bytes, size: int, limit: int = RECORD_SIZE_LIMIT) -> bytes:
    """A chunk's records: ``data`` decompressed to exactly ``size`` bytes, never more.

    Raises
    ------
    Unreadable
        Unknown compression, data that does not decompress, or a size other than ``size``.
    """
    if size > limit:
        raise Unreadable(f"chunk declares {size} bytes uncompressed, above the limit {limit}")
    try:
        if compression == "":
            records = bytes(data)
        elif compression == "zstd":  # stream: a frame's own size field may not be trusted
            records = _read_bounded(zstandard.ZstdDecompressor().stream_reader(data).read, size)
        elif compression == "lz4":
            records = _read_bounded(_lz4_reader(data), size)
        else:
            raise Unreadable(f"compression {compression!r} is not zstd, lz4 or none")
    except (zstandard.ZstdError, RuntimeError, ValueError, OSError) as exc:
        raise Unreadable(f"{compression} data does not decompress ({exc})") from exc
    if len(records) != size:
        raise Unreadable(f"chunk inflates to {len(records)} bytes, declares {size}")
    return records


def _lz4_reader(data: bytes) -> Any:
    """``read(n)`` over an lz4 frame, as zstandard's stream reader offers one."""
    decompressor = lz4.frame.LZ4FrameDecompressor()
    unread = [data]

    def read(n: int) -> bytes:
        if decompressor.eof:
            return b""
        piece = decompressor.decompress(unread.pop() if unread else b"", max_length=n)
        if not piece and decompressor.needs_input:
            return b""  # the frame ends early: the size check reports it
        return piece

    return read


def inflate_prefix(compression: str, data: bytes, size: int, limit: int) -> bytes:
    """What the start of a cut chunk's data decompresses to (at most ``size`` bytes)."""
    size = min(size, limit)
    if compression == "":
        return data[:size]
    out = bytearray()
    try:
        read = (zstandard.ZstdDecompressor().stream_reader(data).read if compression == "zstd"
                else _lz4_reader(data))
        while len(out) < size:
            piece = read(min(_INFLATE_STEP, size - len(out)))
            if not piece:
                break
            out += piece
    except (zstandard.ZstdError, RuntimeError, ValueError, OSError):
        pass  # the cut: keep what came before it
    return bytes(out)


def _read_bounded(read: Any, size: int) -> bytes:
    out = bytearray()
    while len(out) <= size:
        piece = read(min(_INFLATE_STEP, size + 1 - len(out)))
        if not piece:
            break
        out += piece
    return bytes(out)
