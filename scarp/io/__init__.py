"""Reading and writing point clouds and meshes.

>>> from scarp.io import read_points, write_points
>>> cloud = read_points("scan.pcd")                # doctest: +SKIP
>>> write_points("scan.ply", cloud, encoding="ascii")  # doctest: +SKIP
"""

from scarp.io.cloud import PointCloud, check_points
from scarp.io.formats import DEFAULT_MESH_SAMPLES, FORMATS, format_of, read_bytes, read_mesh, read_points, write_points

__all__ = ["DEFAULT_MESH_SAMPLES", "FORMATS", "PointCloud", "check_points", "format_of", "read_bytes", "read_mesh", "read_points",
           "write_points"]
