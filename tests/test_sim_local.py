"""True local derivatives of nonlinear flights: the model linearized along its trajectory."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flightlog.sim.config import load_bo105
from flightlog.sim.flights import fly
from flightlog.sim.inputs import Manoeuvre
from flightlog.sim.linearize import derivative_names, derivatives
from flightlog.sim.local import local_derivatives
from flightlog.sim.recording import load_truth, write_recording
from flightlog.sim.trim import trim
from flightlog.traces import read_traces

CONFIG = load_bo105()
SPEED = 41.2  # [m/s], 80 kt


@pytest.fixture(scope="module")
def flight():
    """A 4 deg collective 3211 and a 4 deg longitudinal cyclic 3211, nonlinear model."""
    schedule = [Manoeuvre("theta0", "3211", 2.0, np.deg2rad(4.0), pulse_width=0.3,
                          ramp_time=0.1),
                Manoeuvre("theta1s", "3211", 10.0, np.deg2rad(4.0), pulse_width=0.3,
                          ramp_time=0.1)]
    return fly(schedule, 20.0, model="level1", speed=SPEED)


def test_at_trim_the_local_derivatives_are_the_linearization():
    point = trim(SPEED, CONFIG)
    frame = fly([], 1.0, model="level1", speed=SPEED)[0]
    local = local_derivatives(frame, CONFIG)
    at_trim = derivatives(point, CONFIG, "axis")
    # the flight stays at trim: every sample gives the derivatives of the trim point
    for name in ("X_u", "Z_w", "M_q", "L_p", "N_r", "Z_theta0", "N_theta0tr"):
        assert_allclose(local[name], at_trim[name], rtol=1e-6, atol=1e-9)


def test_local_derivatives_predict_the_change_of_the_recorded_loads(flight):
    """First-order Taylor: the load change between samples 5 ms apart is the local Jacobian
    times the change of states and controls (what makes it the truth of a local estimate)."""
    frame, truth = flight
    local = truth["local"]["traces"]
    variables = ["u", "v", "w", "p", "q", "r", "theta0", "theta1s", "theta1c", "theta0tr"]
    moving = frame.index[(frame["time"] > 2.0) & (frame["time"] < 16.0)][:-1:7]
    for load, divisor in (("Z", CONFIG.mass), ("M", CONFIG.Iyy), ("X", CONFIG.mass)):
        change = (frame[load].to_numpy()[moving + 1] - frame[load].to_numpy()[moving]) / divisor
        jacobian = local.loc[moving, [f"{load}_{v}" for v in variables]].to_numpy()
        step = frame.loc[moving + 1, variables].to_numpy() - frame.loc[moving, variables].to_numpy()
        predicted = (jacobian * step).sum(axis=1)
        # measured: relative rms error 0.4-1.5 % (the interpolation of the 50 Hz grid)
        error = np.sqrt(np.mean((predicted - change) ** 2) / np.mean(change**2))
        assert error < 0.05, (load, error)


def test_large_inputs_move_the_local_derivatives(flight):
    _, truth = flight
    local, at_trim = truth["local"]["traces"], truth["local"]["at_trim"]
    inside = (local["time"] > 2.0) & (local["time"] < 20.0)
    swing = {name: np.ptp(local.loc[inside, name]) / abs(at_trim[name])
             for name in ("Z_w", "M_q", "Z_theta0", "X_u")}
    # measured: Z_w 0.36, M_q 0.23, Z_theta0 0.33, X_u 1.07 of their trim values
    assert all(value > 0.15 for value in swing.values()), swing
    assert swing["X_u"] > 0.5, swing


def test_truth_file_carries_traces_mean_and_at_trim(flight, tmp_path):
    frame, truth = flight
    _, truth_path = write_recording(frame, tmp_path / "f.mcap", truth)
    assert (tmp_path / "f.local.parquet").is_file()
    stored = load_truth(truth_path)
    local = stored["local"]
    traces = read_traces(tmp_path / "f.local.parquet")
    assert list(traces.columns) == ["time", *derivative_names()]
    assert traces.attrs["units"]["X_u"] == "1/s" and traces.attrs["units"]["M_q"] == "1/s"
    assert traces.attrs["units"]["Z_theta0"] == "m/s^2"
    assert_allclose(local["traces"]["Z_w"], truth["local"]["traces"]["Z_w"])
    # the mean is over the analysed spans: start to 5 s after the end of each input
    spans = local["spans"]
    assert spans[0][0] == 2.0 and spans[1][1] == pytest.approx(10.0 + 2.2 + 5.0)
    inside = np.zeros(len(traces), dtype=bool)
    for start, stop in spans:
        inside |= (traces["time"] >= start) & (traces["time"] <= stop)
    assert local["mean"]["Z_w"] == pytest.approx(traces.loc[inside, "Z_w"].mean())
    # at trim: the aircraft starts trimmed, so the first manoeuvre's trim is the trim point
    point = trim(SPEED, CONFIG)
    assert local["manoeuvres"][0]["at_trim"]["Z_w"] == pytest.approx(
        derivatives(point, CONFIG, "axis")["Z_w"], rel=1e-6)
