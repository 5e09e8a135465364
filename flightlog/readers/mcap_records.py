"""MCAP records front to back, past damage: skip what is broken, resynchronise, go on.

Why not :class:`mcap.reader.NonSeekingReader` alone: it stops at the first record it cannot read,
so one bad chunk in the middle of a flight would lose every chunk after it. Here the framing
(opcode, length) is walked by hand and each record's content is still parsed by the mcap
library's record classes. A record whose content does not fill its declared length exactly, a
chunk that does not decompress or fails its CRC, a length that runs past the file: the record is
skipped and reported as a :class:`Damage`. Where the framing itself is lost, the walk
resynchronises on the next offset that holds a record that parses and is followed by two more
record headers that fit the file (a chunk whose CRC passes needs no such chain).

What decides:

- A chunk's CRC outranks its record length: a chunk whose own fields fit and whose data passes
  its CRC is read even where the length in front of it is wrong.
- A record without a CRC (message index, schema, an unchunked message) is believed when the next
  record header fits the file; where it does not, and an intact record turns up inside the
  declared extent, the length was wrong and the record is dropped.
- In a chunked file no message stands outside a chunk: the records inside an uncompressed chunk
  look exactly like top-level ones, and taking them would bypass the chunk's CRC.
- A chunk the end of the file cuts (a logger that died while writing it) gives the messages its
  data decompresses to up to the cut; no CRC can vouch for those, and the damage says so.
- The summary (channels, schemas, statistics) is used only where its CRC passes: it names the
  channels of messages whose own channel record is damaged and counts what was lost.

Allocation is bounded: no record may be longer than the file or ``record_size_limit``, and a chunk
is inflated to at most its declared size (:mod:`flightlog.readers.mcap_inflate`).
"""

from __future__ import annotations

import re
import struct
import zlib
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from io import BytesIO
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Message,
    MessageIndex,
    Schema,
    Statistics,
)

from flightlog.readers.mcap_format import FOOTER, MAGIC
from flightlog.readers.mcap_format import RECORD_HEAD as _HEAD
from flightlog.readers.mcap_inflate import (
    RECORD_SIZE_LIMIT,
    Unreadable,
    inflate,
    inflate_prefix,
)

_MESSAGE = struct.Struct("<HIQQ")  # channel, sequence, log_time, publish_time
_MESSAGE_FIXED = _MESSAGE.size
# a record header: an opcode of the specification, and a length below 2**40
_CANDIDATE = re.compile(rb"[\x01-\x0f][\x00-\xff]{5}\x00\x00\x00", re.DOTALL)
_SKIPPED = (Opcode.ATTACHMENT, Opcode.ATTACHMENT_INDEX, Opcode.METADATA, Opcode.METADATA_INDEX,
            Opcode.SUMMARY_OFFSET)
_PARSERS: dict[int, type[McapRecord]] = {
    Opcode.HEADER: Header, Opcode.FOOTER: Footer, Opcode.SCHEMA: Schema,
    Opcode.CHANNEL: Channel, Opcode.MESSAGE_INDEX: MessageIndex,
    Opcode.CHUNK_INDEX: ChunkIndex, Opcode.STATISTICS: Statistics, Opcode.DATA_END: DataEnd,
}


@dataclass
class Damage:
    """One stretch of the file that could not be read (or, from the data-section CRC, the
    whole data section read but altered somewhere)."""

    what: str  # "truncated", "damaged chunk", "damaged records"
    detail: str
    byte_from: int
    byte_to: int
    before_ns: int | None = None  # log time of the last message read before the damage
    after_ns: int | None = None  # and of the first one after it
    start_ns: int | None = None  # the damaged chunk's own message time span, when it has one
    end_ns: int | None = None
    # log times of the lost messages per channel, from the message indexes after a chunk
    lost: dict[int, list[int]] | None = None
    complete: bool = True  # False: some of those message indexes may be lost as well


def parse(opcode: int, body: bytes | memoryview) -> McapRecord:
    """The record of ``opcode`` whose content is ``body``, filling it exactly."""
    if opcode == Opcode.MESSAGE:  # the commonest record, read as Message.read reads it
        if len(body) < _MESSAGE_FIXED:
            raise Unreadable(f"message record of {len(body)} bytes")
        channel_id, sequence, log_time, publish_time = _MESSAGE.unpack_from(body, 0)
        return Message(channel_id=channel_id, sequence=sequence, log_time=log_time,
                       publish_time=publish_time, data=bytes(body[_MESSAGE_FIXED:]))
    stream = ReadDataStream(BytesIO(body))
    try:
        if opcode == Opcode.CHUNK:
            record = Chunk.read(stream)
        else:
            record = _PARSERS[opcode].read(stream)
    except Unreadable:
        raise
    except Exception as exc:  # EndOfFile, struct.error, UnicodeDecodeError: content is damaged
        raise Unreadable(f"{Opcode(opcode).name.lower()} record does not parse") from exc
    if stream.count != len(body):
        raise Unreadable(f"{Opcode(opcode).name.lower()} record does not fill its length")
    return record


def _stretch(position: int, found: int, unverified: int | None) -> tuple[int, int]:
    """The bytes lost between a damaged record at ``position`` and the intact one ``found``;
    found before it, the record before (at ``unverified``) is the one that ran over."""
    if found < position and unverified is not None:
        return unverified, found
    return position, found


class RecordWalker:
    """Schemas, channels and messages of an MCAP file, in file order, past any damage.

    Parameters
    ----------
    data : bytes-like
        The whole file (a memory map does).
    record_size_limit : int
        No record longer than this is loaded. [bytes]
    """

    def __init__(self, data: Any, record_size_limit: int = RECORD_SIZE_LIMIT):
        self._data = data
        self._size = len(data)
        self._limit = record_size_limit
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.statistics: Statistics | None = None  # from an intact summary only
        self.damages: list[Damage] = []
        self.records: Counter[int] = Counter()  # messages read per channel id
        self.undeclared: dict[int, list[int]] = {}  # log times of messages on unknown channels
        self.opening_magic_damaged = False
        self.position = 0  # where the walk is: for progress reports [bytes]
        self._last_ns: int | None = None
        self._awaiting: list[Damage] = []  # damages still without the first message after them
        self._summary_damage: tuple[int, int] | None = None
        self._chunked = False  # messages are in chunks: none belongs outside them
        self._read_summary()

    # -- the walk ---------------------------------------------------------------------------

    def messages(self) -> Iterator[tuple[Schema | None, Channel, Message]]:
        """Every readable message with its channel and schema; damage goes to :attr:`damages`."""
        position = len(MAGIC)
        if bytes(self._data[:len(MAGIC)]) != MAGIC:
            self.opening_magic_damaged = True
        pending_index: Damage | None = None  # a lost chunk: its message indexes follow it
        # the last record whose length no CRC confirms: where a damaged record turns up, that
        # one may have run over the start of an intact one, so the search starts after it
        unverified: int | None = None
        while position < self._size:
            self.position = position
            if position + 9 > self._size:
                self._damage("truncated", f"file ends inside a record header at byte {position}",
                             position, self._size)
                break
            opcode, length = _HEAD.unpack_from(self._data, position)
            end = position + 9 + length
            own_framing = False  # a chunk whose own fields fit: its CRC decides, not its length
            if end > self._size and opcode == Opcode.CHUNK:
                if (yield from self._cut_chunk(position)):
                    break
                own_framing = self._chunk_fits(position)
            if (end > self._size or length > self._limit) and not own_framing:
                if pending_index is not None:
                    pending_index.complete = False
                found = self._resync_after(position, unverified)
                if found is None:
                    self._damage("truncated", f"record at byte {position} (opcode {opcode:#04x}) "
                                 f"declares {length} bytes, {self._size - position - 9} are left",
                                 position, self._size)
                    break
                self._damage("damaged records", f"record at byte {position} declares {length} "
                             "bytes", *_stretch(position, found, unverified))
                position, pending_index, unverified = found, None, None
                continue
            if opcode != Opcode.MESSAGE_INDEX:
                pending_index = None
            try:
                if opcode == Opcode.CHUNK:
                    pending_index, end = yield from self._chunk(position, end)
                elif opcode == Opcode.MESSAGE:
                    yield from self._top_level_message(position, end)
                elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                    record = parse(opcode, self._data[position + 9:end])
                    self._check_next(position, end)
                    self._declare(record)
                elif opcode == Opcode.MESSAGE_INDEX:
                    index = parse(opcode, self._data[position + 9:end])
                    self._check_next(position, end)
                    if pending_index is not None:
                        times = [t for t, _ in index.records]
                        pending_index.lost = pending_index.lost or {}
                        pending_index.lost.setdefault(index.channel_id, []).extend(times)
                elif opcode == Opcode.DATA_END:
                    record = parse(opcode, self._data[position + 9:end])
                    self._check_next(position, end)
                    if not self.damages and record.data_section_crc != 0:
                        computed = zlib.crc32(self._data[:position])
                        if computed != record.data_section_crc:
                            # every record parsed, so nothing is unread and no time span
                            # is known: the altered bytes are somewhere before this record
                            self.damages.append(Damage(
                                "damaged records",
                                f"data section CRC does not match: some of bytes 0-{position} "
                                "were altered after writing; every record was read, which "
                                "ones hold wrong values is not known", 0, 0))
                elif opcode in _PARSERS:
                    record = parse(opcode, self._data[position + 9:end])
                    if not isinstance(record, Footer):
                        self._check_next(position, end)
                    else:
                        self._finish(end)
                        break
                elif opcode in _SKIPPED or opcode >= 0x80:  # attachments, metadata, custom
                    self._check_next(position, end)
                else:
                    raise Unreadable(f"opcode {opcode:#04x} is no MCAP record")
            except Unreadable as exc:
                if pending_index is not None:
                    pending_index.complete = False
                found = self._resync_after(position, unverified)
                self._damage("damaged records" if found is not None else "truncated",
                             f"record at byte {position}: {exc}",
                             *_stretch(position, self._size if found is None else found,
                                       unverified))
                if found is None:
                    break
                position, pending_index, unverified = found, None, None
                continue
            verified = opcode == Opcode.CHUNK and pending_index is None
            unverified = None if verified else position
            position = end
        else:
            self._damage("truncated", f"file ends at byte {self._size} without a footer "
                         "(the writer did not finish)", self._size, self._size)

    def _finish(self, end: int) -> None:
        """At the footer: what of the summary and the closing magic is damaged."""
        if self._summary_damage is not None and not self.damages:
            self._damage("damaged records", "summary section CRC does not match: the summary "
                         "is not used", *self._summary_damage)
        if bytes(self._data[end:end + len(MAGIC)]) != MAGIC:
            self._damage("truncated", "the closing magic after the footer is missing or "
                         "damaged", end, self._size)

    def _chunk(self, position: int, end: int) -> Iterator[tuple[Any, Channel, Message]]:
        """The chunk's messages; returns the damage if the chunk is lost (else None), and where
        the next record starts."""
        chunk, content_end = self._chunk_at(position)  # Unreadable: framing lost
        self._chunked = True
        if content_end != end:
            # the record length disagrees with the chunk's own: a CRC that passes settles it
            if chunk.uncompressed_crc == 0:
                raise Unreadable(f"chunk length {end - position - 9} disagrees with its data")
            records = self._inflate_checked(chunk)
            damage = self._damage("damaged records", f"chunk at byte {position}: its record "
                                  f"length {end - position - 9} is wrong; its data (CRC passes) "
                                  "is read", position, content_end)
            damage.lost = {}
            yield from self._chunk_records(records, position, content_end)
            return None, content_end
        try:
            records = self._inflate_checked(chunk)
        except Unreadable as exc:
            declared = end
            if not self._header_fits(end, truncated_ok=True):  # bytes lost inside: no length
                found = self._resync(position + 1)  # of this chunk's is to be trusted
                if found is not None and found < end:
                    end = found
            damage = self._damage("damaged chunk", f"chunk at byte {position}: {exc}",
                                  position, end)
            damage.complete = end == declared  # else the framing broke: indexes may be lost
            damage.start_ns, damage.end_ns = chunk.message_start_time, chunk.message_end_time
            return damage, end
        yield from self._chunk_records(records, position, end)
        return None, end

    def _cut_chunk(self, position: int) -> Iterator[tuple[Any, Channel, Message]]:
        """The messages at the start of a chunk the end of the file cuts (a logger that died
        while writing it): what its data decompresses to up to the cut, record by record. No
        CRC can vouch for them; the damage says so. Returns False if this is no cut chunk."""
        try:
            chunk, content_end = self._chunk_at(position, cut=True)
        except Unreadable:
            return False
        if content_end <= self._size or chunk.compression not in ("", "zstd", "lz4"):
            return False
        self._chunked = True
        records = inflate_prefix(chunk.compression, chunk.data, chunk.uncompressed_size,
                                  self._limit)
        before = sum(self.records.values())
        yield from self._chunk_records(records, position, self._size, cut=True)
        read = sum(self.records.values()) - before
        damage = self._damage("truncated", f"the file ends inside the chunk at byte {position} "
                              f"({self._size - position} of {content_end - position} bytes); "
                              f"{read} messages read from its start, unchecked (its CRC covers "
                              "the whole chunk)", self._size, self._size)
        damage.start_ns, damage.end_ns = chunk.message_start_time, chunk.message_end_time
        return True

    def _chunk_records(self, records: bytes, position: int, end: int, cut: bool = False
                       ) -> Iterator[tuple[Any, Channel, Message]]:
        inner, inner_end = 0, len(records)
        while inner < inner_end:
            if inner + 9 > inner_end:
                break
            opcode, length = _HEAD.unpack_from(records, inner)
            stop = inner + 9 + length
            if stop > inner_end:
                break
            try:
                if opcode == Opcode.MESSAGE:
                    yield from self._message(parse(opcode, records[inner + 9:stop]))
                elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                    self._declare(parse(opcode, records[inner + 9:stop]))
            except Unreadable:
                break
            inner = stop
        if inner != inner_end and not cut:  # only with a CRC of 0 (not computed) can this happen
            self._damage("damaged chunk", f"chunk at byte {position}: records inside run past "
                         f"its data at offset {inner}", position, end)

    def _chunk_fits(self, position: int) -> bool:
        try:
            self._chunk_at(position)
        except Unreadable:
            return False
        return True

    def _chunk_at(self, position: int, cut: bool = False) -> tuple[Chunk, int]:
        """The chunk record at ``position`` by its own fields (as :meth:`Chunk.read` reads
        them), and where its data ends; with ``cut``, data the file's end cuts is kept short."""
        base = position + 9
        if base + 32 > self._size:
            raise Unreadable("chunk header cut")
        start_ns, end_ns, size, crc, name_length = struct.unpack_from("<QQQII", self._data, base)
        if name_length > 64 or base + 40 + name_length > self._size:
            raise Unreadable(f"chunk compression name of {name_length} bytes")
        try:
            name = bytes(self._data[base + 32:base + 32 + name_length]).decode()
        except UnicodeDecodeError as exc:
            raise Unreadable("chunk compression name is not text") from exc
        (data_length,) = struct.unpack_from("<Q", self._data, base + 32 + name_length)
        data_start = base + 40 + name_length
        data_end = data_start + data_length
        if data_end > self._size and not cut or data_length > self._limit:
            raise Unreadable(f"chunk data of {data_length} bytes runs past the file")
        data = bytes(self._data[data_start:min(data_end, self._size)])
        return Chunk(compression=name, data=data, message_start_time=start_ns,
                     message_end_time=end_ns, uncompressed_crc=crc,
                     uncompressed_size=size), data_end

    def _inflate_checked(self, chunk: Chunk) -> bytes:
        records = inflate(chunk.compression, chunk.data, chunk.uncompressed_size, self._limit)
        if chunk.uncompressed_crc != 0:
            crc = zlib.crc32(records)
            if crc != chunk.uncompressed_crc:
                raise Unreadable(f"CRC {crc:#010x} does not match {chunk.uncompressed_crc:#010x}")
        return records

    def _top_level_message(self, position: int, end: int
                           ) -> Iterator[tuple[Any, Channel, Message]]:
        if self._chunked:
            raise Unreadable("a message record outside the chunks of a chunked file (the "
                             "records of a damaged uncompressed chunk look just like that)")
        message = parse(Opcode.MESSAGE, self._data[position + 9:end])
        self._check_next(position, end)
        yield from self._message(message)

    def _check_next(self, position: int, end: int) -> None:
        """A record without a CRC of its own: that its length is right shows in the next header.
        Where that does not fit, either this length is wrong or the next header is damaged; a
        record found inside this one's declared extent means the length is the wrong one."""
        if not self._header_fits(end, truncated_ok=True):
            found = self._resync(position + 1)
            if found is not None and found < end:
                raise Unreadable(f"length {end - position - 9} runs over the next record")

    def _message(self, message: Message) -> Iterator[tuple[Any, Channel, Message]]:
        channel = self.channels.get(message.channel_id)
        self.records[message.channel_id] += 1
        if channel is None:
            self.undeclared.setdefault(message.channel_id, []).append(message.log_time)
            return
        self._last_ns = message.log_time
        for damage in self._awaiting:
            damage.after_ns = message.log_time
        self._awaiting.clear()
        yield self.schemas.get(channel.schema_id), channel, message

    def _declare(self, record: McapRecord) -> None:
        if isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            self.channels[record.id] = record

    def _damage(self, what: str, detail: str, start: int, stop: int) -> Damage:
        if self.damages and self.damages[-1].byte_to == start and what != "damaged chunk" \
                and self.damages[-1].what != "damaged chunk":
            damage = self.damages[-1]  # one stretch of broken framing, however it was entered
            damage.byte_to, damage.what = stop, what if what == "truncated" else damage.what
            return damage
        damage = Damage(what, detail, start, stop, before_ns=self._last_ns)
        self.damages.append(damage)
        self._awaiting.append(damage)
        return damage

    # -- resynchronisation ------------------------------------------------------------------

    def _resync_after(self, position: int, unverified: int | None) -> int | None:
        """The next intact record after the damaged one at ``position``: found from just after
        the last record no CRC vouches for, it may start before ``position``."""
        if unverified is not None:
            found = self._resync(unverified + 1)
            if found is not None and found != position:
                return found
        return self._resync(position + 1)

    def _resync(self, start: int) -> int | None:
        """The first offset from ``start`` that holds a record which checks out, or None."""
        position = start
        while True:
            match = _CANDIDATE.search(self._data, position)
            if match is None:
                return None
            candidate = match.start()
            if self._valid_at(candidate):
                return candidate
            position = candidate + 1

    def _valid_at(self, position: int) -> bool:
        opcode, length = _HEAD.unpack_from(self._data, position)
        end = position + 9 + length
        if end > self._size or length > self._limit:
            return False
        if opcode not in _PARSERS and opcode not in (Opcode.MESSAGE, Opcode.CHUNK):
            return False
        try:
            if opcode == Opcode.CHUNK:
                record, content_end = self._chunk_at(position)
                self._inflate_checked(record)
                if record.uncompressed_crc != 0:
                    return True  # a CRC that passes is proof enough
                if content_end != end:
                    return False
            else:
                record = parse(opcode, self._data[position + 9:end])
            if isinstance(record, Message) and (self._chunked
                                                or record.channel_id not in self.channels):
                return False
        except Unreadable:
            return False
        return self._chain_fits(end, 2)

    def _chain_fits(self, position: int, steps: int) -> bool:
        for _ in range(steps):
            if position == self._size or (position == self._size - len(MAGIC)
                                          and bytes(self._data[position:]) == MAGIC):
                return True
            if not self._header_fits(position, truncated_ok=False):
                return False
            position += 9 + _HEAD.unpack_from(self._data, position)[1]
        return True

    def _header_fits(self, position: int, truncated_ok: bool) -> bool:
        """A record header of a known opcode at ``position`` whose length fits the file (or the
        end of the file; or, with ``truncated_ok``, a header the end of the file cuts)."""
        if position == self._size or (position == self._size - len(MAGIC)
                                      and bytes(self._data[position:]) == MAGIC):
            return True
        if position + 9 > self._size:
            return truncated_ok
        opcode, length = _HEAD.unpack_from(self._data, position)
        if not Opcode.HEADER <= opcode <= Opcode.DATA_END and opcode < 0x80:  # 0x80+: custom
            return False
        return position + 9 + length <= self._size

    # -- the summary ------------------------------------------------------------------------

    def _read_summary(self) -> None:
        """Schemas, channels and statistics from the summary, when the footer leads to one: they
        name the channels of messages whose own channel record is damaged, and count what was
        lost. A summary whose CRC fails, or that does not parse to the footer, is not used."""
        footer_at = self._size - len(MAGIC) - FOOTER.size
        if footer_at < len(MAGIC) or bytes(self._data[-len(MAGIC):]) != MAGIC:
            return
        opcode, length = _HEAD.unpack_from(self._data, footer_at)
        if opcode != Opcode.FOOTER or length != FOOTER.size - _HEAD.size:
            return
        try:
            footer = parse(opcode, self._data[footer_at + _HEAD.size:footer_at + FOOTER.size])
        except Unreadable:
            return
        position = footer.summary_start
        covered = position if 0 < position < footer_at else footer_at
        if footer.summary_crc != 0 and footer.summary_crc != zlib.crc32(
                self._data[covered:footer_at + 25]):  # the summary through the footer's offsets
            self._summary_damage = (covered, footer_at + FOOTER.size)
            return
        if not len(MAGIC) <= position < footer_at:
            return
        schemas, channels, statistics, chunked = {}, {}, None, False
        while position < footer_at:
            opcode, length = _HEAD.unpack_from(self._data, position)
            end = position + 9 + length
            if end > footer_at:
                return
            if opcode in _PARSERS:
                try:
                    record = parse(opcode, self._data[position + 9:end])
                except Unreadable:
                    return
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Statistics):
                    statistics = record
                elif isinstance(record, ChunkIndex):
                    chunked = True
            position = end
        if position == footer_at:
            self.schemas.update(schemas)
            self.channels.update(channels)
            self.statistics = statistics
            self._chunked = chunked or bool(statistics and statistics.chunk_count)
