"""Baselines: equation-error OLS with standard errors, finite differences on trim sweeps,
error measures."""

import numpy as np
import pytest
import scipy.signal
from estimator_data import eq6_noise, simulate_bo105
from numpy.testing import assert_allclose

from estimator import (
    delta_derivatives,
    equation_error,
    error_norm,
    lowpass,
    r2_score,
    theil_inequality,
    trim_sweep_derivative,
)
from estimator.uncertainty import block_length

COEF = np.array([-2.0, 0.7, 3.5])


def regression_data(seed, n=400, noise=0.1):
    """Fixed correlated design, noise drawn from ``seed``."""
    X = np.random.default_rng(12345).normal(size=(n, 3)) @ [[1.0, 0.4, 0.0], [0.0, 1.0, 0.3],
                                                            [0.0, 0.0, 1.0]]
    rng = np.random.default_rng(seed)
    return X, 1.5 + X @ COEF + noise * rng.standard_normal(n)


def test_ols_recovers_known_coefficients_exactly_without_noise():
    X, y = regression_data(0, noise=0.0)
    table = equation_error(X, y, input_names=("p", "r", "da"), output_names=("pdot",))
    assert table.derivative == ("pdot_p", "pdot_r", "pdot_da")
    assert_allclose(table.value, COEF, rtol=1e-12)
    assert_allclose(table.std, 0.0, atol=1e-12)
    assert table.method == "ols"


def test_ols_standard_errors_match_the_monte_carlo_spread():
    estimates, errors, covered = [], [], []
    for seed in range(300):
        X, y = regression_data(seed)
        table = equation_error(X, y)
        estimates.append(table.value)
        errors.append(table.std)
        covered.append((table.ci_low <= COEF) & (COEF <= table.ci_high))
    # measured: spread / mean standard error 0.95-1.06, coverage 0.937-0.963
    assert_allclose(np.std(estimates, axis=0), np.mean(errors, axis=0), rtol=0.1)
    assert_allclose(np.mean(covered, axis=0), 0.95, atol=0.03)


def test_ols_standard_errors_allow_for_coloured_residuals():
    """AR(1) residuals (correlation 0.9 per sample) on AR(1) regressors (0.95): white-noise
    standard errors are far too small; the coloured-residual ones come close (some
    shortfall remains: with correlation this strong 2000 samples hold only about 150
    independent ones, and the covariance is itself estimated from them)."""
    X = scipy.signal.lfilter([1.0], [1.0, -0.95],
                             np.random.default_rng(7).normal(size=(2000, 3)), axis=0)
    covered = {"coloured": [], "white": []}
    for seed in range(200):
        noise = scipy.signal.lfilter([1.0], [1.0, -0.9],
                                     np.random.default_rng(seed).standard_normal(2000))
        y = 1.5 + X @ COEF + noise
        for kind, hits in covered.items():
            table = equation_error(X, y, residuals=kind)
            hits.append((table.ci_low <= COEF) & (COEF <= table.ci_high))
    coverage = {kind: np.mean(hits) for kind, hits in covered.items()}
    # measured: coloured 0.885 (531 of 600), white 0.405 (243)
    assert 0.85 <= coverage["coloured"] <= 0.98 and coverage["white"] < 0.6, coverage
    # within three binomial standard deviations of what was measured
    assert coverage["coloured"] == pytest.approx(0.885, abs=0.04), coverage
    assert coverage["white"] == pytest.approx(0.405, abs=0.06), coverage


def test_coloured_standard_errors_are_the_bartlett_sum_of_score_autocovariances():
    X, _ = regression_data(0)
    noise = scipy.signal.lfilter([1.0], [1.0, -0.8], np.random.default_rng(3).standard_normal(400))
    y = 1.5 + X @ COEF + noise
    table = equation_error(X, y)
    design = np.column_stack([np.ones(len(X)), X])
    scores = design * (y - design @ np.linalg.lstsq(design, y, rcond=None)[0])[:, None]
    lags = block_length(scores[:, :1] / design[:, :1])
    middle = scores.T @ scores
    for k in range(1, lags + 1):
        cross = scores[k:].T @ scores[:-k]
        middle += (1 - k / (lags + 1)) * (cross + cross.T)
    inverse = np.linalg.inv(design.T @ design)
    covariance = inverse @ middle @ inverse * len(X) / (len(X) - 4)
    assert lags > 1
    assert_allclose(table.std, np.sqrt(np.diag(covariance)[1:]), rtol=1e-10)


@pytest.mark.slow
def test_ols_intervals_on_a_simulated_record_before_and_after_a_lowpass():
    """5 % Eq. 6 noise on the outputs of the simulated BO 105 at 25 Hz, 16 seeds x 60.

    Low-passed, the residuals are coloured: the classical residual-variance standard errors
    (``residuals="white"``) are then far too small, the default ones are not.
    """
    covered = {(None, "coloured"): [], (2.0, "coloured"): [], (2.0, "white"): []}
    for seed in range(16):
        record = simulate_bo105(seed, rate=25, noise=0.0)
        outputs = eq6_noise(record.outputs, 0.05, np.random.default_rng(100 + seed))
        truth = record.derivatives.ravel()
        for (cutoff, residuals), hits in covered.items():
            X, Y = record.inputs, outputs
            if cutoff:
                X, Y = lowpass(X, 25.0, cutoff), lowpass(Y, 25.0, cutoff)
            table = equation_error(X, Y, residuals=residuals)
            hits.append((table.ci_low <= truth) & (truth <= table.ci_high))
    coverage = {key: np.mean(hits) for key, hits in covered.items()}
    # measured, of 960: 0.950 as recorded (912), 0.941 low-passed at 2 Hz (903); white
    # standard errors low-passed 0.558 (536)
    assert 0.90 <= coverage[None, "coloured"] <= 0.98, coverage
    assert 0.90 <= coverage[2.0, "coloured"] <= 0.98, coverage
    assert coverage[2.0, "white"] < 0.6, coverage
    # and the README's figures, within three binomial standard deviations
    assert coverage[None, "coloured"] == pytest.approx(0.950, abs=0.02), coverage
    assert coverage[2.0, "coloured"] == pytest.approx(0.941, abs=0.025), coverage
    assert coverage[2.0, "white"] == pytest.approx(0.558, abs=0.05), coverage


def test_ols_output_scale_and_two_outputs():
    X, y = regression_data(1)
    table = equation_error(X, np.column_stack([y, -y]), output_scale=[2.0, 1.0])
    assert_allclose(table.value[:3], -2.0 * table.value[3:], rtol=1e-12)
    assert_allclose(table.std[:3], 2.0 * table.std[3:], rtol=1e-12)


@pytest.mark.parametrize(
    ("X", "y", "match"),
    [
        (np.ones((3, 3)), np.ones(3), "more samples than parameters"),
        (np.ones((10, 2)), np.ones(9), "samples but y has"),
    ],
)
def test_ols_invalid_input(X, y, match):
    with pytest.raises(ValueError, match=match):
        equation_error(X, y)


def test_trim_sweep_derivative_exact_on_quadratic_with_uneven_spacing():
    speed = np.array([0.0, 5.0, 12.0, 20.0, 31.0, 45.0, 70.0])
    force = 0.02 * speed**2 - 0.5 * speed + 3.0
    shuffled = np.array([3, 0, 6, 1, 5, 2, 4])
    slope = trim_sweep_derivative(speed[shuffled], force[shuffled])
    assert_allclose(slope, 0.04 * speed[shuffled] - 0.5, atol=1e-12)


@pytest.mark.parametrize(
    ("sweep", "values", "match"),
    [([0.0, 1.0], [1.0, 2.0], ">= 3 trim points"),
     ([0.0, 1.0, 1.0], [1.0, 2.0, 3.0], "distinct")],
)
def test_trim_sweep_derivative_invalid(sweep, values, match):
    with pytest.raises(ValueError, match=match):
        trim_sweep_derivative(sweep, values)


def test_error_norm_is_eq7():
    reference = np.array([1.0, 2.0, 2.0])
    assert error_norm(reference, reference) == 0.0
    assert_allclose(error_norm(reference + [0.0, 0.0, 0.75], reference), np.sqrt(0.25))
    with pytest.raises(ValueError, match="differs from reference"):
        error_norm(reference, reference[:2])


def test_theil_inequality_and_r2():
    z = np.sin(np.linspace(0, 6, 200))
    assert theil_inequality(z, z) == 0.0
    assert_allclose(theil_inequality(z, -z), 1.0)
    assert_allclose(theil_inequality(z, 0.5 * z), 1 / 3)
    assert_allclose(r2_score(z, z), 1.0)


def trim_sweep_force(speed):
    """Side force along a trim sweep: large at low speed (inflow), fading with speed. [N]"""
    return 200.0 * np.exp(-speed / 20.0) + 0.05 * speed**2


def test_delta_method_beats_finite_differences_on_a_noisy_trim_sweep():
    """Seed paper Tables 1-2 setting: 70 trim speeds, 35 for training, 5 % Eq. 6 noise."""
    speed = np.linspace(0.0, 70.0, 70)
    train = slice(None, None, 2)
    reference = trim_sweep_derivative(speed, trim_sweep_force(speed))[train]
    rbfn, fd = [], []
    for seed in range(5):
        rng = np.random.default_rng(seed)
        force = trim_sweep_force(speed) * (1.0 + 0.1 * rng.random(70) - 0.05)
        table = delta_derivatives(speed[train, None], force[train], input_names=("u",),
                                  uncertainty="none", random_state=0)
        rbfn.append(error_norm(table.traces[:, 0], reference))
        fd.append(error_norm(trim_sweep_derivative(speed[train], force[train]), reference))
    # measured (Eq. 7, mean of 5 seeds): delta method 0.52, finite differences 0.74
    assert np.mean(rbfn) < 0.8 * np.mean(fd)


def test_trim_controls_that_follow_speed_are_flagged():
    speed = np.linspace(0.0, 70.0, 35)
    X = np.column_stack([speed, 0.1 + 2e-3 * (speed - 35.0) ** 2 / 35.0, -1e-3 * speed])
    table = delta_derivatives(X, trim_sweep_force(speed), uncertainty="none", random_state=0,
                              input_names=("u", "theta0", "theta1s"))
    assert list(table.identifiable) == [False, True, False]
    assert "most correlated: theta1s" in table.note[0]
