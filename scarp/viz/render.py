"""Render point clouds to a PNG: one panel, or a grid of panels, each overlaying clouds."""

from __future__ import annotations

import io
import os
from typing import Sequence

import numpy as np

from scarp.errors import ScarpError
from scarp.io.atomic import atomic_write

PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b")
"""Colours of the first, second, ... cloud of a panel."""


def render_panels(panels: Sequence[Sequence[np.ndarray]], out: str | os.PathLike, *,
                  titles: Sequence[str] | None = None, columns: int | None = None, elevation: float = 20.0,
                  azimuth: float = -60.0, panel_size: float = 3.0, point_size: float = 1.0,
                  up: str = "z") -> None:
    """Draw panels of overlaid point clouds into one PNG, written atomically.

    Args:
        panels: per panel, a list of (N_k, 3) clouds drawn in :data:`PALETTE` order.
        out: PNG path.
        titles: one caption per panel.
        columns: panels per row; by default all in one row.
        elevation, azimuth: camera angles in degrees.
        panel_size: inches per panel (at 100 dpi).
        point_size: marker size in points².
        up: the axis drawn upwards, ``z`` or ``y``.
    """
    if not panels:
        raise ScarpError("nothing to render")
    if up not in ("z", "y"):
        raise ScarpError(f"up must be z or y, not {up!r}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = min(columns or len(panels), len(panels))
    rows = -(-len(panels) // columns)
    figure = plt.figure(figsize=(panel_size * columns, panel_size * rows), dpi=100)
    for k, clouds in enumerate(panels):
        axes = figure.add_subplot(rows, columns, k + 1, projection="3d")
        everything = np.vstack(clouds)
        center = (everything.max(axis=0) + everything.min(axis=0)) / 2
        half = (everything.max(axis=0) - everything.min(axis=0)).max() / 2 or 1.0
        for j, cloud in enumerate(clouds):
            c = cloud - center
            if up == "y":
                c = c[:, [0, 2, 1]] * np.array([1, -1, 1])
            axes.scatter(c[:, 0], c[:, 1], c[:, 2], s=point_size, c=PALETTE[j % len(PALETTE)], depthshade=True,
                         linewidths=0)
        axes.set_xlim(-half, half), axes.set_ylim(-half, half), axes.set_zlim(-half, half)
        axes.set_box_aspect((1, 1, 1))
        axes.view_init(elev=elevation, azim=azimuth)
        axes.set_axis_off()
        if titles:
            axes.set_title(titles[k], fontsize=9)
    figure.subplots_adjust(left=0, right=1, bottom=0, top=1 - 0.1 / rows if titles else 1, wspace=0, hspace=0.1)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    plt.close(figure)
    atomic_write(out, lambda stream: stream.write(buffer.getvalue()))
