"""Frequency-domain equation error on a flight table: `estimate_flight(method="fdee")` on the
bundled 80 kt 3211 flight against the derivatives it was flown with."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from flightlog import read_flight, segment
from flightlog.errors import FlightLogWarning
from flightlog.estimation import PRIMARY, estimate_flight

FLIGHT = Path(__file__).resolve().parent.parent / "fixtures" / "bo105_80kt_3211"


def test_fdee_on_the_3211s_of_the_bundled_flight():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlightLogWarning)
        table = read_flight(FLIGHT.with_suffix(".mcap"), FLIGHT.with_suffix(".map.toml"))
    found = segment(table)
    rows = estimate_flight(table, segments=found[found["kind"] == "3211"],
                           method="fdee").derivatives.set_index("derivative")
    assert set(rows["method"]) == {"fdee"} and len(rows) == 60
    truth = json.loads(FLIGHT.with_suffix(".truth.json").read_text())["derivatives"]
    errors = np.array([abs(rows.loc[name, "value"] / truth[name] - 1) for name in PRIMARY])
    # measured: 0.073 % median, 0.91 % at most over the 25 primary derivatives (bar: 3 %)
    assert np.median(errors) < 0.0022
    assert errors.max() < 0.027
    assert rows["unit"]["M_q"] == "1/s" and (rows["std"] > 0).all()
