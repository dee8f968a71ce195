"""Pose application, inversion and sampling (row vectors, ``x = s q Rᵀ + t``)."""

from __future__ import annotations

import numpy as np


def apply_pose(points: np.ndarray, rotation: np.ndarray, translation: np.ndarray,
               scale: float = 1.0) -> np.ndarray:
    """Map canonical points to the observed frame.

    Args:
        points: (N, 3) canonical points ``q``.
        rotation: (3, 3) rotation ``R``.
        translation: (3,) translation ``t``.
        scale: scalar ``s``.

    Returns:
        (N, 3) observed points ``x = s * q @ R.T + t``.
    """
    return scale * points @ np.asarray(rotation).T + np.asarray(translation)


def invert_pose(points: np.ndarray, rotation: np.ndarray, translation: np.ndarray,
                scale: float = 1.0) -> np.ndarray:
    """Map observed points back to the canonical frame.

    Args:
        points: (N, 3) observed points ``x``.
        rotation: (3, 3) rotation ``R``.
        translation: (3,) translation ``t``.
        scale: scalar ``s > 0``.

    Returns:
        (N, 3) canonical points ``q = (x - t) @ R / s``.
    """
    return (points - np.asarray(translation)) @ np.asarray(rotation) / scale


def pose_matrix(rotation: np.ndarray, translation: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """The 4x4 homogeneous matrix ``[[s R, t], [0, 1]]`` of a pose.

    Args:
        rotation: (3, 3) rotation ``R``.
        translation: (3,) translation ``t``.
        scale: scalar ``s``.

    Returns:
        (4, 4) float64 matrix acting on column vectors ``[q, 1]``.
    """
    matrix = np.eye(4)
    matrix[:3, :3] = scale * np.asarray(rotation)
    matrix[:3, 3] = translation
    return matrix


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A rotation drawn uniformly (Haar measure) from SO(3).

    Args:
        rng: numpy random generator.

    Returns:
        (3, 3) float64 rotation matrix with determinant +1.
    """
    from scipy.spatial.transform import Rotation

    return Rotation.random(random_state=rng).as_matrix()
