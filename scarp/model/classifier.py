"""One-pass category prediction from rotation-invariant point features.

:func:`invariant_features` describes each point by quantities that no
rotation, translation or scaling of the cloud changes: its distance to the
centroid, the absolute values of its coordinates along the principal axes
(the sign of an axis is arbitrary, so only magnitudes are kept), the shape
of its neighbourhood (normalised local eigenvalues, local size) and the
alignment of its local normal with the principal axes, plus the cloud's own
normalised principal variances; with ``context``, :func:`context_features`
adds what the point's neighbourhood holds. :class:`CategoryClassifier` is a
PointNet on those features: a shared MLP, max and mean pooling, and a head
giving one logit per category; with ``graph``, chosen layers of the shared MLP
also take a learnt projection of their input's mean over each point's
neighbourhood (a graph convolution on the fixed neighbourhood graph). Being
invariant by construction, it needs no rotation augmentation and no pose.
"""

from __future__ import annotations

import torch
from torch import nn

from scarp.errors import ScarpError
from scarp.model.config import ClassifierConfig

FEATURES = 14
"""Features per point of :func:`invariant_features` without context."""

CONTEXT = 5
"""With context, :func:`context_features` gives this many times the features."""


def feature_count(config: ClassifierConfig) -> int:
    """Features per point that a classifier of ``config`` takes."""
    return FEATURES * (CONTEXT if config.context else 1)


def context_features(features: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """Each point's features joined by what its neighbourhood holds, so that a per-point MLP sees
    parts larger than one neighbourhood (a handle's ring, a rim's edge).

    Args:
        features: (B, P, F) per-point features.
        index: (B, P, K) each point's neighbours (itself included).

    Returns:
        (B, P, 5F): the features, their mean, maximum and minimum over the neighbourhood, and the
        mean over the neighbourhood of those means (two rings).
    """
    rows = torch.arange(len(features))[:, None, None]
    near = features[rows, index]
    mean = near.mean(dim=2)
    return torch.cat([features, mean, near.amax(dim=2), near.amin(dim=2), mean[rows, index].mean(dim=2)], dim=-1)


def neighbourhood_mean(values: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """The mean of ``values`` (B, P, C) over each point's neighbourhood ``index`` (B, P, K):
    (B, P, C)."""
    b, p, k = index.shape
    # A dense (B, P, P) averaging matrix: its product is far faster to back-propagate than a gather.
    average = torch.zeros(b, p, p, dtype=values.dtype, device=values.device)
    average.scatter_add_(2, index.long(), torch.full(index.shape, 1 / k, dtype=values.dtype, device=values.device))
    return average @ values


def invariant_features(points: torch.Tensor, neighbours: int = 16, context: bool = False,
                       with_index: bool = False) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
    """Per-point features unchanged by a similarity transform of the cloud.

    Args:
        points: (B, P, 3) clouds, P > ``neighbours``; any position and scale.
        neighbours: points of each local neighbourhood (the point itself included).
        context: join each point's features by its neighbourhood's (:func:`context_features`).
        with_index: return the neighbourhoods too.

    Returns:
        (B, P, 14): radius, |principal coordinates| (3), local eigenvalues / their sum (3),
        local RMS size, |local normal · principal axes| (3), global eigenvalues / their sum (3);
        lengths in units of the cloud's RMS radius. With ``context``, (B, P, 70). With
        ``with_index``, also the neighbourhoods (B, P, ``neighbours``), each point's nearest first.
    """
    x = points - points.mean(dim=1, keepdim=True)
    x = x / x.square().sum(-1).mean(-1).sqrt().clamp_min(1e-12)[:, None, None]
    variances, axes = torch.linalg.eigh(x.transpose(1, 2) @ x / x.shape[1])
    principal = (x @ axes).abs()
    index = torch.cdist(x, x).topk(neighbours, dim=-1, largest=False).indices
    local = x[torch.arange(len(x))[:, None, None], index]
    local = local - local.mean(dim=2, keepdim=True)
    local_variances, local_axes = torch.linalg.eigh(local.transpose(2, 3) @ local / neighbours)
    local_variances = local_variances.clamp_min(0)
    total = local_variances.sum(-1, keepdim=True)
    normal = local_axes[..., 0]
    alignment = (normal @ axes).abs()
    spread = (variances / variances.sum(-1, keepdim=True))[:, None].expand(-1, x.shape[1], -1)
    features = torch.cat([x.norm(dim=-1, keepdim=True), principal, local_variances / total.clamp_min(1e-12),
                          total.sqrt(), alignment, spread], dim=-1)
    features = context_features(features, index) if context else features
    return (features, index) if with_index else features


class CategoryClassifier(nn.Module):
    """PointNet on :func:`invariant_features`: (B, P, 3) points → (B, C) logits."""

    def __init__(self, config: ClassifierConfig):
        super().__init__()
        self.config = config
        # Standardises the features, whose ranges differ by orders of magnitude.
        self.scale = nn.BatchNorm1d(feature_count(config))
        layers, width = [], feature_count(config)
        for out in config.widths:
            layers += [nn.Linear(width, out), nn.ReLU()]
            width = out
        self.points = nn.Sequential(*layers)
        self.graph = nn.ModuleDict({str(k): nn.Linear(([feature_count(config)] + list(config.widths))[k],
                                                      config.widths[k], bias=False) for k in config.graph})
        self.head = nn.Sequential(nn.Linear(2 * width, config.head), nn.ReLU(), nn.Dropout(0.3),
                                  nn.Linear(config.head, len(config.categories)))

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        """Logits (B, C) of clouds ``points``: (B, P, 3)."""
        features, index = invariant_features(points, self.config.neighbours, self.config.context, with_index=True)
        return self.classify(features, index)

    def classify(self, features: torch.Tensor, index: torch.Tensor | None = None,
                 keep: torch.Tensor | None = None) -> torch.Tensor:
        """Logits (B, C) from precomputed ``features`` (B, P, F), F = :func:`feature_count`; see :meth:`hidden`."""
        return self.head[2:](self.hidden(features, index, keep))

    def hidden(self, features: torch.Tensor, index: torch.Tensor | None = None,
               keep: torch.Tensor | None = None) -> torch.Tensor:
        """The head's hidden layer (B, ``config.head``) of ``features`` (B, P, F): what
        :mod:`scarp.model.typicality` measures.

        Args:
            features: (B, P, F) per-point features.
            index: (B, P, K) their neighbourhoods, needed where ``config.graph`` names layers.
            keep: (Q,) the points that the pooling sees (all if None).
        """
        if self.config.graph and index is None:
            raise ScarpError("this classifier's graph layers need the neighbourhoods (index)")
        # Past the last graph layer the layers are per point: only the pooled points need them. Without
        # one the subset goes in whole, so that the batch norm's statistics are the pooled points'.
        last = max(self.config.graph, default=-1)
        if last < 0 and keep is not None:
            features, keep = features[:, keep], None
        b, p, f = features.shape
        x = self.scale(features.reshape(b * p, f)).reshape(b, p, f)
        for k in range(len(self.config.widths)):
            if k == last + 1 and keep is not None:
                x, keep = x[:, keep], None
            y = self.points[2 * k](x)
            if str(k) in self.graph:
                y = y + self.graph[str(k)](neighbourhood_mean(x, index))
            x = torch.relu(y)
        x = x if keep is None else x[:, keep]
        return self.head[:2](torch.cat([x.amax(dim=1), x.mean(dim=1)], dim=-1))
