"""The parallel-jaw gripper as boxes: two fingers and the palm behind them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Gripper:
    """A parallel-jaw gripper, in metres, in the gripper frame of :mod:`scarp.grasp`.

    Attributes:
        max_opening: largest distance between the inner faces of the fingers.
        finger_length: along z, from the palm to the fingertips.
        finger_width: along y.
        finger_thickness: along x.
        palm: (x, y, z) size of the hand body behind the fingers.
    """

    max_opening: float = 0.08
    finger_length: float = 0.045
    finger_width: float = 0.02
    finger_thickness: float = 0.01
    palm: tuple[float, float, float] = (0.204, 0.063, 0.06)

    def boxes(self, opening: np.ndarray | float) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The ``(low, high)`` corners, each (G, 3) for openings (G,) or (3,) for one, of the two
        fingers, the palm and the closing region between the fingers."""
        half = np.asarray(opening, dtype=np.float64) / 2
        t, w, f = self.finger_thickness, self.finger_width / 2, self.finger_length
        px, py, pz = self.palm

        def corners(*values):
            values = np.broadcast_arrays(half, *values)[1:]
            return np.stack(values[:3], axis=-1), np.stack(values[3:], axis=-1)

        return {
            "left": corners(-half - t, -w, -f, -half, w, 0.0),
            "right": corners(half, -w, -f, half + t, w, 0.0),
            "palm": corners(-px / 2, -py / 2, -f - pz, px / 2, py / 2, -f),
            "closing": corners(-half, -w, -f, half, w, 0.0),
        }


PANDA = Gripper()
"""Franka Emika's Panda hand: an 8 cm stroke; finger and palm sizes approximate the maker's drawing
of the hand (fingers 2 cm wide and 1 cm thick, 4.5 cm from palm to tip; hand body 20.4 x 6.3 x 6 cm)."""


def gripper_outline(matrix: np.ndarray, opening: float, gripper: Gripper = PANDA, *, step: float = 0.002) -> np.ndarray:
    """Points (K, 3) along the gripper's skeleton (two fingers, the bar joining them, the approach
    stem), for drawing a grasp beside a cloud.

    Args:
        matrix: (4, 4) grasp pose, in metres.
        opening: finger opening, metres.
        step: spacing of the points, metres.
    """
    half, f = opening / 2, gripper.finger_length
    corners = [((-half, 0, 0), (-half, 0, -f)), ((half, 0, 0), (half, 0, -f)), ((-half, 0, -f), (half, 0, -f)),
               ((0, 0, -f), (0, 0, -2 * f))]
    segments = []
    for start, end in corners:
        start, end = np.array(start, dtype=np.float64), np.array(end, dtype=np.float64)
        count = max(2, int(np.linalg.norm(end - start) / step) + 1)
        segments.append(start + np.linspace(0, 1, count)[:, None] * (end - start))
    local = np.vstack(segments)
    return local @ matrix[:3, :3].T + matrix[:3, 3]
