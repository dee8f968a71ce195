"""The rotation-equivariant pose branch: a tensor field network built on e3nn.

Input points are centred on their mean and divided by their RMS radius, so
every output is exactly invariant to translation and equivariant to
rotation and uniform scale. Three point-convolution levels with
spherical-harmonic filters (l <= 2) over k-nearest neighbourhoods work on
farthest-point samples of the previous level. Attention pooling (a softmax
over points of invariant scores) gives global invariant and equivariant
features, and the heads map them to a pose:

* up axis: the top eigenvector of the symmetric matrix of a pooled l = 2
  feature (an axis line), its sign from a pooled vector;
* front axis: a second pooled vector, made orthogonal to up (Gram-Schmidt);
* translation: a pooled vector; scale: an invariant scalar.

The paper's rotation head, three pooled vectors projected onto SO(3) by SVD,
is there too (``head="svd"``), to be measured against.
"""

from __future__ import annotations

import torch
from torch import nn

from scarp.model.e3nn_import import import_e3nn
from scarp.model.ops import edge_geometry, farthest_point_sample, gather, knn, normalise


class PointConvolution(nn.Module):
    """One equivariant convolution from source points to target points.

    ``f_out(t) = Gate(L(mean_{s in kNN(t)} TP(f(s), Y(s - t); w(|s - t|))))``,
    with spherical harmonics Y up to ``lmax`` and radial weights w from an MLP
    of a smooth radial basis.

    Two forms of the tensor product (``product``):

    * ``full``: fully connected, every path weighted per edge, and no L. Per
      edge it needs as many weights as paths (1,200 at the default widths).
    * ``channelwise``: each input channel times each harmonic, weighted per
      edge and channel (e3nn's ``uvu`` mode; NequIP's form), and L, an
      equivariant linear map after the mean, mixes the channels. About 12x
      fewer per-edge weights, and so a much cheaper backward pass.
    """

    def __init__(self, irreps_in: str, irreps_out: str, lmax: int = 2, basis: int = 8, product: str = "full"):
        super().__init__()
        e3nn = import_e3nn()
        o3, FullyConnectedNet, Gate = e3nn.o3, e3nn.nn.FullyConnectedNet, e3nn.nn.Gate

        irreps_in, irreps_out = o3.Irreps(irreps_in), o3.Irreps(irreps_out)
        scalars = o3.Irreps([(m, ir) for m, ir in irreps_out if ir.l == 0])
        gated = o3.Irreps([(m, ir) for m, ir in irreps_out if ir.l > 0])
        gates = o3.Irreps(f"{gated.num_irreps}x0e")
        self.gate = Gate(scalars, [torch.nn.functional.silu], gates, [torch.sigmoid], gated)
        self.irreps_sh = o3.Irreps.spherical_harmonics(lmax)
        if product == "full":
            self.tp = o3.FullyConnectedTensorProduct(irreps_in, self.irreps_sh, self.gate.irreps_in,
                                                     shared_weights=False)
            self.mix = nn.Identity()
        elif product == "channelwise":
            wanted = {ir for _, ir in self.gate.irreps_in}
            middle, instructions = [], []
            for i, (mul, ir_in) in enumerate(irreps_in):
                for j, (_, ir_sh) in enumerate(self.irreps_sh):
                    for ir_out in ir_in * ir_sh:
                        if ir_out in wanted:
                            instructions.append((i, j, len(middle), "uvu", True))
                            middle.append((mul, ir_out))
            self.tp = o3.TensorProduct(irreps_in, self.irreps_sh, o3.Irreps(middle), instructions,
                                       shared_weights=False, internal_weights=False)
            self.mix = o3.Linear(self.tp.irreps_out, self.gate.irreps_in)
        else:
            raise ValueError(f"product must be full or channelwise, not {product!r}")
        self.radial = FullyConnectedNet([basis, 32, self.tp.weight_numel], torch.nn.functional.silu)
        self.basis = basis
        self.irreps_out = self.gate.irreps_out

    def forward(self, features: torch.Tensor, source: torch.Tensor, target: torch.Tensor,
                neighbours: torch.Tensor) -> torch.Tensor:
        """
        Args:
            features: (B, N, irreps_in.dim) at the source points.
            source: (B, N, 3) source positions.
            target: (B, M, 3) target positions.
            neighbours: (B, M, k) source indices of each target.

        Returns:
            (B, M, irreps_out.dim).
        """
        e3nn = import_e3nn()
        o3, soft_one_hot_linspace = e3nn.o3, e3nn.math.soft_one_hot_linspace

        # Unit vectors by hand: a zero edge (a point and itself) then has Y_l = 0 for l > 0.
        unit, distance = edge_geometry(source, target, neighbours)
        sh = o3.spherical_harmonics(self.irreps_sh, unit, normalize=False, normalization="component")
        radial = soft_one_hot_linspace(distance, 0.0, 1.0, self.basis, basis="smooth_finite", cutoff=False)
        messages = self.tp(gather(features, neighbours), sh, self.radial(radial))
        return self.gate(self.mix(messages.mean(dim=2)))


class PoseEncoder(nn.Module):
    """Equivariant pose features of a partial cloud.

    Args:
        widths: multiplicities ``(scalars, vectors, l2)`` of each level's features.
        levels: point counts of the levels, e.g. (256, 64, 16).
        k: neighbours per point.
        code: size of the invariant shape code.
        head: ``axis`` (l = 2 axis line and Gram-Schmidt) or ``svd`` (the paper's:
            three vectors projected onto SO(3)).
        product: the convolutions' tensor product, ``full`` or ``channelwise``
            (see :class:`PointConvolution`).
        constants: the plain layers' constants for this shape (:mod:`scarp.model.plain`): the
            same network without e3nn, channel-wise product only; None builds it of e3nn's layers.
    """

    def __init__(self, widths=(16, 8, 4), levels=(256, 64, 16), k: int = 16, code: int = 64, lmax: int = 2,
                 head: str = "axis", product: str = "full", constants: dict | None = None):
        super().__init__()
        self.head = head
        s, v, t = widths
        self.levels, self.k, self.code, self.scalars = tuple(levels), k, code, s
        heads = dict(up="1x2e", vectors="3x1o", invariants=f"{code + 1}x0e")
        if head == "svd":
            heads["frame"] = "3x1o"
        if constants is None:
            o3 = import_e3nn().o3
            hidden = f"{s}x0e + {v}x1o + {t}x2e"
            irreps = ["1x0e + 1x1o"] + [hidden] * len(levels)
            self.convolutions = nn.ModuleList(PointConvolution(irreps[i], irreps[i + 1], lmax, product=product)
                                              for i in range(len(levels)))

            def linear(name, irreps_out):
                return o3.Linear(self.convolutions[-1].irreps_out, irreps_out)

            cg = o3.wigner_3j(1, 1, 2) * 5 ** 0.5
        else:
            from scarp.model.plain import PlainConvolution, PlainLinear

            self.convolutions = nn.ModuleList(PlainConvolution(constants, f"conv{i}") for i in range(len(levels)))

            def linear(name, irreps_out):
                return PlainLinear(constants, name)

            cg = constants["cg"].float()
        # Four attention heads: up (l=2), sign and front vectors, translation; a fifth pools the invariant code.
        self.score = nn.Linear(s, 5)
        for name, irreps_out in heads.items():
            setattr(self, name, linear(name, irreps_out))
        self.register_buffer("cg", cg, persistent=False)

    def forward(self, points: torch.Tensor) -> dict[str, torch.Tensor]:
        """
        Args:
            points: (B, N, 3) observed points, N >= levels[0].

        Returns:
            dict with ``centre`` (B, 3) and ``extent`` (B,) of the input,
            ``up2`` (B, 5) the pooled l = 2 feature, ``axis`` (B, 3) the unit
            up-axis line, ``sign`` (B, 3), ``front`` (B, 3) and ``shift`` (B, 3)
            pooled vectors (shift in units of the extent), ``log_scale`` (B,)
            and ``code`` (B, code) invariants; with the SVD head also
            ``frame`` (B, 3, 3), whose columns are three pooled vectors.
        """
        centre, extent, x = normalise(points)
        features = torch.cat([torch.ones_like(x[..., :1]), x], dim=-1)
        source = x
        for count, conv in zip(self.levels, self.convolutions):
            target = gather(source, farthest_point_sample(source, count))
            features = conv(features, source, target, knn(target, source, self.k))
            source = target
        scalars = features[..., : self.scalars]
        weights = torch.softmax(self.score(scalars), dim=1)  # (B, P, 5)
        pooled = torch.einsum("bph,bpd->bhd", weights, features)
        up2 = self.up(pooled[:, 0])
        vectors = self.vectors(pooled[:, 1:4]).reshape(-1, 3, 3, 3)
        sign, front, shift = vectors[:, 0, 0], vectors[:, 1, 1], vectors[:, 2, 2]
        invariants = self.invariants(pooled[:, 4])
        matrix = torch.einsum("ijm,bm->bij", self.cg.to(up2.dtype), up2)
        axis = torch.linalg.eigh(matrix).eigenvectors[..., -1]
        out = dict(centre=centre, extent=extent, up2=up2, axis=axis, sign=sign, front=front, shift=shift,
                   log_scale=invariants[:, 0], code=invariants[:, 1:])
        if self.head == "svd":
            out["frame"] = self.frame(pooled[:, 0]).reshape(-1, 3, 3).transpose(1, 2)
        return out


def rotation_from_axes(axis: torch.Tensor, sign: torch.Tensor, front: torch.Tensor) -> torch.Tensor:
    """The rotation R′ with columns (front, up × front, up): canonical +x to the front, +z up.

    Args:
        axis: (B, 3) unit up-axis line (sign arbitrary).
        sign: (B, 3) vector whose side of the line is up.
        front: (B, 3) vector giving the front, made orthogonal to up.

    Returns:
        (B, 3, 3) proper rotations.
    """
    up = axis * torch.where((axis * sign).sum(-1, keepdim=True) < 0, -1.0, 1.0).to(axis.dtype)
    x = front - (front * up).sum(-1, keepdim=True) * up
    x = x / x.norm(dim=-1, keepdim=True).clamp_min(1e-9)
    y = torch.cross(up, x, dim=-1)
    return torch.stack([x, y, up], dim=-1)


def rotation_from_frame(frame: torch.Tensor) -> torch.Tensor:
    """The rotation nearest to a matrix (special orthogonal Procrustes, by SVD): the paper's head.

    Args:
        frame: (B, 3, 3) matrices whose columns are predicted (front, left, up).

    Returns:
        (B, 3, 3) proper rotations ``U diag(1, 1, det(U Vᵀ)) Vᵀ``.
    """
    u, _, vt = torch.linalg.svd(frame)
    d = torch.linalg.det(u @ vt)
    u = torch.cat([u[..., :2], u[..., 2:] * d[:, None, None]], dim=-1)
    return u @ vt
