"""Static markdown documents of the review: aircraft, ingest report, derivatives, segments, fits."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import pandas as pd

from flightlog.report import IngestReport
from flightlog.review.inputs import Manoeuvre

AIRCRAFT_UNITS = {"mass": "kg", "Ixx": "kg m^2", "Iyy": "kg m^2", "Izz": "kg m^2",
                  "Ixz": "kg m^2", "accelerometer_position": "m"}


def _cell(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value).replace("|", "\\|").replace("\n", " ")


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A GitHub-flavoured markdown table (the viewer renders it; pandas would need tabulate)."""
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    lines += ["| " + " | ".join(_cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def aircraft(description: dict[str, Any]) -> str:
    """The aircraft of the flight table (``flightlog.aircraft``)."""
    rows = [(key, value, AIRCRAFT_UNITS.get(key, "")) for key, value in description.items()
            if key != "name"]
    return (f"# Aircraft: {description.get('name', 'unnamed')}\n\n"
            + markdown_table(("property", "value", "unit"), rows))


def ingest_report(report: IngestReport) -> str:
    """The ingest report: source, rate, and per signal its source, units, counts and gaps."""
    lines = [f"# Ingest report\n\n`{report.source}` ({report.format}): {report.rows} rows at "
             f"{report.rate_hz:g} Hz, {report.duration_s:.2f} s; aircraft: "
             f"{report.aircraft or 'none (no loads)'}\n",
             markdown_table(("signal", "source", "unit in", "unit", "rate [Hz]", "in", "out",
                             "gaps", "nulls"),
                            [(s.name, s.source, s.source_unit, s.unit, s.source_rate_hz,
                              s.samples_in, s.samples_out, s.gaps, s.nulls)
                             for s in report.signals])]
    lines += [f"\n- derived {name}: {how}" for name, how in report.derived.items()]
    lines += [f"- not computed: {line}" for line in report.not_computed]
    lines += [f"- lost: {loss}" for loss in report.losses]
    lines += [f"- warning: {line}" for line in report.warnings]
    return "\n".join(lines)


def derivatives(frame: pd.DataFrame) -> str:
    """The derivative table, one row per derivative and method."""
    return "# Derivatives\n\n" + markdown_table(
        [str(c) for c in frame.columns], frame.itertuples(index=False))


def segments(manoeuvres: list[Manoeuvre]) -> str:
    """The manoeuvres, one row each."""
    return "# Segments\n\n" + markdown_table(
        ("kind", "axis", "t_start [s]", "t_end [s]", "analysis_end [s]", "amplitude",
         "unit", "dt_unit [s]", "f_min [rad/s]", "f_max [rad/s]", "confidence"),
        [(m.kind, m.axis or "", m.t_start, m.t_end, m.analysis_end, m.amplitude, m.unit,
          m.dt_unit, m.f_min, m.f_max, m.confidence) for m in manoeuvres])


def fits(quality: list[dict[str, Any]]) -> str:
    """Goodness of fit of each model to each measured output."""
    return ("# Fits\n\nR^2 = 1 - SS_res / SS_tot over samples where measured and predicted are "
            "both finite.\n\n" + markdown_table(
                ("output", "model", "samples", "R^2"),
                [(q["output"], q["model"], q["samples"], q["R^2"]) for q in quality]))
