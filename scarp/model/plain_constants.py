"""What the plain pose layers (:mod:`scarp.model.plain`) need for one shape of network, computed
by e3nn: layouts, Clebsch-Gordan blocks with their normalisations, the spherical harmonics on the
monomials and the activations' constants, all in float64."""

from __future__ import annotations

import torch

from scarp.model.e3nn_import import import_e3nn
from scarp.model.plain import monomials
from scarp.model.pose import PoseEncoder


def pose_constants(config) -> dict[str, torch.Tensor]:
    """What the plain layers need for networks of ``config``, computed by e3nn (float64)."""
    o3 = import_e3nn().o3
    encoder = PoseEncoder(config.pose_widths, config.pose_levels, config.neighbours, config.code,
                          head=config.rotation_head, product=config.product).double()
    out: dict[str, torch.Tensor] = {"cg": encoder.cg.double()}
    # Spherical harmonics of degree <= 2 are quadratic polynomials: fit them on the monomials exactly.
    probe = torch.randn(256, 3, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    sh = o3.spherical_harmonics(encoder.convolutions[0].irreps_sh, probe, normalize=False, normalization="component")
    out["sh"] = torch.linalg.lstsq(monomials(probe), sh).solution
    for k, conv in enumerate(encoder.convolutions):
        prefix = f"conv{k}"
        out.update(_tensor_product(conv.tp, prefix + ".tp"))
        out.update(_linear(conv.mix, prefix + ".mix"))
        out.update(_radial(conv.radial, prefix + ".radial"))
        out.update(_gate(conv.gate, prefix + ".gate"))
    heads = ("up", "vectors", "invariants") + (("frame",) if config.rotation_head == "svd" else ())
    for name in heads:
        out.update(_linear(getattr(encoder, name), name))
    return out


def _linear(linear, prefix: str) -> dict[str, torch.Tensor]:
    starts_in = [s.start for s in linear.irreps_in.slices()]
    starts_out = [s.start for s in linear.irreps_out.slices()]
    paths, first = [], 0
    for ins in linear.instructions:
        mul_in, mul_out = ins.path_shape
        d = linear.irreps_in[ins.i_in].ir.dim
        paths.append([starts_in[ins.i_in], mul_in, starts_out[ins.i_out], mul_out, d, first])
        first += mul_in * mul_out
    if first != linear.weight.numel():
        raise ValueError(f"{prefix}: e3nn's Linear holds {linear.weight.numel()} weights, the layout {first}")
    scalars = [torch.arange(s.start, s.stop) for s, (_, ir) in zip(linear.irreps_out.slices(), linear.irreps_out)
               if ir.l == 0]
    bias_cols = torch.cat(scalars)[: linear.bias.numel()] if scalars else torch.zeros(0, dtype=torch.long)
    return {f"{prefix}.paths": torch.tensor(paths).reshape(-1, 6),
            f"{prefix}.path_weight": torch.tensor([float(i.path_weight) for i in linear.instructions],
                                                  dtype=torch.float64),
            f"{prefix}.bias_cols": bias_cols,
            f"{prefix}.shape": torch.tensor([linear.irreps_in.dim, linear.irreps_out.dim, linear.weight.numel(),
                                             linear.bias.numel()])}


def _tensor_product(tp, prefix: str) -> dict[str, torch.Tensor]:
    """Layout rows (in start, mul, d1, sh start, d2, out start, d3, weight start) and, per path,
    its coefficients probed from e3nn with unit weights, so that every normalisation is in them."""
    out, layout, w_start = {}, [], 0
    in1, in2, mid = tp.irreps_in1.slices(), tp.irreps_in2.slices(), tp.irreps_out.slices()
    for i, ins in enumerate(tp.instructions):
        if ins.connection_mode != "uvu" or i != ins.i_out:
            raise ValueError(f"{prefix}: the plain layers cover channel-wise products in their own order only")
        mul, ir1 = tp.irreps_in1[ins.i_in1]
        d1, d2, d3 = ir1.dim, tp.irreps_in2[ins.i_in2].ir.dim, tp.irreps_out[ins.i_out].ir.dim
        x = torch.zeros(d1 * d2, tp.irreps_in1.dim, dtype=torch.float64)
        y = torch.zeros(d1 * d2, tp.irreps_in2.dim, dtype=torch.float64)
        for a in range(d1):
            for b in range(d2):
                x[a * d2 + b, in1[ins.i_in1].start + a] = 1.0
                y[a * d2 + b, in2[ins.i_in2].start + b] = 1.0
        probed = tp(x, y, torch.ones(d1 * d2, tp.weight_numel, dtype=torch.float64))
        out[f"{prefix}.cg{i}"] = probed[:, mid[ins.i_out].start:mid[ins.i_out].start + d3].reshape(d1, d2, d3)
        layout.append([in1[ins.i_in1].start, mul, d1, in2[ins.i_in2].start, d2, mid[ins.i_out].start, d3, w_start])
        w_start += mul
    if w_start != tp.weight_numel:
        raise ValueError(f"{prefix}: e3nn's product takes {tp.weight_numel} weights per edge, the layout {w_start}")
    out[f"{prefix}.layout"] = torch.tensor(layout)
    return out


def _radial(net, prefix: str) -> dict[str, torch.Tensor]:
    layers = list(net.children())
    pre = [1 / (layer.h_in * layer.var_in) ** 0.5 if layer.act is not None
           else 1 / (layer.h_in * layer.var_in / layer.var_out) ** 0.5 for layer in layers]
    post = [layer.var_out ** 0.5 for layer in layers]
    act = next(layer.act for layer in layers if layer.act is not None)
    cst = 1.0 if act._is_id else act.cst
    sizes = [layers[0].h_in] + [layer.h_out for layer in layers]
    return {f"{prefix}.sizes": torch.tensor(sizes),
            f"{prefix}.scales": torch.tensor([pre, post, [cst] * len(layers)], dtype=torch.float64)}


def _gate(gate, prefix: str) -> dict[str, torch.Tensor]:
    where = gate.sc(torch.arange(gate.irreps_in.dim, dtype=torch.float64))
    scalars, gates, gated = (part.long() for part in where)
    first = 0
    expand = []
    for mul, ir in gate.irreps_gated:
        expand.append(first + torch.arange(mul).repeat_interleave(ir.dim))
        first += mul
    expand = torch.cat(expand)
    factor = gate.mul(torch.ones(gate.irreps_gated.dim, dtype=torch.float64),
                      torch.ones(gate.irreps_gates.dim, dtype=torch.float64))
    csts = [1.0 if a._is_id else a.cst for a in (gate.act_scalars.acts[0], gate.act_gates.acts[0])]
    return {f"{prefix}.scalars": scalars, f"{prefix}.gates": gates, f"{prefix}.gated": gated,
            f"{prefix}.expand": expand, f"{prefix}.factor": factor,
            f"{prefix}.cst": torch.tensor(csts, dtype=torch.float64)}
