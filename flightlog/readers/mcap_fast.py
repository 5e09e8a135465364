"""Columnar fast path for MCAP recordings that have a summary.

Why not the library path alone: :class:`mcap.reader.NonSeekingReader` builds a Python object per
record and the decoder factories another per message, which holds ingest to some 50-130 k
messages per second. Here the summary (chunk indexes, message indexes) says which chunks hold
mapped channels; each such chunk is decompressed once (a thread decompresses the next chunk
while this one is decoded, through the bounded :func:`flightlog.readers.mcap_inflate.inflate` the
library path uses too), its message records are located in bulk from the message index with
numpy (or, in a chunk or an unchunked file without one, by walking the record headers), and the
payloads of each channel are decoded together (:mod:`flightlog.readers.payload_columns`,
:mod:`flightlog.readers.cdr_columns`). Only the numeric columns outlive a chunk. Chunk CRCs are
checked as the library path checks them, and so is the data end record's CRC of the whole data
section where the writer set one (the C++ and Go writers, so rosbag2; the Python writer with
``enable_data_crcs``): it alone covers message indexes, chunk header times and payloads outside
chunks. That is one pass of ``zlib.crc32`` over the file in 1 MiB blocks (some 3 GB/s once the
file is in the page cache; it does read the chunks of unmapped topics from disk).

Anything this path does not cover - no summary or footer (a truncated file), a CRC that does not
match (of a chunk, the summary or the data section), an index that disagrees with the
statistics, an encoding or a message layout it cannot decode in bulk, a field that is not
there - raises :class:`NotFast`, and
:func:`flightlog.readers.mcap_reader.read_mcap` reads the file through the library path instead,
which stays the reference for every result and every error message. ``tests/test_readers_fast.py``
checks that both give identical flight tables.
"""

from __future__ import annotations

import struct
import zlib
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from mcap.reader import SeekingReader
from mcap.records import Channel, ChunkIndex, Schema
from mcap.well_known import MessageEncoding, SchemaEncoding

from flightlog.channel_map import ChannelMap, SignalSpec, TimeSpec, parse_field_path
from flightlog.readers.cdr_columns import CdrColumns
from flightlog.readers.mcap_format import DATA_END, FOOTER, MAGIC, RECORD_HEAD, Opcode
from flightlog.readers.mcap_inflate import Unreadable, inflate
from flightlog.readers.payload_columns import (
    FieldPath,
    JsonColumns,
    NotFast,
    PayloadColumns,
    ProtobufColumns,
)

_OP_MESSAGE, _OP_CHUNK, _OP_MESSAGE_INDEX = Opcode.MESSAGE, Opcode.CHUNK, Opcode.MESSAGE_INDEX
_CRC_BLOCK = 1 << 20  # bytes read at a time for the data-section CRC
_MESSAGE_HEAD = 31  # opcode 1, length 8, channel 2, sequence 4, log_time 8, publish_time 8
_ORDER_SHIFT = 40  # order key of a message: (chunk number << 40) | offset in the chunk

__all__ = ["NotFast", "read_topics"]


@dataclass
class TopicColumns:
    """Samples of the mapped signals of one topic, in the order the file holds them."""

    topic: str
    specs: list[SignalSpec]
    time_ns: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    values: list[np.ndarray] = field(default_factory=list)


@dataclass
class _ChannelBlocks:
    """Decoded blocks of one mapped channel, one per chunk, joined at the end."""

    topic: str
    decoder: PayloadColumns
    shared: bool = False  # other channels carry the same topic: keep order keys to merge
    order: list[np.ndarray] = field(default_factory=list)
    time_ns: list[np.ndarray] = field(default_factory=list)
    values: list[list[np.ndarray]] = field(default_factory=list)


def read_topics(
    path: Path, mapping: ChannelMap, progress: Callable[[int], None] | None = None
) -> tuple[dict[str, TopicColumns], dict[str, int]]:
    """The mapped topics' samples and every topic's message count, read through the summary.

    Raises
    ------
    NotFast
        When the file needs the library path (see the module docstring). Any other failure
        inside is turned into one too: the library path then reads the file, or reports what
        is wrong with it.
    """
    try:
        return _read_topics(path, mapping, progress)
    except (NotFast, MemoryError):
        raise
    except Exception as exc:
        raise NotFast(f"{type(exc).__name__}: {exc}") from exc


def _read_topics(
    path: Path, mapping: ChannelMap, progress: Callable[[int], None] | None
) -> tuple[dict[str, TopicColumns], dict[str, int]]:
    with path.open("rb") as stream:
        size = stream.seek(0, 2)
        summary = _summary(stream, size)
        _check_data_crc(stream, size)
        channels: dict[int, Channel] = summary.channels
        wanted = {spec.topic for spec in mapping.signals.values()}
        blocks = {
            cid: _ChannelBlocks(ch.topic, _decoder(mapping, ch, summary.schemas))
            for cid, ch in channels.items() if ch.topic in wanted
        }
        for block in blocks.values():
            block.shared = sum(b.topic == block.topic for b in blocks.values()) > 1
        counts: dict[int, int] = {}
        if summary.chunk_indexes:
            chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
            for number, (index, records, offsets) in enumerate(_load_ahead(path, chunks, blocks)):
                _use_chunk(number, records, offsets, blocks, counts)
                if progress:
                    progress(index.chunk_start_offset + index.chunk_length
                             + index.message_index_length)
        else:
            data_end = _summary_start(stream, size)
            stream.seek(len(MAGIC))
            _scan(stream.read(data_end - len(MAGIC)), 0, blocks, counts, top_level=True)
        if progress:
            progress(size)
    _check_counts(summary, channels, counts)
    topic_counts: dict[str, int] = {}
    for cid, n in counts.items():
        if n == 0:
            continue
        if cid not in channels:
            raise NotFast(f"channel {cid} is not in the summary")
        topic = channels[cid].topic
        topic_counts[topic] = topic_counts.get(topic, 0) + n
    return _join_topics(mapping, blocks), topic_counts


def _summary(stream: BinaryIO, size: int) -> Any:
    if size < 2 * len(MAGIC) + FOOTER.size:
        raise NotFast("too short for a footer")
    stream.seek(0)
    if stream.read(len(MAGIC)) != MAGIC:
        raise NotFast("no opening magic")
    stream.seek(size - len(MAGIC))
    if stream.read(len(MAGIC)) != MAGIC:
        raise NotFast("no closing magic: truncated")
    stream.seek(0)
    try:
        summary = SeekingReader(stream).get_summary()
    except Exception as exc:  # any damage to the summary: the library path reports it
        raise NotFast(f"summary not readable: {exc}") from exc
    if summary is None:
        raise NotFast("no summary")
    _check_summary_crc(stream, size)
    for index in summary.chunk_indexes:  # a damaged index would have us read past the file
        if index.chunk_start_offset + index.chunk_length + index.message_index_length > size:
            raise NotFast("chunk index points past the end of the file")
    return summary


def _check_summary_crc(stream: BinaryIO, size: int) -> None:
    """The footer's CRC of the summary (through the footer's own offsets), where it has one."""
    footer_at = size - len(MAGIC) - FOOTER.size
    stream.seek(footer_at)
    _, _, start, _, crc = FOOTER.unpack(stream.read(FOOTER.size))
    if crc == 0:
        return
    covered = start if len(MAGIC) <= start < footer_at else footer_at
    stream.seek(covered)
    if zlib.crc32(stream.read(size - len(MAGIC) - 4 - covered)) != crc:
        raise NotFast("summary CRC does not match")


def _check_data_crc(stream: BinaryIO, size: int) -> None:
    """The data end record's CRC of the data section, where it has one: of every byte before
    that record, the opening magic included, as the mcap writers and the library path compute
    it (:mod:`flightlog.readers.mcap_records`)."""
    data_end = _summary_start(stream, size) - DATA_END.size
    stream.seek(data_end)
    opcode, length, crc = DATA_END.unpack(stream.read(DATA_END.size))
    if opcode != Opcode.DATA_END or length != 4:
        raise NotFast("no data end record before the summary")
    if crc == 0:
        return
    block = memoryview(bytearray(_CRC_BLOCK))
    computed, left = 0, data_end
    stream.seek(0)
    while left:
        read = stream.readinto(block[:min(_CRC_BLOCK, left)])
        if not read:
            raise NotFast("file ends inside the data section")
        computed, left = zlib.crc32(block[:read], computed), left - read
    if computed != crc:
        raise NotFast("data section CRC does not match")


def _summary_start(stream: BinaryIO, size: int) -> int:
    """Offset of the summary section (the end of the data section)."""
    stream.seek(size - len(MAGIC) - FOOTER.size)
    opcode, _, start, _, _ = FOOTER.unpack(stream.read(FOOTER.size))
    if opcode != Opcode.FOOTER or start == 0:
        raise NotFast("no footer")
    return start


def _decoder(mapping: ChannelMap, channel: Channel, schemas: dict[int, Schema]
             ) -> PayloadColumns:
    schema = schemas.get(channel.schema_id) if channel.schema_id else None
    if channel.schema_id and schema is None:
        raise NotFast(f"schema {channel.schema_id} not in the summary")
    paths = [parse_field_path(spec.field or "") for spec in mapping.for_topic(channel.topic)]
    return columns_decoder(channel, schema, paths, mapping.time)


def columns_decoder(channel: Channel, schema: Schema | None, paths: list[FieldPath],
                    time: TimeSpec) -> PayloadColumns:
    """The bulk decoder for a channel, chosen as the library path chooses its decoder factory."""
    encoding = channel.message_encoding
    if encoding == "json":
        return JsonColumns(paths, time)
    if (encoding == MessageEncoding.Protobuf and schema is not None
            and schema.encoding == SchemaEncoding.Protobuf):
        return ProtobufColumns(channel, schema, paths, time)
    if (encoding == MessageEncoding.CDR and schema is not None
            and schema.encoding == SchemaEncoding.ROS2):
        return CdrColumns(schema, paths, time)
    raise NotFast(f"message encoding {encoding!r}")


def _load_ahead(path: Path, chunks: list[ChunkIndex], blocks: dict[int, _ChannelBlocks]
                ) -> Iterator[tuple[ChunkIndex, bytes | None, dict[int, np.ndarray] | None]]:
    """Chunks read and decompressed one ahead, in a thread (zstd and lz4 release the GIL), so
    that decompression overlaps decoding on a second core."""
    with ThreadPoolExecutor(max_workers=1) as pool, path.open("rb") as stream:
        pending: deque[Future] = deque()
        for index in chunks:
            pending.append(pool.submit(_load_chunk, stream, index, blocks))
            if len(pending) > 1:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()


def _load_chunk(stream: BinaryIO, index: ChunkIndex, blocks: dict[int, _ChannelBlocks]
                ) -> tuple[ChunkIndex, bytes | None, dict[int, np.ndarray] | None]:
    """The chunk's records (None when nothing mapped is in it) and its message index."""
    if index.message_index_offsets and not any(c in blocks for c in index.message_index_offsets):
        # nothing mapped here: counted from the message index, never decompressed
        stream.seek(index.chunk_start_offset + index.chunk_length)
        return index, None, _message_index(stream.read(index.message_index_length))
    stream.seek(index.chunk_start_offset)
    raw = stream.read(index.chunk_length + index.message_index_length)
    records = _decompress(raw, index)
    if not index.message_index_offsets:
        return index, records, None
    return index, records, _message_index(memoryview(raw)[index.chunk_length:])


def _use_chunk(number: int, records: bytes | None, offsets: dict[int, np.ndarray] | None,
               blocks: dict[int, _ChannelBlocks], counts: dict[int, int]) -> None:
    if offsets is None:  # a chunk without message indexes: walk its records
        _scan(records or b"", number, blocks, counts, top_level=False)
        return
    for cid, positions in offsets.items():
        counts[cid] = counts.get(cid, 0) + positions.size
        if cid in blocks and records is not None:
            if positions.size > 1 and not (np.diff(positions) > 0).all():
                positions = np.sort(positions)  # written in log-time order, not file order
                if not (np.diff(positions) > 0).all():
                    raise NotFast("message index repeats a message")
            _decode_block(records, number, cid, positions, blocks[cid])


def _decompress(raw: bytes, index: ChunkIndex) -> bytes:
    opcode, length = RECORD_HEAD.unpack_from(raw, 0)
    if opcode != _OP_CHUNK or length + 9 != index.chunk_length:
        raise NotFast("chunk index does not point at a chunk")
    _, _, size, crc, name_length = struct.unpack_from("<QQQII", raw, 9)
    name = bytes(raw[41:41 + name_length]).decode()
    (data_length,) = struct.unpack_from("<Q", raw, 41 + name_length)
    start = 49 + name_length
    if start + data_length != index.chunk_length:
        raise NotFast("chunk data length does not fill the chunk")
    try:  # the library path's bounded inflation: a frame never grows past the declared size
        records = inflate(name, memoryview(raw)[start:start + data_length], size)
    except Unreadable as exc:
        raise NotFast(f"chunk does not inflate as declared: {exc}") from exc
    if crc != 0 and zlib.crc32(records) != crc:
        raise NotFast("chunk CRC does not match")
    return records


def _message_index(raw: bytes | memoryview) -> dict[int, np.ndarray]:
    """Record offsets per channel from the message index records after a chunk."""
    offsets: dict[int, np.ndarray] = {}
    position = 0
    while position < len(raw):
        opcode, record_length = RECORD_HEAD.unpack_from(raw, position)
        if opcode == _OP_MESSAGE_INDEX:
            cid, pairs_length = struct.unpack_from("<HI", raw, position + 9)
            pairs = np.frombuffer(raw, "<u8", pairs_length // 8, position + 15).reshape(-1, 2)
            offsets[cid] = pairs[:, 1].astype(np.int64)
        position += 9 + record_length
    if position != len(raw):
        raise NotFast("message index runs past its length")
    return offsets


def _scan(records: bytes, number: int, blocks: dict[int, _ChannelBlocks],
          counts: dict[int, int], top_level: bool) -> None:
    """Walk records one by one (no message index): messages, and chunks at the top level."""
    found: dict[int, list[int]] = {}
    position, end = 0, len(records)
    chunk_number = number
    while position < end:
        opcode, length = RECORD_HEAD.unpack_from(records, position)
        if opcode == _OP_MESSAGE:
            (cid,) = struct.unpack_from("<H", records, position + 9)
            found.setdefault(cid, []).append(position)
        elif opcode == _OP_CHUNK and top_level:
            raise NotFast("chunks without a chunk index")
        position += 9 + length
    if position != end:
        raise NotFast("records run past the end of the data")
    for cid, positions in found.items():
        counts[cid] = counts.get(cid, 0) + len(positions)
        if cid in blocks:
            _decode_block(records, chunk_number, cid, np.asarray(positions, np.int64),
                          blocks[cid])


def _decode_block(records: bytes, number: int, cid: int, positions: np.ndarray,
                  blocks: _ChannelBlocks) -> None:
    if positions.size == 0:
        return
    buffer = np.frombuffer(records, np.uint8)
    if positions.size and positions[-1] + _MESSAGE_HEAD > buffer.size:
        raise NotFast("message index points past the chunk")
    head = np.lib.stride_tricks.sliding_window_view(buffer, _MESSAGE_HEAD)[positions]
    lengths = head[:, 1:9].copy().view("<u8").ravel().astype(np.int64)
    if (head[:, 0] != _OP_MESSAGE).any() or (head[:, 9:11].copy().view("<u2").ravel() != cid).any():
        raise NotFast("message index does not point at this channel's messages")
    starts = positions + _MESSAGE_HEAD
    sizes = lengths - (_MESSAGE_HEAD - 9)
    if (sizes < 0).any() or (starts + sizes > buffer.size).any():
        raise NotFast("message runs past the chunk")
    values, time_ns = blocks.decoder.decode(records, starts, sizes)
    if time_ns is None:
        stamp = head[:, 15:23] if blocks.decoder.time_source == "log_time" else head[:, 23:31]
        time_ns = stamp.copy().view("<i8").ravel()
    if blocks.shared:
        blocks.order.append((np.int64(number) << _ORDER_SHIFT) | positions)
    blocks.time_ns.append(time_ns)
    blocks.values.append(values)


def _check_counts(summary: Any, channels: dict[int, Channel], counts: dict[int, int]) -> None:
    """Messages outside the indexed chunks would be missed: the statistics must agree."""
    statistics = summary.statistics
    if statistics is None:
        return
    if statistics.message_count != sum(counts.values()) or any(
        statistics.channel_message_counts.get(cid, 0) != counts.get(cid, 0) for cid in channels
    ):
        raise NotFast("message counts of the statistics and the index disagree")


def _join_topics(mapping: ChannelMap, blocks: dict[int, _ChannelBlocks]
                 ) -> dict[str, TopicColumns]:
    """One column per signal; blocks are dropped as they are joined, to bound peak memory."""
    topics = {topic: TopicColumns(topic, mapping.for_topic(topic)) for topic in mapping.topics()}
    for topic, columns in topics.items():
        parts = [b for b in blocks.values() if b.topic == topic and b.time_ns]
        if not parts:
            columns.values = [np.empty(0) for _ in columns.specs]
            continue
        time_ns = np.concatenate([t for b in parts for t in b.time_ns])
        values = []
        for i in range(len(columns.specs)):
            values.append(np.concatenate([v[i] for b in parts for v in b.values]))
            for b in parts:
                for v in b.values:
                    v[i] = None
        if len(parts) > 1:  # several channels on one topic: back to file order
            sort = np.argsort(np.concatenate([o for b in parts for o in b.order]), kind="stable")
            time_ns, values = time_ns[sort], [v[sort] for v in values]
        for b in parts:
            b.time_ns, b.values, b.order = [], [], []
        columns.time_ns, columns.values = time_ns, values
    return topics
