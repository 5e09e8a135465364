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
from flightlog.perturbation_model import input_noise_level
from flightlog.sim.flights import fly, input_sequence
from flightlog.sim.recording import write_recording
from tools.fvsysid import attas_aileron_rudder, joined

ATTAS = SHARED / "flight-data" / "fvsysid"
LATERAL = {"inputs": ["p", "r", "beta", "aileron", "rudder"], "outputs": ["pdot", "rdot"]}


def flown(folder, **options):
    """Output error on the 3211 flight of seed 11 (1 % noise) through MCAP, and its truth."""
    frame, truth = fly(input_sequence("3211", spacing=16.0), 70.0, noise=0.01, seed=11,
                       **options)
    map_path, _ = write_recording(frame, folder / "flight.mcap", truth)
    table = read_flight(folder / "flight.mcap", map_path)
    return estimate_flight(table, method="oem").derivatives, truth


@pytest.fixture(scope="module")
def bo105(tmp_path_factory):
    return flown(tmp_path_factory.mktemp("flight"))


@pytest.fixture(scope="module")
def hands_off(tmp_path_factory):
    """The same flight hands off: the model is then exact (median error 4e-6 noise free)."""
    return flown(tmp_path_factory.mktemp("hands_off"), pilot=None)


def coverage(derivatives, truth):
    """Share of the 60 intervals that hold the true derivative."""
    rows = derivatives.set_index("derivative")
    return np.mean([rows.loc[n, "ci_low"] <= v <= rows.loc[n, "ci_high"]
                    for n, v in truth["derivatives"].items()])


def errors(rows, truth):
    rows = rows.set_index("derivative")
    return np.array([abs(rows.loc[n, "value"] / truth["derivatives"][n] - 1) for n in PRIMARY])


def test_primary_derivatives_within_one_percent(bo105):
    derivatives, truth = bo105
    assert list(derivatives.columns) == COLUMNS and set(derivatives["method"]) == {"oem"}
    assert len(derivatives) == 60
    error = errors(derivatives, truth)
    # measured: median 0.037 %, 90th percentile 0.37 % (1.41 % and 24 % without the
    # rigid-body equations' nonlinear remainder as inputs)
    assert np.median(error) <= 0.01, np.median(error)
    assert np.median(error) <= 0.0018 and np.percentile(error, 90) <= 0.015, error
    rows = derivatives.set_index("derivative")
    assert rows.loc["L_theta1c", "unit"] == "1/s^2"
    assert rows.loc["X_u", "dimensional"] == pytest.approx(2200.0 * rows.loc["X_u", "value"])


def test_intervals_hold_the_noise_on_the_controls(hands_off):
    """1 % noise on every sensor and on the controls, which output error takes as exact. With
    the controls' noise propagated into the bounds the intervals hold 0.833 of the 60 truths
    on this flight (0.783 without; 0.983 when the controls are recorded exactly; 0.93 over
    16 hands-off flights in docs/experiments/maximum_likelihood.md)."""
    assert coverage(*hands_off) >= 0.8, coverage(*hands_off)


def test_corrected_intervals_cover_the_truth(bo105):
    """With the holding pilot, who holds his command over each integration step as the
    recording holds each control: measured, the intervals hold all 60 truths on this flight
    (0.96 over 16 piloted flights in docs/experiments/maximum_likelihood.md)."""
    assert coverage(*bo105) >= 0.9, coverage(*bo105)


def test_input_noise_level_of_a_3211_recorded_at_half_the_table_rate():
    """White noise of 0.01 at 100 Hz on a 3211 (0.1 s ramps), interpolated to 200 Hz: the
    level at every table sample with the same density is 0.01 sqrt(2)."""
    t = np.arange(0.0, 60.0, 0.005)
    signal = np.interp(t, [5.0, 5.1, 6.5, 6.6, 7.5, 7.6, 8.0, 8.1, 8.5, 8.6],
                       [0.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0, -1.0, -1.0, 0.0])
    sensor = t[::2]
    recorded = np.interp(t, sensor, signal[::2] + 0.01 * np.random.default_rng(4).normal(
        size=sensor.size))
    assert input_noise_level(recorded, 2) == pytest.approx(0.01 * np.sqrt(2), rel=0.03)
    assert input_noise_level(signal, 2) == pytest.approx(0.0, abs=1e-12)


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
