"""Pictures of point clouds, drawn headless (matplotlib's Agg backend, imported lazily)."""

from scarp.viz.render import PALETTE, render_panels

__all__ = ["PALETTE", "render_panels"]
