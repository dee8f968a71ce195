"""Training losses of SCARP (shape, rotation, translation, orthonormality) and direct pose supervision.

Batched row-vector clouds: X′ (B, M, 3) predicted canonical shape, X (B, F, 3)
true canonical shape, R (B, 3, 3) true rotation, R′ the predicted one.
"""

from __future__ import annotations

import numpy as np
import torch

from scarp.model.e3nn_import import import_e3nn


def _nearest_indices(x: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Index (B, N) of the nearest y of each x and (B, M) of the nearest x of each y.

    On the CPU one scipy KD-tree per cloud and direction: about 4x faster than
    a dense cdist then argmin at 1,024 points, and O(N + M) memory.
    """
    if x.device.type != "cpu":
        d = torch.cdist(x, y)
        return d.min(dim=2).indices, d.min(dim=1).indices
    from scipy.spatial import cKDTree

    xs, ys = x.detach().numpy(), y.detach().numpy()
    ixy = np.stack([cKDTree(b).query(a)[1] for a, b in zip(xs, ys)])
    iyx = np.stack([cKDTree(a).query(b)[1] for a, b in zip(xs, ys)])
    return torch.from_numpy(ixy), torch.from_numpy(iyx)


def _nearest(x: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Squared nearest-neighbour distances both ways, differentiable through the chosen pairs only.

    The search runs without autograd; the distances of the chosen pairs are then
    recomputed, so the backward pass costs O(N + M), not O(N·M).

    Args:
        x: (B, N, 3).
        y: (B, M, 3).

    Returns:
        ``xy`` (B, N) and its indices into y, ``yx`` (B, M) and its indices into x.
    """
    ixy, iyx = _nearest_indices(x, y)
    xy = (x - torch.gather(y, 1, ixy[..., None].expand(-1, -1, 3))).square().sum(-1)
    yx = (y - torch.gather(x, 1, iyx[..., None].expand(-1, -1, 3))).square().sum(-1)
    return xy, ixy, yx, iyx


def chamfer_l2(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """CD-L2 per sample: ``mean_x nn(x,Y)² + mean_y nn(y,X)²`` for x (B, N, 3), y (B, M, 3) → (B,)."""
    xy, _, yx, _ = _nearest(x, y)
    return xy.mean(dim=1) + yx.mean(dim=1)


def _dcd(xy, ixy, yx, iyx, alpha: float, n_lambda: float) -> torch.Tensor:
    def term(dist: torch.Tensor, index: torch.Tensor, n_target: int) -> torch.Tensor:
        counts = torch.zeros(index.shape[0], n_target, dtype=dist.dtype, device=dist.device)
        counts.scatter_add_(1, index, torch.ones_like(dist))
        weight = torch.gather(counts, 1, index).detach() ** n_lambda
        return (1 - torch.exp(-alpha * dist) * (dist.shape[1] / n_target) / weight).mean(dim=1)

    return (term(xy, ixy, yx.shape[1]) + term(yx, iyx, xy.shape[1])) / 2


def density_aware_chamfer(x: torch.Tensor, y: torch.Tensor, alpha: float = 1000.0, n_lambda: float = 1.0) -> torch.Tensor:
    """DCD per sample (B,), as :func:`scarp.metrics.density_aware_chamfer` defines it; counts are detached."""
    return _dcd(*_nearest(x, y), alpha, n_lambda)


def shape_loss(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """DCD + CD-L2 (B,) of x (B, N, 3) against y (B, M, 3), from one neighbour search.

    DCD with alpha = 1000 saturates at 1, gradient-free, until points are within
    ~0.05 of the truth; CD-L2 beside it gives an untrained generator a gradient everywhere.
    """
    xy, ixy, yx, iyx = _nearest(x, y)
    return _dcd(xy, ixy, yx, iyx, 1000.0, 1.0) + xy.mean(dim=1) + yx.mean(dim=1)


def posed_shape_loss(out: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> torch.Tensor:
    """:func:`shape_loss` of the output in the observed frame, centred on the input's centre and
    divided by the true scale, so that it is invariant to the pose and units of the view.

    Args:
        out: ``output`` (B, M, 3) and ``centre`` (B, 3).
        batch: ``full_observed`` (B, F, 3) and ``scale`` (B,).
    """
    centre, scale = out["centre"][:, None], batch["scale"][:, None, None]
    return shape_loss((out["output"] - centre) / scale, (batch["full_observed"] - centre) / scale).mean()


def up_axis_angle(rotation_pred: torch.Tensor, rotation_true: torch.Tensor) -> torch.Tensor:
    """Angle (B,) in degrees between predicted and true canonical +z in the observed frame."""
    cos = (rotation_pred[:, :, 2] * rotation_true[:, :, 2]).sum(-1).clamp(-1, 1)
    return torch.rad2deg(torch.arccos(cos))


def geodesic_angle(rotation_pred: torch.Tensor, rotation_true: torch.Tensor) -> torch.Tensor:
    """``arccos((tr(R_pᵀ R) − 1) / 2)`` (B,) in degrees."""
    trace = torch.einsum("bij,bij->b", rotation_pred, rotation_true)
    return torch.rad2deg(torch.arccos(((trace - 1) / 2).clamp(-1, 1)))


def scarp_losses(out: dict[str, torch.Tensor], batch: dict[str, torch.Tensor], *, symmetric: bool,
                 posed_weight: float = 0.0) -> dict[str, torch.Tensor]:
    """Every loss term, each a scalar; ``total`` is their weighted sum.

    Args:
        out: the network's output dict.
        batch: ``full`` (B, F, 3) canonical truth, ``rotation`` (B, 3, 3),
            ``translation`` (B, 3), ``scale`` (B,).
        symmetric: the category has continuous symmetry about z: the
            correspondence and front terms are dropped (γ = 0).
        posed_weight: weight of :func:`posed_shape_loss`, the end-to-end term on
            the output in the observed pose; it teaches the generator to make up
            for the pose error (0 leaves it out).
    """
    o3 = import_e3nn().o3

    full, rotation = batch["full"], batch["rotation"]
    gamma = 0.0 if symmetric else 1.0
    shape = shape_loss(out["canonical"], full).mean()
    posed_truth = full @ rotation.transpose(1, 2)
    posed_pred = out["canonical"].detach() @ out["rotation"].transpose(1, 2)
    correspondence = (full @ out["rotation"].transpose(1, 2) - posed_truth).norm(dim=-1).mean()
    rotation_loss = chamfer_l2(posed_truth, posed_pred).mean() + gamma * correspondence
    up_true = rotation[:, :, 2]
    front = 1 - (out["rotation"][:, :, 0] * rotation[:, :, 0]).sum(-1)
    if "frame" in out:
        # The SVD head: the matrix before projection supervised directly (its up column only when the
        # front is arbitrary) and kept orthonormal. SVD ignores M's size, and e3nn's vectors start near
        # 1e-4, so both terms see M scaled to the Frobenius norm of a rotation.
        frame = out["frame"] * (3 ** 0.5 / out["frame"].norm(dim=(1, 2), keepdim=True).clamp_min(1e-12))
        up = 1 - (out["rotation"][:, :, 2] * up_true).sum(-1)
        direct = ((frame[:, :, 2] - up_true).square().sum(-1)
                  + gamma * (frame[:, :, :2] - rotation[:, :, :2]).square().sum((1, 2)))
        axes = (up + direct).mean() + 0.5 * gamma * front.mean()
        gram = frame.transpose(1, 2) @ frame
        orthonormality = (gram - torch.eye(3, dtype=gram.dtype, device=gram.device)).square().sum((1, 2)).mean()
    else:
        line = 1 - (out["axis"] * up_true).sum(-1).square()
        harmonic = (out["up2"] - o3.spherical_harmonics(2, up_true, normalize=True,
                                                         normalization="component")).square().mean(-1)
        sign = 1 - torch.nn.functional.cosine_similarity(out["sign"], up_true, dim=-1)
        axes = (line + harmonic + sign).mean() + 0.5 * gamma * front.mean()
        unit_front = out["front"] / out["front"].norm(dim=-1, keepdim=True).clamp_min(1e-9)
        orthonormality = ((unit_front * out["rotation"][:, :, 2]).sum(-1).square()).mean()
    extent = out["extent"]
    shift_true = (batch["translation"] - out["centre"]) / extent[:, None]
    translation = (out["shift"] - shift_true).abs().sum(-1).mean()
    scale = (out["log_scale"] - torch.log(batch["scale"] / extent)).abs().mean()
    total = shape + rotation_loss + axes + translation + orthonormality + scale
    losses = dict(shape=shape, rotation=rotation_loss, axes=axes, translation=translation,
                  orthonormality=orthonormality, scale=scale)
    if posed_weight > 0:
        losses["posed"] = posed_shape_loss(out, batch)
        total = total + posed_weight * losses["posed"]
    return dict(total=total, **losses)


def completion_losses(out: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Loss of a baseline that completes in the observed frame: :func:`posed_shape_loss` alone."""
    shape = posed_shape_loss(out, batch)
    return dict(total=shape, shape=shape)
