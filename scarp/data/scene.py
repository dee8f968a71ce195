"""Generated tabletop scenes: two to five generated objects on a table, seen by one depth camera.

Each object is a shape of the test split (its shape seed falls in ``test``,
so no scene object was trained on; ``split`` picks another for training data) at a real size in metres, standing
upright at a random yaw, or, for a bottle or a can with probability
``lying``, lying on its side. Footprints do not overlap; the gap between
neighbours is drawn in ``gap``, so some nearly touch. One pinhole camera
looks at the middle of the objects from above the table; rays are cast
against every mesh at once (open3d's RaycastingScene), so objects occlude
each other and the table. The points come back in the camera's frame
(x right, y down, z forward), as a depth camera gives them, so the table
is not at z = 0: a segmentation has to find it.

Objects can also come from a folder of meshes (:func:`load_library`), e.g.
``../shared/real_objects``. Truth per object: category, pose ``(R, t, s)`` in the camera frame, and
``n_full`` points of its full surface there; per point, the label of what the
ray hit (-1 the table, k the object).
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from scarp.errors import ScarpError

SCENE_CATEGORIES = ("bowl", "bottle", "can", "mug", "basket")
SIZES = {"bowl": (0.07, 0.09), "bottle": (0.09, 0.13), "can": (0.055, 0.075), "mug": (0.05, 0.065),
         "basket": (0.10, 0.13)}
"""Range of each category's scale s (max radius about the centroid), metres, about the typical sizes of
:data:`scarp.grasp.evaluate.OBJECT_RADIUS`."""


@dataclass(frozen=True)
class SceneConfig:
    """How scenes are drawn.

    Attributes:
        objects: (fewest, most) objects per scene.
        categories: categories to draw from.
        lying: probability that a bottle or a can lies on its side.
        gap: (low, high) of the gap between neighbouring footprints, metres.
        table: (length, width, thickness) of the table top, metres.
        width, height, fov_deg: the camera's image size in pixels and its horizontal field of view.
        distance: (near, far) distance of the camera from the middle of the objects, metres.
        elevation_deg: (low, high) angle of the camera above the table.
        range_noise: standard deviation of the range noise, relative to the range.
        dropout: fraction of pixels dropped at random.
        n_full: truth points per object.
        split: the split of the generated shapes drawn (``test``; ``train`` for training data).
        families: the generators' recipe (:func:`~scarp.data.shapes.make_shape`): ``base``, or
            ``wide`` / ``wide2`` / ``wide3`` to draw a share of the objects from the extra families
            (deep bowls, ramekins, flat bottles, tins, tall cans...).
    """

    objects: tuple[int, int] = (2, 5)
    categories: tuple[str, ...] = SCENE_CATEGORIES
    lying: float = 0.2
    gap: tuple[float, float] = (0.005, 0.05)
    table: tuple[float, float, float] = (1.2, 0.8, 0.03)
    width: int = 320
    height: int = 240
    fov_deg: float = 60.0
    distance: tuple[float, float] = (0.6, 0.9)
    elevation_deg: tuple[float, float] = (35.0, 65.0)
    range_noise: float = 0.002
    dropout: float = 0.05
    n_full: int = 2048
    split: str = "test"
    families: str = "base"

    def check(self) -> "SceneConfig":
        """Raise ScarpError for a parameter outside its range; return self."""
        if not 1 <= self.objects[0] <= self.objects[1]:
            raise ScarpError(f"objects per scene must satisfy 1 <= fewest <= most, not {self.objects}")
        if not self.categories or any(c not in SIZES for c in self.categories):
            raise ScarpError(f"scene categories must be among {', '.join(SIZES)}, not {', '.join(self.categories)}")
        from scarp.data.records import SPLITS
        from scarp.data.shapes import check_families

        if self.split not in SPLITS:
            raise ScarpError(f"split must be one of {', '.join(SPLITS)}, not {self.split!r}")
        check_families(self.families)
        if not 0 <= self.lying <= 1 or not 0 <= self.gap[0] <= self.gap[1]:
            raise ScarpError("lying must lie in [0, 1] and the gap range be ordered and non-negative")
        if self.width < 8 or self.height < 8 or not 1 <= self.fov_deg < 180:
            raise ScarpError("the image needs at least 8x8 pixels and a field of view in [1, 180)")
        if not 0 < self.distance[0] <= self.distance[1] or self.range_noise < 0 or not 0 <= self.dropout < 1:
            raise ScarpError("camera distance must be positive and ordered, noise >= 0 and dropout in [0, 1)")
        return self


@dataclass(frozen=True)
class GeneratedScene:
    """One generated scene, in the camera's frame (metres).

    Attributes:
        points: (N, 3) float32 what the camera saw.
        labels: (N,) int, -1 for the table, k for object k.
        plane: (4,) ``(n, d)`` of the table top, ``n`` up.
        objects: per object: ``category``, ``source``, ``rotation`` (3, 3), ``translation`` (3,),
            ``scale``, ``lying`` and ``full`` (n_full, 3) points of its whole surface.
    """

    points: np.ndarray
    labels: np.ndarray
    plane: np.ndarray
    objects: list[dict] = field(default_factory=list)


def _shape_seeds(seed: int, split: str):
    from scarp.data.synth import shape_seed, split_of

    index = 0
    while True:
        candidate = shape_seed(seed, index)
        index += 1
        if split_of(candidate) == split:
            yield candidate


def _place(rng: np.random.Generator, radii: list[float], config: SceneConfig) -> list[np.ndarray]:
    """Centres (2,) on the table of footprints of these radii, apart by a drawn gap, or a ScarpError."""
    reach = 0.3 * np.array(config.table[:2])
    for _ in range(50):
        centres: list[np.ndarray] = []
        for radius in radii:
            for _ in range(200):
                spot = rng.uniform(-reach, reach)
                gap = rng.uniform(*config.gap)
                if all(np.linalg.norm(spot - c) >= radius + r + gap for c, r in zip(centres, radii)):
                    centres.append(spot)
                    break
            else:
                break
        if len(centres) == len(radii):
            return centres
    raise ScarpError("could not place the scene's objects apart on the table; ask for fewer")


def load_library(folder: str | os.PathLike, *, categories: Sequence[str] = SCENE_CATEGORIES,
                 y_up: Sequence[str] = ()) -> dict[str, list[tuple[np.ndarray, np.ndarray, str]]]:
    """Meshes of ``folder/<category>/`` for the scene categories it has, normalised to the canonical
    convention (:func:`~scarp.data.synth.normalise_mesh`; y-up where the file name matches a glob
    of ``y_up``): ``{category: [(vertices (V, 3), faces (F, 3), file name), ...]}``."""
    from fnmatch import fnmatch

    from scarp.data.synth import normalise_mesh
    from scarp.io import read_mesh

    library = {}
    for name in categories:
        files = sorted(p for p in (Path(folder) / name).glob("*")
                       if p.suffix.lower() in (".obj", ".stl", ".off", ".glb", ".ply"))
        meshes = []
        for path in files:
            vertices, faces = read_mesh(path)
            up = "y" if any(fnmatch(path.name, pattern) for pattern in y_up) else "z"
            meshes.append((normalise_mesh(vertices, faces, up=up), faces, path.name))
        if meshes:
            library[name] = meshes
    if not library:
        raise ScarpError(f"{folder}: has no meshes under any of {', '.join(f'{c}/' for c in categories)}")
    return library


def make_scene(seed: int, config: SceneConfig = SceneConfig(),
               library: dict[str, list[tuple[np.ndarray, np.ndarray, str]]] | None = None) -> GeneratedScene:
    """Draw scene number ``seed``; equal seeds give equal scenes.

    Args:
        seed: the scene's seed.
        config: a :class:`SceneConfig`.
        library: meshes to draw the objects from instead of generated shapes (:func:`load_library`);
            only its categories among ``config.categories`` take part.

    Raises:
        ScarpError: the objects do not fit on the table apart.
    """
    import trimesh

    from scarp.data.shapes import make_shape
    from scarp.data.shapes.build import rotation_x, rotation_z
    from scarp.io.mesh import sample_mesh
    from scarp.open3d_import import import_open3d

    o3d = import_open3d()
    config.check()
    rng = np.random.default_rng(np.random.SeedSequence([seed, 5]))
    seeds = _shape_seeds(seed, config.split)
    count = int(rng.integers(config.objects[0], config.objects[1] + 1))
    names = [c for c in config.categories if library is None or c in library]
    if not names:
        raise ScarpError("the mesh library has none of the scene categories")
    drawn = []
    for _ in range(count):
        name = str(rng.choice(names))
        if library is None:
            generated = make_shape(name, next(seeds), families=config.families)
            shape = (generated.vertices, generated.faces, generated.seed)
        else:
            shape = library[name][int(rng.integers(len(library[name])))]
        scale = float(rng.uniform(*SIZES[name]))
        lying = name in ("bottle", "can") and rng.random() < config.lying
        rotation = rotation_z(rng.uniform(0, 2 * np.pi)) @ (rotation_x(np.pi / 2) if lying else np.eye(3))
        world = scale * shape[0] @ rotation.T
        footprint = float(np.linalg.norm(world[:, :2] - world[:, :2].mean(axis=0), axis=1).max())
        drawn.append(dict(shape=shape, name=name, scale=scale, lying=lying, rotation=rotation, world=world,
                          footprint=footprint))
    centres = _place(rng, [d["footprint"] for d in drawn], config)
    raycast = o3d.t.geometry.RaycastingScene()
    length, width, thickness = config.table
    table = trimesh.creation.box(extents=(length, width, thickness))
    raycast.add_triangles(o3d.core.Tensor(np.asarray(table.vertices - [0, 0, thickness / 2], np.float32)),
                          o3d.core.Tensor(np.asarray(table.faces, np.uint32)))
    objects = []
    for item, centre in zip(drawn, centres):
        world = item["world"]
        # Stand on the table top (z = 0), footprint centred on its spot.
        shift = np.array([*(centre - world[:, :2].mean(axis=0)), -world[:, 2].min()])
        vertices, faces, source = item["shape"]
        raycast.add_triangles(o3d.core.Tensor((world + shift).astype(np.float32)),
                              o3d.core.Tensor(faces.astype(np.uint32)))
        full = sample_mesh(vertices, faces, config.n_full, seed=int(rng.integers(2 ** 32)))
        objects.append(dict(category=item["name"], source=str(source), rotation=item["rotation"],
                            translation=shift, scale=item["scale"], lying=item["lying"],
                            full=item["scale"] * full @ item["rotation"].T + shift))
    middle = np.mean([o["translation"] for o in objects], axis=0) + [0, 0, 0.05]
    elevation = np.radians(rng.uniform(*config.elevation_deg))
    azimuth = rng.uniform(0, 2 * np.pi)
    eye = middle + rng.uniform(*config.distance) * np.array(
        [np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
    rays = o3d.t.geometry.RaycastingScene.create_rays_pinhole(
        fov_deg=config.fov_deg, center=o3d.core.Tensor(middle.astype(np.float32)),
        eye=o3d.core.Tensor(eye.astype(np.float32)), up=o3d.core.Tensor(np.array([0, 0, 1], np.float32)),
        width_px=config.width, height_px=config.height)
    rays = rays.numpy().reshape(-1, 6).astype(np.float64)
    cast = raycast.cast_rays(o3d.core.Tensor(rays.astype(np.float32)))
    t_hit, geometry = cast["t_hit"].numpy().astype(np.float64), cast["geometry_ids"].numpy().astype(np.int64)
    keep = np.isfinite(t_hit) & (rng.random(len(t_hit)) >= config.dropout)
    t_hit = t_hit[keep] * (1 + config.range_noise * rng.normal(size=int(keep.sum())))
    points = rays[keep, :3] + rays[keep, 3:] * t_hit[:, None]
    labels = geometry[keep] - 1
    # The camera's frame: z forward to the middle, x right, y down.
    forward = (middle - eye) / np.linalg.norm(middle - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    camera = np.stack([right, np.cross(forward, right), forward])
    to_camera = lambda x: (x - eye) @ camera.T  # noqa: E731
    for o in objects:
        o.update(rotation=camera @ o["rotation"], translation=to_camera(o["translation"]),
                 full=to_camera(o["full"]).astype(np.float32))
    up = camera @ np.array([0.0, 0.0, 1.0])
    plane = np.append(up, -to_camera(np.zeros(3)) @ up)
    return GeneratedScene(to_camera(points).astype(np.float32), labels, plane, objects)


def write_scenes(*, out: str | os.PathLike, n: int, seed: int = 0, config: SceneConfig = SceneConfig(),
                 library: dict | None = None, overwrite: bool = False,
                 progress: Callable[[int], None] | None = None) -> Path:
    """Write ``n`` scenes to ``out``: ``scene_NNNN.ply`` (the points) and ``scene_NNNN.npz``
    (``points``, ``labels``, ``plane``, and per object ``categories``, ``rotation``, ``translation``,
    ``scale``, ``lying``, ``full``, ``source``: the shape seed or the mesh's file name), plus
    ``meta.json`` with the config and seed.

    Scene k is :func:`make_scene` of seed ``[seed, k]`` (with ``library``), so any subset can be redrawn alone.
    """
    from scarp.io import write_points
    from scarp.io.atomic import atomic_write

    if n < 1:
        raise ScarpError(f"--n must be at least 1, not {n}")
    config.check()
    folder = Path(out)
    if folder.exists() and any(folder.iterdir()) and not overwrite:
        raise ScarpError(f"{out}: is not empty; pass --overwrite to write into it")
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(n):
        scene = make_scene(int(np.random.SeedSequence([seed, k]).generate_state(1)[0]), config, library)
        truth = dict(points=scene.points, labels=scene.labels, plane=scene.plane,
                     categories=np.array([o["category"] for o in scene.objects]),
                     **{key: np.stack([np.asarray(o[key]) for o in scene.objects])
                        for key in ("rotation", "translation", "scale", "lying", "full", "source")})
        atomic_write(folder / f"scene_{k:04d}.npz", lambda stream: np.savez_compressed(stream, **truth))
        write_points(folder / f"scene_{k:04d}.ply", scene.points)
        if progress:
            progress(1)
    meta = dict(kind="scenes", n=n, seed=seed, config=asdict(config),
                library={name: [m[2] for m in meshes] for name, meshes in library.items()} if library else None)
    (folder / "meta.json").write_text(json.dumps(meta, indent=2))
    return folder


def load_scene(path: str | os.PathLike) -> GeneratedScene:
    """A scene written by :func:`write_scenes`, from its ``.npz``."""
    with np.load(path) as data:
        objects = [dict(category=str(data["categories"][k]), source=str(data["source"][k]),
                        rotation=data["rotation"][k], translation=data["translation"][k],
                        scale=float(data["scale"][k]), lying=bool(data["lying"][k]), full=data["full"][k])
                   for k in range(len(data["categories"]))]
        return GeneratedScene(data["points"], data["labels"], data["plane"], objects)
