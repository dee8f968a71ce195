"""The shipped networks' forward pass in numpy: inference without importing torch.

``import torch`` alone costs more than a second, more than the rest of a ``scarp complete`` of one
file. The torch modules of :mod:`scarp.model` define and train the networks; this module runs the
same computation, in eval mode, from the same weights (a ``.safetensors`` state dict read as numpy
arrays) and, for the pose branch, the constants of :mod:`scarp.model.plain` (``pose-<key>.safetensors``).
What is fixed once the weights are is folded at load: batch norms into the convolutions before them,
the tree-GCN's two loop maps into one, and each equivariant linear map into its dense matrix.

Row vectors throughout, as in :mod:`scarp.model.network`: ``output = s′ · X′ @ R′ᵀ + t′``.
``tests/test_runtime.py`` checks every shipped model and the classifier against the torch forms,
and equivariance in float64.
"""

from __future__ import annotations

import numpy as np

from scarp.model.config import ClassifierConfig, ScarpConfig

BATCH_NORM_EPS = 1e-5
"""torch's default ``eps`` of ``BatchNorm1d`` and ``BatchNorm2d``."""

_PROBE = np.random.default_rng(0).normal(size=(4096, 3)).astype(np.float32)
"""A cloud that each network runs on once as it is built: weights that do not fit the config fail
there (ValueError), rather than on the user's first cloud."""

SMOOTH = float(np.float32(1.14136) * np.exp(np.float32(2.0)))
"""e3nn's smooth basis normalisation, 1.14136 e², in float32 as e3nn computes it."""


def farthest_point_indices(points: np.ndarray, count: int) -> np.ndarray:
    """``count`` indices of ``points`` (N, 3) by farthest-point sampling (``fpsample``), started at
    the point farthest from the centroid, so that the choice commutes with rotations and
    translations (ties aside). Returns (count,) int64."""
    import fpsample

    start = int(np.linalg.norm(points - points.mean(axis=0), axis=1).argmax())
    return np.asarray(fpsample.fps_sampling(points, count, start_idx=start), dtype=np.int64)


def _fps(points: np.ndarray, count: int) -> np.ndarray:
    """(B, count) int64 indices of each row of ``points`` (B, N, 3)."""
    return np.stack([farthest_point_indices(row, count) for row in points])


def _gather(values: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Rows of ``values`` (B, N, C) picked by ``index`` (B, ...) → (B, ..., C)."""
    b = values.shape[0]
    return values[np.arange(b).reshape((b,) + (1,) * (index.ndim - 1)), index]


def _nearest(query: np.ndarray, points: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` nearest ``points`` (B, N, 3) of each ``query`` (B, M, 3), nearest first: indices
    (B, M, k) and distances (B, M, k), from a KD-tree per cloud (faster here than a partial sort
    of every distance)."""
    from scarp.kdtree import Tree

    k = min(k, points.shape[1])
    index = np.empty(query.shape[:2] + (k,), dtype=np.int64)
    distance = np.empty(query.shape[:2] + (k,), dtype=query.dtype)
    for row, (q, p) in enumerate(zip(query, points)):
        found, near = Tree(p).query(q, k=k)
        index[row], distance[row] = np.reshape(near, (len(q), k)), np.reshape(found, (len(q), k))
    return index, distance


def _silu(x: np.ndarray) -> np.ndarray:
    return x / (1 + np.exp(-x))


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1 / (1 + np.exp(-x))


def _leaky(x: np.ndarray) -> np.ndarray:
    return np.where(x > 0, x, 0.2 * x)


def softmax(x: np.ndarray, axis: int) -> np.ndarray:
    """exp(x) normalised to sum 1 along ``axis``, shifted by the maximum first."""
    e = np.exp(x - x.max(axis=axis, keepdims=True))
    return e / e.sum(axis=axis, keepdims=True)


def _probe(run, shape: tuple[int, ...], key: str | None) -> None:
    """Run a network once; a missing or misshapen weight raises ValueError with what went wrong."""
    try:
        out = run()
    except (KeyError, ValueError, IndexError) as error:
        raise ValueError(f"{type(error).__name__}: {error}") from None
    out = out[key] if key else out
    if out.shape != shape:
        raise ValueError(f"it gives {out.shape} where its config promises {shape}")


class _Arrays:
    """A state dict of numpy arrays, every floating array as ``dtype``."""

    def __init__(self, state: dict[str, np.ndarray], dtype):
        self.state, self.dtype = state, dtype

    def __call__(self, name: str) -> np.ndarray:
        value = np.asarray(self.state[name])
        return value.astype(self.dtype) if value.dtype.kind == "f" else value


def _linear(arrays: _Arrays, prefix: str, bias: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """A torch ``Linear``'s ``(Wᵀ, b)``."""
    return arrays(f"{prefix}.weight").T, arrays(f"{prefix}.bias") if bias else None


def _batch_norm(arrays: _Arrays, prefix: str) -> tuple[np.ndarray, np.ndarray]:
    """An eval-mode batch norm as ``x · scale + shift``."""
    scale = arrays(f"{prefix}.weight") / np.sqrt(arrays(f"{prefix}.running_var") + BATCH_NORM_EPS)
    return scale, arrays(f"{prefix}.bias") - arrays(f"{prefix}.running_mean") * scale


def _apply(x: np.ndarray, layer: tuple[np.ndarray, np.ndarray | None]) -> np.ndarray:
    weight, bias = layer
    return x @ weight if bias is None else x @ weight + bias


def _equivariant_linear(arrays: _Arrays, constants: _Arrays, weights: str, name: str) -> tuple[np.ndarray, np.ndarray]:
    """An e3nn ``o3.Linear`` (:class:`scarp.model.plain.PlainLinear`) as a dense ``(M, b)``."""
    dim_in, dim_out = constants(f"{name}.shape").tolist()[:2]
    flat = arrays(f"{weights}.weight")
    matrix = np.zeros((dim_in, dim_out), dtype=arrays.dtype)
    for (start_in, mul_in, start_out, mul_out, d, first), factor in zip(constants(f"{name}.paths").tolist(),
                                                                       constants(f"{name}.path_weight")):
        block = flat[first:first + mul_in * mul_out].reshape(mul_in, mul_out) * factor
        for m in range(d):
            matrix[start_in + m:start_in + mul_in * d:d, start_out + m:start_out + mul_out * d:d] = block
    bias = np.zeros(dim_out, dtype=arrays.dtype)
    np.add.at(bias, constants(f"{name}.bias_cols"), arrays(f"{weights}.bias"))
    return matrix, bias


class _Convolution:
    """:class:`scarp.model.plain.PlainConvolution`: radial MLP, channel-wise tensor product with the
    harmonics of each edge, averaged over neighbours, equivariant mix, gate."""

    def __init__(self, arrays: _Arrays, constants: _Arrays, index: int, basis: int = 8):
        prefix, name = f"pose.convolutions.{index}", f"conv{index}"
        self.basis = basis
        pre, post, cst = constants(f"{name}.radial.scales")
        sizes = constants(f"{name}.radial.sizes").tolist()
        self.radial = [(arrays(f"{prefix}.radial.layer{k}.weight") * pre[k], cst[k] * post[k])
                       for k in range(len(sizes) - 1)]
        self.mix = _equivariant_linear(arrays, constants, f"{prefix}.mix", f"{name}.mix")
        self.sh = constants("sh")
        self.layout = []
        for i, (start, mul, d1, sh_start, d2, _, d3, w_start) in enumerate(constants(f"{name}.tp.layout").tolist()):
            cg = constants(f"{name}.tp.cg{i}")  # (d1, d2, d3)
            self.layout.append((start, mul, d1, sh_start, d2, d3, w_start,
                                cg.transpose(1, 0, 2).reshape(d2, d1 * d3)))
        self.gate = {key: constants(f"{name}.gate.{key}") for key in ("scalars", "gates", "gated", "expand")}
        self.gate_factor, self.gate_cst = constants(f"{name}.gate.factor"), constants(f"{name}.gate.cst")

    def _radial(self, distance: np.ndarray) -> np.ndarray:
        values = np.linspace(0.0, 1.0, self.basis, dtype=distance.dtype)
        diff = (distance[..., None] - values) / (values[1] - values[0])

        def step(t):
            return np.where(t > 0, np.exp(-1.0 / np.where(t > 0, t, 1.0)), 0.0)

        x = (SMOOTH * step(diff + 1) * step(1 - diff)).astype(distance.dtype)
        for k, (weight, scale) in enumerate(self.radial):
            x = x @ weight
            if k < len(self.radial) - 1:
                x = _silu(x) * scale
        return x

    def __call__(self, features: np.ndarray, source: np.ndarray, target: np.ndarray,
                 neighbours: np.ndarray) -> np.ndarray:
        """features (B, N, C) at ``source`` (B, N, 3) → (B, M, C′) at ``target`` (B, M, 3), from each
        target's ``neighbours`` (B, M, k) in source."""
        edge = _gather(source, neighbours) - target[:, :, None]
        length = np.linalg.norm(edge, axis=-1)
        unit = edge / np.maximum(length, 1e-9)[..., None]
        distance = length / np.maximum(length.max(axis=-1, keepdims=True), 1e-9)
        x, y, z = np.moveaxis(unit, -1, 0)
        sh = np.stack([np.ones_like(x), x, y, z, x * x, y * y, z * z, x * y, x * z, y * z], axis=-1) @ self.sh
        weights = self._radial(distance)
        at = _gather(features, neighbours)
        b, m, k, _ = at.shape
        parts = []
        for start, mul, d1, sh_start, d2, d3, w_start, cg in self.layout:
            x = at[..., start:start + mul * d1].reshape(b, m, k, mul, d1) * weights[..., w_start:w_start + mul, None]
            y = (sh[..., sh_start:sh_start + d2] @ cg).reshape(b, m, k * d1, d3)
            x = x.transpose(0, 1, 3, 2, 4).reshape(b, m, mul, k * d1)
            parts.append((x @ y).reshape(b, m, mul * d3) / k)
        mixed = _apply(np.concatenate(parts, axis=-1), self.mix)
        scalars = _silu(mixed[..., self.gate["scalars"]]) * self.gate_cst[0]
        gates = _sigmoid(mixed[..., self.gate["gates"]]) * self.gate_cst[1]
        gated = mixed[..., self.gate["gated"]] * gates[..., self.gate["expand"]] * self.gate_factor
        return np.concatenate([scalars, gated], axis=-1)


class NumpyScarp:
    """:class:`scarp.model.network.Scarp` in eval mode, in numpy.

    Args:
        config: the network's sizes; the channel-wise tensor product only
            (:func:`scarp.model.config.supports`).
        state: its state dict, arrays by name (float16 is computed in ``dtype``).
        constants: the pose constants of :mod:`scarp.model.plain` for ``config``.
        dtype: float32 (as the torch forms run) or float64.
    """

    def __init__(self, config: ScarpConfig, state: dict[str, np.ndarray], constants: dict[str, np.ndarray],
                 dtype=np.float32):
        self.config, self.dtype = config, np.dtype(dtype)
        arrays, fixed = _Arrays(state, self.dtype), _Arrays(constants, self.dtype)
        self.convolutions = [_Convolution(arrays, fixed, i) for i in range(len(config.pose_levels))]
        self.score = _linear(arrays, "pose.score")
        heads = ["up", "vectors", "invariants"] + (["frame"] if config.rotation_head == "svd" else [])
        self.heads = {name: _equivariant_linear(arrays, fixed, f"pose.{name}", name) for name in heads}
        # Rounded to float32, as the torch network holds it, so that float64 runs of both agree.
        self.cg = constants["cg"].astype(np.float32).astype(self.dtype)
        self.shape = None if config.features == "pose" else self._pointnet(arrays)
        self.fusion = [_linear(arrays, "fusion.0"), _linear(arrays, "fusion.2")]
        self.generator = self._generator(arrays)
        _probe(lambda: self(_PROBE[: config.input_points][None]), (1, self.output_points, 3), "output")

    @property
    def output_points(self) -> int:
        return int(np.prod(self.config.generator_degrees))

    @staticmethod
    def _pointnet(arrays: _Arrays) -> dict:
        def mlp(prefix: str) -> list:
            layers, k = [], 0
            while f"{prefix}.{k}.weight" in arrays.state:
                weight = arrays(f"{prefix}.{k}.weight")[:, :, 0, 0].T
                scale, shift = _batch_norm(arrays, f"{prefix}.{k + 1}")
                layers.append((weight * scale, arrays(f"{prefix}.{k}.bias") * scale + shift))
                k += 3
            return layers

        return dict(sa=[mlp(f"shape.sa{i}.mlp") for i in (1, 2, 3)],
                    head=[_linear(arrays, "shape.head.0"), _linear(arrays, "shape.head.2")])

    def _generator(self, arrays: _Arrays) -> list[dict]:
        layers, nodes = [], 1
        count = len(self.config.generator_degrees)
        for i, degree in enumerate(self.config.generator_degrees):
            prefix = f"generator.layers.{i}"
            loop = arrays(f"{prefix}.loop.0.weight").T @ arrays(f"{prefix}.loop.1.weight").T
            layers.append(dict(root=[arrays(f"{prefix}.root.{j}.weight").T for j in range(i + 1)],
                               branch=arrays(f"{prefix}.branch"), loop=loop, degree=degree, nodes=nodes,
                               bias=np.tile(arrays(f"{prefix}.bias"), (1, nodes, 1)) if i < count - 1 else None))
            nodes *= degree
        return layers

    def _set_abstraction(self, layers: list, xyz: np.ndarray, features: np.ndarray | None, count: int | None,
                         radius: float, k: int) -> tuple[np.ndarray, np.ndarray]:
        if count is None:
            centres = np.zeros((xyz.shape[0], 1, 3), dtype=xyz.dtype)
            grouped = xyz[:, None]
            extra = features[:, None] if features is not None else None
        else:
            centres = _gather(xyz, _fps(xyz, count))
            index, distance = _nearest(centres, xyz, k)
            index = np.where(distance > radius, index[..., :1], index)
            grouped = _gather(xyz, index) - centres[:, :, None]
            extra = _gather(features, index) if features is not None else None
        if extra is not None:
            grouped = np.concatenate([grouped, extra], axis=-1)
        for layer in layers:
            grouped = np.maximum(_apply(grouped, layer), 0)
        return centres, grouped.max(axis=2)

    def _shape_features(self, points: np.ndarray) -> np.ndarray:
        n, sa = self.config.input_points, self.shape["sa"]
        xyz, features = self._set_abstraction(sa[0], points, None, n // 2, 0.25, 24)
        xyz, features = self._set_abstraction(sa[1], xyz, features, n // 8, 0.5, 24)
        _, features = self._set_abstraction(sa[2], xyz, features, None, 0.0, 0)
        hidden = np.maximum(_apply(features[:, 0], self.shape["head"][0]), 0)
        return _apply(hidden, self.shape["head"][1])

    def _pose(self, points: np.ndarray) -> dict[str, np.ndarray]:
        centre = points.mean(axis=1)
        extent = np.maximum(np.sqrt(((points - centre[:, None]) ** 2).sum(-1).mean(-1)), 1e-12)
        x = (points - centre[:, None]) / extent[:, None, None]
        features = np.concatenate([np.ones_like(x[..., :1]), x], axis=-1)
        source = x
        for count, convolution in zip(self.config.pose_levels, self.convolutions):
            target = _gather(source, _fps(source, count))
            neighbours, _ = _nearest(target, source, self.config.neighbours)
            features = convolution(features, source, target, neighbours)
            source = target
        weights = softmax(_apply(features[..., : self.config.pose_widths[0]], self.score), axis=1)
        pooled = np.einsum("bph,bpd->bhd", weights, features)
        up2 = _apply(pooled[:, 0], self.heads["up"])
        vectors = _apply(pooled[:, 1:4], self.heads["vectors"]).reshape(-1, 3, 3, 3)
        invariants = _apply(pooled[:, 4], self.heads["invariants"])
        axis = np.linalg.eigh(np.einsum("ijm,bm->bij", self.cg, up2))[1][..., -1]
        out = dict(centre=centre, extent=extent, up2=up2, axis=axis, sign=vectors[:, 0, 0], front=vectors[:, 1, 1],
                   shift=vectors[:, 2, 2], log_scale=invariants[:, 0], code=invariants[:, 1:])
        if "frame" in self.heads:
            out["frame"] = _apply(pooled[:, 0], self.heads["frame"]).reshape(-1, 3, 3).transpose(0, 2, 1)
        return out

    def _generate(self, code: np.ndarray) -> np.ndarray:
        tree = [code[:, None, :]]
        for layer in self.generator:
            last, b = tree[-1], tree[-1].shape[0]
            children = layer["nodes"] * layer["degree"]
            root = sum(np.repeat(level @ weight, children // level.shape[1], axis=1)
                       for weight, level in zip(layer["root"], tree))
            branch = np.matmul(last.transpose(1, 0, 2), layer["branch"]).transpose(1, 0, 2)
            out = _leaky(branch).reshape(b, children, -1) @ layer["loop"] + root
            if layer["bias"] is not None:
                out = _leaky(out + layer["bias"])
            tree.append(out)
        return tree[-1]

    def __call__(self, points: np.ndarray) -> dict[str, np.ndarray]:
        """As :meth:`scarp.model.network.Scarp.forward`: ``points`` (B, input_points, 3) → ``output``
        (B, M, 3), ``canonical`` (B, M, 3), ``rotation`` (B, 3, 3), ``translation`` (B, 3), ``scale``
        (B,) and the pose branch's features."""
        points = np.asarray(points, dtype=self.dtype)
        pose = self._pose(points)
        rotation = rotation_from_frame(pose["frame"]) if "frame" in pose else rotation_from_axes(
            pose["axis"], pose["sign"], pose["front"])
        extent = pose["extent"]
        translation = pose["centre"] + extent[:, None] * pose["shift"]
        scale = extent * np.exp(pose["log_scale"])
        local = (points - pose["centre"][:, None]) / extent[:, None, None]
        parts = [] if self.shape is None else [self._shape_features(local @ rotation)]
        if self.config.features != "shape":
            parts.append(pose["code"])
        code = _apply(np.maximum(_apply(np.concatenate(parts, axis=-1), self.fusion[0]), 0), self.fusion[1])
        canonical = np.tanh(self._generate(code))
        output = scale[:, None, None] * canonical @ rotation.transpose(0, 2, 1) + translation[:, None]
        return dict(pose, output=output, canonical=canonical, rotation=rotation, translation=translation, scale=scale)


def rotation_from_axes(axis: np.ndarray, sign: np.ndarray, front: np.ndarray) -> np.ndarray:
    """:func:`scarp.model.pose.rotation_from_axes`: (B, 3) up-axis line, up side and front → (B, 3, 3)."""
    up = axis * np.where((axis * sign).sum(-1, keepdims=True) < 0, -1.0, 1.0).astype(axis.dtype)
    x = front - (front * up).sum(-1, keepdims=True) * up
    x = x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), 1e-9)
    return np.stack([x, np.cross(up, x), up], axis=-1)


def rotation_from_frame(frame: np.ndarray) -> np.ndarray:
    """:func:`scarp.model.pose.rotation_from_frame`: the rotations (B, 3, 3) nearest to ``frame`` (B, 3, 3)."""
    u, _, vt = np.linalg.svd(frame)
    u = np.concatenate([u[..., :2], u[..., 2:] * np.linalg.det(u @ vt)[:, None, None]], axis=-1)
    return u @ vt


def invariant_features(points: np.ndarray, neighbours: int = 16, context: bool = False,
                       with_index: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """:func:`scarp.model.classifier.invariant_features`: (B, P, 3) → (B, P, 14), or (B, P, 70)
    with ``context``; with ``with_index``, also the neighbourhoods (B, P, ``neighbours``)."""
    x = points - points.mean(axis=1, keepdims=True)
    x = x / np.maximum(np.sqrt((x ** 2).sum(-1).mean(-1)), 1e-12)[:, None, None]
    variances, axes = np.linalg.eigh(x.transpose(0, 2, 1) @ x / x.shape[1])
    principal = np.abs(x @ axes)
    index, _ = _nearest(x, x, neighbours)
    local = _gather(x, index)
    local = local - local.mean(axis=2, keepdims=True)
    local_variances, local_axes = np.linalg.eigh(local.transpose(0, 1, 3, 2) @ local / neighbours)
    local_variances = np.maximum(local_variances, 0)
    total = local_variances.sum(-1, keepdims=True)
    alignment = np.abs(local_axes[..., 0] @ axes)
    spread = np.broadcast_to((variances / variances.sum(-1, keepdims=True))[:, None], x.shape)
    features = np.concatenate([np.linalg.norm(x, axis=-1, keepdims=True), principal,
                               local_variances / np.maximum(total, 1e-12), np.sqrt(total), alignment, spread], axis=-1)
    if context:
        near = _gather(features, index)
        mean = near.mean(axis=2)
        features = np.concatenate([features, mean, near.max(axis=2), near.min(axis=2),
                                   _gather(mean, index).mean(axis=2)], axis=-1)
    return (features, index) if with_index else features


class NumpyClassifier:
    """:class:`scarp.model.classifier.CategoryClassifier` in eval mode, in numpy: (B, P, 3) → (B, C) logits.

    Args:
        config: its sizes and categories.
        state: its state dict, arrays by name, and the :mod:`scarp.model.typicality` statistics
            where the weights file holds them.
        dtype: float32 or float64.

    Attributes:
        statistics: those statistics, or None (a classifier trained before they were kept).
    """

    def __init__(self, config: ClassifierConfig, state: dict[str, np.ndarray], dtype=np.float32):
        from scarp.model.typicality import PREFIX

        self.config = config
        arrays = _Arrays(state, np.dtype(dtype))
        self.scale = _batch_norm(arrays, "scale")
        self.points = [_linear(arrays, f"points.{2 * k}") for k in range(len(config.widths))]
        self.graph = {k: _linear(arrays, f"graph.{k}", bias=False) for k in config.graph}
        self.head = [_linear(arrays, "head.0"), _linear(arrays, "head.3")]
        self.dtype = arrays.dtype
        self.statistics = {k: np.asarray(v) for k, v in state.items() if k.startswith(PREFIX)} or None
        _probe(lambda: self(_PROBE[: 2 * config.neighbours][None]), (1, len(config.categories)), None)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        return self.logits(self.hidden(points))

    def hidden(self, points: np.ndarray) -> np.ndarray:
        """The head's hidden layer (B, ``config.head``) of clouds ``points`` (B, P, 3)."""
        scale, shift = self.scale
        features, index = invariant_features(np.asarray(points, dtype=self.dtype), self.config.neighbours,
                                             self.config.context, with_index=True)
        hidden = features * scale + shift
        for k, layer in enumerate(self.points):
            out = _apply(hidden, layer)
            if k in self.graph:
                out = out + _apply(_gather(hidden, index).mean(axis=2), self.graph[k])
            hidden = np.maximum(out, 0)
        pooled = np.concatenate([hidden.max(axis=1), hidden.mean(axis=1)], axis=-1)
        return np.maximum(_apply(pooled, self.head[0]), 0)

    def logits(self, hidden: np.ndarray) -> np.ndarray:
        """Logits (B, C) of :meth:`hidden`'s (B, H)."""
        return _apply(hidden, self.head[1])
