"""Damage done to valid recordings, and what of them is still intact afterwards.

:func:`layout` walks a valid MCAP file written by ``tools.recordings.write_recording`` and notes
where each chunk (or, unchunked, each message record) lies and which messages it holds per channel.
A :class:`Mutation` edits the bytes (truncation, overwrite, bit flip, insertion, deletion, a
declared length made huge) and knows where every original byte went, so :meth:`Mutation.intact`
counts, per channel, the messages that are still readable in principle:

- in a chunked file, those of every chunk that still sits whole at its (shifted) place, and
  still decompresses and passes its CRC (the mcap library's own chunk decoder decides);
- in an unchunked file, those whose record bytes are unchanged.

The readers must recover at least these (all of them: nothing lost), and in a chunked file,
where every chunk is checked by its CRC, exactly these.

Every layout of the corpus is there twice: as the Python mcap writer writes it by default, with
no CRC of the data section, and with one (:func:`with_data_crc`, as the C++ and Go writers and
rosbag2 write it): there every change to the bytes before the summary is detected, even where
the payload still decodes or the bytes are never read.
"""

from __future__ import annotations

import os
import random
import re
import struct
import warnings
import zlib
from collections import Counter
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Chunk, Message
from mcap.stream_reader import breakup_chunk

MAGIC = b"\x89MCAP0\r\n"
_HEAD = struct.Struct("<BQ")
_MESSAGE_HEAD = 31  # opcode 1, length 8, channel 2, sequence 4, log_time 8, publish_time 8


@dataclass(frozen=True)
class Span:
    """One chunk, or one top-level message, of the original file."""

    start: int
    end: int
    chunk: bool
    counts: Counter  # messages per channel id


@dataclass
class Layout:
    data: bytes
    spans: list[Span]
    records: list[tuple[int, int, int]]  # (opcode, start, end) of every top-level record
    topics: dict[int, str] = field(default_factory=dict)  # channel id -> topic
    chunked: bool = False

    def totals(self) -> Counter:
        total: Counter = Counter()
        for span in self.spans:
            total.update(span.counts)
        return total


def layout(data: bytes) -> Layout:
    """Where the chunks and messages of a valid file are."""
    spans, records, topics = [], [], {}
    position = len(MAGIC)
    chunked = False
    while position < len(data) - len(MAGIC):
        opcode, length = _HEAD.unpack_from(data, position)
        end = position + 9 + length
        records.append((opcode, position, end))
        body = ReadDataStream(BytesIO(data[position + 9:end]))
        if opcode == 0x06:
            chunked = True
            counts: Counter = Counter()
            for record in breakup_chunk(Chunk.read(body), validate_crc=True):
                if isinstance(record, Message):
                    counts[record.channel_id] += 1
                elif isinstance(record, Channel):
                    topics[record.id] = record.topic
            spans.append(Span(position, end, True, counts))
        elif opcode == 0x05:
            message = Message.read(body, length)
            spans.append(Span(position, end, False, Counter([message.channel_id])))
        elif opcode == 0x04:
            channel = Channel.read(body)
            topics[channel.id] = channel.topic
        if opcode == 0x02:
            break
        position = end
    return Layout(data, spans, records, topics, chunked)


@dataclass(frozen=True)
class Mutation:
    """An edit of the file: bytes ``[start, stop)`` replaced by ``insert``; ``cut`` truncates."""

    kind: str
    start: int
    stop: int
    insert: bytes = b""
    cut: int | None = None

    def apply(self, data: bytes) -> bytes:
        if self.cut is not None:
            return data[:self.cut]
        return data[:self.start] + self.insert + data[self.stop:]

    def moved(self, start: int, end: int) -> int | None:
        """Where original bytes ``[start, end)`` now begin, or None if the edit touched them."""
        if self.cut is not None:
            return start if end <= self.cut else None
        if end <= self.start:
            return start
        if start >= self.stop:
            return start + len(self.insert) - (self.stop - self.start)
        if len(self.insert) == self.stop - self.start:
            return start  # overwritten in place: judged by content
        return None

    def intact(self, original: Layout, mutated: bytes) -> Counter:
        """Messages per channel id that a reader can still recover."""
        found: Counter = Counter()
        for span in original.spans:
            at = self.moved(span.start, span.end)
            if at is None:
                if span.chunk and self.cut is not None and span.start < self.cut:
                    found.update(_cut_chunk_messages(mutated[span.start:self.cut]))
                continue
            piece = mutated[at:at + span.end - span.start]
            if piece == original.data[span.start:span.end]:
                found.update(span.counts)
            elif span.chunk and _chunk_still_reads(piece, span):
                found.update(span.counts)
        return found

    def describe(self) -> str:
        if self.cut is not None:
            return f"{self.kind} at {self.cut}"
        return f"{self.kind} [{self.start}:{self.stop}] <- {self.insert[:16].hex()}"


def _cut_chunk_messages(prefix: bytes) -> Counter:
    """Messages whose records are whole in what the start of a cut chunk decompresses to."""
    import lz4.frame
    import zstandard

    found: Counter = Counter()
    if len(prefix) < 9 + 40:
        return found
    _, _, size, _, name_length = struct.unpack_from("<QQQII", prefix, 9)
    if name_length > 64 or len(prefix) < 49 + name_length:
        return found
    name = prefix[41:41 + name_length]
    data = prefix[49 + name_length:]
    try:
        if name == b"zstd":
            records = zstandard.ZstdDecompressor().decompressobj().decompress(data)
        elif name == b"lz4":
            records = lz4.frame.LZ4FrameDecompressor().decompress(data)
        elif name == b"":
            records = data
        else:
            return found
    except Exception:  # noqa: BLE001 - nothing decodes
        return found
    records = records[:size]
    position = 0
    while position + 9 <= len(records):
        opcode, length = _HEAD.unpack_from(records, position)
        if position + 9 + length > len(records):
            break
        if opcode == 0x05:
            found[struct.unpack_from("<H", records, position + 9)[0]] += 1
        position += 9 + length
    return found


def _chunk_still_reads(piece: bytes, span: Span) -> bool:
    """A chunk whose bytes changed, but not its own fields, its data or its CRC (a record
    length that is wrong does not matter where the CRC vouches for the data)."""
    opcode, length = _HEAD.unpack_from(piece, 0)
    if opcode != 0x06:
        return False
    try:
        stream = ReadDataStream(BytesIO(piece[9:]))
        chunk = Chunk.read(stream)
        if 9 + stream.count != span.end - span.start or chunk.uncompressed_size > 1 << 24:
            return False
        if 9 + length != span.end - span.start and chunk.uncompressed_crc == 0:
            return False
        name_length = struct.unpack_from("<I", piece, 9 + 28)[0]
        if struct.unpack_from("<Q", piece, 9 + 32 + name_length)[0] != len(chunk.data):
            return False  # the data length field is wrong (a short read hides it)
        if chunk.compression not in ("", "zstd", "lz4"):
            return False
        records = breakup_chunk(chunk, validate_crc=True)
    except Exception:  # noqa: BLE001 - any failure: the chunk is not intact
        return False
    if chunk.compression == "zstd":
        import zstandard

        inflated = zstandard.ZstdDecompressor().decompressobj().decompress(chunk.data)
    elif chunk.compression == "lz4":
        import lz4.frame

        inflated = lz4.frame.decompress(chunk.data)
    else:
        inflated = chunk.data
    if len(inflated) != chunk.uncompressed_size:
        return False
    counts = Counter(r.channel_id for r in records if isinstance(r, Message))
    return counts == span.counts


def with_data_crc(data: bytes) -> bytes:
    """A valid file as a writer with data CRCs writes it (the mcap ``Writer``'s
    ``enable_data_crcs``, the C++ and Go writers): the data end record holds the CRC-32 of every
    byte before it, the opening magic included. Nothing else changes: no other CRC covers it."""
    at = next(start for opcode, start, _ in layout(data).records if opcode == 0x0F)
    return data[:at + 9] + struct.pack("<I", zlib.crc32(data[:at])) + data[at + 13:]


def unguarded_byte(original: Layout, where: str) -> int:
    """A byte that no chunk CRC covers and that the fast path does not read, or reads without
    noticing a change: only the data section CRC tells. ``where``: ``"payload"`` (a digit of
    field ``a`` of the first message of an unchunked json file, which still decodes),
    ``"header"`` (the writer's name in the header record), ``"chunk time"`` (the first chunk's
    message start time) or ``"message index time"`` (a log time in the first message index)."""
    data = original.data
    if where == "payload":
        span = next(s for s in original.spans if not s.chunk)
        payload = span.start + _MESSAGE_HEAD
        return payload + re.search(rb'"a": -?\d', data[payload:span.end]).end() - 1
    if where == "header":
        start = next(s for opcode, s, _ in original.records if opcode == 0x01)
        (profile,) = struct.unpack_from("<I", data, start + 9)
        return start + 9 + 4 + profile + 4
    if where == "chunk time":
        return next(s for s in original.spans if s.chunk).start + 9
    if where == "message index time":
        start = next(s for opcode, s, _ in original.records if opcode == 0x07)
        return start + 9 + 2 + 4  # after the channel id and the array's length
    raise ValueError(f"no unguarded byte {where!r}")


UNGUARDED = ("payload", "header", "chunk time", "message index time")


# -- mutations -----------------------------------------------------------------------------------

KINDS = ("truncate at record", "truncate inside record", "truncate anywhere", "bit flip",
         "byte burst", "zero run", "huge length", "wrong length", "wrong magic", "insert garbage",
         "delete bytes", "chunk data", "crc field", "compression name", "uncompressed size",
         "schema encoding", "message encoding")


def mutate(original: Layout, kind: str, rng: random.Random) -> Mutation:
    """One mutation of ``kind`` at a place chosen by ``rng``."""
    data, size = original.data, len(original.data)
    records = original.records
    if kind == "truncate at record":
        return Mutation(kind, 0, 0, cut=rng.choice([s for _, s, _ in records] + [size - 8]))
    if kind == "truncate inside record":
        _, start, end = rng.choice(records)
        return Mutation(kind, 0, 0, cut=rng.randrange(start + 1, end))
    if kind == "truncate anywhere":
        return Mutation(kind, 0, 0, cut=rng.randrange(0, size))
    if kind == "bit flip":
        at = rng.randrange(size)
        return Mutation(kind, at, at + 1, bytes([data[at] ^ (1 << rng.randrange(8))]))
    if kind == "byte burst":
        at = rng.randrange(size)
        n = min(rng.randint(1, 64), size - at)
        return Mutation(kind, at, at + n, rng.randbytes(n))
    if kind == "zero run":
        at = rng.randrange(size)
        n = min(rng.randint(1, 256), size - at)
        return Mutation(kind, at, at + n, bytes(n))
    if kind in ("huge length", "wrong length"):
        _, start, end = rng.choice(records)
        length = _HEAD.unpack_from(data, start)[1]
        new = (rng.choice([2**64 - 1, 2**63, 2**40, 2**32 + length, size * 2, 2**31])
               if kind == "huge length" else max(0, length + rng.randint(-40, 40)))
        return Mutation(kind, start + 1, start + 9, struct.pack("<Q", new))
    if kind == "wrong magic":
        at = rng.choice([0, size - 8])
        return Mutation(kind, at, at + 8, rng.choice([b"\x89MCAP1\r\n", b"PK\x03\x04\0\0\0\0",
                                                      rng.randbytes(8), bytes(8)]))
    if kind == "insert garbage":
        at = rng.randrange(size)
        return Mutation(kind, at, at, rng.randbytes(rng.randint(1, 300)))
    if kind == "delete bytes":
        at = rng.randrange(size)
        return Mutation(kind, at, min(size, at + rng.randint(1, 300)))
    chunks = [s for s in original.spans if s.chunk] or original.spans
    span = rng.choice(chunks)
    if kind == "chunk data":
        at = rng.randrange(span.start + 9, span.end)
        return Mutation(kind, at, at + 1, bytes([data[at] ^ 0xFF]))
    if span.chunk and kind in ("crc field", "compression name", "uncompressed size"):
        offset = {"uncompressed size": 25, "crc field": 33, "compression name": 41}[kind]
        width = {"uncompressed size": 8, "crc field": 4, "compression name": 2}[kind]
        value = (rng.randbytes(width) if kind != "compression name"
                 else rng.choice([b"zs", b"lz", b"xx", b"\xff\xfe"]))
        return Mutation(kind, span.start + offset, span.start + offset + width, value)
    if kind in ("schema encoding", "message encoding"):
        names = {"schema encoding": [b"protobuf", b"ros2msg", b"jsonschema"],
                 "message encoding": [b"json", b"protobuf", b"cdr"]}[kind]
        for name in names:
            at = data.find(name)
            if at >= 0:
                swap = rng.choice([n for n in names if len(n) == len(name) and n != name]
                                  or [bytes(reversed(name))])
                return Mutation(kind, at, at + len(name), swap)
    at = rng.randrange(size)
    return Mutation("bit flip", at, at + 1, bytes([data[at] ^ 1]))


# -- CSV ---------------------------------------------------------------------------------------

CSV_KINDS = ("binary garbage", "ragged row", "nan inf", "backwards time", "truncate", "bit flip",
             "header garbage", "duplicate header", "not a number", "huge number", "empty lines",
             "bom and crlf", "delete bytes", "constant time")


def csv_text(rows: int = 120) -> str:
    lines = ["time [s],p [deg/s],q [deg/s],ax [m/s^2]"]
    for i in range(rows):
        t = i / 40
        lines.append(f"{t:.3f},{10 * (t % 1):.4f},{-3 + t:.4f},{9.81 - t / 10:.4f}")
    return "\n".join(lines) + "\n"


def mutate_csv(text: str, kind: str, rng: random.Random) -> bytes:
    """One mutation of a valid CSV recording."""
    lines = text.splitlines()
    row = rng.randrange(1, len(lines))
    cells = lines[row].split(",")
    if kind == "binary garbage":
        data = bytearray(text.encode())
        at = rng.randrange(len(data))
        data[at:at + rng.randint(1, 200)] = rng.randbytes(rng.randint(1, 200))
        return bytes(data)
    if kind == "ragged row":
        lines[row] = ",".join(cells[:rng.randint(0, len(cells) - 1)] if rng.random() < 0.5
                              else cells + ["1.0"] * rng.randint(1, 3))
    elif kind == "nan inf":
        for _ in range(rng.randint(1, 20)):
            row = rng.randrange(1, len(lines))
            cells = lines[row].split(",")
            cells[rng.randrange(len(cells))] = rng.choice(["nan", "inf", "-inf", "", "NaN"])
            lines[row] = ",".join(cells)
    elif kind == "backwards time":
        other = rng.randrange(1, len(lines))
        lines[row], lines[other] = lines[other], lines[row]
        if rng.random() < 0.5:
            lines[1:] = lines[:0:-1]
    elif kind == "truncate":
        return text.encode()[:rng.randrange(len(text))]
    elif kind == "bit flip":
        data = bytearray(text.encode())
        data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        return bytes(data)
    elif kind == "header garbage":
        lines[0] = rng.choice(["time [s],p [deg/s,q]", "time [s],p [],q [deg/s],ax [m/s^2]",
                               "\x00\x01\x02", "time [fortnight],p [deg/s],q [deg/s],ax [g]",
                               "time,p,q,ax", ",,,"])
    elif kind == "duplicate header":
        lines[0] = "time [s],time [s],q [deg/s],ax [m/s^2]"
    elif kind == "not a number":
        cells[rng.randrange(len(cells))] = rng.choice(["fast", "1,2", '"x"', "0x10", "--1"])
        lines[row] = ",".join(cells)
    elif kind == "huge number":
        cells[rng.randrange(len(cells))] = rng.choice(["1e308", "-1e308", "1e999", "9" * 400])
        lines[row] = ",".join(cells)
    elif kind == "empty lines":
        lines.insert(row, "")
    elif kind == "bom and crlf":
        return ("\ufeff" + "\r\n".join(lines) + "\r\n").encode()
    elif kind == "delete bytes":
        data = text.encode()
        at = rng.randrange(len(data))
        return data[:at] + data[at + rng.randint(1, 100):]
    elif kind == "constant time":
        lines[1:] = [",".join(["0.0", *line.split(",")[1:]]) for line in lines[1:]]
    return ("\n".join(lines) + "\n").encode()


# -- the corpus and one case -------------------------------------------------------------------

@dataclass
class Corpus:
    """Valid recordings of every MCAP layout, and the CSV, written once into ``folder``."""

    folder: Path
    files: dict[str, Path]
    maps: dict[str, Path]
    layouts: dict[str, Layout]
    csv: str


MCAP_LAYOUTS = (("zstd", True, True), ("lz4", True, False), ("none", True, True),
                ("zstd", False, True), ("zstd", False, False))
DURATION = 0.5  # [s] 175 messages: 25 on /ahrs/attitude, 50 on /ahrs/rates, 100 on /imu/accel


def corpus(folder: Path) -> Corpus:
    """Every layout in every encoding, each also with a data CRC (named ``...-datacrc``)."""
    from tools.recordings import write_recording

    files, maps, layouts = {}, {}, {}
    for encoding in ("json", "protobuf", "ros2"):
        for compression, chunked, summary in MCAP_LAYOUTS:
            name = (f"{encoding}-{compression + '-chunked' if chunked else 'unchunked'}-"
                    f"{'summary' if summary else 'nosummary'}")
            path = folder / f"{name}.mcap"
            mapping = write_recording(path, encoding, compression, chunked, summary, DURATION)
            twin = path.with_name(f"{name}-datacrc.mcap")
            twin.write_bytes(with_data_crc(path.read_bytes()))
            for key, file in ((name, path), (f"{name}-datacrc", twin)):
                files[key], maps[key], layouts[key] = file, mapping, layout(file.read_bytes())
    return Corpus(folder, files, maps, layouts, csv_text())


ACCEPTED = ("table", "error")


@dataclass
class Outcome:
    """What one mutated file gave: ``table``, ``error`` (a FlightLogError, one line naming the
    file), or a failure: ``other`` (another exception), ``bad message``, ``count``."""

    kind: str
    what: str
    detail: str = ""
    recovered: int | None = None
    intact: int | None = None
    countable: bool = False  # the reader's messages_lost were all known
    reported: bool = True  # damage to the bytes shows in the losses or warnings
    # where countable: recovered + reported lost == what the file held
    loss_report_exact: bool = True


def _case_path(corpus_: Corpus, suffix: str) -> Path:
    return corpus_.folder / f"case-{os.getpid()}{suffix}"


def _read(path: Path, mapping: Path | None) -> tuple[Any, list[str], Outcome | None]:
    from flightlog import FlightLogError, read_flight

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            table = read_flight(path, mapping)
        except FlightLogError as exc:
            message = str(exc)
            if "\n" in message or str(path) not in message:
                return None, [], Outcome("bad message", "", message)
            return None, [], Outcome("error", type(exc).__name__, message)
        except Exception as exc:  # noqa: BLE001 - exactly what the fuzzing looks for
            import traceback

            return None, [], Outcome("other", type(exc).__name__,
                                     "".join(traceback.format_exception(exc)[-3:]))
    return table, [str(w.message) for w in caught], None


def check_mcap_case(corpus_: Corpus, name: str, kind: str, seed: int,
                    cut: int | None = None) -> Outcome:
    """Mutate one corpus file, read it, and judge the result."""
    from flightlog import ingest_report

    original = corpus_.layouts[name]
    mutation = (Mutation(kind, 0, 0, cut=cut) if cut is not None
                else mutate(original, kind, random.Random(seed)))
    data = mutation.apply(original.data)
    path = _case_path(corpus_, ".mcap")
    path.write_bytes(data)
    table, messages, failed = _read(path, corpus_.maps[name])
    what = f"{name}: {mutation.describe()}"
    if failed is not None:
        failed.what = f"{what}: {failed.what}"
        return failed
    report = ingest_report(table)
    topic_ids = {topic: cid for cid, topic in original.topics.items()}
    recovered = {topic_ids[t]: v["records"] for t, v in report.inventory.items() if t in topic_ids}
    countable = bool(report.losses) and "nosummary" not in name
    lost: dict[int, int] = {}
    undecoded = 0  # records read that gave no sample: a damaged record can look like a message
    for loss in report.losses:
        if loss["messages_lost"] is None:
            countable = False
            continue
        for key, n in loss["messages_lost"].items():
            cid = int(key.split()[1]) if key.startswith("channel ") else topic_ids.get(key)
            if loss["what"] == "undeclared channel":
                recovered[cid] = recovered.get(cid, 0) + n
            elif loss["what"] in ("undecodable messages", "implausible time stamps"):
                undecoded += n
            else:
                lost[cid] = lost.get(cid, 0) + n
    intact = mutation.intact(original, data)
    totals = original.totals()
    outcome = Outcome("table", what, recovered=sum(recovered.values()),
                      intact=sum(intact.values()), countable=countable,
                      reported=data == original.data or bool(report.losses or messages))
    # every chunk has its CRC: what is intact is exactly what is read; but the records of an
    # uncompressed chunk whose framing broke are read one by one where nothing (no summary, no
    # chunk read before) tells them from top-level records, as in an unchunked file
    exact = original.chunked and "-none-" not in name
    for cid, total in totals.items():
        got = recovered.get(cid, 0)
        if got < intact[cid] or (exact and got != intact[cid]):
            outcome.kind, outcome.detail = "count", (
                f"channel {cid}: recovered {got}, intact {intact[cid]} of {total}")
        if exact and countable and got + lost.get(cid, 0) != total:
            outcome.loss_report_exact, outcome.detail = False, (
                f"channel {cid}: recovered {got} + reported lost {lost.get(cid, 0)} "
                f"!= {total} in the file")
    # without CRCs a damaged channel id moves a message to another channel: totals only
    got, dropped = sum(recovered.values()), sum(lost.values())
    unattributed = got - sum(recovered.get(cid, 0) for cid in totals)
    if countable and not exact and sum(totals.values()) not in (got + dropped,
                                                                 got + dropped - unattributed):
        outcome.loss_report_exact, outcome.detail = False, (
            f"recovered {got} + reported lost {dropped} != {sum(totals.values())} in the file")
    if got - undecoded > sum(totals.values()):
        outcome.kind, outcome.detail = "count", (
            f"{got - undecoded} messages recovered and decoded, more than the "
            f"{sum(totals.values())} the file holds")
    return outcome


def check_csv_case(corpus_: Corpus, kind: str, seed: int) -> Outcome:
    """Mutate the CSV recording, read it, and judge the result."""
    data = mutate_csv(corpus_.csv, kind, random.Random(seed))
    path = _case_path(corpus_, ".csv")
    path.write_bytes(data)
    table, _, failed = _read(path, None)
    if failed is not None:
        failed.what = f"csv: {kind} ({seed}): {failed.what}"
        return failed
    return Outcome("table", f"csv: {kind} ({seed})")
