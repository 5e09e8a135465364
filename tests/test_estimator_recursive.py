"""The recursive frequency-domain estimate on a second-order plant of known derivatives: exact
without noise, trim offsets carried by the bias, converged within two cycles of the mode after
a 3211 starts, and a forgetting factor that follows a derivative that changes."""

from __future__ import annotations

import numpy as np
import pytest

from estimator.recursive import RecursiveFourier

DT = 0.01  # [s]
OMEGA, ZETA = 2.0, 0.3  # [rad/s], [-]
START = 1.0  # [s] of the 3211
TRUTH = np.array([-OMEGA**2, -2 * ZETA * OMEGA, 1.5])  # d(qdot)/d(theta, q, u)


def pitch_like(duration: float = 20.0, gain=lambda t: 1.5, noise: float = 0.0, seed: int = 0):
    """theta' = q, q' = -w^2 theta - 2 z w q + b u, a 3211 of 0.5 s steps in u at 1 s."""
    t = np.arange(0.0, duration, DT)
    u = np.zeros_like(t)
    for start, end, value in [(0, 1.5, 1), (1.5, 2.5, -1), (2.5, 3.0, 1), (3.0, 3.25, -1)]:
        u[(t >= START + start) & (t < START + end)] = value
    x = np.zeros((t.size, 2))
    for i in range(t.size - 1):  # Euler steps: the derivative below is exactly the model's
        x[i + 1] = x[i] + DT * np.array([x[i, 1], TRUTH[0] * x[i, 0] + TRUTH[1] * x[i, 1]
                                         + gain(t[i]) * u[i]])
    qdot = TRUTH[0] * x[:, 0] + TRUTH[1] * x[:, 1] + np.array([gain(v) for v in t]) * u
    inputs, outputs = np.column_stack([x, u]), qdot[:, None]
    rng = np.random.default_rng(seed)
    inputs = inputs + noise * rng.standard_normal(inputs.shape) * inputs.std(axis=0)
    outputs = outputs + noise * rng.standard_normal(outputs.shape) * outputs.std()
    return t, inputs, outputs


def test_exact_without_noise_and_trim_offsets_make_no_difference():
    t, inputs, outputs = pitch_like()
    for offset in (0.0, 5.0):
        estimate = RecursiveFourier(3, 1, band=(0.05, 1.0))
        estimate.update(t, inputs + offset, outputs - 2 * offset)
        theta, _ = estimate.solve()
        assert np.allclose(theta[:, 0], TRUTH, rtol=1e-9, atol=1e-9)


def test_converged_within_two_cycles_of_the_mode_after_the_3211_starts():
    t, inputs, outputs = pitch_like(noise=0.01)
    batch = RecursiveFourier(3, 1, band=(0.05, 1.0))
    batch.update(t, inputs, outputs)
    final, final_std = batch.solve()
    assert np.allclose(final[:, 0], TRUTH, rtol=0.006)  # measured 0.32 % at most (q)
    live = RecursiveFourier(3, 1, band=(0.05, 1.0))
    two_cycles = START + 2 * 2 * np.pi / (OMEGA * np.sqrt(1 - ZETA**2))  # 7.6 s
    for first in range(0, t.size, 100):  # a second of samples at a time
        live.update(t[first:first + 100], inputs[first:first + 100],
                    outputs[first:first + 100])
        if t[first] + 1.0 >= two_cycles:
            break
    theta, std = live.solve()
    assert (np.abs(theta - final) < 2 * (std + final_std)).all()
    assert np.allclose(theta[:, 0], TRUTH, rtol=0.006)


def test_forgetting_follows_a_control_derivative_that_halves():
    def gain(t: float) -> float:
        return 1.5 if t < 10.0 else 0.75

    t, inputs, outputs = pitch_like(duration=40.0, gain=gain)
    repeat = (t >= 20.0) & (t < 23.25)  # a second 3211 at 20 s
    inputs[repeat, 2] = inputs[(t >= START) & (t < START + 3.25), 2][: repeat.sum()]
    outputs = (TRUTH[0] * inputs[:, 0] + TRUTH[1] * inputs[:, 1]
               + np.array([gain(v) for v in t]) * inputs[:, 2])[:, None]
    kept, faded = RecursiveFourier(3, 1), RecursiveFourier(3, 1, forgetting=0.8)
    for estimate in (kept, faded):
        estimate.update(t, inputs, outputs)
    assert faded.solve()[0][2, 0] == pytest.approx(0.75, rel=0.02)
    assert abs(kept.solve()[0][2, 0] - 0.75) > 0.1  # the whole record averages both


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="forgetting factor"):
        RecursiveFourier(3, 1, forgetting=0.0)
    with pytest.raises(ValueError, match="band"):
        RecursiveFourier(3, 1, band=(1.0, 0.5))
