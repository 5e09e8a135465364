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
    FlightLogError,
    FlightLogWarning,
    RecordingError,
    SignalNotFoundError,
    UnitError,
)
from flightlog.ingest import ingest_report, load_flight, read_flight, write_flight

_LAZY = {
    "segment": "flightlog.segment",
    "Thresholds": "flightlog.segment",
    "load_segments": "flightlog.segment",
    "estimate": "flightlog.estimate",
    "estimate_flight": "flightlog.estimate",
    "verify": "flightlog.verify",
}


def __getattr__(name: str):
    # stages that load scikit-learn, scipy or matplotlib are imported on first use
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'flightlog' has no attribute {name!r}")


__all__ = [
    "Aircraft",
    "AircraftError",
    "ChannelMap",
    "ChannelMapError",
    "DataLossWarning",
    "FlightLogError",
    "FlightLogWarning",
    "RecordingError",
    "SignalNotFoundError",
    "SignalSpec",
    "TimeSpec",
    "UnitError",
    "ingest_report",
    "load_aircraft",
    "load_channel_map",
    "load_flight",
    "read_flight",
    "write_flight",
]
