"""The blueprint the review opens with: plots by unit in tabs, the segment log and documents beside.

::

    +------------------------------------------------+------------------+
    | [states & controls] [loads] [derivatives] [fits] [other]          |
    |  manoeuvre indicators                           | segment log      |
    |  controls [rad]                                 |                  |
    |  velocities [m/s], rates [rad/s], attitudes     +------------------+
    |  ...                                            | documents (tabs) |
    +------------------------------------------------+------------------+
"""

from __future__ import annotations

from dataclasses import dataclass, field

import rerun.blueprint as rrb

from flightlog.review import paths
from flightlog.review.series import FLIGHT_TIME


@dataclass
class Contents:
    """What a review recording holds, for the layout to show."""

    signals: list[str] = field(default_factory=list)
    groups: dict[str, dict[str, tuple[str, ...]]] = field(
        default_factory=lambda: dict(paths.SIGNAL_GROUPS))
    other_units: dict[str, str] = field(default_factory=dict)
    lanes: list[str] = field(default_factory=list)
    derivatives: dict[str, list[str]] = field(default_factory=dict)
    fits: list[str] = field(default_factory=list)
    documents: list[str] = field(default_factory=list)


def _signal_views(contents: Contents, groups: tuple[str, ...]) -> list[rrb.TimeSeriesView]:
    views = []
    for group in groups:
        controls = tuple(n for names in contents.groups["controls"].values() for n in names)
        for title, names in contents.groups[group].items():
            present = [paths.signal(n, controls) for n in names if n in contents.signals]
            if present:
                views.append(rrb.TimeSeriesView(name=title, origin=f"/signals/{group}",
                                                contents=present))
    return views


def _indicator_view(contents: Contents) -> list[rrb.TimeSeriesView]:
    if not contents.lanes:
        return []
    return [rrb.TimeSeriesView(name="manoeuvres (1 input, 0.5 analysis)",
                               origin="/segments/indicator")]


def _tab(name: str, views: list) -> list[rrb.Vertical]:
    return [rrb.Vertical(*views, name=name)] if views else []


def blueprint(contents: Contents) -> rrb.Blueprint:
    """The layout for a review holding ``contents``."""
    tabs = _tab("states & controls",
                _indicator_view(contents) + _signal_views(contents, ("controls", "states")))
    tabs += _tab("loads", _indicator_view(contents)
                 + _signal_views(contents, ("accelerations", "loads")))
    derivative_tabs = [
        rrb.Grid(*[rrb.TimeSeriesView(name=name, origin=paths.derivative(output, name))
                   for name in names], name=output)
        for output, names in contents.derivatives.items()
    ]
    if derivative_tabs:
        tabs.append(rrb.Tabs(*derivative_tabs, name="derivatives"))
    if contents.fits:
        tabs.append(rrb.Grid(*[rrb.TimeSeriesView(name=f"{output} fit",
                                                  origin=f"/fit/{paths.part(output)}")
                               for output in contents.fits], name="fits"))
    units = sorted(set(contents.other_units.values()))
    tabs += _tab("other signals", [
        rrb.TimeSeriesView(name=f"[{unit}]" if unit else "other", origin="/signals/other",
                           contents=[f"/signals/other/{paths.part(n)}"
                                     for n, u in contents.other_units.items()
                                     if u == unit])
        for unit in units
    ])
    side = [rrb.TextLogView(name="segment log", origin=paths.SEGMENT_LOG)] if contents.lanes else []
    if contents.documents:
        side.append(rrb.Tabs(*[rrb.TextDocumentView(name=name, origin=paths.document(name))
                               for name in contents.documents], name="documents"))
    main = rrb.Tabs(*tabs, active_tab=0, name="review")
    root = rrb.Horizontal(main, rrb.Vertical(*side), column_shares=[3, 1]) if side else main
    return rrb.Blueprint(root, rrb.TimePanel(timeline=FLIGHT_TIME), collapse_panels=False)
