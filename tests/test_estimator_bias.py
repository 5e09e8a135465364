"""The known weakness: Gaussian units alone shrink delta-method derivatives toward zero.

Same simulated 3211 record (BO 105 at 80 kt, 5 % Eq. 6 noise on every channel), same
k-means centres, same nearest-centre widths, same ridge penalty: only the basis differs.
"""

import numpy as np
import pytest
from estimator_data import INPUTS, OUTPUTS, simulate_bo105
from numpy.testing import assert_allclose

from estimator import RBFN, delta_derivatives, equation_error

DAMPING = ("L_p", "M_q", "Z_w", "N_r")


@pytest.fixture(scope="module")
def record():
    return simulate_bo105(3, rate=25)


def ratios(record, estimator):
    table = delta_derivatives(record.inputs, record.outputs, estimator=estimator,
                              input_names=INPUTS, output_names=OUTPUTS, uncertainty="none")
    value = table.to_frame().set_index("derivative")["value"]
    return np.array([value[name] / record.true(*name.split("_")) for name in DAMPING])


# the largest |ratio| of the Gaussian units alone at each penalty: measured 0.168, 0.054,
# 0.0027; about three times that where it is far inside the 0.2 of the claim
SHRUNK = {1e-10: 0.2, 1.0: 0.16, 100.0: 0.01}


@pytest.mark.parametrize("alpha", list(SHRUNK))
def test_gaussian_units_alone_shrink_and_the_linear_tail_does_not(record, alpha):
    # alpha=1e-10 with basis="gaussian" is the paper's recipe: k-means centres, widths from
    # the centres (Eq. 2), plain least squares for the output weights (Eq. 1)
    common = {"width_rule": "nearest", "alpha": alpha, "random_state": 0}
    plain = ratios(record, RBFN(basis="gaussian", **common))
    augmented = ratios(record, RBFN(basis="augmented", **common))
    # measured (L_p M_q Z_w N_r / true): plain 0.01 0.02 0.17 0.06 at alpha 1e-10, all
    # within 0.06 of zero at alpha 1 and 100; augmented 0.96-1.00 at every alpha
    assert np.all(np.abs(plain) < 0.2)
    assert np.all(np.abs(plain) < SHRUNK[alpha]), plain
    assert_allclose(augmented, 1.0, atol=0.05)


def test_default_matches_truth_as_closely_as_ols(record):
    default = ratios(record, RBFN(random_state=0))
    ols = equation_error(record.inputs, record.outputs, input_names=INPUTS,
                         output_names=OUTPUTS).to_frame().set_index("derivative")["value"]
    ols_ratio = np.array([ols[n] / record.true(*n.split("_")) for n in DAMPING])
    # measured: default 0.963 0.983 0.969 0.997, OLS 0.96 0.98 0.97 1.00; the 2-4 % left
    # is errors-in-variables attenuation from the noise on the inputs, shared by OLS
    assert_allclose(default, 1.0, atol=0.05)
    assert_allclose(default, ols_ratio, atol=0.01)
    assert_allclose(default, ols_ratio, atol=0.003)  # measured: at most 0.0011 apart

