"""Shapes of the flight-test inputs."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flightlog.sim.inputs import (
    doublet,
    frequency_sweep,
    modified_3211,
    multistep,
    off_axis_activity,
    orthogonal_multisine,
    step,
    sweep_frequency,
)

DT = 1e-3


def plateaus(signal):
    """(level, duration) of each run of constant value."""
    edges = np.flatnonzero(np.diff(signal) != 0) + 1
    runs = np.split(signal, edges)
    return [(run[0], len(run) * DT) for run in runs]


def test_modified_3211_plateaus_are_3_2_1_1_with_alternating_sign():
    t = np.arange(0.0, 6.0, DT)
    runs = plateaus(modified_3211(t, amplitude=0.02, pulse_width=0.4, start=1.0))
    levels = [level for level, _ in runs[1:-1]]
    widths = [width for _, width in runs[1:-1]]
    assert_allclose(levels, [0.02, -0.02, 0.02, -0.02])
    assert_allclose(widths, [1.2, 0.8, 0.4, 0.4], atol=1.5 * DT)
    assert_allclose(runs[0], (0.0, 1.0), atol=1.5 * DT)
    assert runs[-1][0] == 0.0


def test_doublet_and_step():
    t = np.arange(0.0, 4.0, DT)
    runs = plateaus(doublet(t, 0.01, 0.5, start=1.0))
    assert_allclose([r[0] for r in runs], [0.0, 0.01, -0.01, 0.0])
    assert_allclose([r[1] for r in runs[1:3]], [0.5, 0.5], atol=1.5 * DT)
    assert_allclose(step(np.array([0.5, 1.0, 2.0]), 0.03, start=1.0), [0.0, 0.03, 0.03])


def test_ramps_are_linear_and_reach_the_plateau():
    t = np.array([1.0, 1.05, 1.1, 1.5])
    assert_allclose(multistep(t, [0.02], [1.0], start=1.0, ramp_time=0.1), [0, 0.01, 0.02, 0.02])
    assert_allclose(step(t, 0.02, start=1.0, ramp_time=0.1), [0, 0.01, 0.02, 0.02])


def test_sweep_follows_the_exponential_law():
    w_min, w_max, period = 0.3, 12.0, 60.0
    tau = np.array([0.0, 30.0, 60.0])
    k = 0.0187 * (np.exp(4.0 * tau / period) - 1.0)
    assert_allclose(sweep_frequency(tau, w_min, w_max, period), w_min + k * (w_max - w_min))
    # instantaneous frequency of the signal = derivative of its phase; check through the
    # zero crossings' spacing near t = 30 s: half period = pi / omega
    t = np.arange(0.0, 65.0, DT)
    signal = frequency_sweep(t, 0.01, w_min, w_max, period, start=2.0)
    crossings = t[1:][np.diff(np.sign(signal)) != 0]
    mid = crossings[(crossings > 31.0) & (crossings < 33.0)]
    omega = np.pi / np.diff(mid).mean()
    assert_allclose(omega, sweep_frequency(30.0, w_min, w_max, period), rtol=0.05)
    # trim (zero) before and after the sweep
    assert np.all(signal[t < 2.0] == 0.0) and np.all(signal[t > 62.0] == 0.0)
    assert_allclose(np.abs(signal).max(), 0.01, rtol=1e-3)


def test_off_axis_activity_is_seeded_with_the_requested_rms():
    t = np.arange(0.0, 600.0, 0.01)
    first = off_axis_activity(0.002, random_state=3)
    again = off_axis_activity(0.002, random_state=3)
    assert_allclose(first(t), again(t))
    assert_allclose(np.sqrt(np.mean(first(t) ** 2)), 0.002, rtol=0.1)
    assert not np.allclose(first(t), off_axis_activity(0.002, random_state=4)(t))


@pytest.mark.parametrize("pulse_width", [0.2, 0.7])
def test_3211_has_zero_mean_area_sign_pattern(pulse_width):
    t = np.arange(0.0, 10.0, DT)
    signal = modified_3211(t, 1.0, pulse_width)
    # 3 - 2 + 1 - 1 = 1 unit of area
    assert_allclose(signal.sum() * DT, pulse_width, atol=2 * DT)


def test_orthogonal_multisines_are_uncorrelated_with_their_peak():
    t = np.arange(0.0, 50.0, 0.01)
    band = {"omega_min": 0.6, "omega_max": 12.0, "period": 20.0, "start": 5.0, "cycles": 2}
    signals = np.array([orthogonal_multisine(t, 0.05, k, 4, **band) for k in range(4)])
    inside = (t >= 5.0) & (t < 45.0)
    assert_allclose(np.abs(signals).max(axis=1), 0.05, rtol=2e-3)
    assert not signals[:, ~((t >= 5.0) & (t <= 45.0))].any()
    correlation = np.corrcoef(signals[:, inside])
    assert np.abs(correlation - np.eye(4)).max() < 1e-3
    # each channel takes every fourth harmonic of 0.05 Hz in the band: 2, 6, 10, ... for
    # the first
    spectrum = np.abs(np.fft.rfft(signals[0, inside]))
    assert set(np.flatnonzero(spectrum > 0.1 * spectrum.max()) // 2) == set(range(2, 39, 4))
    # Schroeder's phases keep the peak factor low: RMS over half the peak
    assert signals[0, inside].std() > 0.5 * 0.05
    with pytest.raises(ValueError, match="channel must be in 0..3"):
        orthogonal_multisine(t, 0.05, 4, 4, **band)
