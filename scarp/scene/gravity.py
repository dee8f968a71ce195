"""The table's normal as a prior on the pose of the objects standing on it.

A bowl, a can or a mug on a table stands with its canonical +z along the
table's normal. :func:`with_gravity` tries that pose beside the network's
own: the completion is turned, about its centroid, by the least rotation
that takes its up axis to the normal, set down on the table, and fitted to
the observed points by an ICP that may only turn it about the normal and
slide it along the table. The upright pose is kept unless the free one
explains clearly more of the observed points (``margin``), counting as
unexplained any part of a completion that sinks into the table. A bottle
lying on its side keeps the free pose, since the upright one explains
little of it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from scarp.inference.completer import Completion, explained_fraction


def least_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation (3, 3) of least angle taking unit vector ``a`` (3,) to unit vector ``b`` (3,)."""
    axis, cos = np.cross(a, b), float(a @ b)
    if cos < -1 + 1e-9:
        # Opposite vectors: a half turn about any axis normal to a.
        normal = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        normal /= np.linalg.norm(normal)
        return 2 * np.outer(normal, normal) - np.eye(3)
    cross = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + cross + cross @ cross / (1 + cos)


def _turn_about(normal: np.ndarray, angle: float) -> np.ndarray:
    cross = np.array([[0, -normal[2], normal[1]], [normal[2], 0, -normal[0]], [-normal[1], normal[0], 0]])
    return np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * cross @ cross


def upright(completion: Completion, plane: np.ndarray, observed: np.ndarray, *, iterations: int = 15) -> Completion:
    """The completion turned upright on ``plane`` (4,) and fitted to ``observed`` (N, 3) points by an
    ICP that turns it about the normal only and moves it freely.

    Returns:
        a :class:`Completion` with its points, rotation and translation moved (canonical,
        scale and category unchanged) and its score recomputed.
    """
    from scipy.spatial import cKDTree

    normal = plane[:3]
    points = completion.points
    centre = points.mean(axis=0)
    up = completion.rotation[:, 2]
    # A can upside down is a can upright: turn to the nearer of the two directions of the normal.
    turn = least_rotation(up, normal if up @ normal >= 0 else -normal)
    motion, shift = turn, centre - centre @ turn.T
    moved = points @ motion.T + shift
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    basis = np.stack([u, np.cross(normal, u)])
    for _ in range(iterations):
        tree = cKDTree(moved)
        distance, index = tree.query(observed, k=1)
        near = distance <= 3 * np.median(distance) + 1e-12
        source, target = moved[index[near]] @ basis.T, observed[near] @ basis.T
        a, b = source - source.mean(axis=0), target - target.mean(axis=0)
        angle = float(np.arctan2((a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum(), (a * b).sum()))
        step = _turn_about(normal, angle)
        pivot = moved[index[near]].mean(axis=0)
        offset = observed[near].mean(axis=0) - pivot
        # x -> step (x - pivot) + pivot + offset, composed onto the motion so far.
        motion, shift = step @ motion, (shift - pivot) @ step.T + pivot + offset
        moved = points @ motion.T + shift
        if abs(angle) < 1e-6 and np.linalg.norm(offset) < 1e-9 * max(1.0, np.abs(centre).max()):
            break
    return replace(completion, points=moved, rotation=motion @ completion.rotation,
                   translation=completion.translation @ motion.T + shift, score=explained_fraction(observed, moved))


def support_quality(completion: Completion, plane: np.ndarray, observed: np.ndarray) -> float:
    """The share of ``observed`` (N, 3) explained, less the share of the completion that lies more
    than a twentieth of the object's radius under ``plane`` (4,)."""
    sunk = float(np.mean(completion.points @ plane[:3] + plane[3] < -0.05 * completion.scale))
    return explained_fraction(observed, completion.points) - sunk


def with_gravity(completion: Completion, plane: np.ndarray, observed: np.ndarray, *, snap_deg: float = 35.0,
                 margin: float = 0.02) -> tuple[Completion, bool]:
    """The upright completion (:func:`upright`) or the free one, as the module docstring says, for
    ``observed`` (N, 3) points; and whether the upright one was kept."""
    standing = upright(completion, plane, observed)
    tilt = np.degrees(np.arccos(min(1.0, abs(float(completion.rotation[:, 2] @ plane[:3])))))
    if tilt <= snap_deg or (support_quality(standing, plane, observed)
                            >= support_quality(completion, plane, observed) - margin):
        return standing, True
    return completion, False
