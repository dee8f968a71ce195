"""The pose branch's e3nn layers in plain torch, so that inference need not import e3nn.

e3nn defines the network and trains it. For one shape of network, e3nn also computes, once,
everything its layers do that is not a learned weight (:mod:`scarp.model.plain_constants`): where each
block of an equivariant linear map or tensor product reads and writes, its Clebsch-Gordan
coefficients with every normalisation folded in, the spherical harmonics as a matrix on the
monomials of degree <= 2, and the activations' normalising constants. ``scarp export`` writes
them beside the weights (``pose-<key>.safetensors``). The layers here take the same learned
weights, under the same state-dict names, with those constants, and give e3nn's outputs to
rounding (tests/test_plain.py checks every shipped model).
"""

from __future__ import annotations

import torch
from torch import nn

from scarp.model.ops import edge_geometry, gather

SMOOTH = float(1.14136 * torch.tensor(2.0).exp())
"""The smooth basis's normalisation, 1.14136 e², as e3nn computes it: in float32."""


def monomials(vectors: torch.Tensor) -> torch.Tensor:
    """(..., 3) → (..., 10): 1, x, y, z, x², y², z², xy, xz, yz."""
    x, y, z = vectors.unbind(-1)
    return torch.stack([torch.ones_like(x), x, y, z, x * x, y * y, z * z, x * y, x * z, y * z], dim=-1)


def smooth_basis(x: torch.Tensor, number: int) -> torch.Tensor:
    """e3nn's ``soft_one_hot_linspace(x, 0, 1, number, basis="smooth_finite", cutoff=False)``.

    Args:
        x: (...) values in [0, 1].

    Returns:
        (..., number).
    """
    values = torch.linspace(0.0, 1.0, number, dtype=x.dtype, device=x.device)
    diff = (x[..., None] - values) / (values[1] - values[0])

    def step(t):
        return torch.where(t > 0, torch.exp(-1.0 / torch.where(t > 0, t, torch.ones_like(t))), torch.zeros_like(t))

    return SMOOTH * step(diff + 1) * step(1 - diff)


class PlainLinear(nn.Module):
    """An e3nn ``o3.Linear`` from its flat ``weight``: ``y = x @ M + b``, where each path scatters
    its block of weights, times its path weight, to every channel pair and component it maps.

    Args:
        constants: ``<prefix>.paths`` (P, 6) int rows (in start, in channels, out start, out
            channels, components, first weight), ``.path_weight`` (P,), ``.shape`` (dims in and
            out, weights, biases) and ``.bias_cols`` (the columns the biases add to).
    """

    def __init__(self, constants: dict, prefix: str):
        super().__init__()
        shape = constants[f"{prefix}.shape"].tolist()
        self.dims = shape[:2]
        # Initialised as e3nn initialises it: standard normal.
        self.weight = nn.Parameter(torch.randn(shape[2]))
        self.register_buffer("bias", torch.zeros(shape[3]))
        rows, cols, index, factor = [], [], [], []
        paths = constants[f"{prefix}.paths"].tolist()
        for (start_in, mul_in, start_out, mul_out, d, first), weight in zip(paths, constants[f"{prefix}.path_weight"]):
            u, v, m = torch.meshgrid(torch.arange(mul_in), torch.arange(mul_out), torch.arange(d), indexing="ij")
            rows.append((start_in + u * d + m).flatten())
            cols.append((start_out + v * d + m).flatten())
            index.append((first + u * mul_out + v).flatten())
            factor.append(weight.expand(u.numel()))
        for name, values in dict(rows=rows, cols=cols, index=index, factor=factor).items():
            self.register_buffer(f"_{name}", torch.cat(values), persistent=False)
        self.register_buffer("_bias_cols", constants[f"{prefix}.bias_cols"].long(), persistent=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(..., dim_in) → (..., dim_out)."""
        matrix = x.new_zeros(self.dims)
        matrix[self._rows, self._cols] = self.weight.to(x.dtype)[self._index] * self._factor.to(x.dtype)
        out = x @ matrix
        if self.bias.numel():
            out = out.index_add(-1, self._bias_cols, self.bias.to(x.dtype).expand(*out.shape[:-1], -1))
        return out


class _Layer(nn.Module):
    def __init__(self, rows: int, cols: int):
        super().__init__()
        self.weight = nn.Parameter(torch.randn(rows, cols))


class PlainRadial(nn.Module):
    """e3nn's ``FullyConnectedNet``: layers ``x @ (W · pre)``, then ``act(·) · cst · post`` but after the last."""

    def __init__(self, constants: dict, prefix: str):
        super().__init__()
        sizes = constants[f"{prefix}.sizes"].tolist()
        for k, (rows, cols) in enumerate(zip(sizes, sizes[1:])):
            self.add_module(f"layer{k}", _Layer(rows, cols))
        self.register_buffer("_scales", constants[f"{prefix}.scales"].clone(), persistent=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        layers = list(self.children())
        pre, post, cst = self._scales.to(x.dtype)
        for k, layer in enumerate(layers):
            x = x @ (layer.weight.to(x.dtype) * pre[k])
            if k < len(layers) - 1:
                x = torch.nn.functional.silu(x) * cst[k] * post[k]
        return x


class PlainConvolution(nn.Module):
    """:class:`~scarp.model.pose.PointConvolution` (channel-wise product) without e3nn; same
    forward, same weights."""

    def __init__(self, constants: dict, prefix: str, basis: int = 8):
        super().__init__()
        self.basis = basis
        self.radial = PlainRadial(constants, f"{prefix}.radial")
        self.mix = PlainLinear(constants, f"{prefix}.mix")
        self.register_buffer("_sh", constants["sh"].clone(), persistent=False)
        self._layout = [tuple(row) for row in constants[f"{prefix}.tp.layout"].tolist()]
        for i in range(len(self._layout)):
            self.register_buffer(f"_cg{i}", constants[f"{prefix}.tp.cg{i}"].clone(), persistent=False)
        for name in ("scalars", "gates", "gated", "expand", "factor", "cst"):
            self.register_buffer(f"_gate_{name}", constants[f"{prefix}.gate.{name}"].clone(), persistent=False)

    def messages(self, features: torch.Tensor, sh: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
        """The channel-wise tensor product on every edge, averaged over each target's neighbours.

        Args:
            features: (B, M, k, dim_in) at the neighbours, sh: (B, M, k, 9), weights: (B, M, k, paths).

        Returns:
            (B, M, dim_mid).
        """
        parts = []
        for i, (start, mul, d1, sh_start, d2, _, d3, w_start) in enumerate(self._layout):
            x = features[..., start:start + mul * d1].unflatten(-1, (mul, d1))
            x = x * weights[..., w_start:w_start + mul, None]
            # Harmonics into the coefficients first, then one product over neighbours and components.
            y = torch.einsum("...j,ijk->...ik", sh[..., sh_start:sh_start + d2], getattr(self, f"_cg{i}").to(x.dtype))
            parts.append(torch.einsum("bmeui,bmeik->bmuk", x, y).flatten(-2) / x.shape[2])
        return torch.cat(parts, dim=-1)

    def gate(self, x: torch.Tensor) -> torch.Tensor:
        cst = self._gate_cst.to(x.dtype)
        scalars = torch.nn.functional.silu(x[..., self._gate_scalars]) * cst[0]
        gates = torch.sigmoid(x[..., self._gate_gates]) * cst[1]
        gated = x[..., self._gate_gated] * gates[..., self._gate_expand] * self._gate_factor.to(x.dtype)
        return torch.cat([scalars, gated], dim=-1)

    def forward(self, features: torch.Tensor, source: torch.Tensor, target: torch.Tensor,
                neighbours: torch.Tensor) -> torch.Tensor:
        """As :meth:`scarp.model.pose.PointConvolution.forward`."""
        unit, distance = edge_geometry(source, target, neighbours)
        sh = monomials(unit) @ self._sh.to(unit.dtype)
        messages = self.messages(gather(features, neighbours), sh, self.radial(smooth_basis(distance, self.basis)))
        return self.gate(self.mix(messages))
