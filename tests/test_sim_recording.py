"""A simulated flight written as MCAP goes back through the reader with its truth."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

import flightlog
from flightlog.sim.inputs import Manoeuvre, schedule_inputs
from flightlog.sim.recording import record_simulated_flight


@pytest.mark.slow
# theta0 and theta0tr are held at trim, which the reader reports as constant signals
@pytest.mark.filterwarnings("ignore:signal .* is constant")
def test_recording_round_trip(tmp_path):
    schedule = [
        Manoeuvre("theta1s", "3211", start=0.5, amplitude=0.005, pulse_width=0.3),
        Manoeuvre("theta1c", "doublet", start=2.8, amplitude=0.004, pulse_width=0.3),
    ]
    path = tmp_path / "bo105_3211.mcap"
    map_path, truth_path = record_simulated_flight(path, 30.0, schedule, 4.0)
    truth = json.loads(truth_path.read_text())
    assert truth["manoeuvres"][0]["shape"] == "3211"
    assert "M_theta1s" in truth["derivatives"]
    table = flightlog.read_flight(path, map_path)
    q = table.column("q").to_numpy(zero_copy_only=False)
    theta1s = table.column("theta1s").to_numpy(zero_copy_only=False)
    assert np.nanmax(np.abs(q)) > 0.01
    assert_allclose(np.nanmax(theta1s), truth["trim_controls"]["theta1s"] + 0.005, atol=1e-6)


def test_schedule_sums_manoeuvres_per_control():
    t = np.array([0.0, 1.0, 5.0])
    inputs = schedule_inputs(
        [Manoeuvre("theta0", "step", start=0.5, amplitude=0.01),
         Manoeuvre("theta0", "step", start=2.0, amplitude=0.02)]
    )  # fmt: skip
    assert_allclose(inputs["theta0"](t), [0.0, 0.01, 0.03])
    with pytest.raises(ValueError, match="manoeuvre shape"):
        Manoeuvre("theta0", "ramp", start=0.0, amplitude=0.01).signal(t)
