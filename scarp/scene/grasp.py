"""Grasps in a tabletop scene: proposed on each object's completion, kept only where the gripper
clears the table and every other object.

A grasp is dropped when a finger or the palm reaches below the table's plane,
or holds a point of the scene that is not the object's own (the table's and the
other objects' observed points) or a point of another object's completion.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from scarp.grasp.gripper import PANDA, Gripper


def below_table(rotation: np.ndarray, translation: np.ndarray, opening: np.ndarray, plane: np.ndarray, *,
                gripper: Gripper = PANDA) -> np.ndarray:
    """Which grasps (G,) put a corner of a finger or of the palm under ``plane`` (4,), all in metres.

    Args:
        rotation: (G, 3, 3), translation: (G, 3), opening: (G,).
    """
    boxes = gripper.boxes(np.asarray(opening, dtype=np.float64))
    below = np.zeros(len(rotation), dtype=bool)
    for part in ("left", "right", "palm"):
        low, high = boxes[part]
        for pick in np.ndindex(2, 2, 2):
            corner = np.where(np.array(pick, dtype=bool), high, low)
            world = np.einsum("gij,gj->gi", rotation, corner) + translation
            below |= world @ plane[:3] + plane[3] < 0
    return below


def scene_grasps(points: np.ndarray, result, *, metres_per_unit: float = 1.0, count: int = 30,
                 gripper: Gripper = PANDA, seed: int = 0) -> list[dict]:
    """Grasps for every object of a completed scene, each dropped where it hits the table or
    another object (module docstring).

    Args:
        points: (N, 3) the scene, in its units.
        result: its :class:`~scarp.scene.complete.SceneResult`.
        metres_per_unit: the length of a unit, since the gripper is metric.
        count: grasps proposed per object, before the drops.

    Returns:
        per object: ``id``, ``category``, ``grasps`` (a :class:`~scarp.grasp.proposer.Grasps`, in
        metres, the survivors) and ``dropped`` (how many were dropped).
    """
    from scarp.grasp.checks import gripper_gap, to_gripper
    from scarp.grasp.proposer import propose_grasps

    metres = np.asarray(points, dtype=np.float64) * metres_per_unit
    plane = None
    if result.plane is not None:
        plane = np.append(result.plane[:3], result.plane[3] * metres_per_unit)
    mine = np.zeros(len(points), dtype=int) - 1
    for k, found in enumerate(result.objects):
        mine[found.indices] = k
    out = []
    for k, found in enumerate(result.objects):
        completion = found.completion.points * metres_per_unit
        up = None if plane is None else plane[:3]
        grasps = propose_grasps(completion, count=count, gripper=gripper, up=up, seed=seed)
        if len(grasps):
            others = [metres[mine != k]] + [o.completion.points * metres_per_unit
                                            for j, o in enumerate(result.objects) if j != k]
            obstacles = np.vstack(others)
            # Only what a gripper at this object can reach matters.
            reach = np.linalg.norm(completion - completion.mean(axis=0), axis=1).max() + np.linalg.norm(gripper.palm)
            obstacles = obstacles[np.linalg.norm(obstacles - completion.mean(axis=0), axis=1) <= reach]
            hits = np.zeros(len(grasps), dtype=bool)
            if len(obstacles):
                local = to_gripper(obstacles, grasps.rotation, grasps.translation)
                hits = gripper_gap(local, grasps.opening, gripper) <= 0
            if plane is not None:
                hits |= below_table(grasps.rotation, grasps.translation, grasps.opening, plane, gripper=gripper)
            keep = ~hits
            kept = replace(grasps, rotation=grasps.rotation[keep], translation=grasps.translation[keep],
                           opening=grasps.opening[keep], score=grasps.score[keep], contacts=grasps.contacts[keep])
            dropped = int(hits.sum())
        else:
            kept, dropped = grasps, 0
        out.append(dict(id=k, category=found.completion.category, grasps=kept, dropped=dropped))
    return out
