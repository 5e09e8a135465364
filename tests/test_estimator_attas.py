"""Real flight data: ATTAS aileron/rudder record, RBFN delta method beside equation-error OLS.

Record ``fAttasAilRud1.asc`` of Jategaonkar (2015), channels from ``fvsysid/README.txt``
(1-based): 7 PRGX roll rate, 9 RRGZ yaw rate [deg/s], 14 BECG sideslip [deg], 17 PDOT,
19 RDOT [deg/s^2], 28/29 DAIL_L/DAIL_R, 30 DRUD [deg]; 25 Hz.
"""

import os
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from estimator import RBFN, delta_derivatives, equation_error, lowpass

RECORD = (Path(__file__).resolve().parents[1].parent
          / "shared/flight-data/fvsysid/fAttasAilRud1.asc")
INPUTS = ("p", "r", "beta", "aileron", "rudder")
OUTPUTS = ("pdot", "rdot")
RATE = 25.0  # [Hz]
COMPARED = ("pdot_p", "pdot_beta", "pdot_aileron", "rdot_r", "rdot_beta", "rdot_rudder")


@pytest.fixture(scope="module")
def attas():
    if not RECORD.exists():
        if os.environ.get("CI"):
            pytest.fail(f"ATTAS record missing: {RECORD}")
        pytest.skip(f"ATTAS record not found at {RECORD}")
    data = np.deg2rad(np.loadtxt(RECORD))
    column = {name: data[:, number - 1] for name, number in
              [("p", 7), ("r", 9), ("beta", 14), ("pdot", 17), ("rdot", 19),
               ("dail_l", 28), ("dail_r", 29), ("rudder", 30)]}
    column["aileron"] = (column["dail_l"] - column["dail_r"]) / 2
    return column


def test_ailerons_move_antisymmetrically(attas):
    assert np.corrcoef(attas["dail_l"], attas["dail_r"])[0, 1] < -0.95


def frames(attas, estimator=None, cutoff=None):
    X = np.column_stack([attas[name] for name in INPUTS])
    Y = np.column_stack([attas[name] for name in OUTPUTS])
    if cutoff:
        X, Y = lowpass(X, RATE, cutoff), lowpass(Y, RATE, cutoff)
    names = {"input_names": INPUTS, "output_names": OUTPUTS}
    rbfn = delta_derivatives(X, Y, estimator=estimator, random_state=0, **names)
    ols = equation_error(X, Y, **names)
    return (rbfn.to_frame().set_index("derivative"), ols.to_frame().set_index("derivative"))


def test_default_rbfn_within_15_percent_of_ols(attas):
    rbfn, ols = frames(attas)
    # measured RBFN / OLS: pdot_p 0.99, pdot_beta 0.98, pdot_aileron 1.01, rdot_r 0.98,
    # rdot_beta 1.00, rdot_rudder 1.05
    assert_allclose(rbfn.loc[list(COMPARED), "value"], ols.loc[list(COMPARED), "value"],
                    rtol=0.15)
    # the README's 0.98-1.05 (measured 0.977-1.050)
    ratio = rbfn.loc[list(COMPARED), "value"] / ols.loc[list(COMPARED), "value"]
    assert ratio.between(0.97, 1.06).all(), ratio
    assert rbfn.loc[list(COMPARED), "identifiable"].all()
    assert (rbfn.loc[list(COMPARED), "std"] > 0).all()


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_agreement_does_not_hinge_on_the_kmeans_seed(attas, seed):
    rbfn, ols = frames(attas, RBFN(random_state=seed))
    assert_allclose(rbfn.loc[list(COMPARED), "value"], ols.loc[list(COMPARED), "value"],
                    rtol=0.15)


def test_lowpass_leaves_the_real_records_derivatives_in_place(attas):
    """Inputs and outputs filtered alike at 2 Hz: least squares moves by at most 1.5 %
    (measured 1.4 %, pdot_aileron), and the delta method stays within 15 % of it (measured
    RBFN / OLS 0.946-1.028)."""
    rbfn, ols = frames(attas, cutoff=2.0)
    _, raw = frames(attas)
    assert_allclose(ols.loc[list(COMPARED), "value"], raw.loc[list(COMPARED), "value"],
                    rtol=0.015)
    assert_allclose(rbfn.loc[list(COMPARED), "value"], ols.loc[list(COMPARED), "value"],
                    rtol=0.15)
    # the README's 0.95-1.03
    ratio = rbfn.loc[list(COMPARED), "value"] / ols.loc[list(COMPARED), "value"]
    assert ratio.between(0.94, 1.04).all(), ratio
