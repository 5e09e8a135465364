"""flightlog: model-free stability and control derivatives from flight-test recordings.

The data flow one way: recording (.mcap/.csv) -> :func:`read_flight` -> flight table (Arrow, SI,
one time base, with forces and moments) -> later stages.
"""

from flightlog.aircraft import Aircraft, load_aircraft
from flightlog.channel_map import ChannelMap, SignalSpec, TimeSpec, load_channel_map
from flightlog.errors import (
    AircraftError,
    ChannelMapError,
    DataLossWarning,
    EstimationError,
    FlightLogError,
    FlightLogWarning,
    RecordingError,
    ReviewError,
    SignalNotFoundError,
    UnitError,
    VerificationError,
)
from flightlog.ingest import ingest_report, load_flight, read_flight, write_flight

_LAZY = {
    "segment": "flightlog.segmentation",
    "Thresholds": "flightlog.segmentation",
    "load_segments": "flightlog.segmentation",
    "batch": "flightlog.campaign",
    "estimate": "flightlog.estimation",
    "estimate_flight": "flightlog.estimation",
    "estimate_per_segment": "flightlog.estimation",
    "verify": "flightlog.verification",
    "write_review": "flightlog.review",
    "read_derivatives": "flightlog.review",
    "read_segments": "flightlog.review",
    "from_estimate": "flightlog.review",
}


def __getattr__(name: str):
    # stages that load scikit-learn, scipy or matplotlib are imported on first use
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'flightlog' has no attribute {name!r}")


__all__ = [  # noqa: RUF022 -- the lazy names follow
    *_LAZY,
    "Aircraft",
    "AircraftError",
    "ChannelMap",
    "ChannelMapError",
    "DataLossWarning",
    "EstimationError",
    "FlightLogError",
    "FlightLogWarning",
    "RecordingError",
    "ReviewError",
    "SignalNotFoundError",
    "SignalSpec",
    "TimeSpec",
    "UnitError",
    "VerificationError",
    "ingest_report",
    "load_aircraft",
    "load_channel_map",
    "load_flight",
    "read_flight",
    "write_flight",
]
