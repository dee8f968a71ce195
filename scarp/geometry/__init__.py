"""Rigid and similarity transforms of point clouds.

Convention, followed everywhere in scarp: points are **row vectors**. A pose
``(R, t, s)`` maps canonical points ``q`` to observed points ``x`` by::

    x = s * q @ R.T + t

with ``R`` a proper rotation (``det R = +1``), ``t`` a translation in the
input's units and ``s`` the max radius of the full shape about its centroid.
The 4x4 matrix of the pose is ``[[s R, t], [0, 1]]``, acting on column
vectors ``[q, 1]``.
"""

from scarp.geometry.cleaning import Cleaned, clean_cloud
from scarp.geometry.registration import align_to_observed, icp
from scarp.geometry.transforms import (
    apply_pose,
    invert_pose,
    pose_matrix,
    random_rotation,
)

__all__ = ["Cleaned", "clean_cloud", "align_to_observed", "icp", "apply_pose", "invert_pose", "pose_matrix", "random_rotation"]
