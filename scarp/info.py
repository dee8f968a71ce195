"""What ``scarp info`` reports: versions, formats and threads, without importing heavy packages."""

from __future__ import annotations

import os
import platform
from importlib import metadata

from scarp._version import __version__

_PACKAGES = ("numpy", "scipy", "plyfile", "pypcd4", "trimesh", "typer", "rich", "torch", "e3nn",
             "safetensors", "open3d")


def system_info() -> dict:
    """Versions of scarp's dependencies (None when missing), formats and thread counts."""
    from scarp.io import FORMATS

    packages = {}
    for name in _PACKAGES:
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = None
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {
        "scarp": __version__,
        "python": platform.python_version(),
        "packages": packages,
        "cpus": os.cpu_count(),
        "threads": usable,
        "formats": {k: {"write": f.write is not None, "description": f.description,
                        "encodings": list(f.encodings)} for k, f in FORMATS.items()},
    }
