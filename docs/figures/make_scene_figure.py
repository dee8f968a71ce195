"""docs/figures/scene.png: a generated tabletop scene, the objects scarp found on it, and their
completions over the scene, drawn with the table's normal up.

    python docs/figures/make_scene_figure.py [--seed 4]
"""

from __future__ import annotations

import argparse
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seed", type=int, default=4)
    parser.add_argument("--out", default=str(Path(__file__).parent / "scene.png"))
    args = parser.parse_args()

    import numpy as np

    from scarp.data.scene import SceneConfig, make_scene
    from scarp.scene.complete import complete_scene
    from scarp.scene.files import scene_models
    from scarp.scene.gravity import least_rotation
    from scarp.viz import render_panels

    scene = make_scene(args.seed, SceneConfig(objects=(4, 4)))
    result = complete_scene(scene.points, scene_models(category="auto", weights=None))
    points = scene.points.astype(np.float64)
    # Draw in the table's frame: its normal up, the objects' middle at the origin.
    turn = least_rotation(result.plane[:3], np.array([0.0, 0.0, 1.0]))
    middle = np.vstack([points[o.indices] for o in result.objects]).mean(axis=0)

    def table_frame(x: np.ndarray) -> np.ndarray:
        return (x - middle) @ turn.T

    near = np.linalg.norm(table_frame(points)[:, :2], axis=1) < 0.28
    table = table_frame(points[near])
    found = [table_frame(points[o.indices]) for o in result.objects]
    completed = [table_frame(o.completion.points) for o in result.objects]
    names = ", ".join(o.completion.category for o in result.objects)
    render_panels([[table], found, [table[::4]] + completed], args.out, elevation=35, azimuth=-70,
                  titles=["scene (one depth view)", f"{len(found)} objects found", f"completed: {names}"],
                  panel_size=4.0, point_size=0.6)
    print(f"wrote {args.out}: {names}")


if __name__ == "__main__":
    main()
