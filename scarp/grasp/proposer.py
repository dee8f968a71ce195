"""Antipodal grasp proposals for a parallel-jaw gripper, from a point cloud alone.

1. Normals from the principal axes of each point's neighbourhood, taken
   as lines (a thin wall's two sides share one estimate, so no outward
   sign can be trusted).
2. Contact pairs: from a random sample of points, closing lines run along
   the normal both ways; the second contact is the nearest point near that
   line, within the gripper's opening, whose normal line lies within the
   friction cone of it.
3. Gripper frames: the closing axis through the pair's midpoint,
   ``approaches`` approach directions about it, and the pair at three
   depths between the fingertips and the palm (:data:`DEPTHS`).
4. Scores: antipodality (the two cone cosines), clearance of the finger and
   palm boxes from the cloud's own points (a grasp whose boxes hold any of
   them is dropped; the box grown by up to 1 cm scores higher) and the approach direction (from outside towards the
   object's centre, or from above where ``up`` is given).

The hand approaches fully open and closes on the contacts, so its boxes
are those of the open hand (``Grasps.opening`` is the gripper's
``max_opening``). Fingers placed just beyond the contacts would leave no
room for a surface that is a few millimetres off, which a completed one is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scarp.errors import ScarpError
from scarp.grasp.checks import gripper_gap, to_gripper
from scarp.grasp.gripper import PANDA, Gripper


MARGINS = (0.0, 0.0025, 0.005, 0.01)
"""Clearances tested: the finger and palm boxes grown by each of these (metres)."""

DEPTHS = (0.15, 0.5, 0.85)
"""Where the contacts sit between the fingertips (0) and the palm (1), as shares of the finger length."""


@dataclass(frozen=True)
class Grasps:
    """Grasps, best first.

    Attributes:
        rotation: (G, 3, 3) gripper orientations, columns the closing, finger-width and approach axes.
        translation: (G, 3) fingertip centres.
        opening: (G,) finger openings while approaching, metres (the hand is open).
        score: (G,) in [0, 1].
        contacts: (G, 2, 3) the two contact points.
    """

    rotation: np.ndarray
    translation: np.ndarray
    opening: np.ndarray
    score: np.ndarray
    contacts: np.ndarray

    def __len__(self) -> int:
        return len(self.score)

    @property
    def width(self) -> np.ndarray:
        """(G,) distance between the two contacts, metres: what the fingers close to."""
        return np.linalg.norm(self.contacts[:, 1] - self.contacts[:, 0], axis=1)

    def matrices(self) -> np.ndarray:
        """(G, 4, 4) poses ``[[R, t], [0, 1]]``."""
        out = np.tile(np.eye(4), (len(self), 1, 1))
        out[:, :3, :3], out[:, :3, 3] = self.rotation, self.translation
        return out

    def to_records(self) -> list[dict]:
        """One JSON-ready dict per grasp: ``matrix``, ``opening``, ``width``, ``score``, ``contacts``."""
        return [dict(matrix=m.tolist(), opening=float(o), width=float(w), score=float(s), contacts=c.tolist())
                for m, o, w, s, c in zip(self.matrices(), self.opening, self.width, self.score, self.contacts)]


def estimate_normals(points: np.ndarray, neighbours: int = 16) -> np.ndarray:
    """Unit normal lines (N, 3), sign arbitrary: the least principal axis of each point's neighbourhood.

    Args:
        points: (N, 3).
    """
    from scipy.spatial import cKDTree

    k = min(neighbours, len(points))
    _, index = cKDTree(points).query(points, k=k)
    local = points[index] - points[index].mean(axis=1, keepdims=True)
    return np.linalg.eigh(np.einsum("nki,nkj->nij", local, local))[1][:, :, 0]


def propose_grasps(points: np.ndarray, *, count: int = 30, gripper: Gripper = PANDA, up: np.ndarray | None = None,
                   samples: int = 384, pairs_kept: int = 192, approaches: int = 8, friction_deg: float = 25.0,
                   seed: int = 0, chunk: int = 64) -> Grasps:
    """The ``count`` best grasps on a cloud.

    Args:
        points: (N, 3) cloud in metres, N >= 16.
        count: grasps returned at most.
        gripper: the gripper's geometry.
        up: (3,) the up direction of the scene, if known; approaches from above then score higher.
        samples: first contacts drawn.
        pairs_kept: the most antipodal contact pairs that get gripper frames.
        approaches: approach directions tried about each closing axis.
        friction_deg: half-angle of the friction cone at each contact.
        seed: seed of the contact sample.
        chunk: grasps checked for clearance at a time.

    Returns:
        :class:`Grasps`, possibly fewer than ``count`` (none when nothing fits).
    """
    from scipy.spatial import cKDTree

    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 16:
        raise ScarpError(f"grasps need an (N, 3) cloud with N >= 16, got shape {points.shape}")
    if not np.isfinite(points).all():
        raise ScarpError("the cloud has NaN or Inf coordinates")
    if count < 1:
        raise ScarpError(f"--count must be positive, not {count}")
    rng = np.random.default_rng(seed)
    normals = estimate_normals(points)
    tree = cKDTree(points)
    spacing = float(np.median(tree.query(points, k=2)[0][:, 1]))
    cone = np.cos(np.radians(friction_deg))
    first = rng.choice(len(points), min(samples, len(points)), replace=False)
    pairs, quality = [], []
    for i in first:
        offset = points - points[i]
        squared = np.einsum("ij,ij->i", offset, offset)
        for closing in (-normals[i], normals[i]):
            along = offset @ closing
            across = np.sqrt(np.maximum(squared - along ** 2, 0.0))
            # Normals are unoriented here: a thin wall's two sides share their estimated normal.
            facing = np.abs(normals @ closing)
            ok = (along > 0.5 * spacing) & (along < gripper.max_opening) & (across < 2 * spacing) & (facing > cone)
            if ok.any():
                j = int(np.flatnonzero(ok)[np.argmin(along[ok])])
                pairs.append((i, j))
                quality.append(float(facing[j]))
    if not pairs:
        return _empty()
    pairs, quality = np.array(pairs), np.array(quality)
    best = np.argsort(-quality)[:pairs_kept]
    pairs, quality = pairs[best], quality[best]
    a, b = points[pairs[:, 0]], points[pairs[:, 1]]
    x = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
    helper = np.where(np.abs(x[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(x, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(x, e1)
    angle = np.arange(approaches) * 2 * np.pi / approaches
    z = np.cos(angle)[None, :, None] * e1[:, None] + np.sin(angle)[None, :, None] * e2[:, None]  # (P, A, 3)
    x = np.broadcast_to(x[:, None], z.shape)
    frames = np.stack([x, np.cross(z, x), z], axis=-1).reshape(-1, 3, 3)
    middle = np.repeat((a + b) / 2, approaches, axis=0)
    shifts = gripper.finger_length * np.array(DEPTHS)
    rotation = np.repeat(frames, len(DEPTHS), axis=0)
    translation = (middle[:, None] + shifts[None, :, None] * frames[:, None, :, 2]).reshape(-1, 3)
    antipodal = np.repeat(quality, approaches * len(DEPTHS))
    contacts = np.repeat(np.stack([a, b], axis=1), approaches * len(DEPTHS), axis=0)
    approach = rotation[:, :, 2]
    if up is not None:
        towards = -np.asarray(up, dtype=np.float64) / np.linalg.norm(up)
        aim = approach @ towards
    else:
        inward = points.mean(axis=0) - translation
        aim = np.einsum("gi,gi->g", approach, inward) / np.linalg.norm(inward, axis=1).clip(1e-12)
    # Clearance only lowers a score, so grasps are checked best bound first, until no unchecked one
    # could enter the top ``count``: the same grasps as checking all of them, at a fraction of the cost.
    bound = antipodal * (0.5 + 0.5 * aim)
    ranked = np.argsort(-bound, kind="stable")
    score = np.full(len(bound), -1.0)
    for start in range(0, len(ranked), chunk):
        index = ranked[start:start + chunk]
        clearance = _clearance(points, rotation[index], translation[index], gripper)
        score[index] = np.where(clearance > 0, bound[index] * clearance, -1.0)
        checked = np.sort(score[ranked[:start + chunk]])[::-1]
        rest = bound[ranked[start + chunk]] if start + chunk < len(ranked) else -np.inf
        if len(checked) >= count and checked[count - 1] >= rest:
            break
    free = score >= 0
    if not free.any():
        return _empty()
    order = np.argsort(-score, kind="stable")[: min(count, int(free.sum()))]
    return Grasps(rotation[order], translation[order], np.full(len(order), gripper.max_opening),
                  np.clip(score[order], 0, 1), contacts[order])


def _clearance(points, rotation, translation, gripper: Gripper) -> np.ndarray:
    """(G,): for grasps, rotations (G, 3, 3) and translations (G, 3), the share of :data:`MARGINS` by
    which the open hand's finger and palm boxes can grow and still hold none of the cloud's points
    (N, 3) (0: the hand hits the cloud)."""
    local = to_gripper(points, rotation, translation)
    gap = gripper_gap(local, np.full(len(local), gripper.max_opening), gripper)
    return np.mean([gap > margin for margin in MARGINS], axis=0) * (gap > 0)


def _empty() -> Grasps:
    return Grasps(np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros((0, 2, 3)))
