"""Forces and moments: a hand-computed rigid body with Ixz, the lever arm, the differentiator."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flightlog.aircraft import Aircraft
from flightlog.loads import compute_loads, euler_moments, savgol_derivative, specific_force_at_cg

BO105 = Aircraft("BO 105", mass=2200.0, Ixx=1433.0, Iyy=4973.0, Izz=4099.0, Ixz=660.0)


def test_euler_moments_hand_computed_with_ixz():
    p, q, r = 0.3, -0.2, 0.5
    pdot, qdot, rdot = 1.0, 0.5, -0.4
    Ixx, Iyy, Izz, Ixz = 1433.0, 4973.0, 4099.0, 660.0
    # the scalar equations of rigid-body rotation with Ixz (Stevens & Lewis, Eq. 1.7-3)
    L = Ixx * pdot - Ixz * (rdot + p * q) + (Izz - Iyy) * q * r
    M = Iyy * qdot + (Ixx - Izz) * p * r + Ixz * (p**2 - r**2)
    N = Izz * rdot - Ixz * (pdot - q * r) + (Iyy - Ixx) * p * q
    # written out: L = 1433 + 660*(0.4+0.06) - 874*(-0.1) = 1433 + 303.6 + 87.4
    assert L == pytest.approx(1824.0)
    moments = euler_moments(np.array([[p, q, r]]), np.array([[pdot, qdot, rdot]]),
                            BO105.inertia_tensor)
    assert_allclose(moments[0], [L, M, N], rtol=1e-12)


def test_lever_arm_hand_computed():
    # sensor 1 m ahead of the CG, yawing at 2 rad/s and accelerating at 1 rad/s^2:
    # centripetal -4 m/s^2 along x, tangential +1 m/s^2 along y
    measured = np.array([[0.0 - 4.0, 0.0 + 1.0, -9.81]])
    at_cg = specific_force_at_cg(measured, np.array([[0.0, 0.0, 2.0]]),
                                 np.array([[0.0, 0.0, 1.0]]), np.array([1.0, 0.0, 0.0]))
    assert_allclose(at_cg, [[0.0, 0.0, -9.81]], atol=1e-12)


def test_savgol_derivative_is_exact_for_quadratics():
    t = np.arange(0, 2, 0.01)
    values = 0.5 - 0.3 * t + 0.7 * t**2
    assert_allclose(savgol_derivative(values, 100.0), -0.3 + 1.4 * t, atol=1e-9)


def test_savgol_derivative_of_a_sine_has_the_least_squares_slope_gain():
    h, omega = 0.01, 2 * np.pi * 0.5
    t = np.arange(0, 10, h)
    derivative = savgol_derivative(np.sin(omega * t), 1 / h, window=0.11)
    # a quadratic fit's central slope over k = -5..5 is sum(k y_k) / (h sum k^2), so a sine
    # comes out as omega cos(omega t) times G = sum(k sin(k omega h)) / (omega h sum k^2)
    k = np.arange(1, 6)
    gain = np.sum(k * np.sin(k * omega * h)) / (omega * h * np.sum(k**2))
    assert 0.997 < gain < 0.998  # 0.29 % attenuation at 0.5 Hz
    assert_allclose(derivative[5:-5], gain * omega * np.cos(omega * t[5:-5]), rtol=0, atol=1e-9)


def test_savgol_derivative_of_a_step_is_a_pulse_of_the_step_area():
    rate = 100.0
    values = np.where(np.arange(400) >= 200, 0.2, 0.0)
    derivative = savgol_derivative(values, rate, window=0.1)
    assert np.sum(derivative) / rate == pytest.approx(0.2, rel=1e-9)
    nonzero = np.flatnonzero(np.abs(derivative) > 1e-12)
    assert nonzero.min() >= 200 - 5 and nonzero.max() <= 200 + 4  # one 11-sample window


def test_null_samples_stay_null_and_runs_are_differentiated_apart():
    t = np.arange(300) * 0.01
    values = 0.3 * t**2 - t
    values[150] = np.nan
    values[200:203] = np.nan
    values[206] = np.nan  # leaves 203..205, a run shorter than the 11-sample window
    derivative = savgol_derivative(values, 100.0)
    assert np.isnan(derivative[[150, 200, 201, 202, 203, 204, 205, 206]]).all()
    finite = np.isfinite(derivative)
    assert finite.sum() == 300 - 8
    assert_allclose(derivative[finite], (0.6 * t - 1.0)[finite], atol=1e-9)


def test_compute_loads_derives_missing_angular_accelerations():
    rate = 100.0
    t = np.arange(0, 5, 1 / rate)
    columns = {"p": 0.1 * t**2, "q": -0.05 * t, "r": 0.02 + 0 * t,
               "ax": 0.1 + 0 * t, "ay": 0 * t, "az": -9.81 + 0 * t}
    loads, not_computed = compute_loads(columns, rate, BO105)
    assert not_computed == []
    assert_allclose(loads["pdot"][0], 0.2 * t, atol=1e-9)
    assert "Savitzky-Golay" in loads["pdot"][1]
    assert_allclose(loads["Z"][0], -9.81 * 2200.0)
    expected = euler_moments(np.column_stack([columns["p"], columns["q"], columns["r"]]),
                             np.column_stack([0.2 * t, -0.05 + 0 * t, 0 * t]),
                             BO105.inertia_tensor)
    assert_allclose(loads["M"][0], expected[:, 1], atol=1e-6)


def test_compute_loads_says_what_it_could_not_do():
    offset = Aircraft("offset", 1000.0, 1e3, 2e3, 2.5e3, 0.0, (1.0, 0.0, 0.0))
    loads, not_computed = compute_loads({"ax": np.zeros(10), "ay": np.zeros(10),
                                         "az": np.zeros(10)}, 100.0, offset)
    assert loads == {}
    assert not_computed == ["L M N: the recording lacks one of p q r",
                            "X Y Z: the accelerometer is off the CG and p q r are missing"]
