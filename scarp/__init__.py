"""scarp: shape completion and pose of point clouds seen in arbitrary poses.

Heavy dependencies (torch, open3d, trimesh) are imported only by the
functions that need them, so importing :mod:`scarp` stays cheap.
"""

from scarp._version import __version__
from scarp.errors import ScarpError

__all__ = ["ScarpError", "__version__"]
