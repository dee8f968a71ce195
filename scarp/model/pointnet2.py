"""PointNet++ shape encoder (single-scale grouping), in pure torch.

Set abstraction: farthest-point samples, a ball query around each, a shared
MLP (1x1 convolutions with batch norm and ReLU) on the relative positions and
features of the neighbours, then a max over them. Sampling starts from the
point farthest from the centroid, so eval mode is deterministic.
"""

from __future__ import annotations

import torch
from torch import nn

from scarp.model.ops import ball_query, farthest_point_sample, gather


def _mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        layers += [nn.Conv2d(a, b, 1), nn.BatchNorm2d(b), nn.ReLU()]
    return nn.Sequential(*layers)


class SetAbstraction(nn.Module):
    """One level: ``count`` centres, ``k`` neighbours within ``radius``, MLP, max."""

    def __init__(self, count: int | None, radius: float, k: int, sizes: list[int]):
        super().__init__()
        self.count, self.radius, self.k = count, radius, k
        self.mlp = _mlp(sizes)

    def forward(self, xyz: torch.Tensor, features: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
        """
        Args:
            xyz: (B, N, 3) positions.
            features: (B, N, C) or None.

        Returns:
            centres (B, M, 3) and their features (B, M, C_out); M = 1 for group-all.
        """
        if self.count is None:
            centres = xyz.new_zeros(xyz.shape[0], 1, 3)
            grouped = xyz[:, None]
            extra = features[:, None] if features is not None else None
        else:
            centres = gather(xyz, farthest_point_sample(xyz, self.count))
            index = ball_query(centres, xyz, self.radius, self.k)
            grouped = gather(xyz, index) - centres[:, :, None]
            extra = gather(features, index) if features is not None else None
        if extra is not None:
            grouped = torch.cat([grouped, extra], dim=-1)
        out = self.mlp(grouped.permute(0, 3, 1, 2))  # (B, C, M, k)
        return centres, out.amax(dim=-1).transpose(1, 2)


class PointNet2(nn.Module):
    """Shape features of a cloud in the canonical frame.

    Args:
        out: size of the feature vector.
        width: channel multiplier.
    """

    def __init__(self, out: int = 128, width: int = 32, levels=(128, 32)):
        super().__init__()
        w = width
        self.sa1 = SetAbstraction(levels[0], 0.25, 24, [3, w, w, 2 * w])
        self.sa2 = SetAbstraction(levels[1], 0.5, 24, [2 * w + 3, 2 * w, 2 * w, 4 * w])
        self.sa3 = SetAbstraction(None, 0.0, 0, [4 * w + 3, 4 * w, 8 * w])
        self.head = nn.Sequential(nn.Linear(8 * w, 4 * w), nn.ReLU(), nn.Linear(4 * w, out))

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        """points: (B, N, 3) → (B, out)."""
        xyz, features = self.sa1(points, None)
        xyz, features = self.sa2(xyz, features)
        _, features = self.sa3(xyz, features)
        return self.head(features[:, 0])
