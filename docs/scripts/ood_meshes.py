"""Six meshes of objects of none of the nine categories, for the confidence figures of docs/results.md.

    python docs/scripts/ood_meshes.py OUT        # writes OUT/other/<name>.ply

A banana (a bent capsule), a drill (boxes and a chuck), scissors (two blades and two rings), a
torus, a lumpy stone and a hammer; made with trimesh's primitives. Their views come from
../shared/eval/make_views.py, as the real objects' do.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def meshes() -> dict:
    import trimesh
    from trimesh.creation import box, capsule, cylinder, icosphere, torus
    from trimesh.transformations import rotation_matrix, translation_matrix

    bent = capsule(height=3.0, radius=0.35, count=[24, 24])
    x, y, z = bent.vertices.T
    angle = z / 3.0 * 1.2
    banana = trimesh.Trimesh(np.c_[(2.5 + x) * np.cos(angle) - 2.5, y, (2.5 + x) * np.sin(angle)], bent.faces)
    drill = trimesh.util.concatenate([
        box(extents=(2.0, 0.6, 0.7)), box(extents=(0.5, 0.5, 1.6), transform=translation_matrix([-0.4, 0, -1.0])),
        cylinder(radius=0.15, height=0.8,
                 transform=rotation_matrix(np.pi / 2, [0, 1, 0]) @ translation_matrix([0, 0, 1.3])),
        box(extents=(0.9, 0.7, 0.5), transform=translation_matrix([-0.4, 0, -1.9]))])
    blades = [box(extents=(2.2, 0.25, 0.05), transform=rotation_matrix(a, [0, 0, 1]) @ translation_matrix([1.1, 0, 0]))
              for a in (0.12, -0.12)]
    rings = [torus(major_radius=0.4, minor_radius=0.08, transform=translation_matrix([-0.5, y, 0]))
             for y in (0.45, -0.45)]
    stone = icosphere(subdivisions=3)
    bumps = 1 + 0.25 * np.random.default_rng(0).normal(size=(len(stone.vertices), 1))
    stone.vertices = stone.vertices * bumps.clip(0.6, 1.5) * [1.4, 1.0, 0.7]
    hammer = trimesh.util.concatenate([cylinder(radius=0.1, height=3.0),
                                       box(extents=(1.2, 0.35, 0.35), transform=translation_matrix([0, 0, 1.5]))])
    return dict(banana=banana, drill=drill, scissors=trimesh.util.concatenate(blades + rings),
                torus=torus(major_radius=1.0, minor_radius=0.3), stone=stone, hammer=hammer)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out")
    args = parser.parse_args()
    folder = Path(args.out) / "other"
    folder.mkdir(parents=True, exist_ok=True)
    for name, mesh in meshes().items():
        mesh.export(folder / f"{name}.ply")


if __name__ == "__main__":
    main()
