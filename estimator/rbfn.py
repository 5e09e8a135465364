"""Radial basis function network regressor (seed paper Eq. 1-2), with a linear tail.

The network maps standardized inputs ``z = (x - mean_) / scale_`` to outputs by

.. math::

    \\hat y(x) = W_0 + \\sum_j b_j z_j + \\sum_{i=1}^{H} W_i a_i(z), \\qquad
    a_i(z) = \\exp\\left[-\\frac{\\lVert z - c_i \\rVert^2}{\\sigma_i^2}\\right]

Centres :math:`c_i` come from batch k-means, widths :math:`\\sigma_i` from a named rule, and the
output weights from linear least squares with a ridge penalty on the Gaussian weights :math:`W_i`
only, its size chosen by cross-validation over time blocks. ``basis="gaussian"`` drops the
linear tail :math:`b_j` and is the network of the seed paper [1]; ``basis="augmented"`` (the
default) keeps it. The tail matters for derivatives: a penalty on the Gaussian weights alone
shrinks the fit toward its unpenalized part. Without a tail that part is a constant and the
delta-method derivatives shrink toward zero; with the tail it is the least-squares linear
model, so slopes the data support are not shrunk [2], [3].

References
----------
.. [1] Rotorcraft parameter identification from real time flight data (the seed paper),
   Eq. 1-2 and Table 3 (``shared/seed/rbfn_rotorcraft_paper.txt``).
.. [2] Buhmann, M. D., *Radial Basis Functions: Theory and Implementations*, Cambridge
   University Press, 2003, ch. 5 (radial functions augmented by polynomials).
.. [3] Golub, G. H., Heath, M., Wahba, G., Generalized cross-validation as a method for choosing
   a good ridge parameter, *Technometrics* 21 (1979) 215-223.
.. [4] Moody, J., Darken, C. J., Fast learning in networks of locally-tuned processing units,
   *Neural Computation* 1 (1989) 281-294 (k-means centres, P-nearest-neighbour widths).
.. [5] Opsomer, J., Wang, Y., Yang, Y., Nonparametric regression with correlated errors,
   *Statistical Science* 16 (2001) 134-153.
"""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.cluster import KMeans
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted, validate_data

from estimator.ridge import blocked_cv_ridge, gcv_ridge, ridge_solve

#: Rows per block when building design matrices, so memory stays bounded on long records.
CHUNK_ROWS = 8192

#: ``n_units="auto"`` tries ``min(60, n_samples // k)`` units for each k here.
AUTO_UNITS_PER_SAMPLE = (10, 4, 2)

#: Candidate multipliers of the nearest-neighbour widths tried by ``width_rule="cv"``.
WIDTH_SCALES = (0.5, 1.0, 2.0, 4.0, 8.0)

#: Ridge candidates of ``alpha="cv"`` and ``"gcv"``, relative to the mean reduced eigenvalue.
ALPHA_GRID = np.logspace(-8.0, 2.0, 41)

#: Number of cross-validation folds of ``alpha="cv"``, and contiguous time blocks per fold.
CV_FOLDS = 5
CV_BLOCKS_PER_FOLD = 10

#: MATLAB ``newrb`` spread convention: a unit gives 0.5 at distance ``spread``.
_SPREAD_TO_SIGMA = 1.0 / np.sqrt(np.log(2.0))


def _fold_blocks(n_samples: int) -> list[tuple[int, int, int]]:
    """Contiguous time blocks ``(fold, first row, end row)``, dealt to the folds in turn."""
    n_blocks = min(n_samples, CV_FOLDS * CV_BLOCKS_PER_FOLD)
    edges = np.arange(n_blocks + 1) * n_samples // n_blocks
    return [(b % CV_FOLDS, edges[b], edges[b + 1]) for b in range(n_blocks)]


def squared_distances(z: np.ndarray, centers: np.ndarray) -> np.ndarray:
    """Squared distances of every standardized input to every centre.

    ``sklearn.metrics.pairwise.euclidean_distances(z, centers, squared=True)`` on float64,
    step for step without its input checks: they cost about a millisecond a call, and a fit
    with its bootstrap makes some 400 calls on checked arrays, half of its time.
    ``tests/test_estimator_rbfn.py`` checks that both agree bit for bit (the live fit is
    what needs the speed).

    Parameters
    ----------
    z : ndarray of shape (n_samples, n_features)
        Standardized inputs, float64. [-]
    centers : ndarray of shape (n_units, n_features)
        Centres, float64. [-]

    Returns
    -------
    ndarray of shape (n_samples, n_units)
        ``|z_i - c_j|^2``, at least 0. [-]
    """
    distances = -2 * (z @ centers.T)
    distances += np.einsum("ij,ij->i", z, z)[:, None]
    distances += np.einsum("ij,ij->i", centers, centers)[None, :]
    return np.maximum(distances, 0, out=distances)


def gaussian_units(sq_distance: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """Hidden-layer outputs of Eq. 2 from squared distances to the centres.

    Parameters
    ----------
    sq_distance : ndarray of shape (n_samples, n_units)
        Squared distances between standardized inputs and centres. [-]
    widths : ndarray of shape (n_units,)
        Unit widths sigma_i in standardized input units. [-]

    Returns
    -------
    ndarray of shape (n_samples, n_units)
        ``exp(-sq_distance / widths**2)``. [-]
    """
    return np.exp(-sq_distance / widths**2)


def nearest_center_widths(centers: np.ndarray, n_neighbors: int = 2) -> np.ndarray:
    """Widths from the RMS distance of each centre to its nearest centres [4].

    Parameters
    ----------
    centers : ndarray of shape (n_units, n_features)
        Centres in standardized input units. [-]
    n_neighbors : int
        Number of nearest other centres averaged (P in [4]).

    Returns
    -------
    ndarray of shape (n_units,)
        Widths; 1 where a centre has no distinct neighbour. [-]
    """
    if len(centers) < 2:
        return np.ones(len(centers))
    sq = squared_distances(centers, centers)
    np.fill_diagonal(sq, np.inf)
    k = min(n_neighbors, len(centers) - 1)
    nearest = np.sort(sq, axis=1)[:, :k]
    widths = np.sqrt(nearest.mean(axis=1))
    positive = widths[widths > 0]
    fallback = np.median(positive) if positive.size else 1.0
    return np.where(widths > 0, widths, fallback)


class RBFN(RegressorMixin, BaseEstimator):
    """Radial basis function network with optional linear tail (seed paper Eq. 1-2).

    Parameters
    ----------
    n_units : int or "auto", default="auto"
        Number of Gaussian units H. ``"auto"`` tries ``min(60, n_samples // k)`` units for k
        in ``AUTO_UNITS_PER_SAMPLE`` (at least 1) and keeps the best validation score; the
        ridge penalty keeps surplus units from overfitting.
    basis : {"augmented", "gaussian"}, default="augmented"
        ``"gaussian"``: bias plus Gaussian units, the network of the seed paper [1].
        ``"augmented"``: bias plus a linear tail in every input plus Gaussian units [2]; the
        tail removes the shrinkage of delta-method derivatives toward zero.
    width_rule : {"cv", "nearest", "spread"}, default="cv"
        ``"nearest"``: sigma_i = RMS distance to the two nearest centres [4].
        ``"cv"``: the nearest-centre widths times the factor from ``WIDTH_SCALES`` with the
        best validation score, the one ``alpha`` is chosen by (scores of the outputs are
        divided by their variances before they are added).
        ``"spread"``: one width from ``spread`` (MATLAB ``newrb`` convention, a unit gives 0.5 at
        distance ``spread``), as in Table 3 of [1].
    spread : float or None, default=None
        Spread for ``width_rule="spread"``, in standardized input units. [-]
    alpha : float, "cv" or "gcv", default="cv"
        Ridge penalty on the Gaussian weights, relative to the mean eigenvalue of their Gram
        matrix (after the tail is projected out). ``"cv"`` picks it per output from
        ``ALPHA_GRID`` by cross-validation over ``CV_FOLDS`` folds of contiguous time blocks
        (robust to serially correlated residuals [5]); ``"gcv"`` by generalized
        cross-validation [3]. A tiny value (``from_paper`` uses 1e-10) approaches the plain
        linear least squares of [1].
    max_center_samples : int, default=5000
        k-means runs on at most this many randomly chosen samples, so fitting a long record
        costs memory in proportion to ``CHUNK_ROWS``, not to its length.
    random_state : int, RandomState instance or None, default=None
        Seed for the k-means initialisation and the k-means subsample.

    Attributes
    ----------
    mean_, scale_ : ndarray of shape (n_features,)
        Input standardization, ``z = (x - mean_) / scale_``. [input units]
    centers_ : ndarray of shape (n_units, n_features)
        Unit centres in standardized units. [-]
    widths_ : ndarray of shape (n_units,)
        Unit widths sigma_i in standardized units. [-]
    intercept_ : float or ndarray of shape (n_outputs,)
        Bias W_0. [output units]
    linear_coef_ : ndarray of shape (n_features,) or (n_outputs, n_features)
        Tail slopes per standardized input (zeros for ``basis="gaussian"``). [output units]
    coef_ : ndarray of shape (n_units,) or (n_outputs, n_units)
        Gaussian unit weights W_i. [output units]
    alpha_ : float or ndarray of shape (n_outputs,)
        Ridge penalty used (absolute).
    width_scale_ : float
        Factor applied to the nearest-centre widths (1 unless ``width_rule="cv"``).
    n_features_in_ : int
        Number of inputs seen in ``fit``.

    References
    ----------
    .. [1] Seed paper, Eq. 1-2 and Table 3 (``shared/seed/rbfn_rotorcraft_paper.txt``).
    .. [2] Buhmann 2003, ch. 5.
    .. [3] Golub, Heath, Wahba 1979.
    .. [4] Moody, Darken 1989.
    .. [5] Opsomer, Wang, Yang 2001.
    """

    def __init__(self, *, n_units="auto", basis="augmented", width_rule="cv", spread=None,
                 alpha="cv", max_center_samples=5000, random_state=None):
        self.n_units = n_units
        self.basis = basis
        self.width_rule = width_rule
        self.spread = spread
        self.alpha = alpha
        self.max_center_samples = max_center_samples
        self.random_state = random_state

    @classmethod
    def from_paper(cls, *, spread: float = 20.0, random_state=None) -> RBFN:
        """The network of the seed paper's Table 3: 234 Gaussian units, no tail, plain LLS.

        Parameters
        ----------
        spread : float, default=20.0
            Spread of the units; Table 3 gives 10-35. [-]
        random_state : int, RandomState instance or None
            Seed for k-means.

        Returns
        -------
        RBFN
            Unfitted estimator (``n_units`` is capped at the number of samples in ``fit``).
        """
        return cls(n_units=234, basis="gaussian", width_rule="spread", spread=spread,
                   alpha=1e-10, random_state=random_state)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        return tags

    @property
    def n_tail_(self) -> int:
        """Number of unpenalized design columns: the bias, plus one per input if augmented."""
        return 1 + (self.n_features_in_ if self.basis == "augmented" else 0)

    def design_matrix(self, X) -> np.ndarray:
        """Design matrix ``[1, z (if augmented), a_1(z) ... a_H(z)]`` of Eq. 1.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs. [input units]

        Returns
        -------
        ndarray of shape (n_samples, n_tail_ + n_units)
            Design rows; ``predict(X) == design_matrix(X) @ weights``.
        """
        check_is_fitted(self)
        X = validate_data(self, X, reset=False)
        return self._design((X - self.mean_) / self.scale_, self.centers_, self.widths_)

    def _design(self, z: np.ndarray, centers: np.ndarray, widths: np.ndarray,
                sq: np.ndarray | None = None) -> np.ndarray:
        """Design rows of standardized inputs ``z``; ``sq`` their squared distances to
        ``centers`` where already known."""
        sq = squared_distances(z, centers) if sq is None else sq
        parts = [np.ones((len(z), 1))]
        if self.basis == "augmented":
            parts.append(z)
        parts.append(gaussian_units(sq, widths))
        return np.hstack(parts)

    def _fold_grams(self, z: np.ndarray, y: np.ndarray, centers: np.ndarray,
                    candidates: list[np.ndarray]):
        """Gram matrices ``Z^T Z``, ``Z^T y`` and ``y^T y`` of each cross-validation fold,
        the first two for each of the candidate widths (indexed ``[candidate, fold]``); the
        distances to the centres are computed once for all candidates."""
        p = self.n_tail_ + len(centers)
        grams = np.zeros((len(candidates), CV_FOLDS, p, p))
        rhs = np.zeros((len(candidates), CV_FOLDS, p, y.shape[1]))
        yy = np.zeros((CV_FOLDS, y.shape[1]))
        for k, lo, hi in _fold_blocks(len(z)):
            for start in range(lo, hi, CHUNK_ROWS):
                rows = slice(start, min(start + CHUNK_ROWS, hi))
                sq = squared_distances(z[rows], centers)
                for c, widths in enumerate(candidates):
                    design = self._design(z[rows], centers, widths, sq)
                    grams[c, k] += design.T @ design
                    rhs[c, k] += design.T @ y[rows]
                yy[k] += (y[rows] ** 2).sum(axis=0)
        return grams, rhs, yy

    def _width_candidates(self, centers: np.ndarray):
        """(scale, widths) pairs the width rule allows for these centres."""
        if self.width_rule == "spread":
            return [(1.0, np.full(len(centers), self.spread * _SPREAD_TO_SIGMA))]
        base = nearest_center_widths(centers)
        scales = WIDTH_SCALES if self.width_rule == "cv" else (1.0,)
        return [(scale, scale * base) for scale in scales]

    def _check_parameters(self) -> None:
        """Reject a hyperparameter outside its range (ValueError naming it), as scikit-learn
        estimators do when fitted."""
        def whole(value) -> bool:
            return isinstance(value, Integral) and not isinstance(value, bool)

        def real(value) -> bool:
            return isinstance(value, Real) and not isinstance(value, bool)

        allowed = {
            "n_units": (self.n_units == "auto" or whole(self.n_units) and self.n_units >= 1,
                        "an integer >= 1 or 'auto'"),
            "basis": (self.basis in ("augmented", "gaussian"), "'augmented' or 'gaussian'"),
            "width_rule": (self.width_rule in ("cv", "nearest", "spread"),
                           "'cv', 'nearest' or 'spread'"),
            "spread": (self.spread is None or real(self.spread) and self.spread > 0,
                       "a number > 0 or None"),
            "alpha": (isinstance(self.alpha, str) and self.alpha in ("cv", "gcv")
                      or real(self.alpha) and self.alpha > 0, "a number > 0, 'cv' or 'gcv'"),
            "max_center_samples": (whole(self.max_center_samples)
                                   and self.max_center_samples >= 1, "an integer >= 1"),
        }
        for name, (ok, expected) in allowed.items():
            if not ok:
                raise ValueError(f"RBFN parameter {name}={getattr(self, name)!r}: expected "
                                 f"{expected}")
        check_random_state(self.random_state)  # a ValueError of its own when not a seed

    def fit(self, X, y):
        """Fit centres by k-means, widths by the width rule, weights by least squares.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs. [input units]
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Outputs. [output units]

        Returns
        -------
        self : RBFN
            Fitted estimator.
        """
        self._check_parameters()
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True)
        if self.width_rule == "spread" and self.spread is None:
            raise ValueError("width_rule='spread' needs a spread (a positive float), got None.")
        rng = check_random_state(self.random_state)
        y2 = y.reshape(len(y), -1).astype(float)
        n = len(X)

        self.mean_ = X.mean(axis=0)
        std = X.std(axis=0)
        constant = std <= 10 * np.finfo(float).eps * np.maximum(np.abs(self.mean_), 1.0)
        self.scale_ = np.where(constant, 1.0, std)
        z = (X - self.mean_) / self.scale_

        sample = z if n <= self.max_center_samples else z[
            rng.choice(n, self.max_center_samples, replace=False)]
        distinct = len(np.unique(sample, axis=0))
        unit_counts = (sorted({max(1, min(60, n // k)) for k in AUTO_UNITS_PER_SAMPLE})
                       if self.n_units == "auto" else [self.n_units])
        y_var = np.where(y2.var(axis=0) > 0, y2.var(axis=0), 1.0)
        relative = (ALPHA_GRID if self.alpha in ("cv", "gcv")
                    else np.array([float(self.alpha)]))
        best = None
        for n_units in sorted({min(h, distinct) for h in unit_counts}):
            centers = KMeans(n_clusters=n_units, n_init=1,
                             random_state=rng).fit(sample).cluster_centers_
            candidates = self._width_candidates(centers)
            all_grams, all_rhs, yy_k = self._fold_grams(z, y2, centers,
                                                        [w for _, w in candidates])
            for (scale, widths), grams, rhs_k in zip(candidates, all_grams, all_rhs,
                                                     strict=True):
                gram, rhs, yy = grams.sum(axis=0), rhs_k.sum(axis=0), yy_k.sum(axis=0)
                if self.alpha == "cv" and n >= CV_FOLDS * CV_BLOCKS_PER_FOLD:
                    alpha, score = blocked_cv_ridge(grams, rhs_k, yy_k, self.n_tail_, relative)
                else:
                    alpha, score = gcv_ridge(gram, rhs, yy, n, self.n_tail_, relative)
                total = (score / y_var).sum()
                if best is None or total < best[0]:
                    best = (total, centers, scale, widths, gram, rhs, alpha)
        _, self.centers_, self.width_scale_, self.widths_, gram, rhs, alpha = best

        weights = ridge_solve(gram, rhs, self.n_tail_, alpha)
        single = y.ndim == 1
        self.intercept_ = weights[0, 0] if single else weights[0]
        tail = weights[1:self.n_tail_]
        gauss = weights[self.n_tail_:]
        self.linear_coef_ = (tail[:, 0] if single else tail.T) if tail.size else (
            np.zeros(X.shape[1]) if single else np.zeros((y2.shape[1], X.shape[1])))
        self.coef_ = gauss[:, 0] if single else gauss.T
        self.alpha_ = float(alpha[0]) if single else alpha
        return self

    @property
    def weights_(self) -> np.ndarray:
        """All output weights as one matrix over ``design_matrix`` columns, (p, n_outputs)."""
        check_is_fitted(self)
        n_out = np.size(self.intercept_)
        parts = [np.reshape(self.intercept_, (1, n_out))]
        if self.basis == "augmented":
            parts.append(np.reshape(self.linear_coef_, (n_out, -1)).T)
        parts.append(np.reshape(self.coef_, (n_out, -1)).T)
        return np.vstack(parts)

    def predict(self, X) -> np.ndarray:
        """Network output, Eq. 1, evaluated in blocks of ``CHUNK_ROWS`` rows.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs. [input units]

        Returns
        -------
        ndarray of shape (n_samples,) or (n_samples, n_outputs)
            Predicted outputs. [output units]
        """
        check_is_fitted(self)
        X = validate_data(self, X, reset=False)
        z = (X - self.mean_) / self.scale_
        weights = self.weights_
        out = np.empty((len(X), weights.shape[1]))
        for start in range(0, len(z), CHUNK_ROWS):
            rows = slice(start, start + CHUNK_ROWS)
            out[rows] = self._design(z[rows], self.centers_, self.widths_) @ weights
        return out[:, 0] if np.ndim(self.intercept_) == 0 else out
