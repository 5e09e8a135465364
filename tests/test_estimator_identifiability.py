"""Derivatives the data cannot determine are marked, not reported with confidence."""

import numpy as np
import pytest
from estimator_data import mildly_nonlinear
from numpy.testing import assert_array_equal

from estimator import assess_identifiability, delta_derivatives, equation_error, hidden_motion

NAMES = ("p", "r", "theta1c")


def with_extra_column(kind):
    X, y, _ = mildly_nonlinear()
    extra = {"constant": np.full(len(X), 0.05), "duplicate": X[:, 0].copy(),
             "barely moving": 0.05 + 1e-6 * np.sin(np.arange(len(X)) / 7.0),
             "near duplicate": X[:, 0] + 1e-3 * X[:, 0].std() * np.cos(np.arange(len(X)))}
    return np.column_stack([X, extra[kind]]), y


def test_well_excited_inputs_are_identifiable():
    X, _, _ = mildly_nonlinear()
    verdict = assess_identifiability(X, np.full(3, 1e-4), input_names=NAMES)
    assert_array_equal(verdict.identifiable, True)
    assert verdict.reason == ("", "", "")
    assert np.all(verdict.vif < 10)


@pytest.mark.parametrize(
    ("kind", "flagged", "match"),
    [
        ("constant", [False, False, False, True], "theta0 barely moves"),
        ("barely moving", [False, False, False, True], "theta0 barely moves"),
        ("duplicate", [True, False, False, True], "nearly collinear"),
        ("near duplicate", [True, False, False, True], "nearly collinear"),
    ],
)
def test_unexcited_and_collinear_inputs_are_marked(kind, flagged, match):
    X, y = with_extra_column(kind)
    names = (*NAMES, "theta0")
    for table in (delta_derivatives(X, y, input_names=names, n_resamples=20, random_state=0),
                  equation_error(X, y, input_names=names)):
        assert_array_equal(~table.identifiable, flagged)
        assert match in table.note[3]
        assert all(table.note[j] == "" for j in np.flatnonzero(~np.array(flagged)))


def test_duplicate_names_its_partner():
    X, _ = with_extra_column("duplicate")
    verdict = assess_identifiability(X, np.full(4, 1e-4), input_names=(*NAMES, "p_copy"))
    assert np.isinf(verdict.vif[3])
    assert "most correlated: p" in verdict.reason[3]
    assert "most correlated: p_copy" in verdict.reason[0]


def _product_samples(spread: float, n: int = 2000) -> np.ndarray:
    """Samples of (x1, x2): x2 follows x1 along a line, off it by ``spread``."""
    rng = np.random.default_rng(3)
    x1 = rng.uniform(-1.0, 1.0, n)
    return np.column_stack([x1, 0.5 * x1 + spread * rng.uniform(-1.0, 1.0, n)])


def test_a_derivative_off_the_line_the_samples_lie_on_is_hidden():
    # F = x1 x2, dF/dx2 = x1: on the line x2 = x1 / 2 the samples give F only along it, and a
    # correction invisible at them can take the derivative's motion away
    X = _product_samples(0.0)
    trace, noise = X[:, 0], 0.01 * (X[:, 0] * X[:, 1]).std()
    hidden = hidden_motion(X, trace, 1, noise, width=1.0, points=np.zeros((1, 2)))
    # measured: 1.0000 removed, the correction 0.100 of the noise at the samples
    assert hidden.removed > 0.99, hidden.removed
    assert hidden.rms <= 0.1
    assert hidden.trace.std() < 0.05 * trace.std()
    assert hidden.shift.shape == (1,)


def test_a_derivative_the_samples_surround_is_seen():
    X = _product_samples(1.0)
    trace, noise = X[:, 0], 0.01 * (X[:, 0] * X[:, 1]).std()
    hidden = hidden_motion(X, trace, 1, noise, width=1.0)
    # measured: 0.007 removed, the correction at the noise it is allowed (0.100)
    assert hidden.removed < 0.02, hidden.removed
    assert hidden.rms <= 0.1
