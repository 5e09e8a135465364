"""The delta method (seed paper Eq. 3, steps 1-7): derivatives of a fitted network.

For one output, one network is fitted over all inputs (step 1-2). Each input j is perturbed
by +/- delta_j with the others held at their recorded values (steps 3-5), and the central
difference

.. math::

    \\frac{\\partial y}{\\partial x_j}(t) =
    \\frac{\\hat f(x(t) + \\delta_j e_j) - \\hat f(x(t) - \\delta_j e_j)}{2 \\delta_j}

gives a derivative at every sample, a *trace* over time (step 6). Its mean is the paper's
result (step 7); the median and standard deviation of the trace are reported beside it,
and the central difference at one given point (the trim a manoeuvre departs from). (Eq. 3 as
printed has ``2 (x_{i+1} - x_{i-1})`` in the denominator; with ``x_{i+-1} = x_i +- delta``
that would halve the derivative, so the step-6 form ``[X+ - X-] / (2 delta)`` is used.)

References
----------
.. [1] Seed paper, Eq. 3, steps 1-7 and Table 3 (``shared/seed/rbfn_rotorcraft_paper.txt``).
.. [2] Raisinghani, S. C., Ghosh, A. K., Kalra, P. K., Two new techniques for aircraft
   parameter estimation using neural networks, *Aeronautical Journal* 102 (1998) 25-29.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from sklearn.base import clone
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_array, check_is_fitted

from estimator.identifiability import assess_identifiability
from estimator.rbfn import CHUNK_ROWS, RBFN, gaussian_units, squared_distances
from estimator.result import DerivativeTable
from estimator.ridge import ridge_solve
from estimator.uncertainty import block_counts, block_length, cell_edges, normal_interval

#: Table 3 of the seed paper: perturbation steps by input name. [m/s], [rad/s], [rad]
PAPER_DELTAS: dict[str, float] = {
    "u": 1e-3, "v": 1e-3, "w": 1e-3,
    "p": 1e-4, "q": 1e-4, "r": 1e-4,
    "theta0": 1e-4, "theta1s": 1e-4, "theta1c": 1e-4, "theta0tr": 1e-4,
}

#: Step for inputs not in Table 3, relative to the input's standard deviation. [-]
RELATIVE_DELTA = 1e-3

UNCERTAINTY_METHODS = ("block-bootstrap", "none")


def resolve_deltas(X: np.ndarray, input_names: Sequence[str],
                   deltas: str | Mapping[str, float] | Sequence[float] = "paper") -> np.ndarray:
    """Perturbation step per input.

    Parameters
    ----------
    X : ndarray of shape (n_samples, n_inputs)
        Inputs. [input units]
    input_names : sequence of str
        Input names; Table 3 names (``PAPER_DELTAS``) get the paper's steps.
    deltas : "paper", "relative", mapping or sequence of float
        ``"paper"``: Table 3 for known names, ``RELATIVE_DELTA * std`` for the others.
        ``"relative"``: ``RELATIVE_DELTA * std`` for all. A mapping overrides ``"paper"``
        per name; a sequence gives every step. An input that does not move gets
        ``RELATIVE_DELTA * max(|mean|, 1)``.

    Returns
    -------
    ndarray of shape (n_inputs,)
        Steps. [input units]
    """
    std = X.std(axis=0)
    scale = np.where(std > 0, std, np.maximum(np.abs(X.mean(axis=0)), 1.0))
    relative = RELATIVE_DELTA * scale
    if isinstance(deltas, str):
        if deltas not in ("paper", "relative"):
            raise ValueError(f"deltas must be 'paper', 'relative', a mapping or a sequence; "
                             f"got {deltas!r}")
        table = PAPER_DELTAS if deltas == "paper" else {}
        steps = np.array([table.get(name, rel) for name, rel in zip(input_names, relative,
                                                                     strict=True)])
    elif isinstance(deltas, Mapping):
        unknown = set(deltas) - set(input_names)
        if unknown:
            raise ValueError(f"deltas names {sorted(unknown)} are not inputs {list(input_names)}")
        steps = np.array([deltas.get(name, PAPER_DELTAS.get(name, rel))
                          for name, rel in zip(input_names, relative, strict=True)])
    else:
        steps = np.asarray(deltas, dtype=float)
        if steps.shape != (X.shape[1],):
            raise ValueError(f"deltas must have one step per input ({X.shape[1]}), "
                             f"got shape {steps.shape}")
    if not np.all(np.isfinite(steps) & (steps > 0)):
        raise ValueError(f"deltas must be positive and finite, got {steps}")
    return steps


def _rbfn_traces(model: RBFN, X: np.ndarray, deltas: np.ndarray):
    """Central differences of the RBFN at every sample, without re-evaluating the network.

    Fast path: moving z by h along axis j changes the squared distance to centre c by
    ``2 h (z_j - c_j) + h^2``, so ``a(z + h e_j) - a(z - h e_j) =
    -2 a(z) exp(-h^2 / sigma^2) sinh(2 h (z_j - c_j) / sigma^2)`` exactly; this is Eq. 3
    without cancellation and without 2 n_inputs extra network evaluations.
    ``tests/test_estimator_delta.py`` checks it against perturbing ``predict``.

    Returns
    -------
    traces : ndarray of shape (n_samples, n_outputs, n_inputs)
    mean_design : ndarray of shape (n_inputs, n_design)
        Sample mean of the differenced design rows, so that the mean derivative of any
        weight matrix W is ``mean_design @ W``.
    """
    weights = model.weights_
    n_tail, d = model.n_tail_, X.shape[1]
    steps = deltas / model.scale_
    sigma2 = model.widths_**2
    traces = np.empty((len(X), weights.shape[1], d))
    mean_design = np.zeros((d, weights.shape[0]))
    if model.basis == "augmented":
        mean_design[:, 1:n_tail] = np.diag(1.0 / model.scale_)
    for start in range(0, len(X), CHUNK_ROWS):
        rows = slice(start, start + CHUNK_ROWS)
        z = (X[rows] - model.mean_) / model.scale_
        sq = squared_distances(z, model.centers_)
        units = gaussian_units(sq, model.widths_)
        for j in range(d):
            h = steps[j]
            x = 2 * h * (z[:, j, None] - model.centers_[:, j]) / sigma2
            with np.errstate(over="ignore", invalid="ignore"):
                d_units = -units * np.exp(-h * h / sigma2) * np.sinh(x) / deltas[j]
            far = ~np.isfinite(d_units)
            if far.any():
                # a narrow unit far off centre: sinh overflows where the unit underflows;
                # the product is exp(-(sq + h^2) / sigma^2 + |x|) / 2 in full
                exponent = (-(sq + h * h) / sigma2 + np.abs(x) - np.log(2.0))[far]
                d_units[far] = -np.sign(x[far]) * np.exp(exponent) / deltas[j]
            traces[rows, :, j] = d_units @ weights[n_tail:] + mean_design[j, :n_tail] @ \
                weights[:n_tail]
            mean_design[j, n_tail:] += d_units.sum(axis=0)
    mean_design[:, n_tail:] /= len(X)
    return traces, mean_design


def _predict_traces(model, X: np.ndarray, deltas: np.ndarray) -> np.ndarray:
    """Central differences by perturbing the inputs of any fitted regressor (Eq. 3)."""
    columns = []
    for j, step in enumerate(deltas):
        plus, minus = X.copy(), X.copy()
        plus[:, j] += step
        minus[:, j] -= step
        diff = (np.asarray(model.predict(plus)) - np.asarray(model.predict(minus))) / (2 * step)
        columns.append(diff.reshape(len(X), -1))
    return np.stack(columns, axis=2)


def _rbfn_bootstrap(model: RBFN, X, Y, mean_design, n_resamples, block, rng):
    """Mean derivatives of circular block resamples, refitting only the output weights."""
    edges = cell_edges(len(X), block)
    cell = edges[1] - edges[0]
    n_design, n_out = model.weights_.shape
    grams = np.empty((len(edges) - 1, n_design, n_design))
    rhs = np.empty((len(edges) - 1, n_design, n_out))
    for c, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        # the rows of design_matrix, without its input checks on every cell
        design = model._design((X[lo:hi] - model.mean_) / model.scale_, model.centers_,
                               model.widths_)
        grams[c] = design.T @ design
        rhs[c] = design.T @ Y[lo:hi]
    counts = block_counts(len(edges) - 1, round(block / cell), n_resamples, rng)
    gram_b = np.tensordot(counts, grams, axes=1)
    rhs_b = np.tensordot(counts, rhs, axes=1)
    weights_b = ridge_solve(gram_b, rhs_b, model.n_tail_, np.atleast_1d(model.alpha_))
    return np.einsum("jp,bpk->bkj", mean_design, weights_b)


def _generic_bootstrap(estimator, X, Y, deltas, n_resamples, block, rng, single):
    """Mean derivatives of circular block resamples, refitting a clone of ``estimator``."""
    edges = cell_edges(len(X), block)
    cell = edges[1] - edges[0]
    counts = block_counts(len(edges) - 1, round(block / cell), n_resamples, rng)
    out = []
    for row in counts.astype(int):
        index = np.concatenate([np.tile(np.arange(lo, hi), k) for lo, hi, k in
                                zip(edges[:-1], edges[1:], row, strict=True) if k])
        target = Y[index, 0] if single else Y[index]
        refit = clone(estimator).fit(X[index], target)
        out.append(_predict_traces(refit, X, deltas).mean(axis=0))
    return np.stack(out)


def delta_derivatives(
    X,
    target,
    *,
    estimator=None,
    input_names: Sequence[str] | None = None,
    output_names: Sequence[str] | None = None,
    deltas: str | Mapping[str, float] | Sequence[float] = "paper",
    uncertainty: str = "block-bootstrap",
    n_resamples: int = 200,
    block_length_samples: int | None = None,
    confidence_level: float = 0.95,
    output_scale: Sequence[float] | None = None,
    vif_max: float = 100.0,
    trim_point: Sequence[float] | None = None,
    random_state=None,
) -> DerivativeTable:
    """Stability and control derivatives by the delta method, with uncertainty.

    Parameters
    ----------
    X : array-like of shape (n_samples, n_inputs)
        Inputs in time order, e.g. u v w [m/s], p q r [rad/s], controls [rad].
    target : array-like of shape (n_samples,) or (n_samples, n_outputs), or fitted regressor
        Outputs in time order (forces, moments or accelerations, e.g. [rad/s^2]); one network
        over all inputs is then fitted (all outputs share its hidden layer). A fitted
        regressor is differentiated as it is, without uncertainty.
    estimator : regressor or None, default=None
        Unfitted regressor to fit; None means ``RBFN(random_state=random_state)``. Any
        scikit-learn regressor works; an :class:`RBFN` gets the fast paths.
    input_names, output_names : sequence of str or None
        Names for the table (default ``x0, x1, ...`` and ``y0, y1, ...``).
    deltas : "paper", "relative", mapping or sequence of float, default="paper"
        Perturbation steps, see :func:`resolve_deltas`. [input units]
    uncertainty : {"block-bootstrap", "none"}, default="block-bootstrap"
        Circular block bootstrap of the mean derivative (see ``estimator.uncertainty``).
    n_resamples : int, default=200
        Bootstrap replicates.
    block_length_samples : int or None, default=None
        Bootstrap block length [samples]; None picks it from the residual autocorrelation.
    confidence_level : float, default=0.95
        Coverage of the interval ``value +- z std``. [-]
    output_scale : sequence of float or None
        Factor per output applied to every reported number (e.g. 1 / mass). [-]
    vif_max : float, default=100.0
        Collinearity limit of :func:`estimator.identifiability.assess_identifiability`.
    trim_point : sequence of float or None, default=None
        Inputs at the trim the manoeuvres depart from; the table's ``at_trim`` is the
        central difference of the model there (NaN without one). [input units]
    random_state : int, RandomState instance or None
        Seed for the network and the bootstrap.

    Returns
    -------
    DerivativeTable
        One row per (output, input), method ``"rbfn"``; ``traces`` holds the derivative at
        every sample, ``8 n_samples n_outputs n_inputs`` bytes; ``model`` is the fitted
        network.

    References
    ----------
    .. [1] Seed paper, Eq. 3 and steps 1-7.
    """
    X = check_array(X, dtype=float)
    if uncertainty not in UNCERTAINTY_METHODS:
        raise ValueError(f"uncertainty must be one of {UNCERTAINTY_METHODS}, got {uncertainty!r}")
    if not 0 < confidence_level < 1:
        raise ValueError(f"confidence_level must be in (0, 1), got {confidence_level}")
    notes_all = ""
    if hasattr(target, "predict"):
        check_is_fitted(target)
        model, Y, single = target, None, None
        if uncertainty != "none":
            notes_all = "no uncertainty: a fitted model was given without its targets"
    else:
        y = check_array(target, ensure_2d=False, dtype=float)
        if len(y) != len(X):
            raise ValueError(f"X has {len(X)} samples but the targets have {len(y)}")
        single = y.ndim == 1
        Y = y.reshape(len(y), -1)
        estimator = RBFN(random_state=random_state) if estimator is None else estimator
        model = clone(estimator).fit(X, y)
    n_in = X.shape[1]
    input_names = tuple(input_names or [f"x{j}" for j in range(n_in)])
    if len(input_names) != n_in:
        raise ValueError(f"{len(input_names)} input names for {n_in} inputs")
    steps = resolve_deltas(X, input_names, deltas)
    ident = assess_identifiability(X, steps, input_names=input_names, vif_max=vif_max)

    if isinstance(model, RBFN):
        traces, mean_design = _rbfn_traces(model, X, steps)
    else:
        traces = _predict_traces(model, X, steps)
    n_out = traces.shape[1]
    output_names = tuple(output_names or ([f"y{k}" for k in range(n_out)] if n_out > 1
                                          else ["y"]))
    if len(output_names) != n_out:
        raise ValueError(f"{len(output_names)} output names for {n_out} outputs")
    scale = np.ones(n_out) if output_scale is None else np.asarray(output_scale, float)
    if scale.shape != (n_out,):
        raise ValueError(f"output_scale needs one factor per output ({n_out}), got {scale}")
    traces *= scale[None, :, None]

    std = low = high = np.full((n_out, n_in), np.nan)
    if Y is not None and uncertainty == "block-bootstrap":
        rng = np.random.default_rng(check_random_state(random_state).randint(2**31))
        residuals = Y - np.asarray(model.predict(X)).reshape(Y.shape)
        block = block_length_samples or block_length(residuals)
        if isinstance(model, RBFN):
            reps = _rbfn_bootstrap(model, X, Y, mean_design, n_resamples, block, rng)
        else:
            reps = _generic_bootstrap(estimator, X, Y, steps, n_resamples, block, rng, single)
        std, low, high = normal_interval(traces.mean(axis=0), reps * scale[None, :, None],
                                         confidence_level)

    flat = traces.reshape(len(X), -1)
    # column by column: whole-array median and std would each copy all traces
    median = np.array([np.median(column) for column in flat.T])
    trace_std = np.array([column.std() for column in flat.T])
    at_trim = np.full(flat.shape[1], np.nan)
    if trim_point is not None:
        point = check_array(np.reshape(np.asarray(trim_point, dtype=float), (1, -1)))
        if point.shape[1] != n_in:
            raise ValueError(f"trim_point has {point.shape[1]} values for {n_in} inputs")
        local = _rbfn_traces(model, point, steps)[0] if isinstance(model, RBFN) else \
            _predict_traces(model, point, steps)
        at_trim = (local.reshape(n_out, n_in) * scale[:, None]).ravel()
    notes = tuple(ident.reason[j] or notes_all for _ in range(n_out) for j in range(n_in))
    return DerivativeTable(
        output=tuple(o for o in output_names for _ in range(n_in)),
        input=input_names * n_out,
        value=flat.mean(axis=0), std=std.ravel(), ci_low=low.ravel(), ci_high=high.ravel(),
        method="rbfn", identifiable=np.tile(ident.identifiable, n_out), note=notes,
        at_trim=at_trim, median=median, trace_std=trace_std, traces=flat,
        confidence_level=confidence_level, model=model,
    )
