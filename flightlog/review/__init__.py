"""Review export: a flight and its derivatives as a Rerun recording that opens on a ready layout.

::

    flight table ---------------------> /signals/...      scalar series, nulls as gaps
    segments (DataFrame) -------------> /segments/...     log entries and indicators
    derivatives, traces (DataFrame) --> /derivatives/...  trace, mean, interval
    fits (arrays) --------------------> /fit/...          measured beside predicted
    table metadata, derivative table -> /docs/...         markdown documents
                                        + blueprint (rerun.blueprint)

Modules: :mod:`~flightlog.review.inputs` checks the inputs, :mod:`~flightlog.review.series`
sends columns, :mod:`~flightlog.review.paths` names the entities,
:mod:`~flightlog.review.segments`, :mod:`~flightlog.review.derivatives` and
:mod:`~flightlog.review.documents` log their parts, :mod:`~flightlog.review.layout` builds the
blueprint and :mod:`~flightlog.review.writer` puts them together.
"""

from flightlog.review.inputs import (
    DERIVATIVE_COLUMNS,
    SEGMENT_COLUMNS,
    SEGMENT_KINDS,
    Manoeuvre,
    from_estimate,
    read_derivatives,
    read_segments,
)
from flightlog.review.series import FLIGHT_TIME, UTC_TIME
from flightlog.review.writer import APPLICATION_ID, write_review

__all__ = [
    "APPLICATION_ID",
    "DERIVATIVE_COLUMNS",
    "FLIGHT_TIME",
    "SEGMENT_COLUMNS",
    "SEGMENT_KINDS",
    "UTC_TIME",
    "Manoeuvre",
    "from_estimate",
    "read_derivatives",
    "read_segments",
    "write_review",
]
