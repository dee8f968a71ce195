"""Parallel-jaw grasps on point clouds: a CPU proposer and the checks of the paper's grasp error.

Frames follow scarp's row-vector convention. A grasp is a pose ``(R, t)``
that maps points ``g`` of the gripper frame to the cloud's frame by
``x = g @ R.T + t``; its 4x4 matrix is ``[[R, t], [0, 1]]``. In the gripper
frame the fingers close along ±x, the hand approaches along +z, the
fingertips lie in the plane z = 0 and the palm behind them (z < 0).
Lengths are in metres.
"""

from scarp.grasp.checks import grasp_outcomes
from scarp.grasp.gripper import PANDA, Gripper
from scarp.grasp.proposer import Grasps, propose_grasps

__all__ = ["Gripper", "PANDA", "Grasps", "propose_grasps", "grasp_outcomes"]
