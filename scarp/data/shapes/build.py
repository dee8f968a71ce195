"""Mesh building blocks of the generators: lathes, lofts, boxes, tubes.

Every block returns a ``trimesh.Trimesh`` in the generator's frame (+z up,
+x front). Parts may overlap: views are ray-cast, so hidden faces never
reach an observation.
"""

from __future__ import annotations

import numpy as np


def lathe(profile: np.ndarray, sections: int = 48):
    """Revolve a profile about the z axis.

    Args:
        profile: (K, 2) points ``(radius, z)``; a profile that starts and ends
            on the axis (radius 0) gives a closed surface.
        sections: segments around the axis.
    """
    import trimesh

    return trimesh.creation.revolve(np.asarray(profile, dtype=np.float64), sections=sections)


def shell_profile(outer: np.ndarray, thickness: float) -> np.ndarray:
    """Turn an open outer profile into a closed wall of the given thickness.

    Args:
        outer: (K, 2) ``(radius, z)`` from the bottom centre (radius 0) up to the rim.
        thickness: wall thickness, measured along the profile normal.

    Returns:
        (2K, 2) profile: outer wall up, inner wall back down to the axis.
    """
    outer = np.asarray(outer, dtype=np.float64)
    tangent = np.gradient(outer, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True) + 1e-12
    inward = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)  # outer normal turned inside
    inner = outer + thickness * inward
    inner[0] = (0.0, outer[0, 1] + thickness)
    inner[:, 0] = np.maximum(inner[:, 0], 0.0)
    return np.vstack([outer, inner[::-1]])


def loft(rings: np.ndarray):
    """A closed surface through a sequence of closed cross-section rings, capped at both ends.

    Args:
        rings: (S, M, 3) points; ring ``s`` is a closed loop of M points.
    """
    import trimesh

    rings = np.asarray(rings, dtype=np.float64)
    s, m, _ = rings.shape
    vertices = np.vstack([rings.reshape(-1, 3), rings[0].mean(axis=0), rings[-1].mean(axis=0)])
    index = np.arange(s * m).reshape(s, m)
    a, b = index[:-1], np.roll(index[:-1], -1, axis=1)
    c, d = index[1:], np.roll(index[1:], -1, axis=1)
    sides = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    first, last = s * m, s * m + 1
    cap0 = np.stack([np.full(m, first), np.roll(index[0], -1), index[0]], axis=1)
    cap1 = np.stack([np.full(m, last), index[-1], np.roll(index[-1], -1)], axis=1)
    return trimesh.Trimesh(vertices, np.vstack([sides, cap0, cap1]), process=False)


def superellipse(m: int, half_width: float, half_height: float, exponent: float) -> np.ndarray:
    """(m, 2) points of the closed curve ``|y/a|^e + |z/b|^e = 1``; e = 2 is an ellipse, large e a box."""
    angle = np.linspace(0, 2 * np.pi, m, endpoint=False)
    # Exact zeros on the axes: a large exponent would blow cos(pi / 2) ~ 1e-16 up to a visible asymmetry.
    c, s = (np.where(np.abs(f) < 1e-12, 0.0, f) for f in (np.cos(angle), np.sin(angle)))
    power = 2.0 / exponent
    return np.stack([half_width * np.sign(c) * np.abs(c) ** power, half_height * np.sign(s) * np.abs(s) ** power], 1)


def box(extents, center, *, rotation: np.ndarray | None = None):
    """A box of (3,) ``extents`` centred at (3,) ``center``, optionally rotated (3, 3) about its centre."""
    import trimesh

    transform = np.eye(4)
    if rotation is not None:
        transform[:3, :3] = rotation
    transform[:3, 3] = center
    return trimesh.creation.box(extents=extents, transform=transform)


def rod(start, end, radius: float, sections: int = 16):
    """A capped cylinder from (3,) ``start`` to (3,) ``end``."""
    import trimesh

    return trimesh.creation.cylinder(radius=radius, segment=np.array([start, end], dtype=np.float64),
                                     sections=sections)


def tube(path: np.ndarray, radius: float, sections: int = 12):
    """A capped tube of circular section swept along a planar polyline.

    Args:
        path: (K, 3) polyline lying in one plane.
        radius: tube radius.
        sections: points around each ring.
    """
    path = np.asarray(path, dtype=np.float64)
    # The plane's normal is the direction of least spread; rings turn with the tangent inside that plane.
    normal = np.linalg.svd(path - path.mean(axis=0))[2][-1]
    tangent = np.gradient(path, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    side = np.cross(tangent, normal)
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    angle = np.linspace(0, 2 * np.pi, sections, endpoint=False)
    rings = path[:, None, :] + radius * (np.cos(angle)[None, :, None] * side[:, None, :]
                                         + np.sin(angle)[None, :, None] * normal[None, None, :])
    return loft(rings)


def wheel(center, radius: float, width: float, sections: int = 24):
    """A wheel: a cylinder with its axis along y."""
    center = np.asarray(center, dtype=np.float64)
    offset = np.array([0.0, width / 2, 0.0])
    return rod(center - offset, center + offset, radius, sections)


def rotation_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rotation_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
