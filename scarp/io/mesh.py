"""Triangle meshes (OBJ, STL, OFF, GLB, and PLY with faces), sampled to points.

trimesh is imported only here, when a mesh is actually read.
"""

from __future__ import annotations

from typing import BinaryIO

import numpy as np

from scarp.errors import ScarpError


def read_mesh(stream: BinaryIO, name: str, *, file_type: str) -> tuple[np.ndarray, np.ndarray]:
    """Read a mesh file, flattening scenes (GLB) into one mesh.

    Args:
        stream: binary file object.
        name: file name for error messages.
        file_type: ``obj``, ``stl``, ``off`` or ``glb``.

    Returns:
        vertices (V, 3) float64 and faces (F, 3) int64.
    """
    import trimesh

    mesh = trimesh.load(stream, file_type=file_type, force="mesh", process=False)
    if not isinstance(mesh, trimesh.Trimesh):
        raise ScarpError(f"{name}: holds no triangle mesh")
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)


def sample_mesh(vertices: np.ndarray, faces: np.ndarray, count: int, *, seed: int = 0,
                name: str = "mesh") -> np.ndarray:
    """Sample points uniformly by area from a triangle mesh.

    Args:
        vertices: (V, 3) float vertex positions.
        faces: (F, 3) int vertex indices.
        count: number of points to draw.
        seed: random seed; the same seed gives the same points.
        name: file name for error messages.

    Returns:
        (count, 3) float64 points on the surface.
    """
    import trimesh

    if len(faces) == 0:
        raise ScarpError(f"{name}: the mesh has no faces, so there is no surface to sample")
    if count < 1:
        raise ScarpError(f"--sample must be at least 1, not {count}")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise ScarpError(f"{name}: faces refer to vertices that do not exist")
    if not np.isfinite(vertices).all():
        raise ScarpError(f"{name}: the mesh has NaN or Inf vertices")
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    if not mesh.area > 0:
        raise ScarpError(f"{name}: the mesh has zero surface area, so there is no surface to sample")
    points, _ = trimesh.sample.sample_surface(mesh, count, seed=seed)
    return np.asarray(points, dtype=np.float64)
