"""Derivatives the data cannot determine are marked, not reported with confidence."""

import numpy as np
import pytest
from estimator_data import mildly_nonlinear
from numpy.testing import assert_array_equal

from estimator import assess_identifiability, delta_derivatives, equation_error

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
