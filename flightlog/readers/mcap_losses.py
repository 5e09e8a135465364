"""What a damaged MCAP recording lost: the ``losses`` entries of the ingest report.

Each stretch the record walk (:mod:`flightlog.readers.mcap_records`) could not read becomes one
entry; messages that were read but do not decode, and messages on channels no record declares,
one entry each. An entry holds:

``what``, ``detail``
    ``"truncated"``, ``"damaged chunk"``, ``"damaged records"``, ``"undecodable messages"``,
    ``"undeclared channel"``, ``"implausible time stamps"`` or ``"messages lost"``; and what
    exactly was found.
``byte_from``, ``byte_to``, ``bytes_unread``, ``bytes_total``
    The stretch of the file and the file's size. [bytes]
``messages_lost``
    Messages lost per topic where that can be counted (the message indexes after a lost chunk,
    or the summary's statistics); ``None`` where it cannot (a truncated file has no summary).
``t_from``, ``t_to``
    Log-time span of the loss, in seconds from the recording's first mapped sample (the flight
    table's ``time`` when the map takes ``log_time``); with ``log_time_from_ns`` and
    ``log_time_to_ns`` absolute. Where the lost messages' own times are not known these are the
    times of the last message read before and the first one after; ``None`` at either end of
    the file.
``messages_recovered``
    Messages read from the whole file.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

from flightlog.readers.mcap_records import Damage, RecordWalker

_NS = 1_000_000_000


def losses(path: Path, size: int, walker: RecordWalker, undecodable: dict[str, list[int]],
           first_error: dict[str, str], counts: dict[str, int], start_ns: int
           ) -> list[dict[str, Any]]:
    """The ``losses`` entries of one read (see the module docstring)."""
    recovered = sum(counts.values())
    topic = {cid: channel.topic for cid, channel in walker.channels.items()}

    def name(cid: int) -> str:
        return topic.get(cid, f"channel {cid}")

    def entry(what: str, detail: str, start: int, stop: int, lost: dict[str, int] | None,
              t_from: int | None, t_to: int | None) -> dict[str, Any]:
        return {
            "what": what, "detail": detail, "byte_from": start, "byte_to": stop,
            "bytes_unread": stop - start, "bytes_total": size, "messages_lost": lost,
            "t_from": _relative(t_from, start_ns), "t_to": _relative(t_to, start_ns),
            "log_time_from_ns": t_from, "log_time_to_ns": t_to,
            "messages_recovered": recovered,
        }

    entries, uncounted = [], []
    for damage in walker.damages:
        lost, detail = None, damage.detail
        if damage.lost is not None:
            lost = dict(Counter({name(c): len(t) for c, t in damage.lost.items()}))
            if not damage.complete:  # a lower bound only
                detail += "; at least " + ", ".join(f"{n} on {t}" for t, n in lost.items())
                lost = None
        t_from, t_to = _span(damage)
        entries.append(entry(damage.what, detail, damage.byte_from, damage.byte_to, lost,
                             t_from, t_to))
        if lost is None:
            uncounted.append(entries[-1])
    for cid, times in sorted(walker.undeclared.items()):
        entries.append(entry("undeclared channel", f"{len(times)} messages on channel {cid}, "
                             "which no channel record declares (damaged or missing)", 0, 0,
                             {f"channel {cid}": len(times)}, min(times), max(times)))
    for name_, times in sorted(undecodable.items()):
        entries.append(entry("undecodable messages", f"{len(times)} messages on {name_} do not "
                             f"decode, or lack a mapped field, in a damaged file (first: "
                             f"{first_error[name_]})", 0, 0, {name_: len(times)},
                             min(times), max(times)))
    _count_from_statistics(walker, entries, uncounted, name)
    return entries


def implausible_times(dropped: dict[str, Any], start_ns: int, recovered: int, size: int
                      ) -> list[dict[str, Any]]:
    """Entries for samples dropped because their stamps lie far from both neighbours."""
    entries = []
    for topic, stamps in sorted(dropped.items()):
        first, last = int(min(stamps)), int(max(stamps))
        entries.append({
            "what": "implausible time stamps",
            "detail": f"{len(stamps)} messages on {topic} stamped far from both neighbours "
                      "(a damaged stamp), dropped",
            "byte_from": 0, "byte_to": 0, "bytes_unread": 0, "bytes_total": size,
            "messages_lost": {topic: len(stamps)},
            "t_from": _relative(first, start_ns), "t_to": _relative(last, start_ns),
            "log_time_from_ns": first, "log_time_to_ns": last, "messages_recovered": recovered,
        })
    return entries


def _span(damage: Damage) -> tuple[int | None, int | None]:
    times = [t for ts in (damage.lost or {}).values() for t in ts] if damage.complete else []
    if times:
        return min(times), max(times)
    inside = [t for t in (damage.before_ns, damage.after_ns) if t is not None]
    if damage.start_ns is not None and damage.end_ns is not None and \
            damage.start_ns <= damage.end_ns and all(
            (damage.before_ns is None or damage.before_ns <= damage.start_ns)
            and (damage.after_ns is None or damage.end_ns <= damage.after_ns) for _ in inside):
        return damage.start_ns, damage.end_ns  # the chunk's own span, where it fits around it
    return damage.before_ns, damage.after_ns


def _count_from_statistics(walker: RecordWalker, entries: list[dict[str, Any]],
                           uncounted: list[dict[str, Any]], name: Any) -> None:
    """With the summary's statistics, what the walk did not read is known in total. What the
    message indexes of lost chunks do not account for goes to the one stretch without a count,
    or else to an entry of its own."""
    statistics = walker.statistics
    damaged = [e for e in entries if e["what"] not in ("undecodable messages",
                                                       "undeclared channel")]
    if statistics is None or not damaged:
        return
    counted: Counter[str] = Counter()
    for item in damaged:
        counted.update(item["messages_lost"] or {})
    missing: Counter[str] = Counter()
    for cid, total in statistics.channel_message_counts.items():
        missing[name(cid)] += max(total - walker.records[cid], 0)
    remainder = {t: n - counted[t] for t, n in sorted(missing.items()) if n - counted[t] > 0}
    if len(uncounted) == 1 or not remainder:
        for item in uncounted:
            item["messages_lost"] = dict(remainder)
            remainder = {}
    if remainder:
        first, last = (uncounted or damaged)[0], (uncounted or damaged)[-1]
        entries.append(dict(
            first, what="messages lost", detail="not accounted for by the message indexes of "
            "the damaged stretches (or in those without a count of their own), counted from "
            "the summary's statistics", byte_from=first["byte_from"], byte_to=last["byte_to"],
            bytes_unread=0, messages_lost=remainder, t_from=first["t_from"],
            t_to=last["t_to"], log_time_from_ns=first["log_time_from_ns"],
            log_time_to_ns=last["log_time_to_ns"]))


def _relative(ns: int | None, start_ns: int) -> float | None:
    return None if ns is None else (ns - start_ns) / _NS


def describe(path: Path, loss: dict[str, Any]) -> str:
    """One line for the warning of one ``losses`` entry."""
    lost = loss["messages_lost"]
    if lost is None:
        count = "an unknown number of messages"
    elif lost:
        count = ", ".join(f"{n} messages on {t}" for t, n in lost.items())
    else:
        count = "no messages"
    span = ""
    if loss["t_from"] is not None or loss["t_to"] is not None:
        span = (f" between t = {_seconds(loss['t_from'], 'the start')} and "
                f"{_seconds(loss['t_to'], 'the end')}")
    where = (f" near byte {loss['byte_from']} of {loss['bytes_total']} "
             f"({loss['bytes_unread']} bytes unread)" if loss["bytes_unread"] or
             loss["what"] == "truncated" else "")
    return (f"{path}: recording is truncated or damaged: {loss['what']}{where}: "
            f"{loss['detail']}; lost {count}{span}; {loss['messages_recovered']} messages "
            "recovered")


def _seconds(value: float | None, otherwise: str) -> str:
    return otherwise if value is None else f"{value:.3f} s"
