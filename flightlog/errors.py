"""The exceptions and warnings flightlog raises.

Every error a user can cause by what they feed in is a :class:`FlightLogError`; the CLI turns
it into one line on stderr and exit code 1. Each message names the file, topic or column and
says what was expected and what was found.

::

    FlightLogError
     +-- RecordingError (ValueError)      the recording: missing, empty, not MCAP/CSV, truncated
     +-- ChannelMapError (ValueError)     the channel map: malformed, unknown topic or field
     +-- UnitError (ValueError)           a unit that is unknown or does not convert
     +-- AircraftError (ValueError)       the aircraft file: mass, inertia tensor
     +-- SignalNotFoundError (KeyError)   a column a stage needs is not in the flight table

    FlightLogWarning (UserWarning)        a recoverable oddity, collected into the ingest report
     +-- DataLossWarning                  data that could not be read (``--strict``: an error)
"""

from __future__ import annotations


class FlightLogError(Exception):
    """Base of every error flightlog raises for bad input."""


class RecordingError(FlightLogError, ValueError):
    """The recording cannot be read as asked."""


class ChannelMapError(FlightLogError, ValueError):
    """The channel map is malformed or does not match the recording."""


class UnitError(FlightLogError, ValueError):
    """A unit is unknown, or does not convert to the unit a signal needs."""


class AircraftError(FlightLogError, ValueError):
    """The aircraft description is not physical."""


class SignalNotFoundError(FlightLogError, KeyError):
    """A column that a stage needs is not in the flight table."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class FlightLogWarning(UserWarning):
    """A recoverable oddity in the input; it is recorded in the ingest report."""


class DataLossWarning(FlightLogWarning):
    """Part of the recording could not be read (for example a truncated file)."""
