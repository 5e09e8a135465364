"""Benchmark: output error on the full 6-DOF BO 105 model (60 derivatives), 60 s at 100 Hz.

``estimator.output_error`` (analytic sensitivities of the sampled model, Levenberg-Marquardt
with R relaxed) against ``scipy.optimize.least_squares`` on the same model and data: its
residuals weighted by the noise R that output error found, the Jacobian by finite
differences (each column one simulation), from the same least-squares start.

Usage::

    python tools/bench/bench_oem.py            # 60 s at 100 Hz
    python tools/bench/bench_oem.py --quick    # 30 s
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.optimize

from estimator import equation_error, output_error
from estimator.state_space import response
from flightlog.aircraft import load_aircraft
from flightlog.estimation import DEFAULT_INPUTS as INPUTS
from flightlog.estimation import DEFAULT_OUTPUTS as OUTPUTS
from flightlog.estimation import PRIMARY, TRIM_WINDOW
from flightlog.perturbation_model import REMAINDER, perturbation_model, record_data
from flightlog.sim.flights import fly, input_sequence
from tools.bench.machine import machine


def problem(duration: float):
    """The BO 105 at 80 kt (Helisim), a 3211 on each control, 1 % noise, 100 Hz: the model,
    its records and start values, and the truth."""
    spacing = (duration - 10.0) / 4
    frame, truth = fly(input_sequence("3211", spacing=spacing), duration, noise=0.01,
                       output_rate=100.0, seed=5)
    aircraft = load_aircraft("bo105")
    scale = np.array([aircraft.mass] * 3 + [aircraft.Ixx, aircraft.Iyy, aircraft.Izz])
    X, Y = frame[list(INPUTS)].to_numpy(), frame[list(OUTPUTS)].to_numpy()
    start = equation_error(X, Y, input_names=INPUTS, output_names=OUTPUTS,
                           output_scale=1.0 / scale)
    time_ = frame["time"].to_numpy()
    first = time_ < TRIM_WINDOW
    trim = {c: float(np.median(frame[c][first])) for c in frame.columns}
    built = perturbation_model(INPUTS, OUTPUTS, dict(zip(start.derivative, start.value,
                                                         strict=True)), trim, aircraft)
    columns = {c: frame[c].to_numpy() for c in frame.columns}
    columns |= built.pseudo_inputs(columns)
    trim |= {c: 0.0 for c in columns if c.startswith(REMAINDER)}
    data, dt = record_data(time_, columns, np.ones(len(time_), bool), built, trim)
    return built, data, dt, truth


def with_least_squares(built, data, dt, noise, between):
    """scipy.optimize.least_squares on the whitened output errors."""
    model = built.model
    (u, z), = data
    n_par = len(model.parameters)
    weight = 1.0 / np.sqrt(np.diag(noise))

    def residuals(p):
        y = response(model, p[:n_par], u, p[n_par:], dt, between=between).outputs
        return ((z - y) * weight).ravel()

    return scipy.optimize.least_squares(residuals, np.r_[built.start, z[0, :len(model.states)]],
                                        x_scale="jac")


def primary_error(values, built, truth) -> float:
    index = [built.model.parameters.index(name) for name in PRIMARY]
    true = np.array([truth["derivatives"][name] for name in PRIMARY])
    return float(np.median(np.abs(values[index] / true - 1)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a 30 s record")
    args = parser.parse_args()
    print(machine(), flush=True)
    duration = 30.0 if args.quick else 60.0
    built, data, dt, truth = problem(duration)
    between = ["linear" if name.startswith(REMAINDER) else "held" for name in built.model.inputs]
    started = time.perf_counter()
    ours = output_error(built.model, data, built.start, dt, between=between)
    elapsed = time.perf_counter() - started
    print(f"record: {len(data[0][0])} samples at {1 / dt:g} Hz, {len(built.derivatives)} "
          f"derivatives, {len(built.model.parameters)} parameters with biases, "
          f"{len(built.model.states)} initial states")
    print(f"estimator.output_error: {elapsed:7.2f} s, {ours.iterations} iterations, "
          f"median primary error {primary_error(ours.value, built, truth):.2%} "
          f"(least-squares start {primary_error(built.start, built, truth):.2%})", flush=True)
    started = time.perf_counter()
    theirs = with_least_squares(built, data, dt, ours.noise_covariance, between)
    other = time.perf_counter() - started
    print(f"scipy.optimize.least_squares: {other:7.2f} s, {theirs.nfev} evaluations, "
          f"{theirs.njev} finite-difference Jacobians, median primary error "
          f"{primary_error(theirs.x, built, truth):.2%}")
    print(f"speed-up: {other / elapsed:.1f}x")


if __name__ == "__main__":
    main()
