"""The demonstration: the whole pipeline on the bundled BO 105 flights.

A 3211 on each control (estimation) and a frequency sweep on each control (verification), at
80 kt, with 1 % measurement noise; their truth files hold the derivatives they were flown with.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pyarrow as pa

from flightlog.atomic import write_csv
from flightlog.errors import FlightLogError, FlightLogWarning
from flightlog.estimation import estimate_flight
from flightlog.ingest import read_flight, write_flight
from flightlog.segmentation import segment
from flightlog.verification import plot_verification, verify

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
ESTIMATION_FLIGHT = "bo105_80kt_3211"
VERIFICATION_FLIGHT = "bo105_80kt_sweep"


@dataclass
class DemoResult:
    """What the demonstration produced, for printing."""

    flight: pa.Table
    segments: pd.DataFrame
    derivatives: pd.DataFrame
    verification: pd.DataFrame
    written: list[Path]


def run_demo(output_dir: Path, fixtures: Path = FIXTURES) -> DemoResult:
    """Ingest, segment, estimate on the 3211s, verify on the sweeps, write the review.

    Raises
    ------
    FlightLogError
        If a bundled fixture is missing.
    """
    from flightlog.review import from_estimate, write_review  # loads rerun: only when used

    for name in (ESTIMATION_FLIGHT, VERIFICATION_FLIGHT):
        if not (fixtures / f"{name}.mcap").is_file():
            raise FlightLogError(f"{fixtures / name}.mcap: bundled fixture missing "
                                 "(python tools/make_fixtures.py writes it)")
    output_dir.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlightLogWarning)  # they are in the ingest report
        flight = read_flight(fixtures / f"{ESTIMATION_FLIGHT}.mcap",
                             fixtures / f"{ESTIMATION_FLIGHT}.map.toml")
        sweep_flight = read_flight(fixtures / f"{VERIFICATION_FLIGHT}.mcap",
                                   fixtures / f"{VERIFICATION_FLIGHT}.map.toml")
    written = [write_flight(flight, output_dir / f"{ESTIMATION_FLIGHT}.parquet")]
    segments = segment(flight)
    estimate = estimate_flight(flight, segments=segments[segments["kind"] == "3211"],
                               method="both", with_fits=True)
    derivatives = estimate.derivatives
    truth = json.loads((fixtures / f"{ESTIMATION_FLIGHT}.truth.json").read_text())
    derivatives["truth"] = derivatives["derivative"].map(truth["derivatives"])
    sweeps = segment(sweep_flight)
    metrics, predictions = verify(sweep_flight, derivatives, sweeps[sweeps["kind"] == "sweep"])
    for frame, name in ((segments, "segments.csv"), (derivatives, "derivatives.csv"),
                        (metrics, "verification.csv")):
        written.append(write_csv(frame, output_dir / name))
    written.append(plot_verification(predictions, metrics, output_dir / "verification.png"))
    written.append(write_review(flight, output_dir / f"{ESTIMATION_FLIGHT}.rrd",
                                segments=segments, **from_estimate(estimate)))
    return DemoResult(flight, segments, derivatives, metrics, written)
