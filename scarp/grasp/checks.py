"""The paper's grasp-error checks: does a grasp collide with the true object, and would it hold it?"""

from __future__ import annotations

import numpy as np

from scarp.grasp.gripper import PANDA, Gripper


def in_box(local: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Which points (G, N, 3) of G gripper frames lie in each frame's box, corners (G, 3) → (G, N) bool."""
    return ((local >= low[:, None]) & (local <= high[:, None])).all(axis=-1)


def gripper_gap(local: np.ndarray, opening: np.ndarray, gripper: Gripper) -> np.ndarray:
    """Per grasp (G,): how far the nearest of the points (G, N, 3) is from the finger and palm boxes,
    along the worst axis (the L-infinity gap; <= 0 when a box holds a point).

    The same as the largest per-axis gap to each box of :meth:`Gripper.boxes`, written out for the
    fingers' mirror symmetry so that a few thousand grasps take milliseconds.
    """
    half = np.asarray(opening, dtype=np.float64)[:, None] / 2
    x, y, z = np.abs(local[..., 0]), np.abs(local[..., 1]), local[..., 2]
    f, (px, py, pz) = gripper.finger_length, gripper.palm
    fingers = np.maximum(np.maximum(x - half - gripper.finger_thickness, half - x),
                         np.maximum(y - gripper.finger_width / 2, np.maximum(-f - z, z)))
    palm = np.maximum(np.maximum(x - px / 2, y - py / 2), np.maximum(-f - pz - z, z + f))
    return np.minimum(fingers, palm).min(axis=1)


def to_gripper(points: np.ndarray, rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Points (N, 3) in the frames of G grasps, rotations (G, 3, 3), translations (G, 3) → (G, N, 3)."""
    return np.matmul(points, rotation) - np.matmul(translation[:, None], rotation)


def grasp_outcomes(rotation: np.ndarray, translation: np.ndarray, opening: np.ndarray, truth: np.ndarray, *,
                   gripper: Gripper = PANDA) -> tuple[np.ndarray, np.ndarray]:
    """Collision (C) and invalidity (I) of grasps against the true object's points.

    A grasp collides when a finger or the palm holds a point of the object, and
    is invalid when the closing region between its fingers holds none.

    Args:
        rotation: (G, 3, 3) grasp rotations.
        translation: (G, 3) grasp positions.
        opening: (G,) finger openings.
        truth: (N, 3) points of the full true object, in the same frame and metres.

    Returns:
        ``collides`` and ``invalid``, both (G,) bool.
    """
    opening = np.asarray(opening, dtype=np.float64)
    local = to_gripper(np.asarray(truth, dtype=np.float64), rotation, translation)
    invalid = ~in_box(local, *gripper.boxes(opening)["closing"]).any(axis=1)
    return gripper_gap(local, opening, gripper) <= 0, invalid
