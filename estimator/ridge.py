"""Least squares with a ridge penalty on all but the leading ("tail") design columns.

The RBFN output weights (seed paper Eq. 1) solve

.. math::

    \\min_{b, w} \\lVert y - T b - G w \\rVert^2 + \\alpha \\lVert w \\rVert^2

with ``T`` the unpenalized bias and linear tail and ``G`` the Gaussian units. Everything here
works on Gram matrices (``Z^T Z``, ``Z^T y``), so that long records are accumulated in
chunks and bootstrap or cross-validation refits never touch the samples again. The penalty
is chosen by generalized cross-validation [1] or by cross-validation over time blocks [2].

References
----------
.. [1] Golub, G. H., Heath, M., Wahba, G., Generalized cross-validation as a method for choosing
   a good ridge parameter, *Technometrics* 21 (1979) 215-223.
.. [2] Opsomer, J., Wang, Y., Yang, Y., Nonparametric regression with correlated errors,
   *Statistical Science* 16 (2001) 134-153.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg


def _reduced_system(gram: np.ndarray, rhs: np.ndarray, n_tail: int):
    """Eigen-decomposition of the Gram matrix with the unpenalized tail projected out."""
    tt_inv = scipy.linalg.pinvh(gram[:n_tail, :n_tail])
    g_tp = gram[:n_tail, n_tail:]
    reduced = gram[n_tail:, n_tail:] - g_tp.T @ tt_inv @ g_tp
    reduced_rhs = rhs[n_tail:] - g_tp.T @ tt_inv @ rhs[:n_tail]
    e, v = scipy.linalg.eigh(reduced)
    return np.clip(e, 0.0, None), v, v.T @ reduced_rhs, tt_inv


def gcv_ridge(gram: np.ndarray, rhs: np.ndarray, yy: np.ndarray, n_samples: int,
              n_tail: int, relative_alphas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Generalized cross-validation [1] of a ridge penalty on the non-tail columns.

    The model is ``y = T b + G w`` with ``T`` the first ``n_tail`` design columns (unpenalized)
    and the remaining columns penalized by ``alpha * ||w||^2``. With the tail projected out,
    the reduced Gram matrix ``S = V diag(e) V^T`` gives, for ``c = V^T G_r^T y_r``,

    ``RSS(alpha) = y_r^T y_r - sum c^2 (e + 2 alpha) / (e + alpha)^2``,
    ``df(alpha) = n_tail + sum e / (e + alpha)``, ``GCV = n RSS / (n - df)^2``.

    Parameters
    ----------
    gram : ndarray of shape (p, p)
        Design Gram matrix ``Z^T Z``.
    rhs : ndarray of shape (p, n_outputs)
        ``Z^T y``.
    yy : ndarray of shape (n_outputs,)
        ``y^T y`` per output.
    n_samples : int
        Number of rows of ``Z``.
    n_tail : int
        Number of unpenalized leading columns.
    relative_alphas : ndarray of shape (n_alphas,)
        Candidate penalties relative to the mean eigenvalue of ``S``.

    Returns
    -------
    best : ndarray of shape (n_outputs,)
        The candidate with the lowest GCV score per output (absolute penalty).
    score : ndarray of shape (n_outputs,)
        That lowest score. [output units squared]
    """
    e, _, c, tt_inv = _reduced_system(gram, rhs, n_tail)
    yr2 = yy - np.einsum("ij,ik,kj->j", rhs[:n_tail], tt_inv, rhs[:n_tail])
    c2 = c**2
    alphas = relative_alphas * (e.mean() if e.mean() > 0 else 1.0)
    a = alphas[:, None]
    rss = yr2[None, :] - ((e + 2 * a) / (e + a) ** 2) @ c2
    rss = np.clip(rss, np.finfo(float).eps * np.abs(yy).max(), None)
    df = n_tail + (e / (e + a)).sum(axis=1)
    score = n_samples * rss / np.clip(n_samples - df, 1.0, None)[:, None] ** 2
    best = np.argmin(score, axis=0)
    return alphas[best], score[best, np.arange(score.shape[1])]


def blocked_cv_ridge(fold_grams: np.ndarray, fold_rhs: np.ndarray, fold_yy: np.ndarray,
                     n_tail: int, relative_alphas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ridge penalty by cross-validation over contiguous time blocks.

    GCV assumes independent errors; flight-test residuals are serially correlated, and GCV
    then picks too little regularization [2]. Holding out whole time blocks does not. Every
    fold's fit and held-out error follow from Gram matrices: for training weights ``W``, the
    held-out sum of squares is ``y_k^T y_k - 2 W^T Z_k^T y_k + W^T Z_k^T Z_k W``.

    Parameters
    ----------
    fold_grams : ndarray of shape (n_folds, p, p)
        ``Z_k^T Z_k`` of each fold.
    fold_rhs : ndarray of shape (n_folds, p, n_outputs)
        ``Z_k^T y_k``.
    fold_yy : ndarray of shape (n_folds, n_outputs)
        ``y_k^T y_k``.
    n_tail : int
        Number of unpenalized leading columns.
    relative_alphas : ndarray of shape (n_alphas,)
        Candidate penalties relative to the mean eigenvalue of the full reduced Gram matrix.

    Returns
    -------
    best : ndarray of shape (n_outputs,)
        Penalty (absolute) with the lowest held-out error per output.
    score : ndarray of shape (n_outputs,)
        That held-out mean squared error. [output units squared]
    """
    e_all = _reduced_system(fold_grams.sum(axis=0), fold_rhs.sum(axis=0), n_tail)[0]
    alphas = relative_alphas * (e_all.mean() if e_all.mean() > 0 else 1.0)
    sse = np.zeros((len(alphas), fold_rhs.shape[2]))
    for k in range(len(fold_grams)):
        gram = fold_grams.sum(axis=0) - fold_grams[k]
        rhs = fold_rhs.sum(axis=0) - fold_rhs[k]
        e, v, c, tt_inv = _reduced_system(gram, rhs, n_tail)
        w_gauss = v @ (c[None] / (e[None, :, None] + alphas[:, None, None]))
        w_tail = tt_inv @ (rhs[:n_tail] - gram[:n_tail, n_tail:] @ w_gauss)
        w = np.concatenate([w_tail, w_gauss], axis=1)
        sse += (fold_yy[k] - 2 * np.einsum("apm,pm->am", w, fold_rhs[k])
                + np.einsum("apm,apm->am", w, fold_grams[k] @ w))
    best = np.argmin(sse, axis=0)
    n = fold_grams[:, 0, 0].sum()
    return alphas[best], sse[best, np.arange(sse.shape[1])] / n


def ridge_solve(gram: np.ndarray, rhs: np.ndarray, n_tail: int,
                alpha: np.ndarray) -> np.ndarray:
    """Output weights minimizing ``||y - Z W||^2 + alpha ||W_gauss||^2``, one alpha per output.

    The tail columns get a vanishing penalty (1e-10 of their mean Gram diagonal) so that a
    constant or duplicated input gives the minimum-norm split instead of a singular system.

    Parameters
    ----------
    gram : ndarray of shape (p, p) or (n_batch, p, p)
        Design Gram matrix ``Z^T Z``; a batch solves several data sets at once.
    rhs : ndarray of shape (p, n_outputs) or (n_batch, p, n_outputs)
        ``Z^T y``.
    n_tail : int
        Number of unpenalized leading columns.
    alpha : ndarray of shape (n_outputs,)
        Ridge penalty per output (absolute).

    Returns
    -------
    ndarray of shape (p, n_outputs) or (n_batch, p, n_outputs)
        Weights.
    """
    gram = np.asarray(gram)
    p = gram.shape[-1]
    tail_scale = np.trace(gram[..., :n_tail, :n_tail], axis1=-2, axis2=-1) / max(n_tail, 1)
    eps = 1e-10 * np.maximum(tail_scale, np.finfo(float).tiny)
    weights = np.empty(rhs.shape)
    for k, a in enumerate(np.atleast_1d(alpha)):
        penalty = np.full(gram.shape[:-2] + (p,), float(a))
        penalty[..., :n_tail] = eps[..., None] if gram.ndim == 3 else eps
        system = gram + penalty[..., None] * np.eye(p)
        weights[..., k] = np.linalg.solve(system, rhs[..., k, None])[..., 0]
    return weights
