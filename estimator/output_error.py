"""Output-error maximum likelihood for linear state-space models, with Cramér-Rao bounds.

The parameters minimise the negative log-likelihood of the measured outputs given the inputs,
with the measurement noise Gaussian, white and of unknown covariance R [1, ch. 4]:

.. math::

    L(\\theta, R) = \\tfrac12 \\sum_k v_k^T R^{-1} v_k + \\tfrac{N}{2} \\ln\\det R,
    \\qquad v_k = z_k - y_k(\\theta).

R is estimated by relaxation: for fixed parameters its optimum is the residual covariance,
``R = diag(sum v v^T) / N`` (diagonal as in FVSysID; ``noise="full"`` keeps it whole); for
fixed R the parameters take a
Levenberg-Marquardt step on the first term, in parameters scaled by the square roots of the
information matrix's diagonal, with the Marquardt factor raised until the cost falls (step
control) [1, sec. 4.11-4.13]. It stops when a step moves no parameter by more than
``tolerance`` of its Cramér-Rao bound (what is left to gain is then far inside the
uncertainty; relaxation converges only linearly, and a cost criterion would either stop
early or wait long). The initial state of each record is estimated with the parameters.

At the optimum the Cramér-Rao bound is the inverse of the information matrix
``M = sum_k S_k^T R^{-1} S_k`` (``S_k = dy_k/dtheta``); its square roots are the standard
deviations for white residuals. Flight-test residuals are coloured (unmodelled dynamics,
filtered or interpolated sensors), which makes that bound optimistic by a factor of 2-5
[2, sec. 6.8]. ``residuals="coloured"`` (the default) uses the covariance of Morelli and Klein
[3] instead, from the residuals' own auto- and cross-correlation ``R_vv``:

.. math::

    \\operatorname{cov}\\hat\\theta = M^{-1} \\Big[\\sum_i\\sum_j S_i^T R^{-1}
    R_{vv}(i - j)\\, R^{-1} S_j\\Big] M^{-1},

with ``R_vv`` truncated at twice the lag where the autocorrelation of every output's residual
has died out (inside ``2 / sqrt(n)``) under Bartlett weights ``1 - |k| / (L + 1)``, which keep
it positive semi-definite; the double sum is a convolution, computed by FFT. (The bootstrap's
rule, ``estimator.uncertainty.block_length``, waits for the mean over the outputs; here the
slowest output sets the lag: on the BO 105 flight of ``tests/test_output_error_flights.py``
it is 104 samples against 25, and the intervals, the inputs taken as exact, hold 0.73 of
the truths against 0.58.)

The likelihood takes the inputs as exact. Where they carry measurement noise (errors in
variables), the model integrates it into slow output errors that the fit's biases and initial
states largely take up: the residuals hardly show it, neither bound does, and the errors it
causes exceed them. With ``input_noise`` (the standard deviation of white noise on each input
at each sample) its share of the covariance is added, propagated to first order through the
estimate as the residuals' is above,

.. math::

    \\operatorname{cov}\\hat\\theta \\mathrel{+}= M^{-1} \\Big[\\sum_j H_j^T
    \\Sigma_u H_j\\Big] M^{-1}, \\qquad H_j = \\frac{\\partial}{\\partial u_j}
    \\sum_k S_k^T R^{-1} y_k,

with ``Sigma_u = diag(input_noise^2)`` and ``H_j`` from the adjoint of the sampled model run
backwards over the record. The residual-based term sees a part of the same errors as well,
so the sum errs, a little, on the wide side.

References
----------
.. [1] Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA 2015, ch. 4.
.. [2] Klein, V., Morelli, E. A., *Aircraft System Identification*, AIAA 2006, secs. 6.8, 9.
.. [3] Morelli, E. A., Klein, V., Accuracy of aerodynamic model parameters estimated from
   flight test data, *J. Guidance, Control, and Dynamics* 20 (1997) 74-80.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.fft
import scipy.linalg
import scipy.stats

from estimator.result import DerivativeTable
from estimator.state_space import StateSpaceModel, discretize, response

RESIDUALS = ("coloured", "white")
NOISE = ("diagonal", "full")
#: Pairs of parameters correlated above this are named in the result. [-]
CORRELATION_FLAG = 0.9
#: Marquardt factor at the start and the bounds of its range. [-]
MARQUARDT = (1e-3, 1e-9, 1e8)


class ConvergenceError(ValueError):
    """The iteration did not reach the optimum (no step lowers the cost, or too many steps)."""


@dataclass(frozen=True)
class OutputErrorResult:
    """What the fit found and how, like ``scipy.optimize.OptimizeResult``.

    Attributes
    ----------
    parameters : tuple of str
    value : numpy.ndarray
        Estimates. [parameter units]
    std : numpy.ndarray
        Standard deviations: the Cramér-Rao bound, corrected for coloured residuals where
        ``residuals="coloured"``. [same]
    std_white : numpy.ndarray
        The Cramér-Rao bound for white residuals, ``sqrt(diag M^-1)``. [same]
    ci_low, ci_high : numpy.ndarray
        Normal interval ``value -+ z std`` at ``confidence_level``. [same]
    correlation : numpy.ndarray
        Correlation matrix of the estimates (from the bound in ``std``). [-]
    insensitivity : numpy.ndarray
        ``1 / sqrt(M_jj)``: the standard deviation the parameter would have if all others
        were known [1, sec. 4.17]. [same]
    correlated : list of (str, str, float)
        Pairs correlated above ``CORRELATION_FLAG`` (0.9), strongest first.
    x0 : numpy.ndarray, shape (n_records, nx)
        Estimated initial state of each record. [SI]
    noise_covariance : numpy.ndarray, shape (ny, ny)
        R. [output units^2]
    fits : list of numpy.ndarray
        Model outputs of each record at the estimate, (n, ny).
    residual_lags : list of int
        Lags L of the coloured-residual correction, per record. [samples]
    iterations : int
    cost : float
        ``(1/2) ln det R``, per sample the likelihood's R-dependent part, at the estimate.
    history : list of float
        ``cost`` after each iteration, the start first.
    converged : bool
    message : str
    confidence_level : float
    """

    parameters: tuple[str, ...]
    value: np.ndarray
    std: np.ndarray
    std_white: np.ndarray
    ci_low: np.ndarray
    ci_high: np.ndarray
    correlation: np.ndarray
    insensitivity: np.ndarray
    correlated: list[tuple[str, str, float]]
    x0: np.ndarray
    noise_covariance: np.ndarray
    fits: list[np.ndarray] = field(repr=False)
    residual_lags: list[int]
    iterations: int
    cost: float
    history: list[float]
    converged: bool
    message: str
    confidence_level: float

    def derivative_table(self, rows: Mapping[str, tuple[str, str]],
                         output_scale: Mapping[str, float] | None = None,
                         method: str = "oem") -> DerivativeTable:
        """The derivatives among the parameters, as the other estimators report them.

        Parameters
        ----------
        rows : mapping of str to (str, str)
            Parameter name -> (output, input) of the derivative it is, in table order.
        output_scale : mapping of str to float, optional
            Factor per output applied to every number (default 1). [-]
        method : str
            Name in the table's ``method`` column.
        """
        index = [self.parameters.index(name) for name in rows]
        outputs = tuple(o for o, _ in rows.values())
        scale = np.array([1.0 if output_scale is None else output_scale.get(o, 1.0)
                          for o in outputs])
        value = self.value[index] * scale
        notes, identifiable = [], []
        for name in rows:
            partners = [f"{b if a == name else a} ({r:+.2f})" for a, b, r in self.correlated
                        if name in (a, b)]
            notes.append(f"correlated with {', '.join(partners)}" if partners else "")
            identifiable.append(bool(np.isfinite(self.std[self.parameters.index(name)])))
        nan = np.full(len(index), np.nan)
        return DerivativeTable(
            output=outputs, input=tuple(i for _, i in rows.values()), value=value,
            std=self.std[index] * np.abs(scale), ci_low=self.ci_low[index] * scale,
            ci_high=self.ci_high[index] * scale, method=method,
            identifiable=np.array(identifiable), note=tuple(notes), at_trim=value,
            median=nan, trace_std=nan, confidence_level=self.confidence_level)


def output_error(
    model: StateSpaceModel,
    records: Sequence[tuple[np.ndarray, np.ndarray]],
    theta0: np.ndarray,
    dt: float,
    *,
    max_iterations: int = 50,
    tolerance: float = 0.01,
    confidence_level: float = 0.95,
    residuals: str = "coloured",
    between: str | Sequence[str] = "held",
    noise: str = "diagonal",
    input_noise: np.ndarray | None = None,
) -> OutputErrorResult:
    """Fit the free parameters of ``model`` to records of inputs and measured outputs.

    Parameters
    ----------
    model : StateSpaceModel
    records : sequence of (inputs, outputs)
        Each record's inputs (n, nu) and measured outputs (n, ny), sampled every ``dt``;
        one parameter set for all, an initial state for each. [SI]
    theta0 : numpy.ndarray, shape (n_parameters,)
        Start values (e.g. equation-error least squares).
    dt : float
        Sample interval. [s]
    max_iterations : int
    tolerance : float
        Largest step, relative to each parameter's Cramér-Rao bound, at which the fit has
        converged. [-]
    confidence_level : float
        Two-sided coverage of the interval. [-]
    residuals : {"coloured", "white"}
        Standard deviations with the coloured-residual correction (module docstring) or the
        Cramér-Rao bound alone.
    between : {"held", "linear"} or sequence of them, one per input
        The inputs between samples (:func:`estimator.state_space.response`).
    noise : {"diagonal", "full"}
        R diagonal (independent output errors, as FVSysID assumes), or in full (errors of
        outputs computed from the same sensors are correlated; the relaxation then
        converges more slowly, and on some records not at all).
    input_noise : numpy.ndarray, shape (nu,), optional
        Standard deviation of white measurement noise on each input at each sample (0 where
        an input is exact); its effect is added to ``std`` (module docstring). [input units]

    Raises
    ------
    ConvergenceError
        The start gives a non-finite response, or no optimum within ``max_iterations``.
    ValueError
        Records or start values that do not match the model.
    """
    if residuals not in RESIDUALS:
        raise ValueError(f"residuals must be one of {RESIDUALS}, got {residuals!r}")
    if noise not in NOISE:
        raise ValueError(f"noise must be one of {NOISE}, got {noise!r}")
    nx, ny, n_par = len(model.states), len(model.outputs), len(model.parameters)
    theta = np.asarray(theta0, dtype=float).copy()
    if theta.shape != (n_par,):
        raise ValueError(f"{n_par} start values needed, got {theta.size}")
    records = [(np.asarray(u, dtype=float), np.asarray(z, dtype=float)) for u, z in records]
    for u, z in records:
        if u.shape[1:] != (len(model.inputs),) or z.shape != (len(u), ny):
            raise ValueError(f"a record needs inputs (n, {len(model.inputs)}) and outputs "
                             f"(n, {ny}); got {u.shape} and {z.shape}")
    if input_noise is not None:
        input_noise = np.asarray(input_noise, dtype=float)
        if input_noise.shape != (len(model.inputs),):
            raise ValueError(f"input_noise needs one standard deviation per input "
                             f"({len(model.inputs)}), got shape {input_noise.shape}")
    n_total = sum(len(u) for u, _ in records)
    x0 = np.array([_initial_state(model, theta, u[0], z[0]) for u, z in records])

    def simulate(theta, x0, sensitivity=False):
        # a trial step may make the model diverge: its cost is then infinite, not a warning
        with np.errstate(over="ignore", invalid="ignore"):
            return [response(model, theta, u, start, dt, sensitivity=sensitivity,
                             between=between)
                    for (u, _), start in zip(records, x0, strict=True)]

    def residual(responses):
        return [z - r.outputs for (_, z), r in zip(records, responses, strict=True)]

    v = residual(simulate(theta, x0))
    if not all(np.isfinite(r).all() for r in v):
        raise ConvergenceError("the start values give a non-finite response of the model")
    fit = relaxation_fit(theta, x0, v, simulate, residual,
                         lambda v: _relax(v, n_total, noise), n_par, nx, max_iterations,
                         tolerance)
    if not fit.converged:
        raise ConvergenceError(
            f"output error did not converge in {max_iterations} iterations (the last step moved "
            f"a parameter by {fit.moved:.2g} of its Cramér-Rao bound; tolerance {tolerance:g})")
    theta, x0, v, whitener = fit.theta, fit.x0, fit.v, fit.whitener

    responses = simulate(theta, x0, sensitivity=True)
    information, _ = _normal_equations(responses, v, whitener, n_par, nx)
    bound = scipy.linalg.pinvh(information)
    lags = [_correlation_lag(r) for r in v]
    if residuals == "coloured":
        middle = _coloured_middle(responses, v, whitener, n_par, nx, lags)
        covariance = bound @ middle @ bound
    else:
        covariance = bound
    if input_noise is not None and input_noise.any():
        kinds = [between] * len(model.inputs) if isinstance(between, str) else list(between)
        covariance = covariance + bound @ _input_noise_middle(
            model, theta, responses, whitener, dt, kinds, input_noise, n_par) @ bound
    std_all = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    std = std_all[:n_par]
    with np.errstate(invalid="ignore", divide="ignore"):
        correlation = covariance[:n_par, :n_par] / np.outer(std, std)
    half = scipy.stats.norm.ppf(0.5 + confidence_level / 2) * std
    return OutputErrorResult(
        parameters=model.parameters, value=theta, std=std,
        std_white=np.sqrt(np.clip(np.diag(bound)[:n_par], 0.0, None)),
        ci_low=theta - half, ci_high=theta + half, correlation=correlation,
        insensitivity=1.0 / np.sqrt(np.diag(information)[:n_par]),
        correlated=_correlated(model.parameters, correlation), x0=x0,
        noise_covariance=np.linalg.inv(whitener.T @ whitener),
        fits=[r.outputs for r in responses], residual_lags=lags,
        iterations=fit.iterations, cost=fit.history[-1], history=fit.history, converged=True,
        message=fit.message, confidence_level=confidence_level)


@dataclass
class Relaxed:
    """Where :func:`relaxation_fit` stopped."""

    theta: np.ndarray
    x0: np.ndarray  # (records, nx)
    v: list[np.ndarray]  # the residuals of each record
    whitener: np.ndarray  # W with W^T W = R^-1
    history: list[float]  # the likelihood's ln det R part after each relaxation
    iterations: int
    converged: bool
    message: str
    moved: float  # the last step's largest move, in Cramér-Rao bounds


def relaxation_fit(theta: np.ndarray, x0: np.ndarray, v: list[np.ndarray], simulate, residual,
                   relax, n_par: int, nx: int, max_iterations: int,
                   tolerance: float) -> Relaxed:
    """Levenberg-Marquardt steps on the parameters and initial states, R relaxed after each,
    until a step moves no parameter by more than ``tolerance`` of its Cramér-Rao bound or no
    step lowers the cost (the module docstring).

    ``simulate(theta, x0, sensitivity)`` gives each record's responses, ``residual`` their
    residuals ``v`` (those of the start given), ``relax(v)`` the whitener of R.
    """
    whitener = relax(v)
    history = [_ml_cost(whitener)]
    marquardt, moved = MARQUARDT[0], np.inf
    for iterations in range(1, max_iterations + 1):
        responses = simulate(theta, x0, sensitivity=True)
        information, gradient = _normal_equations(responses, v, whitener, n_par, nx)
        scale = np.sqrt(np.diag(information))
        scale[scale == 0] = 1.0
        scaled = information / np.outer(scale, scale)
        cost = _weighted_cost(v, whitener)

        def tried(step, theta=theta, x0=x0, whitener=whitener):
            trial_theta = theta + step[:n_par]
            trial_x0 = x0 + step[n_par:].reshape(x0.shape)
            trial = residual(simulate(trial_theta, trial_x0))
            return _finite_cost(trial, whitener), (trial_theta, trial_x0, trial)

        step, (trial_theta, trial_x0, trial), marquardt = marquardt_step(
            scaled, gradient, scale, marquardt, cost, tried)
        if marquardt > MARQUARDT[2]:  # no step, however short, lowers the cost: a minimum
            return Relaxed(theta, x0, v, whitener, history, iterations, True,
                           "no step lowers the cost", moved)
        theta, x0, v = trial_theta, trial_x0, trial
        whitener = relax(v)
        history.append(_ml_cost(whitener))
        moved = float(np.max(np.abs(step) / np.sqrt(np.clip(
            np.diag(scipy.linalg.pinvh(information)), np.finfo(float).tiny, None))))
        if moved < tolerance:
            return Relaxed(theta, x0, v, whitener, history, iterations, True,
                           f"largest step {moved:.1e} of its Cramér-Rao bound < {tolerance:g}",
                           moved)
    return Relaxed(theta, x0, v, whitener, history, max_iterations, False, "", moved)


def _correlation_lag(residuals: np.ndarray) -> int:
    """Twice the first lag at which every output's residual autocorrelation lies inside
    ``2 / sqrt(n)``, at most ``n / 8``. [samples]"""
    n = len(residuals)
    centred = residuals - residuals.mean(axis=0)
    power = np.abs(scipy.fft.rfft(centred, 2 * n, axis=0)) ** 2
    autocovariance = scipy.fft.irfft(power, 2 * n, axis=0)[:n]
    correlation = autocovariance / np.where(autocovariance[0] > 0, autocovariance[0], 1.0)
    inside = np.flatnonzero((np.abs(correlation) < 2.0 / np.sqrt(n)).all(axis=1))
    lag = int(inside[0]) if inside.size else n
    return int(min(2 * lag, max(1, n // 8)))


def _initial_state(model: StateSpaceModel, theta: np.ndarray, u: np.ndarray,
                   z: np.ndarray) -> np.ndarray:
    """The state that best explains the first sample's outputs (least squares)."""
    m = model.matrices(theta)
    target = z - m["D"] @ u - m["by"][:, 0]
    return scipy.linalg.lstsq(m["C"], target)[0]


def _relax(v: list[np.ndarray], n_total: int, noise: str) -> np.ndarray:
    """``W`` with ``W^T W = R^-1`` for the optimal R of the residuals (the inverse of its
    Cholesky factor); an output that never errs keeps a tiny variance."""
    covariance = sum(r.T @ r for r in v) / n_total
    if noise == "diagonal":
        covariance = np.diag(np.diag(covariance))
    floor = np.finfo(float).eps * max(float(np.trace(covariance)), np.finfo(float).tiny)
    covariance += floor * np.eye(len(covariance))
    return scipy.linalg.solve_triangular(np.linalg.cholesky(covariance),
                                         np.eye(len(covariance)), lower=True)


def _ml_cost(whitener: np.ndarray) -> float:
    return -float(np.log(np.abs(np.diag(whitener))).sum())


def marquardt_step(scaled: np.ndarray, gradient: np.ndarray, scale: np.ndarray,
                   marquardt: float, cost: float, tried):
    """One step-controlled Levenberg-Marquardt step in scaled parameters [1, sec. 4.13].

    The normal equations ``(M / (s s^T) + lambda I) (s step) = g / s`` are solved with the
    Marquardt factor ``lambda``, raised tenfold until ``tried(step)``, returning ``(cost,
    state)`` (an infinite cost where the step fails), lowers ``cost``; after a success it is
    lowered tenfold (not below ``MARQUARDT[1]``).

    Returns
    -------
    (step, state, marquardt)
        The last step tried and its state; ``marquardt`` above ``MARQUARDT[2]`` when no
        step, however short, lowers the cost.
    """
    while True:
        step = scipy.linalg.solve(scaled + marquardt * np.eye(len(scale)),
                                  gradient / scale, assume_a="pos") / scale
        trial_cost, state = tried(step)
        if trial_cost < cost:
            return step, state, max(marquardt / 10, MARQUARDT[1])
        marquardt *= 10
        if marquardt > MARQUARDT[2]:
            return step, state, marquardt


def _finite_cost(v: list[np.ndarray] | None, whitener: np.ndarray) -> float:
    """:func:`_weighted_cost`, infinite where a residual is missing or not finite."""
    if v is None or not all(np.isfinite(r).all() for r in v):
        return np.inf
    return _weighted_cost(v, whitener)


def _weighted_cost(v: list[np.ndarray], whitener: np.ndarray) -> float:
    return 0.5 * float(sum(((r @ whitener.T) ** 2).sum() for r in v))


def _normal_equations(responses, v, whitener, n_par, nx):
    """Information matrix and gradient over all records; columns: the parameters, then each
    record's initial state."""
    size = n_par + nx * len(responses)
    information, gradient = np.zeros((size, size)), np.zeros(size)
    for (columns, s), resid in zip(whitened_sensitivities(responses, whitener, n_par, nx), v,
                                   strict=True):
        information[np.ix_(columns, columns)] += np.dot(s.T, s)
        gradient[columns] += np.dot(s.T, (whitener @ resid.T).ravel())
    return information, gradient


def whitened_sensitivities(responses, whitener, n_par, nx):
    """Each record's columns (the parameters, then its initial state) and ``W S``, rows by
    output then sample, as ``(whitener @ residual.T).ravel()`` orders a residual."""
    return [(np.r_[np.arange(n_par), n_par + nx * r + np.arange(nx)],
             np.tensordot(whitener, resp.sensitivity, axes=(1, 0)).reshape(
                 -1, n_par + nx)) for r, resp in enumerate(responses)]


def _coloured_middle(responses, v, whitener, n_par, nx, lags):
    """``sum_i sum_j S_i^T R^-1 R_vv(i-j) R^-1 S_j`` of Morelli and Klein, per record,
    truncated at each record's lag under Bartlett weights."""
    size = n_par + nx * len(responses)
    middle = np.zeros((size, size))
    inverse = whitener.T @ whitener                             # R^-1
    for r, (resp, resid, lag) in enumerate(zip(responses, v, lags, strict=True)):
        n, ny = resid.shape
        columns = np.r_[np.arange(n_par), n_par + nx * r + np.arange(nx)]
        t = np.tensordot(inverse, resp.sensitivity, axes=(1, 0))  # R^-1 S, (ny, n, p)
        length = scipy.fft.next_fast_len(n + lag + 1, real=True)
        spectrum = scipy.fft.rfft(resid, length, axis=0)
        # R_vv(k)[a, b] = (1/n) sum_i v_i,a v_i+k,b for k = 0..L
        cross = scipy.fft.irfft(np.conj(spectrum)[:, :, None] * spectrum[:, None, :],
                                length, axis=0)[:lag + 1] / n
        weights = 1.0 - np.arange(lag + 1) / (lag + 1)
        # Z_i = sum_k w_k R_vv(k) T_i+k is T convolved with g(l) = w_l R_vv(l)^T at l >= 0
        # and w_l R_vv(|l|) at l < 0
        kernel = np.zeros((length, ny, ny))
        kernel[:lag + 1] = weights[:, None, None] * np.transpose(cross, (0, 2, 1))
        kernel[length - lag:] = (weights[1:, None, None] * cross[1:])[::-1]
        spectra = scipy.fft.rfft(t, length, axis=1).transpose(1, 0, 2)     # (f, ny, p)
        filtered = scipy.fft.irfft(np.matmul(scipy.fft.rfft(kernel, axis=0), spectra),
                                   length, axis=0)[:n]                    # (n, ny, p)
        flat = t.transpose(1, 0, 2).reshape(-1, len(columns))
        middle[np.ix_(columns, columns)] += np.dot(flat.T, filtered.reshape(-1, len(columns)))
    return 0.5 * (middle + middle.T)


def _input_noise_middle(model, theta, responses, whitener, dt, kinds, input_noise, n_par):
    """``sum_j H_j^T diag(input_noise^2) H_j`` over every record (module docstring).

    With ``y_k = C x_k + D u_k``, ``x_k+1 = Phi x_k + Gamma u~_k`` (``u~_k = u_k`` held,
    ``(u_k + u_k+1) / 2`` linear) and ``a_k = R^-1 S_k``, the adjoint ``lambda_k = C^T a_k +
    Phi^T lambda_k+1`` gives ``H_j = D^T a_j + Gamma^T lambda_j+1`` (held; the linear inputs
    take half of ``Gamma^T lambda_j+1`` and half of ``Gamma^T lambda_j``)."""
    nx = len(model.states)
    m = model.matrices(theta)
    phi, gamma = discretize(model, theta, dt)
    gamma = gamma[:, :len(model.inputs)]
    linear = np.array([kind == "linear" for kind in kinds])
    inverse = whitener.T @ whitener                                   # R^-1
    size = n_par + nx * len(responses)
    middle = np.zeros((size, size))
    for r, resp in enumerate(responses):
        columns = np.r_[np.arange(n_par), n_par + nx * r + np.arange(nx)]
        a = np.tensordot(inverse, resp.sensitivity, axes=(1, 0)).transpose(1, 0, 2)
        forced = np.tensordot(a, m["C"], axes=(1, 0)).transpose(0, 2, 1)  # C^T a_k
        n = len(a)
        adjoint = np.empty_like(forced)                                # lambda_k (n, nx, p)
        adjoint[-1] = forced[-1]
        # a plain backward recursion, as the forward one in state_space.response
        for k in range(n - 2, -1, -1):
            adjoint[k] = forced[k] + phi.T @ adjoint[k + 1]
        through = np.zeros((n, len(model.inputs), len(columns)))      # Gamma^T lambda_k+1
        through[:-1] = np.tensordot(adjoint[1:], gamma, axes=(1, 0)).transpose(0, 2, 1)
        h = np.tensordot(a, m["D"], axes=(1, 0)).transpose(0, 2, 1)    # D^T a_j
        h[:, ~linear] += through[:, ~linear]
        h[:, linear] += 0.5 * through[:, linear]
        h[1:, linear] += 0.5 * through[:-1, linear]
        weighted = h * input_noise[None, :, None]
        flat = weighted.reshape(-1, len(columns))
        middle[np.ix_(columns, columns)] += flat.T @ flat
    return middle


def _correlated(names: Sequence[str], correlation: np.ndarray) -> list[tuple[str, str, float]]:
    upper = np.triu(np.abs(np.nan_to_num(correlation)), 1)
    rows, cols = np.nonzero(upper > CORRELATION_FLAG)
    order = np.argsort(-upper[rows, cols])
    return [(names[rows[k]], names[cols[k]], float(correlation[rows[k], cols[k]]))
            for k in order]
