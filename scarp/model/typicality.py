"""How typical a view is of the classifier's training views, in numpy.

A classifier names one of its categories for any cloud, often surely, even for an object of none of
them. How far the cloud's hidden features (the classifier head's hidden layer) lie from those of
the training views tells such objects apart better than the probability does (docs/results.md):
:func:`fit` keeps each category's mean hidden vector and the precision (inverse covariance) of the
hidden vectors about their category's mean, one for all categories; :func:`typicality` maps the
squared Mahalanobis distance ``d`` to the nearest category mean into ``min(1, d₀ / d)``, ``d₀``
the median over the training views, so a half of them score 1.

The statistics travel in the classifier's ``.safetensors`` under :data:`PREFIX`.
"""

from __future__ import annotations

import numpy as np

PREFIX = "typical."
"""Names of the statistics in a classifier's weights file: ``typical.means`` (C, H),
``typical.precision`` (H, H) and ``typical.reference`` (1,)."""

RIDGE = 1e-3
"""Added to the covariance's diagonal before it is inverted: hidden units that ReLU keeps at zero on
every training view would make it singular."""


def squared_distances(hidden: np.ndarray, means: np.ndarray, precision: np.ndarray) -> np.ndarray:
    """Squared Mahalanobis distance of each row of ``hidden`` (B, H) to its nearest row of ``means``
    (C, H) under ``precision`` (H, H); returns (B,)."""
    offsets = hidden[:, None, :] - means[None]
    return ((offsets @ precision) * offsets).sum(axis=-1).min(axis=1)


def fit(hidden: np.ndarray, labels: np.ndarray, classes: int) -> dict[str, np.ndarray]:
    """The statistics of training views' ``hidden`` features (N, H) float, ``labels`` (N,) int in
    ``[0, classes)``, each class present; float32 arrays by their names in the weights file."""
    hidden = np.asarray(hidden, dtype=np.float64)
    means = np.stack([hidden[labels == c].mean(axis=0) for c in range(classes)])
    centred = hidden - means[labels]
    covariance = centred.T @ centred / len(hidden) + RIDGE * np.eye(hidden.shape[1])
    precision = np.linalg.inv(covariance)
    reference = np.median(squared_distances(hidden, means, precision))
    return {f"{PREFIX}means": means.astype(np.float32), f"{PREFIX}precision": precision.astype(np.float32),
            f"{PREFIX}reference": np.array([reference], dtype=np.float32)}


def typicality(hidden: np.ndarray, statistics: dict[str, np.ndarray]) -> np.ndarray:
    """``min(1, d₀ / d)`` of each row of ``hidden`` (B, H) under :func:`fit`'s ``statistics``;
    returns (B,) float64 in (0, 1]."""
    hidden = np.asarray(hidden, dtype=np.float64)
    d = squared_distances(hidden, statistics[f"{PREFIX}means"].astype(np.float64),
                          statistics[f"{PREFIX}precision"].astype(np.float64))
    return np.minimum(1.0, float(statistics[f"{PREFIX}reference"][0]) / np.maximum(d, 1e-12))
