"""Procedural meshes of the paper's nine categories, in their canonical frames.

``make_shape(category, seed)`` draws a mesh from the category's parameter
space and normalises it to the canonical frame of the conventions: origin at
the area-weighted centroid of the surface, unit max radius, +z up, +x front.
The same seed always gives the same mesh. ``families="wide"`` draws half of
the shapes from the families of :mod:`scarp.data.shapes.wide` instead (the
other half are the base shapes of the same seeds); ``families="wide2"`` and
``families="wide3"`` the same from the second and third sets of families
there. ``docs/data.md`` describes each parameter space.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from scarp.data.shapes import offtable, tabletop, wide
from scarp.errors import ScarpError


@dataclass(frozen=True)
class Category:
    """A category: how its shapes stand and what symmetry its losses and metrics use.

    Attributes:
        name: category key.
        kind: ``tabletop`` (stands upright on a table) or ``off-table``.
        symmetry: ``continuous-z`` (any rotation about z), ``2-fold-z``
            (rotation by 180° about z) or ``none`` (mirror plane y = 0 only).
        generate: ``rng -> (parts, params, front)``.
    """

    name: str
    kind: str
    symmetry: str
    generate: Callable


CATEGORIES: dict[str, Category] = {
    "bowl": Category("bowl", "tabletop", "continuous-z", tabletop.bowl),
    "bottle": Category("bottle", "tabletop", "continuous-z", tabletop.bottle),
    "can": Category("can", "tabletop", "continuous-z", tabletop.can),
    "mug": Category("mug", "tabletop", "none", tabletop.mug),
    "basket": Category("basket", "tabletop", "2-fold-z", tabletop.basket),
    "plane": Category("plane", "off-table", "none", offtable.plane),
    "car": Category("car", "off-table", "none", offtable.car),
    "chair": Category("chair", "off-table", "none", offtable.chair),
    "watercraft": Category("watercraft", "off-table", "none", offtable.watercraft),
}


@dataclass(frozen=True)
class Shape:
    """A generated mesh in its canonical frame.

    Attributes:
        vertices: (V, 3) float64, centroid at the origin, max radius 1.
        faces: (F, 3) int64.
        category: category key.
        seed: the shape seed it was drawn with.
        params: the drawn parameters (JSON-safe).
        front: (3,) a landmark on the front of the shape (+x side).
    """

    vertices: np.ndarray
    faces: np.ndarray
    category: str
    seed: int
    params: dict
    front: np.ndarray


def category(name: str) -> Category:
    """The :class:`Category` called ``name``, or a ScarpError listing the choices."""
    if name not in CATEGORIES:
        raise ScarpError(f"unknown category {name!r}; choose from {', '.join(CATEGORIES)}")
    return CATEGORIES[name]


FAMILIES = ("base", *wide.RECIPES)
WIDE_SHARE = 0.5


def check_families(families: str) -> None:
    """Raise the project error unless ``families`` names a recipe of :data:`FAMILIES`."""
    if families not in FAMILIES:
        raise ScarpError(f"--families must be one of {', '.join(FAMILIES)}, not {families!r}")


def make_shape(name: str, seed: int, *, families: str = "base") -> Shape:
    """Draw one shape of a category, normalised to the canonical frame.

    Args:
        name: category key (see :data:`CATEGORIES`).
        seed: shape seed; equal seeds give equal meshes.
        families: ``base`` (the category's generator), ``wide``, ``wide2`` or ``wide3`` (a
            share :data:`WIDE_SHARE` of the seeds from the extra families of
            that recipe; which ones is drawn from a stream of its own, so the
            others stay base shapes).
    """
    import trimesh

    check_families(families)
    generate, family = category(name).generate, None
    extra = wide.RECIPES.get(families, {}).get(name, ())
    if extra:
        pick = np.random.default_rng([seed, _code(name), 1])
        if pick.random() < WIDE_SHARE:
            generate = family = extra[int(pick.integers(len(extra)))]
    rng = np.random.default_rng([seed, _code(name)])
    parts, params, front = generate(rng)
    if family is not None:
        params = {"family": family.__name__, **params}
    mesh = trimesh.util.concatenate(parts)
    vertices, faces = np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)
    centroid = area_centroid(vertices, faces)
    # Every generator builds about the mirror plane y = 0; keep it exact (triangulation skews y by ~1e-6).
    centroid[1] = 0.0
    radius = np.linalg.norm(vertices - centroid, axis=1).max()
    clean = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in params.items()}
    clean = {k: (round(v, 6) if isinstance(v, float) else v) for k, v in clean.items()}
    return Shape((vertices - centroid) / radius, faces, name, int(seed), clean, (np.asarray(front) - centroid) / radius)


def area_centroid(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The centroid of a mesh surface: triangle centroids weighted by area.

    Args:
        vertices: (V, 3) positions.
        faces: (F, 3) indices.

    Returns:
        (3,) centroid, the mean of points sampled uniformly on the surface.
    """
    triangles = vertices[faces]
    areas = np.linalg.norm(np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]), axis=1)
    return (triangles.mean(axis=1) * areas[:, None]).sum(axis=0) / areas.sum()


def _code(name: str) -> int:
    return sum((i + 1) * ord(c) for i, c in enumerate(name))
