"""scarp: shape completion and pose of point clouds seen in arbitrary poses.

Heavy dependencies (torch, open3d, trimesh) are imported only by the
functions that need them, so importing :mod:`scarp` stays cheap; the
installed models run in numpy (:mod:`scarp.model.numpy_runtime`), so
``scarp.Completer`` imports torch only for a run folder's network.
"""

from scarp._version import __version__
from scarp.errors import ScarpError

__all__ = ["Completer", "Completion", "ScarpError", "__version__"]


def __getattr__(name: str):
    if name in ("Completer", "Completion"):
        from scarp import inference

        return getattr(inference, name)
    raise AttributeError(f"module 'scarp' has no attribute {name!r}")
