"""Filter-error maximum likelihood: a linear model in white process noise with known answers,
the BO 105 in unmeasured turbulence against least squares, and the real ATTAS records.

The linear model is a lateral-directional postulate (states p r, inputs aileron and rudder, a
bias on each state equation), 25 Hz, 60 s, two doublets on each control, process noise
``F = diag(0.1, 0.05)`` [rad/s / sqrt(s)] and 2 % measurement noise: output error takes the
disturbed motion as measurement error, the filter estimates it. The BO 105 flight is the one of
``docs/experiments/maximum_likelihood.md`` (80 kt, Helisim derivatives, a 3211 on each
control, 5 % noise, 0.5 m/s of Dryden turbulence the velocity sensors do not see, through
MCAP), flown here and never fitted to.
"""

import json
import warnings

import numpy as np
import pytest
import threadpoolctl
from fvsysid import SHARED, require
from numpy.testing import assert_allclose

from estimator import ConvergenceError, StateSpaceModel, output_error
from estimator.filter_error import filter_error, turbulence_model
from estimator.state_space import discretize
from flightlog import FlightLogWarning, read_flight
from flightlog.estimation import COLUMNS, PRIMARY, estimate_flight, white_noise_step
from flightlog.sim.flights import fly, input_sequence
from flightlog.sim.recording import write_recording
from tools.fvsysid import attas_aileron_rudder, joined

STATES, INPUTS = ("p", "r"), ("aileron", "rudder")
DT = 0.04  # [s]
#: pdot_p pdot_r pdot_aileron pdot_rudder pdot_0, the same for rdot
TRUE = np.array([-2.0, 0.5, -6.0, 0.3, 0.01, -0.1, -0.4, -0.2, 1.0, 0.005])
DERIVATIVES = [0, 1, 2, 3, 5, 6, 7, 8]
PROCESS_NOISE = np.array([0.1, 0.05])  # [rad/s / sqrt(s)]
#: Turbulent BO 105 flights: one, each taking 10-25 s on two shared cores.
SEEDS = (101,)


@pytest.fixture(autouse=True)
def one_thread():
    # the filter's products are of 2x2 to 14x14 matrices: threads only contend for the cores
    with threadpoolctl.threadpool_limits(1):
        yield


def lateral_model() -> StateSpaceModel:
    places = {}
    for row, output in enumerate(("pdot", "rdot")):
        for name in STATES + INPUTS:
            matrix, column = ("A", STATES.index(name)) if name in STATES else \
                ("B", INPUTS.index(name))
            places[f"{output}_{name}"] = [(matrix, row, column, 1.0)]
        places[f"{output}_0"] = [("bx", row, 0, 1.0)]
    return StateSpaceModel.build(STATES, INPUTS, STATES, places, {"C": np.eye(2)})


def doublets() -> np.ndarray:
    t = np.arange(0.0, 60.0, DT)

    def doublet(start, width):
        return ((t > start) & (t < start + width)).astype(float) - \
            ((t > start + width) & (t < start + 2 * width))

    return np.column_stack([0.2 * (doublet(2, 1.0) + doublet(30, 0.7)),
                            0.2 * (doublet(15, 1.5) + doublet(45, 1.0))])


def disturbed(model, u, seed):
    """The model's states under white process noise, measured with 2 % noise."""
    rng = np.random.default_rng(seed)
    phi, gamma = discretize(model, TRUE, DT)
    forcing = np.column_stack([u, np.ones(len(u))]) @ gamma.T + \
        rng.normal(size=(len(u), 2)) * PROCESS_NOISE * np.sqrt(DT)
    x = np.zeros((len(u), 2))
    for k in range(len(u) - 1):
        x[k + 1] = phi @ x[k] + forcing[k]
    return x + 0.02 * x.std(axis=0) * rng.normal(size=x.shape)


@pytest.fixture(scope="module")
def fits():
    """Output error and filter error on eight seeds."""
    model, u = lateral_model(), doublets()
    with threadpoolctl.threadpool_limits(1):
        out = []
        for seed in range(8):
            z = disturbed(model, u, seed)
            out.append((output_error(model, [(u, z)], TRUE, DT, max_iterations=200),
                        filter_error(model, [(u, z)], TRUE, DT)))
    return out


def test_process_noise_is_estimated(fits):
    f = np.array([fem.value[len(TRUE):] for _, fem in fits])
    # measured: mean 0.1077 and 0.0499, each seed within 11 %
    assert_allclose(f.mean(axis=0), PROCESS_NOISE, rtol=0.12)
    assert_allclose(f, np.broadcast_to(PROCESS_NOISE, f.shape), rtol=0.2)
    assert fits[0][1].parameters[len(TRUE):] == ("F_p", "F_r")


def test_filter_error_beats_output_error_in_process_noise(fits):
    fem = np.median([np.median(abs(f.value[DERIVATIVES] / TRUE[DERIVATIVES] - 1))
                     for _, f in fits])
    oem = np.median([np.median(abs(o.value[DERIVATIVES] / TRUE[DERIVATIVES] - 1))
                     for o, _ in fits])
    # measured: median of the seeds' median errors 0.164 against output error's 0.317
    assert fem <= 0.25, fem
    assert fem <= 0.7 * oem, (fem, oem)


def test_cramer_rao_intervals_cover_the_truth(fits):
    z = np.concatenate([(f.value[:len(TRUE)] - TRUE) / f.std[:len(TRUE)] for _, f in fits])
    # measured: 0.975 of 80 inside the 95 % intervals; the errors' root mean square 0.98 of
    # the standard deviations (the bounds neither too wide nor too narrow)
    assert np.mean(abs(z) <= 1.96) >= 0.9, np.mean(abs(z) <= 1.96)
    assert 0.8 <= np.sqrt(np.mean(z**2)) <= 1.25, np.sqrt(np.mean(z**2))
    for _, f in fits:
        assert f.converged and f.cost == min(f.history)
        assert f.noise_covariance.shape == (2, 2) and len(f.fits) == 1


def test_turbulence_model_feeds_the_gust_through_the_aerodynamic_columns():
    places = {"Z_w": [("A", 0, 0, 2.0), ("C", 1, 0, 3.0)], "M_q": [("A", 1, 1, 1.0)],
              "Z_c": [("B", 0, 0, 1.0), ("D", 1, 0, 1.0)]}
    model = StateSpaceModel.build(("w", "q"), ("c",), ("w", "Z"), places,
                                  {"A": [[0.0, 40.0], [0.0, 0.0]], "C": [[1.0, 0.0],
                                                                         [0.0, 0.0]]})
    gusty = turbulence_model(model, ["w"])
    assert gusty.states == ("w", "q", "gust:w")
    assert gusty.parameters == ("Z_w", "M_q", "Z_c", "gust:w_pole")
    m = gusty.matrices(np.array([-0.7, -1.5, 4.0, -0.5]))
    # the aerodynamics see w - w_g; the kinematic 40 q and the sensor of w do not
    assert_allclose(m["A"], [[-1.4, 40.0, 1.4], [0.0, -1.5, 0.0], [0.0, 0.0, -0.5]])
    assert_allclose(m["C"], [[1.0, 0.0, 0.0], [-2.1, 0.0, 2.1]])
    assert_allclose(m["B"], [[4.0], [0.0], [0.0]])
    assert_allclose(m["D"], [[0.0], [4.0]])


@pytest.mark.parametrize(("options", "match"), [
    ({"process_noise": ["beta"]}, "process noise needs states"),
    ({"process_noise": []}, "process noise needs states"),
    ({"f0": np.ones(3)}, "2 start values of F needed"),
    ({"residuals": "red"}, "residuals must be one of"),
    ({"between": ["held"]}, "between must be one of"),
])
def test_invalid_options(options, match):
    model, u = lateral_model(), doublets()[:200]
    with pytest.raises(ValueError, match=match):
        filter_error(model, [(u, np.zeros((200, 2)))], TRUE, DT, **options)


def test_invalid_records_and_start_values():
    model, u = lateral_model(), doublets()[:200]
    with pytest.raises(ValueError, match="10 start values needed, got 3"):
        filter_error(model, [(u, np.zeros((200, 2)))], TRUE[:3], DT)
    with pytest.raises(ValueError, match=r"outputs \(n, 2\)"):
        filter_error(model, [(u, np.zeros((200, 3)))], TRUE, DT)


def test_no_convergence_is_an_error_that_says_how_far_it_got():
    model, u = lateral_model(), doublets()
    start = TRUE * (1 + 0.3 * np.random.default_rng(0).normal(size=TRUE.size))
    with pytest.raises(ConvergenceError, match=r"did not converge in 1 iterations \(the last "
                       r"step moved a parameter by .* of its Cramér-Rao bound"):
        filter_error(model, [(u, disturbed(model, u, 0))], start, DT, max_iterations=1)


@pytest.fixture(scope="module")
def turbulent(tmp_path_factory):
    """Filter error (`flightlog estimate --method fem`) and least squares on BO 105 flights
    in turbulence: each one's median error of the primary derivatives."""
    folder = tmp_path_factory.mktemp("turbulent")
    errors = {"fem": [], "ols": []}
    for seed in SEEDS:
        frame, truth = fly(input_sequence("3211", spacing=16.0), 70.0, noise=0.05,
                           turbulence=0.5, velocity="inertial", seed=seed)
        path = folder / f"flight{seed}.mcap"
        map_path, truth_path = write_recording(frame, path, truth)
        derivatives = json.loads(truth_path.read_text())["derivatives"]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FlightLogWarning)
            table = read_flight(path, map_path)
            errors["ols"].append(median_error(estimate_flight(table, method="ols").derivatives,
                                              derivatives))
        with threadpoolctl.threadpool_limits(1):
            fem = estimate_flight(table, method="fem").derivatives
        errors["fem"].append(median_error(fem, derivatives))
    # velocities and attitude at 50 Hz in the 200 Hz table: one sample in four is white
    assert white_noise_step(table, ["u", "p", "X", "theta0"], 0.005) == 4
    assert white_noise_step(table, ["p", "X"], 0.005) == 2
    return fem, errors


def median_error(rows, truth):
    rows = rows.set_index("derivative")
    return float(np.median([abs(rows.loc[n, "value"] / truth[n] - 1) for n in PRIMARY]))


@pytest.mark.slow
def test_filter_error_in_turbulence_within_a_quarter_of_least_squares(turbulent):
    fem, errors = turbulent
    assert list(fem.columns) == COLUMNS and set(fem["method"]) == {"fem"} and len(fem) == 60
    assert (fem["std"] > 0).all()
    # measured on this flight: 4.7 % against least squares' 44.1 % (0.11 of it; output error
    # 5.1 %); on seeds 100, 102, 103: 5.8 %, 2.9 %, 3.7 % against 51.0 %, 40.0 %, 28.1 %
    assert np.mean(errors["fem"]) <= 0.25 * np.mean(errors["ols"]), errors
    assert np.mean(errors["fem"]) <= 0.09, errors
    assert np.mean(errors["ols"]) >= 0.35, errors


def test_attas_lands_in_the_least_squares_intervals():
    """Jategaonkar's (2015) ATTAS aileron/rudder records fAttasAilRud1 and fAttasAilRud2 (four
    30 s records; states p r, inputs beta, aileron, rudder, biases; channels as in
    ``tests/test_output_error_flights.py``): filter error converges from least squares and,
    measured, lands inside all ten of its 95 % intervals, where output error leaves three
    (pdot_p, rdot_r, pdot_rudder)."""
    folder = require(SHARED / "flight-data" / "fvsysid" / "fAttasAilRud1.mat").parent
    frame = joined(attas_aileron_rudder(folder))
    lateral = {"inputs": ["p", "r", "beta", "aileron", "rudder"], "outputs": ["pdot", "rdot"],
               "lowpass": None}
    ols = estimate_flight(frame, method="ols", **lateral).derivatives.set_index("derivative")
    fem = estimate_flight(frame, method="fem", **lateral).derivatives.set_index("derivative")
    inside = fem["value"].between(ols["ci_low"], ols["ci_high"])
    assert inside.all(), fem["value"][~inside]
    # measured: pdot_p -2.155 (least squares -2.123, output error -2.196), rdot_r -0.438
    # (-0.427, -0.469), pdot_rudder 1.237 (1.252, 1.110)
    assert_allclose(fem.loc[["pdot_p", "rdot_r", "pdot_rudder"], "value"],
                    [-2.155, -0.438, 1.237], atol=0.01)
