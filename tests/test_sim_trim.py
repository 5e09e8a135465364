"""Trim of the level-1 BO 105 in straight and level flight, 0-70 m/s."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flightlog.sim.config import GRAVITY, load_bo105
from flightlog.sim.helisim import helisim_matrices, helisim_trim_attitude
from flightlog.sim.trim import TrimError, trim, trim_sweep

CONFIG = load_bo105()
KNOT = 0.514444


@pytest.fixture(scope="module")
def sweep():
    return trim_sweep(np.arange(0.0, 71.0, 1.0), CONFIG)


def test_trim_converges_at_every_metre_per_second(sweep):
    assert len(sweep) == 71
    assert sweep["residual"].max() < 1e-8
    # the aerodynamic loads balance the weight
    weight = CONFIG.mass * GRAVITY
    assert_allclose(np.hypot(np.hypot(sweep["X"], sweep["Y"]), sweep["Z"]), weight, rtol=1e-9)
    assert_allclose(sweep[["L", "M", "N"]].to_numpy(), 0.0, atol=1e-5)


def test_controls_and_attitude_are_smooth(sweep):
    # no jumps: consecutive 1 m/s steps change no angle by more than 0.5 deg (the steepest
    # is the pitch attitude at 70 m/s, 0.45 deg) and the second difference stays below
    # 0.05 deg (largest 0.037 deg, tail-rotor collective near hover)
    angles = np.rad2deg(sweep[["theta0", "theta1s", "theta1c", "theta0tr", "theta", "phi"]])
    assert np.abs(np.diff(angles, axis=0)).max() < 0.5
    assert np.abs(np.diff(angles, n=2, axis=0)).max() < 0.05


def test_trim_signs_and_magnitudes(sweep):
    # We hold no digitised copy of Padfield's BO 105 trim charts (2007, Ch. 4), so the
    # control checks here are signs, trends and the blade-element hover value; the attitude
    # is checked against Helisim's own trim in the next test.
    deg = np.rad2deg
    hover, cruise = sweep.iloc[0], sweep.iloc[-1]
    # Hover collective at the blade root 14.3 deg (8.3 deg at 0.75 R with -8 deg twist);
    # this is the blade-element / momentum value for C_T = 0.0049, sigma = 0.07, a = 6.11.
    assert_allclose(deg(hover["theta0"]), 14.3, atol=0.2)
    # Collective has a minimum (power bucket) between 25 and 40 m/s and rises again.
    bucket = sweep["speed"][sweep["theta0"].idxmin()]
    assert 25 <= bucket <= 40
    assert sweep["power"][sweep["power"].idxmin()] < 0.6 * hover["power"]
    # Forward cyclic (negative theta1s) grows with speed; the nose drops.
    assert cruise["theta1s"] < sweep["theta1s"].iloc[20] < 0
    assert deg(cruise["theta"]) < -5
    # Tail rotor collective is largest in hover and falls with speed as the fin unloads it.
    assert hover["theta0tr"] == sweep["theta0tr"].max()
    assert 0 < deg(sweep["theta0tr"]).min() < 3
    # Hover roll attitude is left-down to balance the tail-rotor side force.
    assert deg(hover["phi"]) < -2


@pytest.mark.parametrize("speed_kt", [0, 20, 40, 60, 80])
def test_trim_attitude_matches_helisim_up_to_80_kt(speed_kt):
    # Helisim's trim attitude from the gravity terms of its system matrix (Padfield 2007,
    # pp. 287-291): e.g. theta 2.24 deg, phi -2.60 deg in hover; ours 2.64 / -2.65 deg.
    theta_h, phi_h = helisim_trim_attitude(helisim_matrices(speed_kt)[0])
    point = trim(speed_kt * KNOT, CONFIG)
    assert_allclose(np.rad2deg(point.state[7]), np.rad2deg(theta_h), atol=0.6)
    assert_allclose(np.rad2deg(point.state[6]), np.rad2deg(phi_h), atol=0.3)


def test_trim_to_140_kt_converges_for_the_helisim_comparison():
    point = trim(72.0, CONFIG)
    assert point.residual < 1e-8


def test_unreachable_speed_raises_trim_error():
    with pytest.raises(TrimError, match="did not converge"):
        trim(150.0, CONFIG)
