"""Point-set operations in torch: farthest-point sampling, neighbours, gathering.

All take batched row-vector clouds ``(B, N, 3)``.
"""

from __future__ import annotations

import numpy as np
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
    """Indices of ``count`` points chosen by farthest-point sampling (``fpsample``, compiled).

    It starts from the point farthest from the centroid, so the choice
    commutes with rotations and translations of the input (ties aside).
    With ``lengths``, rows of different sizes run as one batch: each row
    gets the indices it would get alone.

    Args:
        points: (B, N, 3).
        count: M <= N (<= every length).
        lengths: (B,) int64, the points of each row (the rest is padding, never chosen); default N.

    Returns:
        (B, M) int64 indices, on the device of ``points``.
    """
    from scarp.model.numpy_runtime import farthest_point_indices

    b, n, _ = points.shape
    sizes = [n] * b if lengths is None else lengths.tolist()
    if count > min(sizes, default=n):
        raise ValueError(f"cannot sample {count} of {min(sizes)} points")
    rows = points.detach().cpu().numpy()
    chosen = np.empty((b, count), dtype=np.int64)
    for j, (row, size) in enumerate(zip(rows, sizes)):
        chosen[j] = farthest_point_indices(row[:size], count)
    return torch.from_numpy(chosen).to(points.device)


def gather(values: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """Rows of ``values`` (B, N, C) picked by ``index`` (B, ...) → (B, ..., C)."""
    b = values.shape[0]
    flat = index.reshape(b, -1)
    picked = torch.gather(values, 1, flat[..., None].expand(-1, -1, values.shape[-1]))
    return picked.reshape(*index.shape, values.shape[-1])


def edge_geometry(source: torch.Tensor, target: torch.Tensor, neighbours: torch.Tensor
                  ) -> tuple[torch.Tensor, torch.Tensor]:
    """Unit vectors and lengths of the edges from each target to its neighbours.

    Args:
        source: (B, N, 3), target: (B, M, 3), neighbours: (B, M, k) source indices.

    Returns:
        unit (B, M, k, 3), zero for a zero edge (a point and itself), and the lengths (B, M, k)
        over the longest of each target's edges.
    """
    edge = gather(source, neighbours) - target[:, :, None, :]
    length = edge.norm(dim=-1)
    reach = length.amax(dim=-1, keepdim=True).clamp_min(1e-9)
    return edge / length[..., None].clamp_min(1e-9), length / reach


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
