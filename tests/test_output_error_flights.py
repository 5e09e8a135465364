"""Output error on flights: a simulated BO 105 with known derivatives, and the real ATTAS.

The BO 105 flight is the one of ``tests/test_estimation.py`` (80 kt, Helisim derivatives, a
3211 on each control, 1 % noise, sensors at 50-200 Hz, through MCAP). The ATTAS records are
Jategaonkar's (2015) aileron/rudder manoeuvres ``fAttasAilRud1`` and ``fAttasAilRud2``
(``.mat``, each two 30 s records joined: four records, each with its own initial state).
"""

import numpy as np
import pytest
from fvsysid import SHARED, require
from numpy.testing import assert_allclose

from flightlog import EstimationError, read_flight
from flightlog.estimation import COLUMNS, PRIMARY, estimate_flight, estimate_flights
from flightlog.sim.flights import fly, input_sequence
from flightlog.sim.recording import write_recording
from tools.fvsysid import attas_aileron_rudder, joined

ATTAS = SHARED / "flight-data" / "fvsysid"
LATERAL = {"inputs": ["p", "r", "beta", "aileron", "rudder"], "outputs": ["pdot", "rdot"]}


@pytest.fixture(scope="module")
def bo105(tmp_path_factory):
    frame, truth = fly(input_sequence("3211", spacing=16.0), 70.0, noise=0.01, seed=11)
    path = tmp_path_factory.mktemp("flight") / "flight.mcap"
    map_path, _ = write_recording(frame, path, truth)
    table = read_flight(path, map_path)
    return estimate_flight(table, method="oem").derivatives, truth


def errors(rows, truth):
    rows = rows.set_index("derivative")
    return np.array([abs(rows.loc[n, "value"] / truth["derivatives"][n] - 1) for n in PRIMARY])


def test_primary_derivatives_within_one_percent(bo105):
    derivatives, truth = bo105
    assert list(derivatives.columns) == COLUMNS and set(derivatives["method"]) == {"oem"}
    assert len(derivatives) == 60
    error = errors(derivatives, truth)
    # measured: median 0.059 %, 90th percentile 0.61 % (1.41 % and 24 % without the
    # rigid-body equations' nonlinear remainder as inputs)
    assert np.median(error) <= 0.01, np.median(error)
    assert np.median(error) <= 0.0018 and np.percentile(error, 90) <= 0.015, error
    rows = derivatives.set_index("derivative")
    assert rows.loc["L_theta1c", "unit"] == "1/s^2"
    assert rows.loc["X_u", "dimensional"] == pytest.approx(2200.0 * rows.loc["X_u", "value"])


@pytest.mark.xfail(strict=True, reason="measured on this flight: the corrected Cramér-Rao "
                   "intervals hold 0.73 of the 60 truths (0.83 on a hands-off flight); the "
                   "errors are 1.7-2.1 times the bounds")
def test_corrected_intervals_cover_the_truth(bo105):
    derivatives, truth = bo105
    rows = derivatives.set_index("derivative")
    covered = [rows.loc[n, "ci_low"] <= v <= rows.loc[n, "ci_high"]
               for n, v in truth["derivatives"].items()]
    assert np.mean(covered) >= 0.9, np.mean(covered)


@pytest.fixture(scope="module")
def attas():
    frames = attas_aileron_rudder(require(ATTAS / "fAttasAilRud1.mat").parent)
    frame = joined(frames)
    derivatives = estimate_flight(frame, **LATERAL, method="all", lowpass=None,
                                  n_resamples=50).derivatives
    return derivatives.pivot(index="derivative", columns="method", values="value"), \
        derivatives[derivatives["method"] == "ols"].set_index("derivative"), frames


def test_attas_converges_from_least_squares_and_lands_in_its_intervals(attas):
    """Measured: 7 of 10 inside least squares' 95 % intervals. Outside: the damping
    derivatives pdot_p (-2.20 against -2.12) and rdot_r (-0.469 against -0.427), larger in
    magnitude, as errors in variables make them (the noise in least squares' regressors p and
    r biases its slopes toward zero), and pdot_rudder (1.11 against 1.25)."""
    values, ols, _ = attas
    assert set(values.columns) == {"rbfn", "ols", "oem"}
    ols = ols.reindex(values.index)
    inside = values["oem"].between(ols["ci_low"], ols["ci_high"])
    assert inside.sum() >= 7, values
    assert set(inside.index[~inside]) <= {"pdot_p", "rdot_r", "pdot_rudder"}
    for name in ("pdot_p", "rdot_r"):
        assert abs(values.loc[name, "oem"]) > abs(values.loc[name, "ols"])
        assert values.loc[name, "oem"] == pytest.approx(values.loc[name, "ols"], rel=0.12)
    assert values.loc["pdot_p", "oem"] == pytest.approx(-2.196, rel=0.01)
    assert values.loc["rdot_r", "oem"] == pytest.approx(-0.469, rel=0.01)


def test_two_records_of_one_aircraft_in_one_fit(attas):
    values, _, frames = attas
    pooled = estimate_flights(frames, **LATERAL, method="oem", lowpass=None)
    rows = pooled.derivatives.set_index("derivative")["value"]
    assert_allclose(rows[values.index], values["oem"], rtol=1e-9)
    # the second record starts a gap after the first ends
    assert pooled.time.max() < frames[0]["time"].iloc[-1] * 2 + 1.0
    with pytest.raises(EstimationError, match="no flight tables"):
        estimate_flights([], method="oem")


@pytest.mark.parametrize(("options", "message"), [
    ({"outputs": ["X", "M"]}, "neither"),
    ({"outputs": ["pdot"], "inputs": ["r", "theta1c"]}, "p must be among the inputs"),
])
def test_models_it_cannot_build(options, message):
    frame, _ = fly(input_sequence("doublet", spacing=5.0), 22.0, seed=1)
    frame = frame.iloc[::4].reset_index(drop=True)
    with pytest.raises(EstimationError, match=message):
        estimate_flight(frame, method="oem", **options)
