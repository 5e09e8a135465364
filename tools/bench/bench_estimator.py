"""Benchmark: all 60 derivatives (6 outputs x 10 inputs) of a 60 s, 100 Hz record.

Compares ``estimator.delta_derivatives`` (shared hidden layer, closed-form central
differences, block bootstrap by Gram-matrix reweighting) with a straightforward scikit-learn
pipeline (StandardScaler + KMeans + Gaussian features + Ridge) fitted per output, perturbed by
calling ``predict`` at x +/- delta, and bootstrapped by refitting it on circular block
resamples. By default the naive bootstrap is timed on 5 replicates and extrapolated to 200,
and the output says so; ``--full-bootstrap`` times all 200 (about 3 minutes more).

Usage::

    python tools/bench/bench_estimator.py                   # 60 s record, speed ratio
    python tools/bench/bench_estimator.py --full-bootstrap  # the naive bootstrap measured whole
    python tools/bench/bench_estimator.py --hour            # also a one-hour record: time of
                                                            # 3 runs and peak memory
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import tracemalloc

import numpy as np
from sklearn.cluster import KMeans
from sklearn.linear_model import Ridge
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer, StandardScaler

from estimator import delta_derivatives, resolve_deltas
from estimator.uncertainty import block_counts, cell_edges
from flightlog.estimation import DEFAULT_INPUTS as INPUTS
from flightlog.estimation import DEFAULT_OUTPUTS as OUTPUTS
from flightlog.schema import CONTROLS
from flightlog.sim.flights import fly, input_sequence

N_RESAMPLES = 200
NAIVE_RESAMPLES = 5
HOUR_RUNS = 3
BLOCK = 50


def gaussian(distance: np.ndarray) -> np.ndarray:
    return np.exp(-(distance**2) / 4.0)


def naive_pipeline(seed: int):
    return make_pipeline(StandardScaler(), KMeans(n_clusters=60, n_init=1, random_state=seed),
                         FunctionTransformer(gaussian), Ridge(alpha=1e-3))


def naive_mean_derivatives(X, Y, deltas, seed):
    """Fit one pipeline per output, perturb every input, average the central differences."""
    out = np.empty((Y.shape[1], X.shape[1]))
    for k in range(Y.shape[1]):
        model = naive_pipeline(seed).fit(X, Y[:, k])
        for j, step in enumerate(deltas):
            plus, minus = X.copy(), X.copy()
            plus[:, j] += step
            minus[:, j] -= step
            out[k, j] = np.mean((model.predict(plus) - model.predict(minus)) / (2 * step))
    return out


def naive_run(X, Y, deltas, n_resamples, seed=0):
    rng = np.random.default_rng(seed)
    edges = cell_edges(len(X), BLOCK)
    counts = block_counts(len(edges) - 1, round(BLOCK / (edges[1] - edges[0])), n_resamples,
                          rng).astype(int)
    naive_mean_derivatives(X, Y, deltas, seed)
    reps = []
    for row in counts:
        index = np.concatenate([np.tile(np.arange(lo, hi), k) for lo, hi, k in
                                zip(edges[:-1], edges[1:], row, strict=True) if k])
        reps.append(naive_mean_derivatives(X[index], Y[index], deltas, seed))
    return np.std(reps, axis=0, ddof=1)


def simulated_record(duration: float) -> tuple[np.ndarray, np.ndarray]:
    """The BO 105 at 80 kt (Helisim), 3211s on each control in turn every 15 s, 5 % noise,
    100 Hz: inputs u..theta0tr and outputs X..N."""
    count = int(duration // 15.0)
    schedule = input_sequence("3211", controls=CONTROLS * (count // 4 + 1), spacing=15.0)
    frame, _ = fly(schedule[:count], duration, noise=0.05, output_rate=100.0)
    return frame[list(INPUTS)].to_numpy(), frame[list(OUTPUTS)].to_numpy()


def timed(function, *args, repeat=1, **kwargs):
    """Best wall-clock time of ``repeat`` calls (the machine may be shared) and the result."""
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        result = function(*args, **kwargs)
        best = min(best, time.perf_counter() - start)
    return best, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hour", action="store_true", help="measure a one-hour record too")
    parser.add_argument("--full-bootstrap", action="store_true",
                        help=f"time the naive bootstrap on all {N_RESAMPLES} replicates instead "
                             f"of extrapolating from {NAIVE_RESAMPLES}")
    args = parser.parse_args()

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, numpy {np.__version__}")
    X, Y = simulated_record(60.0)
    names = {"input_names": INPUTS, "output_names": OUTPUTS}
    deltas = resolve_deltas(X, INPUTS)

    delta_derivatives(X[:500], Y[:500], n_resamples=10, random_state=0, **names)  # warm-up
    ours, table = timed(delta_derivatives, X, Y, n_resamples=N_RESAMPLES, random_state=0,
                        repeat=3, **names)
    point, _ = timed(naive_mean_derivatives, X, Y, deltas, 0, repeat=3)
    if args.full_bootstrap:
        naive, _ = timed(naive_run, X, Y, deltas, N_RESAMPLES)
        how = "measured"
    else:
        few, _ = timed(naive_run, X, Y, deltas, NAIVE_RESAMPLES)
        naive = point + (few - point) * N_RESAMPLES / NAIVE_RESAMPLES
        how = f"extrapolated from {NAIVE_RESAMPLES} replicates"
    print(f"record: {len(X)} samples x {X.shape[1]} inputs -> {Y.shape[1]} outputs, "
          f"{len(table)} derivatives, {N_RESAMPLES} bootstrap replicates")
    print(f"estimator.delta_derivatives: {ours:7.2f} s (point estimates, traces, bootstrap, "
          f"identifiability)")
    print(f"naive scikit-learn pipeline: {point:7.2f} s point estimates only; "
          f"{naive:7.1f} s with {N_RESAMPLES} replicates ({how})")
    print(f"speed-up: {point / ours:.1f}x against the naive point estimates alone, "
          f"{naive / ours:.0f}x with uncertainty ({how})")

    if args.hour:
        long_X, long_Y = simulated_record(3600.0)
        runs = [timed(delta_derivatives, long_X, long_Y, n_resamples=N_RESAMPLES,
                      random_state=0, **names)[0] for _ in range(HOUR_RUNS)]
        tracemalloc.start()  # a run of its own: tracing slows the allocations it counts
        table = delta_derivatives(long_X, long_Y, n_resamples=N_RESAMPLES, random_state=0,
                                  **names)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        traces = table.traces.nbytes
        data = long_X.nbytes + long_Y.nbytes
        print(f"one-hour record ({len(long_X)} samples): {min(runs):.1f}-{max(runs):.1f} s "
              f"over {HOUR_RUNS} runs, peak memory allocated {peak / 2**20:.0f} MiB, of which "
              f"{traces / 2**20:.0f} MiB are the returned derivative traces (inputs and "
              f"outputs: {data / 2**20:.0f} MiB)")


if __name__ == "__main__":
    main()
