"""SCARP: pose from an equivariant branch, shape from PointNet++, a tree-GCN
generator in the canonical frame, and the output brought back to the observed pose.

Row vectors throughout: the output is ``X_o = s′ · X′ @ R′ᵀ + t′``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from scarp.errors import ScarpError
from scarp.model.pointnet2 import PointNet2
from scarp.model.pose import PoseEncoder, rotation_from_axes, rotation_from_frame
from scarp.model.treegcn import TreeGCN


FEATURES = ("both", "shape", "pose")


@dataclass(frozen=True)
class ScarpConfig:
    """Sizes of the network; ``docs/model.md`` says why these.

    Attributes:
        input_points: points the network sees (farthest-point samples of the input).
        pose_levels: point counts of the equivariant levels.
        pose_widths: (scalars, vectors, l=2) multiplicities per level.
        neighbours: k of the equivariant convolutions.
        code: invariant code from the pose branch.
        shape_features: PointNet++ output size.
        pointnet_width: PointNet++ channel multiplier.
        generator_features, generator_degrees: tree-GCN widths and branching.
        rotation_head: ``axis`` (l = 2 axis line, Gram-Schmidt) or ``svd`` (the paper's).
        product: tensor product of the pose convolutions, ``channelwise`` or
            ``full`` (that of models trained before it existed, whose configs lack the key).
        features: what the generator's code is made of: ``both`` (the paper's fusion of the
            TFN code and the PointNet++ features), or, for the ablation of Table II, ``shape``
            (PointNet++ alone, "w/o F_X") or ``pose`` (the TFN code alone, "w/o p").
    """

    input_points: int = 256
    pose_levels: tuple[int, ...] = (128, 32, 16)
    pose_widths: tuple[int, int, int] = (32, 16, 8)
    neighbours: int = 16
    code: int = 64
    shape_features: int = 128
    pointnet_width: int = 32
    generator_features: tuple[int, ...] = (128, 128, 128, 128, 64, 64, 32, 3)
    generator_degrees: tuple[int, ...] = (2, 2, 2, 2, 2, 4, 8)
    rotation_head: str = "axis"
    product: str = "channelwise"
    features: str = "both"

    def __post_init__(self):
        if self.rotation_head not in ("axis", "svd"):
            raise ScarpError(f"rotation head must be 'axis' or 'svd', not {self.rotation_head!r}")
        if self.product not in ("channelwise", "full"):
            raise ScarpError(f"product must be 'channelwise' or 'full', not {self.product!r}")
        if self.features not in FEATURES:
            raise ScarpError(f"features must be one of {', '.join(FEATURES)}, not {self.features!r}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "ScarpConfig":
        data = {"product": "full", **data}
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})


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
