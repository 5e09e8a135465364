"""Manoeuvres on the timeline: a log entry at each start and end, an indicator per control axis."""

from __future__ import annotations

import numpy as np
import rerun as rr

from flightlog.review import paths
from flightlog.review.inputs import Manoeuvre
from flightlog.review.series import Timebase, send_scalars
from flightlog.schema import CONTROLS

#: Indicator levels: the input is being applied; the response is still in the analysis window.
INPUT = 1.0
ANALYSIS = 0.5


def indicator(manoeuvres: list[Manoeuvre], span: tuple[float, float]
              ) -> tuple[np.ndarray, np.ndarray]:
    """Breakpoints [s] and levels of one lane's indicator, to be drawn as steps (hold after).

    The level at a breakpoint holds until the next one: :data:`INPUT` on
    ``[t_start, t_end)``, :data:`ANALYSIS` on ``[t_end, analysis_end)``, 0 elsewhere; where
    manoeuvres overlap, the higher level wins.
    """
    starts = np.array([m.t_start for m in manoeuvres])
    ends = np.array([m.t_end for m in manoeuvres])
    analysis_ends = np.array([m.analysis_end for m in manoeuvres])
    breaks = np.unique(np.concatenate([span, starts, ends, analysis_ends]))
    at = breaks[:, None]
    levels = np.where((starts <= at) & (at < ends), INPUT,
                      np.where((ends <= at) & (at < analysis_ends), ANALYSIS, 0.0)).max(axis=1)
    changes = np.concatenate([[True], levels[1:] != levels[:-1]])
    changes[-1] = True
    return breaks[changes], levels[changes]


def log_entries(manoeuvres: list[Manoeuvre]) -> tuple[np.ndarray, list[str]]:
    """Times [s] and texts of the segment log, in time order."""
    entries = []
    for m in manoeuvres:
        what = m.kind if m.axis is None else f"{m.kind} on {m.axis}"
        entries.append((m.t_start, m.describe()))
        entries.append((m.t_end, f"end of {what}, analysis to {m.analysis_end:g} s"))
    entries.sort(key=lambda entry: entry[0])
    return np.array([t for t, _ in entries]), [text for _, text in entries]


def send_segments(recording: rr.RecordingStream, manoeuvres: list[Manoeuvre],
                  timebase: Timebase, span: tuple[float, float],
                  controls: tuple[str, ...] = CONTROLS) -> list[str]:
    """Log the segment log and one indicator per lane; return the lanes (axes in the order of
    ``controls``, then the others, then ``trim``)."""
    if not manoeuvres:
        return []
    send_log(recording, manoeuvres, timebase)
    return send_lanes(recording, manoeuvres, timebase, span, controls)


def send_log(recording: rr.RecordingStream, manoeuvres: list[Manoeuvre],
             timebase: Timebase) -> None:
    """The segment log's entries of ``manoeuvres``: each one's start and end."""
    seconds, texts = log_entries(manoeuvres)
    recording.send_columns(paths.SEGMENT_LOG, indexes=timebase.columns(seconds),
                           columns=rr.TextLog.columns(text=texts, level=["INFO"] * len(texts)),
                           strict=True)


def send_lanes(recording: rr.RecordingStream, manoeuvres: list[Manoeuvre],
               timebase: Timebase, span: tuple[float, float],
               controls: tuple[str, ...] = CONTROLS) -> list[str]:
    """The indicator and the manoeuvre strip's states of every lane of ``manoeuvres``; return
    the lanes in the order of :func:`send_segments`. Sent again with more manoeuvres, a lane's
    states at each earlier breakpoint are logged anew, so the later ones win."""
    lanes = sorted({m.lane for m in manoeuvres}, key=lambda lane: _lane_order(lane, controls))
    for lane in lanes:
        entity = paths.indicator(lane)
        on_lane = [m for m in manoeuvres if m.lane == lane]
        color = paths.series_color(lane, controls)
        breaks, levels = indicator(on_lane, span)
        send_scalars(recording, entity, timebase.columns(breaks), levels)
        recording.log(entity, rr.SeriesLines(names=f"{lane} manoeuvre",
                                             interpolation_mode="StepAfter", colors=color),
                      static=True, strict=True)
        _send_states(recording, lane, on_lane, timebase, span, color)
    return lanes


#: The state of a lane outside its manoeuvres (not drawn) and in a manoeuvre's analysis tail.
NONE, RESPONSE = "none", "free response"


def states(manoeuvres: list[Manoeuvre], span: tuple[float, float]
           ) -> tuple[np.ndarray, list[str]]:
    """Breakpoints [s] and states of one lane: the kind of the manoeuvre whose input is being
    applied, :data:`RESPONSE` in its analysis tail, :data:`NONE` elsewhere (the indicator's
    levels, named; where manoeuvres overlap the input wins)."""
    breaks, levels = indicator(manoeuvres, span)
    out = []
    for at, level in zip(breaks, levels, strict=True):
        if level == INPUT:
            kind = next(m.kind for m in manoeuvres if m.t_start <= at < m.t_end)
            out.append(str(kind))
        else:
            out.append(RESPONSE if level == ANALYSIS else NONE)
    return breaks, out


def _send_states(recording: rr.RecordingStream, lane: str, manoeuvres: list[Manoeuvre],
                 timebase: Timebase, span: tuple[float, float],
                 color: tuple[int, int, int] | None) -> None:
    entity = paths.manoeuvre_state(lane)
    breaks, named = states(manoeuvres, span)
    recording.send_columns(entity, indexes=timebase.columns(breaks),
                           columns=rr.StateChange.columns(state=named), strict=True)
    kinds = sorted({s for s in named if s not in (NONE, RESPONSE)})
    full = color or (128, 128, 128)
    pale = tuple(int(255 - 0.45 * (255 - c)) for c in full)
    recording.log(entity, rr.StateConfiguration(
        values=[*kinds, RESPONSE, NONE],
        labels=[*kinds, RESPONSE, ""],
        colors=[full] * len(kinds) + [pale, (255, 255, 255)],
        visible=[True] * len(kinds) + [True, False]), static=True, strict=True)


def _lane_order(lane: str, controls: tuple[str, ...]) -> tuple[int, str]:
    if lane in controls:
        return (controls.index(lane), lane)
    return (len(controls) + (lane == "trim"), lane)
