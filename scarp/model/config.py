"""The networks' sizes and the key of the pose constants: plain data, importable without torch.

:mod:`scarp.model.numpy_runtime` runs the shipped networks from these and their weights alone;
the torch modules of :mod:`scarp.model` build from the same configs.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field

from scarp.errors import ScarpError

FORMAT = "scarp-pose-constants/1"
"""Version of the pose constants' layout (:mod:`scarp.model.plain_constants`)."""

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
        return cls(**_tuples({"product": "full", **data}))


@dataclass(frozen=True)
class ClassifierConfig:
    """Sizes of a :class:`CategoryClassifier`.

    Attributes:
        categories: the names of its classes, in logit order.
        widths: the shared per-point MLP's layer widths.
        head: the hidden width of the head.
        neighbours: points of each local neighbourhood of :func:`invariant_features`.
        context: whether each point's features are joined by their mean, maximum and minimum over
            its neighbourhood and the mean of its neighbours' means (:func:`context_features`).
        graph: the shared layers (0 the first) that also add a learnt projection of their input's
            mean over each point's neighbourhood (a graph convolution); () for none.
    """

    categories: tuple[str, ...]
    widths: tuple[int, ...] = (64, 128, 256)
    head: int = 128
    neighbours: int = field(default=16)
    context: bool = False
    graph: tuple[int, ...] = ()

    def __post_init__(self):
        if any(not 0 <= k < len(self.widths) for k in self.graph) or len(set(self.graph)) < len(self.graph):
            raise ScarpError(f"graph {list(self.graph)}: must name distinct shared layers, 0 to {len(self.widths) - 1}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "ClassifierConfig":
        return cls(**_tuples(data))


def _tuples(data: dict) -> dict:
    """A config read from JSON, its lists as the tuples the dataclasses hold."""
    return {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}


def constants_key(config) -> str:
    """A short digest of what the constants depend on: the pose branch's widths, levels and head."""
    fields = dict(pose_widths=list(config.pose_widths), levels=len(config.pose_levels), code=config.code,
                  rotation_head=config.rotation_head, product=config.product, format=FORMAT)
    return hashlib.sha256(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:12]


def supports(config) -> bool:
    """Whether the plain layers cover this network (the channel-wise tensor product only)."""
    return config.product == "channelwise"
