"""Point-set operations in torch: farthest-point sampling, neighbours, gathering.

All take batched row-vector clouds ``(B, N, 3)``.
"""

from __future__ import annotations

import torch


def normalise(points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Centre clouds on their mean and divide by their RMS radius.

    Args:
        points: (B, N, 3).

    Returns:
        centre (B, 3), extent (B,) and the normalised points (B, N, 3).
    """
    centre = points.mean(dim=1)
    extent = (points - centre[:, None]).square().sum(-1).mean(-1).sqrt().clamp_min(1e-12)
    return centre, extent, (points - centre[:, None]) / extent[:, None, None]


def farthest_point_sample(points: torch.Tensor, count: int, lengths: torch.Tensor | None = None) -> torch.Tensor:
    """Indices of ``count`` points chosen by farthest-point sampling.

    It starts from the point farthest from the centroid, so the choice
    commutes with rotations and translations of the input (ties aside).
    With ``lengths``, rows of different sizes run as one batch: each row
    gets the indices it would get alone.

    Args:
        points: (B, N, 3).
        count: M <= N (<= every length).
        lengths: (B,) int64, the points of each row (the rest is padding, never chosen); default N.

    Returns:
        (B, M) int64 indices.
    """
    b, n, _ = points.shape
    available = n if lengths is None else int(lengths.min())
    if count > available:
        raise ValueError(f"cannot sample {count} of {available} points")
    with torch.no_grad():
        nearest = torch.full((b, n), float("inf"), dtype=points.dtype, device=points.device)
        if lengths is None:
            start = (points - points.mean(dim=1, keepdim=True)).norm(dim=-1)
        else:
            padding = torch.arange(n, device=points.device)[None] >= lengths[:, None]
            # Each row's centroid over its own points, computed as for the row alone.
            centres = torch.stack([points[j, :length].mean(dim=0) for j, length in enumerate(lengths.tolist())])
            start = (points - centres[:, None]).norm(dim=-1).masked_fill(padding, float("-inf"))
            nearest = nearest.masked_fill(padding, float("-inf"))
        chosen = torch.empty(b, count, dtype=torch.long, device=points.device)
        current = start.argmax(dim=1)
        rows = torch.arange(b, device=points.device)
        for k in range(count):
            chosen[:, k] = current
            distance = (points - points[rows, current][:, None, :]).square().sum(-1)
            nearest = torch.minimum(nearest, distance)
            current = nearest.argmax(dim=1)
    return chosen


def gather(values: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """Rows of ``values`` (B, N, C) picked by ``index`` (B, ...) → (B, ..., C)."""
    b = values.shape[0]
    flat = index.reshape(b, -1)
    picked = torch.gather(values, 1, flat[..., None].expand(-1, -1, values.shape[-1]))
    return picked.reshape(*index.shape, values.shape[-1])


def knn(query: torch.Tensor, points: torch.Tensor, k: int) -> torch.Tensor:
    """Indices (B, M, k) of the k nearest ``points`` (B, N, 3) of each ``query`` (B, M, 3)."""
    distance = torch.cdist(query, points)
    return distance.topk(min(k, points.shape[1]), dim=-1, largest=False).indices


def ball_query(query: torch.Tensor, points: torch.Tensor, radius: float, k: int) -> torch.Tensor:
    """Up to k neighbours within ``radius``, nearest first; missing ones repeat the nearest.

    Args:
        query: (B, M, 3).
        points: (B, N, 3).

    Returns:
        (B, M, k) int64 indices; deterministic.
    """
    distance = torch.cdist(query, points)
    found = distance.topk(min(k, points.shape[1]), dim=-1, largest=False)
    index = found.indices
    outside = found.values > radius
    return torch.where(outside, index[..., :1].expand_as(index), index)
