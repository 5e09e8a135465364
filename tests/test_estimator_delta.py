"""Delta method (seed paper Eq. 3, steps 1-7): analytic and simulated cases with known slopes."""

import warnings

import numpy as np
import pytest
from estimator_data import INPUTS, OUTPUTS, eq6_noise, mildly_nonlinear, simulate_bo105
from numpy.testing import assert_allclose
from sklearn.linear_model import LinearRegression

from estimator import (
    PAPER_DELTAS,
    RBFN,
    delta_derivatives,
    error_norm,
    resolve_deltas,
    trim_sweep_derivative,
)
from estimator.delta import _predict_traces, _rbfn_traces
from estimator.result import COLUMNS


def test_sine_trace_follows_cosine_including_ends():
    x = np.linspace(0.0, np.pi, 100)[:, None]
    table = delta_derivatives(x[::2], 0.8 * np.sin(x[::2, 0]), uncertainty="none",
                              random_state=0)
    assert_allclose(table.traces[:, 0], 0.8 * np.cos(x[::2, 0]), atol=0.01)
    assert_allclose(table.traces[[0, -1], 0], [0.8, -0.8], atol=0.01)


def test_sine_with_one_percent_eq6_noise_beats_finite_differences():
    x = np.linspace(0.0, np.pi, 100)
    noisy = eq6_noise(0.8 * np.sin(x), 0.01, np.random.default_rng(0))
    exact = 0.8 * np.cos(x[::2])
    table = delta_derivatives(x[::2, None], noisy[::2], uncertainty="none", random_state=0)
    rbfn_error = error_norm(table.traces[:, 0], exact)
    fd_error = error_norm(trim_sweep_derivative(x[::2], noisy[::2]), exact)
    # measured (Eq. 7): RBFN 0.071, finite differences 0.237 (seed 0)
    assert rbfn_error < 0.1
    assert rbfn_error < 0.5 * fd_error
    assert_allclose(table.traces[[0, -1], 0], [0.8, -0.8], atol=0.02)


def test_linear_correlated_inputs_recover_all_60_derivatives():
    record = simulate_bo105(4, rate=50, noise=0.0)
    rng = np.random.default_rng(4)
    outputs = eq6_noise(record.outputs, 0.05, rng)
    table = delta_derivatives(record.inputs, outputs, input_names=INPUTS,
                              output_names=OUTPUTS, uncertainty="none", random_state=0)
    truth = record.derivatives.ravel()
    big = np.abs(truth) > 0.05 * np.abs(record.derivatives).max(axis=1).repeat(10)
    relative = np.abs(table.value[big] / truth[big] - 1)
    # measured: median 0.14 %, largest 8.6 % (Y_theta1c, Y_theta0tr: weak side-force cues)
    assert np.median(relative) < 0.02
    assert np.median(relative) < 0.005  # about three times what was measured
    assert_allclose(table.value[big], truth[big], rtol=0.1)


def test_mildly_nonlinear_trace_matches_known_partials():
    X, y, gradient = mildly_nonlinear()
    table = delta_derivatives(X, y, input_names=("p", "r", "theta1c"), uncertainty="none",
                              random_state=0)
    # measured: within 0.8 % of the mean partials, trace rms error 1.7 %, correlation 0.999
    assert_allclose(table.value, gradient.mean(axis=0), rtol=0.03)
    # d/dp varies with p along the record; the trace follows it
    rms = np.sqrt(np.mean((table.traces[:, 0] - gradient[:, 0]) ** 2))
    assert rms < 0.05 * np.sqrt(np.mean(gradient[:, 0] ** 2))
    assert np.corrcoef(table.traces[:, 0], gradient[:, 0])[0, 1] > 0.99
    # measured: 1 - correlation 0.00094; three times that
    assert np.corrcoef(table.traces[:, 0], gradient[:, 0])[0, 1] > 0.997


def test_fast_rbfn_differences_equal_perturbed_predict():
    X, y, _ = mildly_nonlinear()
    model = RBFN(random_state=0).fit(X, np.column_stack([y, y**2]))
    deltas = resolve_deltas(X, ("p", "r", "theta1c"))
    fast, _ = _rbfn_traces(model, X, deltas)
    assert_allclose(fast, _predict_traces(model, X, deltas), rtol=1e-6, atol=1e-8)


def test_any_regressor_and_fitted_models_are_accepted():
    X, y, gradient = mildly_nonlinear()
    fitted = delta_derivatives(X, LinearRegression().fit(X, y))
    assert np.all(np.isnan(fitted.std))
    assert "without its targets" in fitted.note[0]
    refit = delta_derivatives(X, y, estimator=LinearRegression(), n_resamples=20,
                              random_state=0)
    assert_allclose(refit.value, fitted.value, rtol=1e-9)
    assert np.all(refit.std > 0)
    assert_allclose(refit.model.predict(X), LinearRegression().fit(X, y).predict(X),
                    rtol=1e-12)


def test_table_keeps_the_network_it_differentiated():
    X, y, _ = mildly_nonlinear()
    table = delta_derivatives(X, y, uncertainty="none", random_state=0)
    again = delta_derivatives(X, table.model, uncertainty="none")
    assert_allclose(again.value, table.value, rtol=1e-12)
    assert_allclose(table.model.predict(X), RBFN(random_state=0).fit(X, y).predict(X),
                    rtol=1e-12)


def test_table_columns_names_and_output_scale():
    X, y, _ = mildly_nonlinear()
    names = ("p", "r", "theta1c")
    table = delta_derivatives(X, np.column_stack([y, 2 * y]), input_names=names,
                              output_names=("pdot", "rdot"), output_scale=[1.0, 0.5],
                              n_resamples=50, random_state=0)
    frame = table.to_frame()
    assert tuple(frame.columns) == COLUMNS
    assert list(frame.derivative) == ["pdot_p", "pdot_r", "pdot_theta1c", "rdot_p", "rdot_r",
                                      "rdot_theta1c"]
    assert set(frame.method) == {"rbfn"}
    assert_allclose(frame.value[:3], frame.value[3:], rtol=1e-6)
    assert_allclose(table.trace("rdot_p"), table.traces[:, 3])
    with pytest.raises(KeyError, match="no derivative 'L_p'"):
        table.trace("L_p")


def test_paper_deltas_by_name_and_relative_otherwise():
    X = np.column_stack([np.linspace(0, 1, 50), np.linspace(0, 2, 50), np.zeros(50)])
    steps = resolve_deltas(X, ("u", "beta", "theta0"))
    assert_allclose(steps, [PAPER_DELTAS["u"], 1e-3 * X[:, 1].std(), 1e-4])
    assert_allclose(resolve_deltas(X, ("u", "beta", "c"), {"beta": 0.01})[:2], [1e-3, 0.01])
    assert_allclose(resolve_deltas(X, ("a", "b", "c"), "relative")[2], 1e-3)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"deltas": "tiny"}, "deltas must be"),
        ({"deltas": [1e-3, 1e-3]}, "one step per input"),
        ({"deltas": [1e-3, 0.0, 1e-3]}, "positive"),
        ({"deltas": {"q": 1e-3}}, "are not inputs"),
        ({"uncertainty": "jackknife"}, "uncertainty must be"),
        ({"confidence_level": 1.5}, "confidence_level"),
        ({"input_names": ("p", "r")}, "2 input names for 3 inputs"),
        ({"output_scale": [1.0, 2.0]}, "one factor per output"),
    ],
)
def test_invalid_arguments(kwargs, match):
    X, y, _ = mildly_nonlinear()
    kwargs = {"input_names": ("p", "r", "theta1c"), **kwargs}
    with pytest.raises(ValueError, match=match):
        delta_derivatives(X, y, **kwargs)


def test_mismatched_lengths():
    X, y, _ = mildly_nonlinear()
    with pytest.raises(ValueError, match="samples but the targets have"):
        delta_derivatives(X, y[:-1])


def test_narrow_units_far_off_centre_give_finite_traces_without_warnings():
    X, y, _ = mildly_nonlinear()
    model = RBFN(n_units=8, random_state=0).fit(X, y)
    model.widths_ = model.widths_.copy()
    model.widths_[0] = 1e-3  # sinh(2 h (z - c) / sigma^2) overflows for every sample
    deltas = resolve_deltas(X, ("p", "r", "theta1c"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fast, _ = _rbfn_traces(model, X, deltas)
    assert np.isfinite(fast).all()
    assert_allclose(fast, _predict_traces(model, X, deltas), rtol=1e-6, atol=1e-8)
