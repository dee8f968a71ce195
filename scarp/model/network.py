"""SCARP: pose from an equivariant branch, shape from PointNet++, a tree-GCN
generator in the canonical frame, and the output brought back to the observed pose.

Row vectors throughout: the output is ``X_o = s′ · X′ @ R′ᵀ + t′``.
"""

from __future__ import annotations

import torch
from torch import nn

from scarp.model.config import ScarpConfig
from scarp.model.pointnet2 import PointNet2
from scarp.model.pose import PoseEncoder, rotation_from_axes, rotation_from_frame
from scarp.model.treegcn import TreeGCN


def shape_parts(config: ScarpConfig, code: int) -> tuple[PointNet2 | None, nn.Sequential, TreeGCN]:
    """PointNet++ (None when ``config.features`` is ``pose``), the fusion MLP (its input: the
    PointNet++ features and ``code`` more) and the generator."""
    shape, features = None, code
    if config.features != "pose":
        shape = PointNet2(config.shape_features, config.pointnet_width,
                          (config.input_points // 2, config.input_points // 8))
        features += config.shape_features
    width = config.generator_features[0]
    # Non-linear fusion, as the paper describes (the original code's was linear).
    fusion = nn.Sequential(nn.Linear(features, 2 * width), nn.ReLU(), nn.Linear(2 * width, width))
    return shape, fusion, TreeGCN(config.generator_features, config.generator_degrees)


class Scarp(nn.Module):
    """The SCARP network.

    Args:
        config: a :class:`ScarpConfig`.
        constants: the pose branch's constants for its plain layers (:mod:`scarp.model.plain`),
            to run without e3nn; None builds it of e3nn's layers.
    """

    def __init__(self, config: ScarpConfig = ScarpConfig(), constants: dict | None = None):
        super().__init__()
        self.config = config
        self.pose = PoseEncoder(config.pose_widths, config.pose_levels, config.neighbours, config.code,
                                head=config.rotation_head, product=config.product, constants=constants)
        self.shape, self.fusion, self.generator = shape_parts(config, 0 if config.features == "shape" else config.code)

    @property
    def output_points(self) -> int:
        return self.generator.points

    def forward(self, points: torch.Tensor) -> dict[str, torch.Tensor]:
        """
        Args:
            points: (B, input_points, 3) observed points, any pose, units and position.

        Returns:
            dict with ``output`` (B, M, 3) completion in the observed frame,
            ``canonical`` (B, M, 3) X′, ``rotation`` (B, 3, 3) R′,
            ``translation`` (B, 3) t′, ``scale`` (B,) s′, and the pose
            branch's raw features (see :class:`PoseEncoder`).
        """
        pose = self.pose(points)
        if "frame" in pose:
            rotation = rotation_from_frame(pose["frame"])
        else:
            rotation = rotation_from_axes(pose["axis"], pose["sign"], pose["front"])
        extent = pose["extent"]
        translation = pose["centre"] + extent[:, None] * pose["shift"]
        scale = extent * torch.exp(pose["log_scale"])
        # The shape branch sees the input in the predicted canonical frame: q = (x - c) R′ / e.
        local = (points - pose["centre"][:, None]) / extent[:, None, None]
        canonical_input = local @ rotation.detach()
        parts = [] if self.shape is None else [self.shape(canonical_input)]
        if self.config.features != "shape":
            parts.append(pose["code"])
        code = self.fusion(torch.cat(parts, dim=-1))
        # Canonical shapes have unit max radius, so every coordinate lies in [-1, 1].
        canonical = torch.tanh(self.generator(code))
        output = scale[:, None, None] * canonical @ rotation.transpose(1, 2) + translation[:, None]
        return dict(pose, output=output, canonical=canonical, rotation=rotation, translation=translation,
                    scale=scale)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
