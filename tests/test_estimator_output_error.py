"""Output-error maximum likelihood on a linear model with known parameters.

The model is the ATTAS lateral-directional postulate of Jategaonkar (2015, sec. 4.19): states
p r, inputs aileron, rudder and beta, outputs p r pdot rdot, a bias on each state equation;
25 Hz, 40 s, an aileron and a rudder doublet, Gaussian noise of 5 % of each output's spread.
"""

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from numpy.testing import assert_allclose

from estimator import ConvergenceError, StateSpaceModel, output_error
from estimator.output_error import _input_noise_middle
from estimator.state_space import _augmented, discretize, response

STATES, INPUTS = ("p", "r"), ("aileron", "rudder", "beta")
DT = 0.04  # [s]
#: pdot_p pdot_r pdot_aileron pdot_rudder pdot_beta pdot_0, the same for rdot
TRUE = np.array([-2.0, 0.5, -6.0, 0.3, -3.0, 0.01, -0.1, -0.4, -0.2, 1.0, -2.0, 0.005])


def lateral_model() -> StateSpaceModel:
    places = {}
    for row, output in enumerate(("pdot", "rdot")):
        for name in STATES + INPUTS:
            if name in STATES:
                column = STATES.index(name)
                places[f"{output}_{name}"] = [("A", row, column, 1.0),
                                              ("C", 2 + row, column, 1.0)]
            else:
                column = INPUTS.index(name)
                places[f"{output}_{name}"] = [("B", row, column, 1.0),
                                              ("D", 2 + row, column, 1.0)]
        places[f"{output}_0"] = [("bx", row, 0, 1.0), ("by", 2 + row, 0, 1.0)]
    return StateSpaceModel.build(STATES, INPUTS, ("p", "r", "pdot", "rdot"), places,
                                 {"C": np.vstack([np.eye(2), np.zeros((2, 2))])})


@pytest.fixture(scope="module")
def flight():
    model = lateral_model()
    t = np.arange(0.0, 40.0, DT)
    doublet = ((t > 2) & (t < 3)).astype(float) - ((t > 3) & (t < 4))
    rudder = ((t > 20) & (t < 22)).astype(float) - ((t > 22) & (t < 24))
    u = np.column_stack([0.05 * doublet, 0.05 * rudder, np.zeros_like(t)])
    # beta follows the yaw rate, as a measured sideslip would
    u[:, 2] = 0.3 * response(model, TRUE, u, np.zeros(2), DT).outputs[:, 1]
    return model, u, response(model, TRUE, u, np.zeros(2), DT).outputs


def noisy(clean, seed, coloured=False):
    rng = np.random.default_rng(seed)
    noise = rng.normal(size=clean.shape)
    if coloured:  # sensor noise through a 2 Hz fourth-order filter
        noise = scipy.signal.sosfilt(scipy.signal.butter(4, 2.0, fs=1 / DT, output="sos"),
                                     noise, axis=0)
    return clean + noise / noise.std(axis=0) * 0.05 * clean.std(axis=0)


def test_exact_data_give_the_parameters_from_a_start_20_percent_off(flight):
    model, u, clean = flight
    start = TRUE * (1 + 0.2 * np.random.default_rng(0).normal(size=TRUE.size))
    result = output_error(model, [(u, clean + 1e-9 * np.random.default_rng(1).normal(
        size=clean.shape))], start, DT)
    assert result.converged and result.iterations <= 10, result.iterations  # measured 6
    assert_allclose(result.value, TRUE, rtol=1e-5, atol=1e-8)
    assert result.history[-1] < result.history[0]
    assert_allclose(result.x0, [[0.0, 0.0]], atol=1e-8)


@pytest.fixture(scope="module")
def coverage(flight):
    """16 noise seeds, white and coloured noise: how often the 95 % intervals hold the truth."""
    model, u, clean = flight
    covered = {"white": [], "coloured, bound alone": [], "coloured, corrected": []}
    errors = []
    for seed in range(16):
        white = output_error(model, [(u, noisy(clean, seed))], TRUE, DT, residuals="white")
        covered["white"] += list(abs(white.value - TRUE) <= 1.96 * white.std)
        errors += list(abs(white.value / TRUE - 1))
        coloured = output_error(model, [(u, noisy(clean, seed, coloured=True))], TRUE, DT)
        covered["coloured, corrected"] += list(abs(coloured.value - TRUE) <= 1.96 * coloured.std)
        covered["coloured, bound alone"] += list(
            abs(coloured.value - TRUE) <= 1.96 * coloured.std_white)
    return {name: np.mean(c) for name, c in covered.items()}, np.array(errors)


def test_cramer_rao_intervals_cover_with_white_noise(coverage):
    covered, errors = coverage
    # measured, of 192: 0.943; median error 0.34 %
    assert 0.90 <= covered["white"] <= 0.98, covered
    assert abs(covered["white"] - 0.943) <= 0.03, covered
    assert np.median(errors) <= 0.01, np.median(errors)


def test_coloured_residual_correction(coverage):
    """Morelli-Klein: the bound alone covers half the time in coloured noise; corrected, 0.90."""
    covered, _ = coverage
    assert covered["coloured, bound alone"] <= 0.65, covered  # measured 0.542
    assert 0.88 <= covered["coloured, corrected"] <= 0.98, covered  # measured 0.896
    assert abs(covered["coloured, corrected"] - 0.896) <= 0.03, covered


def test_two_records_share_the_parameters_and_keep_their_initial_states(flight):
    model, u, clean = flight
    second = response(model, TRUE, u[:500], np.array([0.05, -0.02]), DT).outputs
    result = output_error(model, [(u, noisy(clean, 3)), (u[:500], noisy(second, 4))], TRUE, DT)
    assert result.x0.shape == (2, 2)
    assert_allclose(result.x0[1], [0.05, -0.02], atol=3e-3)
    assert (abs(result.value - TRUE) <= 4 * result.std).all()


def test_collinear_inputs_are_flagged(flight):
    model, u, clean = flight
    twin = u.copy()
    twin[:, 1] = u[:, 0] + 1e-3 * np.random.default_rng(5).normal(size=len(u))
    data = response(model, TRUE, twin, np.zeros(2), DT).outputs
    result = output_error(model, [(twin, noisy(data, 6))], TRUE, DT)
    pairs = {frozenset(pair[:2]) for pair in result.correlated}
    assert frozenset({"pdot_aileron", "pdot_rudder"}) in pairs
    assert all(abs(pair[2]) > 0.9 for pair in result.correlated)
    table = result.derivative_table({"pdot_aileron": ("pdot", "aileron")})
    assert "correlated with pdot_rudder" in table.note[0]


def test_no_convergence_is_an_error(flight):
    model, u, clean = flight
    with pytest.raises(ConvergenceError, match="did not converge in 1 iterations"):
        output_error(model, [(u, noisy(clean, 7))], TRUE * 1.5, DT, max_iterations=1)
    diverging = TRUE.copy()
    diverging[0] = 1e3  # pdot_p: a root of +1000/s overflows in 40 s
    with pytest.raises(ConvergenceError, match="non-finite response"):
        output_error(model, [(u, clean)], diverging, DT)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"theta0": TRUE[:3]}, "12 start values needed"),
    ({"residuals": "red"}, "residuals must be one of"),
    ({"between": "cubic"}, "between must be one of"),
    ({"noise": "pink"}, "noise must be one of"),
    ({"input_noise": [0.1, 0.1]}, "one standard deviation per input"),
])
def test_bad_requests(flight, kwargs, message):
    model, u, clean = flight
    arguments = {"theta0": TRUE} | kwargs
    with pytest.raises(ValueError, match=message):
        output_error(model, [(u, clean)], dt=DT, **arguments)


def test_response_is_scipys_zero_order_hold():
    model = lateral_model()
    rng = np.random.default_rng(8)
    u = rng.normal(size=(200, 3))
    ours = response(model, TRUE, u, np.array([0.1, -0.2]), DT).outputs
    m = model.matrices(TRUE)
    system = scipy.signal.cont2discrete(
        (m["A"], np.column_stack([m["B"], m["bx"]]), m["C"],
         np.column_stack([m["D"], m["by"]])), DT, method="zoh")
    _, theirs, _ = scipy.signal.dlsim(system[:4] + (DT,), np.column_stack([u, np.ones(200)]),
                                      x0=[0.1, -0.2])
    assert_allclose(ours, theirs, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize(("dt", "bound"), [(0.005, 1e-14), (0.04, 2e-9)])
def test_sensitivities_of_the_transition_are_scipys_frechet_derivatives(dt, bound):
    """Four-point quadrature against ``scipy.linalg.expm_frechet``, a 13.7/s root: measured
    3.5e-16 at 200 Hz and 7.8e-10 at 25 Hz (|A| dt = 0.55)."""
    rng = np.random.default_rng(0)
    n = 4
    a = rng.normal(size=(n, n))
    a *= 13.7 / np.abs(np.linalg.eigvals(a)).max()
    places = {f"a{i}{j}": [("A", i, j, 1.0)] for i in range(n) for j in range(n)}
    places |= {f"b{i}": [("B", i, 0, 1.0)] for i in range(n)}
    model = StateSpaceModel.build([f"x{i}" for i in range(n)], ["u0", "u1"], ["x0"], places,
                                  {"B": 20 * rng.normal(size=(n, 2)), "C": np.eye(1, n)})
    theta = np.r_[a.ravel(), rng.normal(size=n)]
    _, _, d_phi, d_gamma = discretize(model, theta, dt, derivatives=True)
    m = model.matrices(theta)
    worst = 0.0
    for j in range(len(theta)):
        direction = _augmented(model.basis["A"][j], model.basis["B"][j], model.basis["bx"][j])
        _, exact = scipy.linalg.expm_frechet(_augmented(m["A"], m["B"], m["bx"]) * dt,
                                             direction * dt)
        ours = np.hstack([d_phi[j], d_gamma[j]])
        worst = max(worst, np.abs(ours - exact[:n]).max() / np.abs(exact[:n]).max())
    assert worst <= bound, worst


def test_sensitivities_match_finite_differences(flight):
    model, u, _ = flight
    x0 = np.array([0.02, -0.01])
    exact = response(model, TRUE, u[:300], x0, DT, sensitivity=True).sensitivity
    for j in (0, 4, 5, 12):  # pdot_p, pdot_beta, pdot_0, the initial p
        step = 1e-6
        theta, start = TRUE.copy(), x0.copy()
        if j < len(TRUE):
            theta[j] += step
        else:
            start[j - len(TRUE)] += step
        moved = response(model, theta, u[:300], start, DT).outputs
        numeric = (moved - response(model, TRUE, u[:300], x0, DT).outputs) / step
        assert_allclose(exact[:, :, j].T, numeric, atol=1e-5 * np.abs(numeric).max())


@pytest.mark.parametrize("between", ["held", ["linear", "held", "linear"]])
def test_input_noise_term_is_the_response_to_each_input_sample(between):
    """The adjoint's ``sum_j H_j^T Sigma_u H_j`` against ``H_j`` taken sample by sample:
    the change of ``sum_k S_k^T R^-1 y_k`` when one input sample moves by one."""
    model = lateral_model()
    rng = np.random.default_rng(3)
    u = rng.normal(size=(40, 3))
    x0 = np.array([0.1, -0.1])
    fitted = response(model, TRUE, u, x0, DT, sensitivity=True, between=between)
    whitener = np.diag([2.0, 3.0, 0.5, 0.7])
    sigma = np.array([0.1, 0.2, 0.05])
    kinds = [between] * 3 if isinstance(between, str) else between
    ours = _input_noise_middle(model, TRUE, [fitted], whitener, DT, kinds, sigma, TRUE.size)
    weights = np.tensordot(whitener.T @ whitener, fitted.sensitivity, axes=(1, 0))
    base = fitted.outputs
    expected = np.zeros_like(ours)
    for j in range(len(u)):
        for i in range(3):
            moved = u.copy()
            moved[j, i] += 1.0
            change = response(model, TRUE, moved, x0, DT, between=between).outputs - base
            h = np.tensordot(weights, change.T, axes=([0, 1], [0, 1]))
            expected += sigma[i] ** 2 * np.outer(h, h)
    assert_allclose(ours, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())


def test_input_noise_in_the_bounds(flight):
    """Noise of 5 % of each input's spread on the measured inputs, besides the outputs': the
    likelihood takes the inputs as exact and the corrected intervals hold 0.755 of the truths
    (of 192); with the inputs' noise propagated into the bounds 0.974 (the residual-based
    term sees a part of it as well)."""
    model, u, clean = flight
    sigma = 0.05 * u.std(axis=0)
    covered = {"exact inputs assumed": [], "input noise": []}
    for seed in range(16):
        measured = u + sigma * np.random.default_rng(100 + seed).standard_normal(u.shape)
        z = noisy(clean, seed)
        for name, noise in (("exact inputs assumed", None), ("input noise", sigma)):
            result = output_error(model, [(measured, z)], TRUE, DT, input_noise=noise)
            covered[name] += list(abs(result.value - TRUE) <= 1.96 * result.std)
    covered = {name: np.mean(c) for name, c in covered.items()}
    assert covered["exact inputs assumed"] <= 0.8, covered
    assert abs(covered["input noise"] - 0.974) <= 0.02, covered
