"""How typical a view is of the classifier's training views (scarp.model.typicality)."""

import numpy as np
import pytest

from scarp.model.typicality import RIDGE, fit, squared_distances, typicality


def _hidden(rng, n=300, h=6, classes=3):
    labels = np.arange(n) % classes
    centres = rng.normal(size=(classes, h)) * 4
    return centres[labels] + rng.normal(size=(n, h)) * rng.uniform(0.5, 2, size=h), labels


def test_fit_against_a_naive_reference(rng):
    hidden, labels = _hidden(rng)
    statistics = fit(hidden, labels, 3)
    means = np.array([hidden[labels == c].mean(axis=0) for c in range(3)])
    centred = np.concatenate([hidden[labels == c] - means[c] for c in range(3)])
    precision = np.linalg.inv(np.cov(centred.T, bias=True) + RIDGE * np.eye(6))
    np.testing.assert_allclose(statistics["typical.means"], means, rtol=1e-5)
    np.testing.assert_allclose(statistics["typical.precision"], precision, rtol=1e-4, atol=1e-5)
    d = [min((v - m) @ precision @ (v - m) for m in means) for v in hidden]
    assert statistics["typical.reference"][0] == pytest.approx(np.median(d), rel=1e-5)


def test_typicality_is_one_for_half_the_training_views_and_falls_far_from_them(rng):
    hidden, labels = _hidden(rng)
    statistics = fit(hidden, labels, 3)
    typical = typicality(hidden, statistics)
    assert typical.max() == 1 and typical.min() > 0
    assert np.mean(typical == 1) == pytest.approx(0.5, abs=0.01)
    far = statistics["typical.means"][0] + 50 * rng.normal(size=(20, 6))
    assert typicality(far, statistics).max() < typical.min()
    d = squared_distances(far, statistics["typical.means"].astype(np.float64), statistics["typical.precision"].astype(np.float64))
    np.testing.assert_allclose(typicality(far, statistics), statistics["typical.reference"][0] / d, rtol=1e-6)
