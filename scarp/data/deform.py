"""Smooth free-form deformation of canonical meshes: shape augmentation for training data.

A shape of a category without rotational symmetry is moved by a quadratic
Bernstein lattice (3 x 3 x 3 control points over the cube [-1, 1]^3), made
mirror-symmetric about y = 0 so that the canonical frame keeps its meaning.
A shape with a symmetry about z (``continuous-z``, ``2-fold-z``) keeps it:
its radius is scaled and its height shifted by cubic Bernstein functions of
z alone. Either way the result is brought back to the canonical convention
(centroid 0, unit max radius), moved only along the plane or axis of its
symmetry so that the symmetry stays exact.
"""

from __future__ import annotations

from math import comb

import numpy as np

from scarp.data.shapes import area_centroid


def _bernstein(u: np.ndarray, degree: int) -> np.ndarray:
    """(N, degree + 1) Bernstein basis of ``u``: (N,) in [0, 1]."""
    k = np.arange(degree + 1)
    return np.array([comb(degree, j) for j in k]) * u[:, None] ** k * (1 - u[:, None]) ** (degree - k)


def deform_coefficients(sigma: float, symmetry: str, *, seed: int, index: int, view: int) -> list[float]:
    """The deformation of view ``view`` of shape ``index``: control displacements of standard deviation ``sigma``.

    They draw from a stream of their own (like the stretch factors), so a
    dataset's poses and views stay those of the same recipe without it.

    Returns:
        81 floats (the (3, 3, 3, 3) lattice displacements, mirror-symmetric) for
        ``symmetry == "none"``, else 8 (four radial scales, four height shifts).
    """
    rng = np.random.default_rng(np.random.SeedSequence([seed, index, view, 2]))
    if symmetry != "none":
        return [round(float(c), 5) for c in rng.normal(0.0, sigma, 8)]
    lattice = rng.normal(0.0, sigma, (3, 3, 3, 3))
    mirrored = lattice[:, ::-1] * np.array([1.0, -1.0, 1.0])
    return [round(float(c), 5) for c in ((lattice + mirrored) / 2).ravel()]


def deform_mesh(vertices: np.ndarray, faces: np.ndarray, coefficients: list[float]) -> np.ndarray:
    """Deform a canonical mesh and bring it back to centroid 0 and unit max radius.

    Args:
        vertices: (V, 3) canonical vertices (within the unit ball).
        faces: (F, 3) indices.
        coefficients: 81 or 8 floats from :func:`deform_coefficients`.

    Returns:
        (V, 3) deformed vertices in the canonical convention.
    """
    u = np.clip((vertices + 1.0) / 2.0, 0.0, 1.0)
    c = np.asarray(coefficients, dtype=np.float64)
    if c.size == 8:
        basis = _bernstein(u[:, 2], 3)
        out = vertices * np.column_stack([1 + basis @ c[:4]] * 2 + [np.ones(len(u))])
        out[:, 2] += basis @ c[4:]
    else:
        bx, by, bz = (_bernstein(u[:, a], 2) for a in range(3))
        out = vertices + np.einsum("ni,nj,nk,ijkd->nd", bx, by, bz, c.reshape(3, 3, 3, 3))
    # Only along the symmetry's own plane or axis: a triangulation that is not itself mirrored would
    # otherwise move the centroid off it by ~1e-6 and break the symmetry by as much.
    kept = np.array([1.0, 0.0, 1.0]) if c.size == 81 else np.array([0.0, 0.0, 1.0])
    out = out - area_centroid(out, faces) * kept
    return out / np.linalg.norm(out, axis=1).max()
