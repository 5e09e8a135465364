"""RBFN regressor: scikit-learn contract, the seed paper's illustrative example, settings."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from sklearn.metrics.pairwise import euclidean_distances
from sklearn.utils.estimator_checks import parametrize_with_checks

import estimator.rbfn
from estimator import RBFN
from estimator.rbfn import squared_distances


def sine_example():
    """Seed paper Eq. 4: y = 0.8 sin x on [0, pi], 100 points, alternate ones for training."""
    x = np.linspace(0.0, np.pi, 100)[:, None]
    y = 0.8 * np.sin(x[:, 0])
    return x[::2], y[::2], x[1::2], y[1::2], x


# check_array_api_input is skipped by scikit-learn itself unless SCIPY_ARRAY_API is set;
# no check is expected to fail.
@parametrize_with_checks([RBFN(random_state=0)])
def test_sklearn_estimator_contract(estimator, check):
    check(estimator)


def test_sine_fit_and_derivative_including_range_ends():
    x_train, y_train, x_test, y_test, x_all = sine_example()
    model = RBFN(random_state=0).fit(x_train, y_train)
    assert_allclose(model.predict(x_test), y_test, atol=1e-3)
    h = 1e-4
    slope = (model.predict(x_all + h) - model.predict(x_all - h)) / (2 * h)
    assert_allclose(slope, 0.8 * np.cos(x_all[:, 0]), atol=0.01)
    assert_allclose(slope[[0, -1]], [0.8, -0.8], atol=0.01)


def test_learned_state_shapes_and_weights_reproduce_predict():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(300, 3))
    Y = np.column_stack([X @ [1.0, -2.0, 0.5], np.sin(X[:, 0])])
    model = RBFN(n_units=12, random_state=0).fit(X, Y)
    assert model.centers_.shape == (12, 3)
    assert model.widths_.shape == (12,)
    assert model.coef_.shape == (2, 12)
    assert model.linear_coef_.shape == (2, 3)
    assert model.intercept_.shape == (2,)
    assert_allclose(model.design_matrix(X) @ model.weights_, model.predict(X), rtol=1e-12)


def test_chunked_prediction_matches_one_block(monkeypatch):
    rng = np.random.default_rng(1)
    X = rng.normal(size=(500, 2))
    y = X[:, 0] ** 2 - X[:, 1]
    one_block = RBFN(random_state=0).fit(X, y)
    monkeypatch.setattr(estimator.rbfn, "CHUNK_ROWS", 37)
    chunked = RBFN(random_state=0).fit(X, y)
    assert_allclose(chunked.predict(X), one_block.predict(X), rtol=1e-9, atol=1e-12)


def test_from_paper_is_table_3_network():
    model = RBFN.from_paper(random_state=0)
    assert (model.n_units, model.basis, model.width_rule) == (234, "gaussian", "spread")
    x_train, y_train, _, _, _ = sine_example()
    fitted = model.fit(x_train, y_train)
    assert len(fitted.centers_) == 50  # capped at the number of distinct samples
    assert_allclose(fitted.widths_, 20.0 / np.sqrt(np.log(2.0)))


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"n_units": 0}, "n_units"),
        ({"basis": "cubic"}, "basis"),
        ({"width_rule": "spread"}, "needs a spread"),
        ({"alpha": -1.0}, "alpha"),
        ({"alpha": "loo"}, "alpha"),
        ({"n_units": True}, "n_units"),
        ({"spread": -1.0}, "spread"),
        ({"max_center_samples": 0}, "max_center_samples"),
        ({"random_state": "x"}, "seed"),
    ],
)
def test_invalid_hyperparameters_rejected_in_fit(params, match):
    X = np.linspace(0, 1, 20)[:, None]
    with pytest.raises(ValueError, match=match):
        RBFN(**params).fit(X, X[:, 0])


@pytest.mark.parametrize("rows", [1, 7, 500])
def test_network_distances_are_scikit_learns_bit_for_bit(rows):
    # the fit's fast path (estimator.rbfn.squared_distances) skips only the checks
    rng = np.random.default_rng(rows)
    z, centers = rng.normal(size=(rows, 10)), rng.normal(size=(60, 10))
    centers[3] = z[0]  # a sample on a centre: a rounding below zero is clipped to 0
    np.testing.assert_array_equal(squared_distances(z, centers),
                                  euclidean_distances(z, centers, squared=True))
