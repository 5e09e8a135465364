"""Chunk decompression with a bound: no chunk inflates beyond the size it declares.

``zstandard.decompress`` and ``lz4.frame.decompress`` allocate what a frame header claims, and
an lz4 frame without a content size grows its output for as long as the data runs (a 41 KB frame
of zeros inflates to 10 MB); in a damaged or hostile file that can be anything. Here a frame
that claims more than the chunk declares is refused before anything is allocated, and the
output is capped at the chunk's declared size (itself capped by ``limit``), so a damaged size or
a decompression bomb costs at most that. The library path
(:mod:`flightlog.readers.mcap_records`) and the fast path (:mod:`flightlog.readers.mcap_fast`)
both inflate through :func:`inflate`.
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
        Unknown compression, data that does not decompress, a frame that claims more than
        ``size``, or a size other than ``size``.
    """
    if size > limit:
        raise Unreadable(f"chunk declares {size} bytes uncompressed, above the limit {limit}")
    try:
        if compression == "":
            records = bytes(data)
        elif compression == "zstd":
            records = _inflate_zstd(data, size)
        elif compression == "lz4":
            records = _inflate_lz4(data, size)
        else:
            raise Unreadable(f"compression {compression!r} is not zstd, lz4 or none")
    except (zstandard.ZstdError, RuntimeError, ValueError, OSError) as exc:
        raise Unreadable(f"{compression} data does not decompress ({exc})") from exc
    if len(records) != size:
        raise Unreadable(f"chunk inflates to {len(records)} bytes, declares {size}")
    return records


def _inflate_zstd(data: bytes, size: int) -> bytes:
    # zstandard allocates a frame's own content size where the header has one; without it,
    # ``max_output_size`` bounds the output and more raises ZstdError
    claimed = zstandard.frame_content_size(data)
    if claimed > size:
        raise Unreadable(f"zstd frame holds {claimed} bytes, the chunk declares {size}")
    return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)


def _inflate_lz4(data: bytes, size: int) -> bytes:
    claimed = lz4.frame.get_frame_info(data)["content_size"]  # 0: not in the header
    if claimed > size:
        raise Unreadable(f"lz4 frame holds {claimed} bytes, the chunk declares {size}")
    decompressor = lz4.frame.LZ4FrameDecompressor()
    records = decompressor.decompress(data, max_length=size + 1)  # one byte more shows excess
    if len(records) > size:
        raise Unreadable(f"lz4 frame inflates to more than the {size} bytes the chunk declares")
    if not decompressor.eof:
        raise Unreadable(f"lz4 frame ends early, after {len(records)} of {size} bytes")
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
