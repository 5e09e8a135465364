"""Linear state-space models whose matrices are affine in the parameters, and their response.

.. math::

    \\dot x = A x + B u + b_x, \\qquad y = C x + D u + b_y, \\qquad
    M(\\theta) = M_0 + \\sum_j \\theta_j M_j \\quad (M = A, B, C, D, b_x, b_y)

The fixed parts ``M_0`` hold what is known (kinematic and gravity terms, unit measurement
rows); each free parameter has its places ``M_j`` in one or more matrices (a derivative that
is both in the state equation and in an output equation, as ``pdot_p`` is in
``pdot = pdot_p p + ...`` when pdot is measured). The model definition is kept apart from the
optimiser that fits it (:mod:`estimator.output_error`), as in FVSysID [1].

Inputs are held over each sample (or the mean of its two ends, their linear interpolation to
O(dt^2)): ``x[k+1] = Phi x[k] + Gamma [u[k], 1]`` with ``[[Phi, Gamma], [0, I]]`` the matrix
exponential of ``[[A, B, b_x], [0, 0, 0]] dt``. The sensitivities ``dy/dtheta`` come from the
same recursion differentiated, with ``dPhi/dtheta_j`` and ``dGamma/dtheta_j`` the Fréchet
derivatives of the exponential (:func:`discretize`): analytic, not finite differences.

References
----------
.. [1] Jategaonkar, R. V., *Flight Vehicle System Identification*, 2nd ed., AIAA 2015,
   ch. 3 (model postulates) and sec. 4.5 (state transition matrix, sensitivities).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

MATRICES = ("A", "B", "C", "D", "bx", "by")
BETWEEN = ("linear", "held")


@dataclass(frozen=True)
class StateSpaceModel:
    """A linear model with named states, inputs, outputs and free parameters.

    Attributes
    ----------
    states, inputs, outputs, parameters : tuple of str
        Names, in the order of the matrices' rows and columns and of ``theta``.
    fixed : dict of str to numpy.ndarray
        ``A`` (nx, nx), ``B`` (nx, nu), ``C`` (ny, nx), ``D`` (ny, nu), ``bx`` (nx,),
        ``by`` (ny,): the parts that do not depend on the parameters.
    basis : dict of str to numpy.ndarray
        The same matrices with a leading parameter axis: ``basis["A"][j]`` is where
        parameter j enters A, times its factor.
    """

    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    parameters: tuple[str, ...]
    fixed: dict[str, np.ndarray]
    basis: dict[str, np.ndarray]

    @classmethod
    def build(cls, states: Sequence[str], inputs: Sequence[str], outputs: Sequence[str],
              places: Mapping[str, Sequence[tuple[str, int, int, float]]],
              fixed: Mapping[str, np.ndarray] | None = None) -> StateSpaceModel:
        """A model from its fixed matrices and where each parameter enters.

        Parameters
        ----------
        states, inputs, outputs : sequence of str
        places : mapping of str to sequence of (matrix, row, column, factor)
            For each parameter, in order, every entry it adds to: ``matrix`` one of
            ``MATRICES`` (column 0 for ``bx`` and ``by``), ``factor`` its multiplier there.
        fixed : mapping of str to numpy.ndarray, optional
            Fixed parts; missing ones are zero.

        Raises
        ------
        ValueError
            A matrix of the wrong shape or an unknown matrix name.
        """
        nx, nu, ny = len(states), len(inputs), len(outputs)
        shapes = {"A": (nx, nx), "B": (nx, nu), "C": (ny, nx), "D": (ny, nu), "bx": (nx, 1),
                  "by": (ny, 1)}
        given = dict(fixed or {})
        unknown = set(given) - set(MATRICES)
        if unknown:
            raise ValueError(f"unknown matrices {sorted(unknown)}; expected {MATRICES}")
        base = {}
        for name, shape in shapes.items():
            value = np.zeros(shape) if name not in given else \
                np.asarray(given[name], dtype=float).reshape(shape)
            base[name] = value
        basis = {name: np.zeros((len(places), *shape)) for name, shape in shapes.items()}
        for j, entries in enumerate(places.values()):
            for matrix, row, column, factor in entries:
                if matrix not in MATRICES:
                    raise ValueError(f"unknown matrix {matrix!r}; expected {MATRICES}")
                basis[matrix][j, row, column] += factor
        return cls(tuple(states), tuple(inputs), tuple(outputs), tuple(places), base, basis)

    def matrices(self, theta: np.ndarray) -> dict[str, np.ndarray]:
        """A, B, C, D, bx (nx, 1) and by (ny, 1) at the parameter values ``theta``."""
        theta = np.asarray(theta, dtype=float)
        return {name: self.fixed[name] + np.tensordot(theta, self.basis[name], axes=1)
                for name in MATRICES}

    def eigenvalues(self, theta: np.ndarray) -> np.ndarray:
        """Eigenvalues of A. [1/s]"""
        return np.linalg.eigvals(self.matrices(theta)["A"])


@dataclass(frozen=True)
class Response:
    """Outputs of a model over a record and their sensitivities.

    Attributes
    ----------
    outputs : numpy.ndarray, shape (n, ny)
    states : numpy.ndarray, shape (n, nx)
    sensitivity : numpy.ndarray, shape (ny, n, n_parameters + nx) or None
        d(outputs)/d(theta) and then d(outputs)/d(x0), output by output (so that the
        samples of one output, times its weight, are one block of rows).
    """

    outputs: np.ndarray
    states: np.ndarray
    sensitivity: np.ndarray | None


def discretize(model: StateSpaceModel, theta: np.ndarray, dt: float, *,
               derivatives: bool = False):
    """Transition ``Phi`` (nx, nx) and input matrix ``Gamma`` (nx, nu + 1) over one sample
    (the last column the bias), and with ``derivatives`` their derivatives by each parameter,
    shapes (n_parameters, nx, nx) and (n_parameters, nx, nu + 1). [dt in s]

    The derivative of ``exp(F dt)`` in the direction ``E`` is
    ``int_0^dt exp(F (dt - s)) E exp(F s) ds`` [1, sec. 4.5]; four-point Gauss-Legendre
    quadrature integrates it to a relative 1e-9 where ``|A| dt < 0.5`` (a 13.7/s roll
    subsidence at 25 Hz), all parameters in one batched product: scipy's ``expm_frechet``
    takes one direction at a time, 60 times slower for 60 parameters.
    """
    m = model.matrices(theta)
    nx, nu = m["B"].shape
    augmented = _augmented(m["A"], m["B"], m["bx"]) * dt
    exponential = scipy.linalg.expm(augmented)
    if not derivatives:
        return exponential[:nx, :nx], exponential[:nx, nx:]
    directions = _augmented(model.basis["A"], model.basis["B"], model.basis["bx"]) * dt
    nodes, weights = np.polynomial.legendre.leggauss(4)
    fractions = (nodes + 1.0) / 2.0
    partial = [scipy.linalg.expm(augmented * f) for f in fractions]
    frechet = np.zeros_like(directions)
    # the nodes are symmetric: exp(F (dt - s_i)) is exp(F s_(3-i))
    for i, weight in enumerate(weights):
        frechet += 0.5 * weight * (partial[-1 - i] @ directions @ partial[i])
    return (exponential[:nx, :nx], exponential[:nx, nx:], frechet[:, :nx, :nx],
            frechet[:, :nx, nx:])


def _augmented(a: np.ndarray, b: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """``[[A, B, b_x], [0, 0, 0]]``, with any leading axes of the arguments."""
    nx, nu = b.shape[-2:]
    out = np.zeros((*a.shape[:-2], nx + nu + 1, nx + nu + 1))
    out[..., :nx, :nx], out[..., :nx, nx:nx + nu], out[..., :nx, -1:] = a, b, bias
    return out


def response(model: StateSpaceModel, theta: np.ndarray, inputs: np.ndarray, x0: np.ndarray,
             dt: float, *, sensitivity: bool = False,
             between: str | Sequence[str] = "held") -> Response:
    """Simulate the model over a record from ``x0``, optionally with the sensitivities.

    Parameters
    ----------
    model : StateSpaceModel
    theta : numpy.ndarray, shape (n_parameters,)
    inputs : numpy.ndarray, shape (n, nu)
        Inputs at each sample. [SI]
    x0 : numpy.ndarray, shape (nx,)
        State at the first sample. [SI]
    dt : float
        Sample interval. [s]
    sensitivity : bool
        Also d(outputs)/d(theta, x0) (exact for the sampled model).
    between : {"linear", "held"} or sequence of them, one per input
        What the inputs do between samples: move linearly from one sample to the next (the
        mean of the two held over the step, exact to O(dt^2): samples of a continuous
        signal), or stay at the first (a digital controller's or simulator's zero-order
        hold).
    """
    kinds = [between] * len(model.inputs) if isinstance(between, str) else list(between)
    if len(kinds) != len(model.inputs) or not set(kinds) <= set(BETWEEN):
        raise ValueError(f"between must be one of {BETWEEN} or one per input, got {between!r}")
    u = np.column_stack([np.asarray(inputs, dtype=float), np.ones(len(inputs))])
    n, nx = len(u), len(model.states)
    m = model.matrices(theta)
    if sensitivity:
        phi, gamma, d_phi, d_gamma = discretize(model, theta, dt, derivatives=True)
    else:
        phi, gamma = discretize(model, theta, dt)
    held = u.copy()
    linear = [j for j, kind in enumerate(kinds) if kind == "linear"]
    held[:-1, linear] = 0.5 * (u[:-1, linear] + u[1:, linear])
    forcing = held @ gamma.T
    x = np.empty((n, nx))
    x[0] = x0
    # a plain recursion: nx is small and one matrix-vector product per sample is what it takes
    for k in range(n - 1):
        x[k + 1] = phi @ x[k] + forcing[k]
    c, d = m["C"], np.column_stack([m["D"], m["by"]])
    y = x @ c.T + u @ d.T
    if not sensitivity:
        return Response(y, x, None)
    n_par = len(model.parameters)
    # s_j[k+1] = Phi s_j[k] + dPhi_j x[k] + dGamma_j u[k]; the x0 columns start at identity
    drive = np.zeros((n, nx, n_par + nx))
    drive[:, :, :n_par] = (_by_parameter(d_phi, x) + _by_parameter(d_gamma, held)
                           ).transpose(2, 0, 1)
    s = np.empty((n, nx, n_par + nx))
    s[0] = 0.0
    s[0, :, n_par:] = np.eye(nx)
    for k in range(n - 1):
        s[k + 1] = phi @ s[k] + drive[k]
    out = np.tensordot(c, s, axes=(1, 1))
    d_full = np.concatenate([model.basis["D"], model.basis["by"]], axis=2)
    out[:, :, :n_par] += (_by_parameter(model.basis["C"], x)
                          + _by_parameter(d_full, u)).transpose(0, 2, 1)
    return Response(y, x, out)


def _by_parameter(matrices: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``matrices[j] @ vectors[k]`` for every j and k, shape (rows, n_parameters, n): one
    matrix product (``einsum`` does not use BLAS for it)."""
    return np.tensordot(matrices, vectors, axes=(2, 1)).transpose(1, 0, 2)
