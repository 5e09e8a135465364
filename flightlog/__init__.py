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
