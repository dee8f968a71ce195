"""The learned baselines of the paper's comparison, built from SCARP's own parts.

* ``naive``: PointNet++ and the same fusion and tree-GCN generator, on the
  observed points as they are (centred, scaled), with no pose branch: it
  must complete in whatever pose the object lies.
* ``multistage``: canonicalise the partial by PCA with a deterministic sign
  rule, complete in that frame with the same generator, map back.

Both return ``output`` (B, M, 3) in the observed frame, and the ``centre``
(B, 3) and ``extent`` (B,) of the input they normalised by.
"""

from __future__ import annotations

import torch
from torch import nn

from scarp.errors import ScarpError
from scarp.model.config import ScarpConfig
from scarp.model.network import shape_parts
from scarp.model.ops import normalise

REACH = 3.0
"""Outputs lie within ±REACH input extents (RMS radii) of the input's centre: a partial's RMS radius
is at least a third of the full shape's max radius in every category."""


def pca_frame(points: torch.Tensor) -> torch.Tensor:
    """Principal axes of centred clouds, with a deterministic sign rule.

    Axes are sorted by decreasing variance; each is flipped so that the
    third moment of the points along it is positive, and the third is then
    set to ``e1 × e2`` so the frame is a proper rotation.

    Args:
        points: (B, N, 3) centred points.

    Returns:
        (B, 3, 3) matrices V with the axes as columns; ``points @ V`` is the PCA frame.
    """
    covariance = points.transpose(1, 2) @ points / points.shape[1]
    axes = torch.linalg.eigh(covariance).eigenvectors.flip(-1)
    skew = ((points @ axes) ** 3).mean(dim=1)
    axes = axes * torch.where(skew < 0, -1.0, 1.0).to(axes.dtype)[:, None, :]
    third = torch.cross(axes[:, :, 0], axes[:, :, 1], dim=-1)
    return torch.stack([axes[:, :, 0], axes[:, :, 1], third], dim=-1)


class ShapeOnly(nn.Module):
    """PointNet++ → fusion → tree-GCN, in the observed frame (``naive``) or the PCA frame (``multistage``).

    Args:
        config: the SCARP config whose shape parts are reused.
        frame: ``observed`` or ``pca``.
    """

    def __init__(self, config: ScarpConfig = ScarpConfig(), frame: str = "observed"):
        super().__init__()
        if frame not in ("observed", "pca"):
            raise ValueError(f"frame must be observed or pca, not {frame!r}")
        self.config, self.frame = config, frame
        self.shape, self.fusion, self.generator = shape_parts(config, 0)

    @property
    def output_points(self) -> int:
        return self.generator.points

    def forward(self, points: torch.Tensor) -> dict[str, torch.Tensor]:
        """points: (B, N, 3) observed → dict with ``output`` (B, M, 3), ``centre``, ``extent``."""
        centre, extent, x = normalise(points)
        frame = pca_frame(x) if self.frame == "pca" else torch.eye(3, dtype=x.dtype).expand(len(x), 3, 3)
        local = REACH * torch.tanh(self.generator(self.fusion(self.shape(x @ frame))))
        output = centre[:, None] + extent[:, None, None] * local @ frame.transpose(1, 2)
        return dict(output=output, centre=centre, extent=extent)


def build_model(kind: str, config: ScarpConfig, constants: dict | None = None) -> nn.Module:
    """``scarp`` (the network; with ``constants``, its pose branch of plain layers), or a baseline:
    ``naive`` or ``multistage``."""
    from scarp.model.network import Scarp

    if kind == "scarp":
        return Scarp(config, constants)
    if config.features != "both":
        raise ScarpError(f"features={config.features!r} is an ablation of SCARP; the baselines have no pose branch")
    if kind == "naive":
        return ShapeOnly(config, "observed")
    if kind == "multistage":
        return ShapeOnly(config, "pca")
    raise ValueError(f"unknown model kind {kind!r}")


MODEL_KINDS = ("scarp", "naive", "multistage")
