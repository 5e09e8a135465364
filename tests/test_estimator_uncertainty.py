"""Block bootstrap: building blocks and calibration of the 95 % intervals on simulated data."""

import numpy as np
import pytest
from estimator_data import eq6_noise, simulate_bo105
from numpy.testing import assert_allclose, assert_array_equal

from estimator import delta_derivatives, lowpass
from estimator.uncertainty import MAX_CELLS, block_counts, block_length, cell_edges


def test_block_length_grows_with_residual_correlation():
    rng = np.random.default_rng(0)
    white = rng.standard_normal((4000, 1))
    coloured = np.convolve(white[:, 0], np.ones(40) / 40, mode="same")[:, None]
    assert block_length(white) == int(np.ceil(4000 ** (1 / 3)))
    assert 60 <= block_length(coloured) <= 4000 / 8


def test_cells_bound_memory_and_cover_the_record():
    edges = cell_edges(360_000, 50)
    assert len(edges) - 1 <= MAX_CELLS
    assert (edges[0], edges[-1]) == (0, 360_000)
    assert_array_equal(cell_edges(100, 8), np.append(np.arange(0, 100, 2), 100))


def test_circular_blocks_use_every_cell_equally_often():
    counts = block_counts(40, 5, 4000, np.random.default_rng(1))
    assert_array_equal(counts.sum(axis=1), 40)
    assert_allclose(counts.mean(axis=0), 1.0, atol=0.06)


@pytest.mark.slow
def test_95_percent_intervals_cover_the_true_derivatives():
    """Coverage over 16 seeds x 60 derivatives; noise on the outputs only.

    Noise on the inputs would bias every regression estimate (errors in variables, which no
    bootstrap reveals); the measured accelerations are the noisy channels here.
    """
    covered = []
    for seed in range(16):
        record = simulate_bo105(seed, rate=25, noise=0.0)
        outputs = eq6_noise(record.outputs, 0.05, np.random.default_rng(100 + seed))
        table = delta_derivatives(record.inputs, outputs, random_state=seed)
        truth = record.derivatives.ravel()
        covered.append((table.ci_low <= truth) & (truth <= table.ci_high))
    coverage = np.mean(covered)
    # measured: 0.950 (912 of 960 intervals; per seed 0.83-1.00)
    assert 0.90 <= coverage <= 0.98
    # and the README's figure, within three binomial standard deviations of 960 intervals
    assert coverage == pytest.approx(0.950, abs=0.02)


@pytest.mark.slow
def test_95_percent_intervals_with_noise_on_inputs_too_after_a_lowpass():
    """Coverage over 16 seeds x 60 derivatives; 5 % Eq. 6 noise on every input and output.

    As recorded, the input noise attenuates the slopes (errors in variables) and the
    intervals miss; low-passed at 2 Hz (``estimator.lowpass``), inputs and outputs alike,
    the record keeps 4 % of the noise and the intervals cover again.
    """
    covered = {None: [], 2.0: []}
    for seed in range(16):
        record = simulate_bo105(seed, rate=100, noise=0.05)
        truth = record.derivatives.ravel()
        for cutoff, hits in covered.items():
            X, Y = record.inputs, record.outputs
            if cutoff:
                X, Y = lowpass(X, 100.0, cutoff), lowpass(Y, 100.0, cutoff)
            table = delta_derivatives(X, Y, random_state=seed)
            hits.append((table.ci_low <= truth) & (truth <= table.ci_high))
    coverage = {cutoff: np.mean(hits) for cutoff, hits in covered.items()}
    # measured: 0.911 low-passed (875 of 960), 0.485 as recorded (466)
    assert 0.90 <= coverage[2.0] <= 0.98 and coverage[None] < 0.6, coverage
    # and the README's figures, within three binomial standard deviations of 960 intervals
    assert coverage[2.0] == pytest.approx(0.911, abs=0.03), coverage
    assert coverage[None] == pytest.approx(0.485, abs=0.05), coverage
