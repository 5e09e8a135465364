"""Verification: loads of sweeps predicted from derivatives, Theil's U and R^2."""

import pandas as pd
import pytest

from flightlog import VerificationError
from flightlog.segmentation import segment
from flightlog.sim.flights import fly, input_sequence
from flightlog.verification import plot_verification, verify


@pytest.fixture(scope="module")
def sweep_flight():
    sweeps = input_sequence("sweep", spacing=30.0, omega_min=0.5, omega_max=12.0,
                            sweep_time=25.0, scale=1.5)
    frame, truth = fly(sweeps, 125.0, seed=4, output_rate=100.0)
    return frame, truth


def derivative_table(values: dict[str, float], mass=2200.0, inertia=None):
    inertia = inertia or {"L": 1433.0, "M": 4973.0, "N": 4099.0}
    rows = []
    for name, value in values.items():
        output, variable = name.split("_", 1)
        scale = mass if output in "XYZ" else inertia[output]
        rows.append({"derivative": name, "output": output, "input": variable, "value": value,
                     "dimensional": value * scale, "method": "rbfn"})
    return pd.DataFrame(rows)


def test_true_derivatives_predict_the_sweeps(sweep_flight, tmp_path):
    frame, truth = sweep_flight
    found = segment(frame)
    sweeps = found[found["kind"] == "sweep"]
    assert len(sweeps) == 4
    inputs = ("u", "v", "w", "p", "q", "r", "theta0", "theta1s", "theta1c", "theta0tr")
    exact = {k: v for k, v in truth["derivatives"].items() if k.split("_", 1)[1] in inputs}
    metrics, predictions = verify(frame, derivative_table(exact), sweeps)
    # linear aerodynamics and noise-free data: the prediction is exact up to the trim estimate
    assert (metrics["theil"] < 0.01).all() and (metrics["r2"] > 0.999).all(), metrics
    # derivatives of half the size predict far worse
    halved = verify(frame, derivative_table({k: 0.5 * v for k, v in exact.items()}), sweeps)[0]
    assert (halved["theil"] > 10 * metrics["theil"]).all()
    path = plot_verification(predictions, metrics, tmp_path / "v.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_errors(sweep_flight):
    frame, _ = sweep_flight
    table = derivative_table({"X_u": -0.03})
    sweeps = segment(frame).query("kind == 'sweep'")
    with pytest.raises(VerificationError, match="no derivatives of method 'ols'"):
        verify(frame, table, sweeps, method="ols")
    with pytest.raises(VerificationError, match="no segment"):
        verify(frame, table, sweeps.iloc[:0])
