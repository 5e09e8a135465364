"""Simulator, recording, readers and loads together: a linear-mode flight with known derivatives,
written as a logger's MCAP, ingested and turned into loads, gives its derivatives back by least
squares on noise-free data."""

import numpy as np
from numpy.testing import assert_allclose

from flightlog import read_flight
from flightlog.estimation import DEFAULT_INPUTS
from flightlog.sim.flights import fly, input_sequence
from flightlog.sim.recording import write_recording


def test_ingested_linear_flight_gives_its_derivatives_back(tmp_path):
    schedule = input_sequence("doublet", spacing=12.0) + input_sequence("3211", start=53.0,
                                                                         spacing=14.0)
    frame, truth = fly(schedule, 110.0, pilot=None)  # hands off: no collinear pilot loops
    path = tmp_path / "linear.mcap"
    map_path, _ = write_recording(frame, path, truth, digits=17)  # every bit of each value
    table = read_flight(path, map_path).to_pandas()
    # the instants every topic (50, 100 and 200 Hz) recorded: no interpolation in them
    common = table[np.isclose((table["time"] * 50.0) % 1.0, 0.0, atol=1e-6)
                   | np.isclose((table["time"] * 50.0) % 1.0, 1.0, atol=1e-6)].dropna()
    assert len(common) > 5000
    design = np.column_stack([common[list(DEFAULT_INPUTS)].to_numpy(), np.ones(len(common))])
    for output, normalizer in (("X", 2200.0), ("Y", 2200.0), ("Z", 2200.0), ("L", 1433.0),
                               ("M", 4973.0), ("N", 4099.0)):
        coefficients = np.linalg.lstsq(design, common[output].to_numpy() / normalizer,
                                       rcond=None)[0][:-1]
        expected = np.array([truth["derivatives"][f"{output}_{name}"]
                             for name in DEFAULT_INPUTS])
        largest = np.abs(expected).max()
        assert_allclose(coefficients / largest, expected / largest, rtol=0, atol=1e-6,
                        err_msg=output)
        big = np.abs(expected) > 0.05 * largest
        assert_allclose(coefficients[big], expected[big], rtol=1e-6, err_msg=output)
