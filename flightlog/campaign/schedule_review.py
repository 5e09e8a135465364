"""Derivative schedules as a Rerun recording, in the conventions of ``flightlog review``.

A ``schedules`` tab holds one plot per derivative over a timeline of the flight condition
(``V [cm/s]``: Rerun timelines are integers, so the condition in a finer unit): the estimates
as points with their intervals as markers, the schedule and its band as lines, the truth where
known. As in the review, each plot's title names its unit and its colours and it has no legend
(names on hover), its x axis spans every flown condition (with :data:`X_MARGIN` of their range
beside them) and its y range everything drawn; the summary table sits beside the plots and the
side panels are folded away.
"""

from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np
import pandas as pd

from flightlog.campaign.schedule import LEVEL
from flightlog.errors import FlightLogError

#: Rerun timelines are integers: the flight condition in a finer unit, by condition.
TIMELINE_STEPS = {"V": ("cm/s", 100), "u": ("cm/s", 100), "altitude": ("cm", 100),
                  "mass": ("g", 1000)}
ESTIMATE_COLOR, SCHEDULE_COLOR, BAND_COLOR, TRUTH_COLOR = ((214, 39, 40), (31, 119, 180),
                                                           (150, 180, 220), (0, 0, 0))
#: The colours above named in each plot's title (the band pale blue, the truth black crosses).
COLOR_KEY = "estimates red, schedule blue"
#: Room on each side of the flown conditions on a plot's x axis, of their range.
X_MARGIN = 0.04


def schedule_entity(name: str) -> str:
    """Entity of derivative ``name``'s schedule; children ``estimates`` (and
    ``estimates/ci``), ``schedule``, ``band`` and ``truth``."""
    from flightlog.review import paths

    return f"/schedules/{paths.part(name.split('_', 1)[0])}/{paths.part(name)}"


def write_schedule_review(table: pd.DataFrame, path: str | Path,
                          summary_table: pd.DataFrame | None = None) -> Path:
    """Write the schedules of ``table`` (:func:`flightlog.campaign.schedule.schedule_table`)
    as a Rerun recording with the ``summary_table`` beside them. Written atomically.

    Raises
    ------
    FlightLogError
        ``path`` does not end in ``.rrd`` or its folder does not exist.
    """
    import rerun as rr
    import rerun.blueprint as rrb

    from flightlog.atomic import atomic_output
    from flightlog.review import APPLICATION_ID, paths
    from flightlog.review.documents import markdown_table

    path = Path(path)
    if path.suffix.lower() != ".rrd":
        raise FlightLogError(f"{path}: a review is a Rerun recording; name it *.rrd")
    if not path.parent.exists():
        raise FlightLogError(f"{path}: folder {path.parent} does not exist")
    against = table["against"].iloc[0]
    step_unit, steps = TIMELINE_STEPS[against]
    timeline = f"{against} [{step_unit}]"

    def sequence(x: pd.Series) -> np.ndarray:
        return np.round(np.asarray(x, dtype=float) * steps).astype(np.int64)

    recording = rr.RecordingStream(application_id=APPLICATION_ID, recording_id=uuid.uuid4())
    if not recording.is_enabled():
        raise FlightLogError(f"{path}: Rerun logging is disabled (environment RERUN=off)")
    names = list(dict.fromkeys(table["derivative"]))
    conditions = sequence(table["x"])
    pad = int(round(X_MARGIN * (conditions.max() - conditions.min())))
    span = (int(conditions.min()) - pad, int(conditions.max()) + pad)
    with atomic_output(path) as temporary:
        recording.save(temporary)
        try:
            recording.send_recording_name(f"derivative schedules against {against}")
            views = []
            for name in names:
                group = table[table["derivative"] == name]
                unit = group["unit"].iloc[0]
                _send_schedule(recording, schedule_entity(name), group, unit,
                               lambda x: [rr.TimeColumn(timeline, sequence=sequence(x))])
                views.append(_schedule_view(name, unit, group, timeline, span))
            side = []
            if summary_table is not None:
                recording.log(paths.document("schedules"), rr.TextDocument(
                    markdown_table(list(summary_table.columns),
                                   summary_table.itertuples(index=False)),
                    media_type=rr.MediaType.MARKDOWN), static=True, strict=True)
                side = [rrb.TextDocumentView(name="schedules", origin=paths.document("schedules"))]
            main = rrb.Tabs(rrb.Grid(*views, name="schedules"), name="review")
            root = rrb.Horizontal(main, *side, column_shares=[3, 1]) if side else main
            recording.send_blueprint(rrb.Blueprint(
                root, rrb.BlueprintPanel(state="collapsed"),
                rrb.SelectionPanel(state="collapsed"),
                rrb.TimePanel(timeline=timeline, state="collapsed")),
                make_active=True, make_default=True)
            recording.flush()
        finally:
            recording.disconnect()
    return path


def _schedule_view(name: str, unit: str, group: pd.DataFrame, timeline: str,
                   span: tuple[int, int]):
    """One derivative's plot: title with unit and colours, no legend, the x axis over
    ``span`` (timeline steps: every flown condition and a margin), the y range over
    everything drawn."""
    import rerun.blueprint as rrb

    from flightlog.review.derivatives import y_range

    start, end = (rrb.TimeRangeBoundary.absolute(seq=s) for s in span)
    values = y_range([*group["value"], *group["lower"], *group["upper"]])
    return rrb.TimeSeriesView(
        name=f"{name} [{unit}]: {COLOR_KEY}", origin=schedule_entity(name),
        time_ranges=rrb.VisibleTimeRange(timeline, start=rrb.TimeRangeBoundary.infinite(),
                                         end=rrb.TimeRangeBoundary.infinite()),
        axis_x=rrb.TimeAxis(view_range=rrb.TimeRange(start=start, end=end), zoom_lock=False),
        axis_y=None if values is None else rrb.ScalarAxis(range=values, zoom_lock=False),
        plot_legend=rrb.PlotLegend(visible=False))


def _send_schedule(recording, entity: str, group: pd.DataFrame, unit: str, indexes) -> None:
    """Estimates (points, their intervals as markers), schedule, band and truth of one
    derivative; ``indexes(x)`` gives the timeline column of conditions ``x``."""
    import rerun as rr

    from flightlog.review.series import send_scalars

    def send(child: str, rows: pd.DataFrame, columns, style) -> None:
        send_scalars(recording, f"{entity}/{child}", indexes(rows["x"]),
                     rows[columns].to_numpy())
        recording.log(f"{entity}/{child}", style, static=True, strict=True)

    estimates, schedule, truth = (group[group["kind"] == kind]
                                  for kind in ("estimate", "schedule", "truth"))
    send("estimates", estimates, "value", rr.SeriesPoints(
        names=f"estimates [{unit}]", colors=ESTIMATE_COLOR, marker_sizes=4.0))
    send("estimates/ci", estimates, ["lower", "upper"], rr.SeriesPoints(
        names=[f"ci_low [{unit}]", f"ci_high [{unit}]"], markers=["down", "up"],
        colors=[ESTIMATE_COLOR, ESTIMATE_COLOR], marker_sizes=[3.0, 3.0]))
    send("schedule", schedule, "value", rr.SeriesLines(
        names=f"schedule [{unit}]", colors=SCHEDULE_COLOR, widths=2.0))
    send("band", schedule, ["lower", "upper"], rr.SeriesLines(
        names=[f"band low, {100 * LEVEL:g} % [{unit}]", f"band high, {100 * LEVEL:g} % [{unit}]"],
        colors=[BAND_COLOR, BAND_COLOR]))
    if len(truth):
        send("truth", truth, "value", rr.SeriesPoints(
            names=f"truth [{unit}]", markers="cross", colors=TRUTH_COLOR, marker_sizes=4.0))
