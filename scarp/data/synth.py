"""Datasets of partial views: from the procedural generators, or from a folder of meshes.

Everything is deterministic given the seed, whatever the number of workers:
shape ``i`` has seed ``SeedSequence([seed, i])``, its split follows from that
seed alone (so splits share no shape), and view ``v`` of it draws from
``SeedSequence([seed, i, v])``.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import dataclass, field
from fnmatch import fnmatch
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from scarp._version import __version__
from scarp.data.records import SPLITS, write_shard
from scarp.data.deform import deform_coefficients, deform_mesh
from scarp.data.shapes import area_centroid, category, check_families, make_shape
from scarp.data.views import ViewConfig, Viewer
from scarp.errors import ScarpError
from scarp.geometry.transforms import apply_pose
from scarp.io.atomic import atomic_write

SPLIT_FRACTIONS = (0.8, 0.1, 0.1)


@dataclass(frozen=True)
class Recipe:
    """What a dataset is made of; stored in its ``meta.json``.

    Attributes:
        category: category key.
        n: number of samples in all splits together.
        seed: master seed.
        views_per_shape: views drawn of each shape.
        shard_size: samples per shard file.
        view: how each view is drawn.
        stretch: shape augmentation; > 1 scales each view's shape along its
            canonical axes (:func:`stretch_factors`), 1 keeps the shapes as drawn.
        deform: shape augmentation; > 0 bends each view's shape by a smooth
            free-form deformation of that standard deviation (:mod:`scarp.data.deform`).
        families: ``base``, ``wide``, ``wide2`` or ``wide3`` (:func:`scarp.data.shapes.make_shape`).
    """

    category: str
    n: int
    seed: int = 0
    views_per_shape: int = 2
    shard_size: int = 256
    view: ViewConfig = field(default_factory=ViewConfig)
    stretch: float = 1.0
    deform: float = 0.0
    families: str = "base"

    def check(self) -> "Recipe":
        category(self.category)
        if self.n < 1:
            raise ScarpError(f"--n must be a positive number of samples, not {self.n}")
        if self.views_per_shape < 1 or self.shard_size < 1:
            raise ScarpError("views per shape and shard size must be positive")
        if self.seed < 0:
            raise ScarpError(f"--seed must be non-negative, not {self.seed}")
        _check_augment(self.stretch, self.deform)
        check_families(self.families)
        self.view.check()
        return self


def shape_seed(seed: int, index: int) -> int:
    """The seed of shape ``index`` of a dataset with master ``seed``."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1, np.uint32)[0])


def split_of(seed_of_shape: int) -> str:
    """The split a shape belongs to, from its seed alone."""
    u = (seed_of_shape % 10_000) / 10_000
    cumulative = np.cumsum(SPLIT_FRACTIONS)
    return SPLITS[int(np.searchsorted(cumulative, u, side="right"))]


def plan(recipe: Recipe) -> dict[str, list[tuple[int, int]]]:
    """The (shape index, view index) of every sample, by split, in order."""
    items: dict[str, list[tuple[int, int]]] = {split: [] for split in SPLITS}
    for k in range(recipe.n):
        i, v = divmod(k, recipe.views_per_shape)
        items[split_of(shape_seed(recipe.seed, i))].append((i, v))
    return items


def _samples(vertices: np.ndarray, faces: np.ndarray, views: Sequence[int], *, seed: int, index: int,
             config: ViewConfig, name: str, params: str, seed_of_shape: int) -> list[dict]:
    from scarp.io.mesh import sample_mesh

    viewer = Viewer(vertices, faces, config)
    out = []
    for v in views:
        rng = np.random.default_rng(np.random.SeedSequence([seed, index, v]))
        full = sample_mesh(vertices, faces, config.n_full, seed=rng.integers(2 ** 32), name=name)
        cut_source = None
        if config.method == "halfspace":
            cut_source = sample_mesh(vertices, faces, 4 * config.n_partial, seed=rng.integers(2 ** 32), name=name)
        view = viewer.view(rng, cut_source)
        out.append(dict(
            partial=view.partial,
            full=full.astype(np.float32),
            full_observed=apply_pose(full, view.rotation, view.translation, view.scale).astype(np.float32),
            rotation=view.rotation, translation=view.translation, scale=np.float64(view.scale),
            shape_seed=np.int64(seed_of_shape), view_seed=np.int64(v), params=params, category=name,
        ))
    return out


def _stack(samples: list[dict]) -> dict[str, np.ndarray]:
    return {key: np.stack([s[key] for s in samples]) if key not in ("params", "category")
            else np.array([s[key] for s in samples], dtype=str) for key in samples[0]}


def _synth_shard(task: tuple) -> int:
    recipe, split, number, items, folder = task
    samples = []
    by_shape: dict[int, list[int]] = {}
    for i, v in items:
        by_shape.setdefault(i, []).append(v)
    for i, views in by_shape.items():
        seed_i = shape_seed(recipe.seed, i)
        shape = make_shape(recipe.category, seed_i, families=recipe.families)
        for vertices, which, params in _augmented(shape.vertices, shape.faces, views, shape.params,
                                                  stretch=recipe.stretch, deform=recipe.deform,
                                                  symmetry=category(recipe.category).symmetry, seed=recipe.seed,
                                                  index=i):
            samples += _samples(vertices, shape.faces, which, seed=recipe.seed, index=i, config=recipe.view,
                                name=recipe.category, params=json.dumps(params, sort_keys=True), seed_of_shape=seed_i)
    write_shard(Path(folder) / split / f"shard-{number:05d}.npz", _stack(samples))
    return len(samples)


def _prepare(out: str | os.PathLike, overwrite: bool) -> Path:
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise ScarpError(f"{out}: exists and is not a folder")
    if folder.is_dir() and any(folder.iterdir()):
        if not overwrite:
            raise ScarpError(f"{out}: is not empty; pass --overwrite to replace it")
        shutil.rmtree(folder)
    try:
        for split in SPLITS:
            (folder / split).mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ScarpError(f"{out}: cannot create the dataset folder ({error.strerror})") from None
    if not os.access(folder, os.W_OK):
        raise ScarpError(f"{out}: is not writable")
    return folder


def _run(tasks: list[tuple], work: Callable, workers: int, progress: Callable[[int], None] | None,
         ray: str | None = None) -> None:
    if ray:
        from scarp.cluster import start_ray

        cluster = start_ray(ray)
        remote = cluster.remote(work)
        pending = [remote.options(max_retries=3).remote(task) for task in tasks]
        while pending:
            ready, pending = cluster.wait(pending, num_returns=1)
            if progress:
                progress(cluster.get(ready[0]))
        return
    if workers <= 1:
        for task in tasks:
            done = work(task)
            if progress:
                progress(done)
        return
    import multiprocessing

    # spawn: open3d's thread pools do not survive fork.
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        for done in pool.imap_unordered(work, tasks):
            if progress:
                progress(done)


def _write_meta(folder: Path, meta: dict) -> None:
    atomic_write(folder / "meta.json", lambda s: s.write(json.dumps(meta, indent=2, sort_keys=True).encode()))


def synthesize(*, recipe: Recipe, out: str | os.PathLike, workers: int = 1, overwrite: bool = False,
               ray: str | None = None, progress: Callable[[int], None] | None = None) -> dict:
    """Generate a dataset of procedural shapes and their partial views.

    Args:
        recipe: what to generate.
        out: dataset folder (created; must be empty unless ``overwrite``).
        workers: processes.
        ray: generate the shards as Ray tasks instead (``local``, ``auto`` or
            ``ray://host:port``); every node must see ``out``. The bytes are those of the local run.
        progress: called with the number of samples of each finished shard.

    Returns:
        The dataset's ``meta.json`` content.
    """
    recipe.check()
    if workers < 1:
        raise ScarpError(f"--workers must be at least 1, not {workers}")
    folder = _prepare(out, overwrite)
    items = plan(recipe)
    tasks = [(recipe, split, k // recipe.shard_size, split_items[k:k + recipe.shard_size], str(folder))
             for split, split_items in items.items() for k in range(0, len(split_items), recipe.shard_size)]
    _run(tasks, _synth_shard, workers, progress, ray)
    info = category(recipe.category)
    meta = dict(format="scarp-records/1", source="synth", scarp=__version__, category=recipe.category,
                kind=info.kind, symmetry=info.symmetry, counts={s: len(v) for s, v in items.items()},
                recipe=dict(category=recipe.category, n=recipe.n, seed=recipe.seed,
                            views_per_shape=recipe.views_per_shape, shard_size=recipe.shard_size,
                            split_fractions=SPLIT_FRACTIONS, view=recipe.view.to_dict(),
                            **({"stretch": recipe.stretch} if recipe.stretch != 1.0 else {}),
                            **({"deform": recipe.deform} if recipe.deform else {}),
                            **({"families": recipe.families} if recipe.families != "base" else {})))
    _write_meta(folder, meta)
    return meta


UP_AXES = {"z": np.eye(3), "y": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])}


def normalise_mesh(vertices: np.ndarray, faces: np.ndarray, *, up: str = "z") -> np.ndarray:
    """Bring a mesh to the canonical convention: +z up, centroid at 0, unit max radius.

    Args:
        vertices: (V, 3) positions in the mesh's own frame.
        faces: (F, 3) indices.
        up: the mesh's up axis, ``z`` or ``y`` (y-up meshes are turned so +y becomes +z).

    Returns:
        (V, 3) canonical vertices. The front (+x) is taken as it is.
    """
    if up not in UP_AXES:
        raise ScarpError(f"--up must be z or y, not {up!r}")
    vertices = vertices @ UP_AXES[up].T
    vertices = vertices - area_centroid(vertices, faces)
    return vertices / np.linalg.norm(vertices, axis=1).max()


def turn_mesh(vertices: np.ndarray, degrees: float) -> np.ndarray:
    """(V, 3) canonical vertices turned by ``degrees`` about +z (counter-clockwise seen from above),
    e.g. to bring a mesh's front to +x."""
    angle = np.radians(degrees)
    c, s = np.cos(angle), np.sin(angle)
    return vertices @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T


def parse_turns(turns: Sequence[str]) -> list[tuple[str, float]]:
    """``GLOB=DEGREES`` entries as (glob, degrees) pairs."""
    parsed = []
    for entry in turns:
        pattern, _, degrees = entry.rpartition("=")
        try:
            angle = float(degrees)
        except ValueError:
            angle = None
        if not pattern or angle is None:
            raise ScarpError(f"--turn takes GLOB=DEGREES (e.g. 'kenney_*=-90'), not {entry!r}")
        parsed.append((pattern, angle))
    return parsed


def stretch_mesh(vertices: np.ndarray, faces: np.ndarray, factors: Sequence[float]) -> np.ndarray:
    """Scale a canonical mesh along its own axes, then bring it back to centroid 0 and unit max radius.

    Args:
        vertices: (V, 3) canonical vertices.
        faces: (F, 3) indices.
        factors: (3,) scale along x, y and z.

    Returns:
        (V, 3) vertices of the stretched shape, still in the canonical convention.
    """
    vertices = vertices * np.asarray(factors, dtype=np.float64)
    vertices = vertices - area_centroid(vertices, faces)
    return vertices / np.linalg.norm(vertices, axis=1).max()


def stretch_factors(stretch: float, *, seed: int, index: int, view: int) -> list[float]:
    """The (3,) axis scales of view ``view`` of mesh ``index``: each log-uniform in [1/stretch, stretch].

    They draw from a stream of their own, so the poses and views of a dataset
    made without stretching stay the same with it.
    """
    rng = np.random.default_rng(np.random.SeedSequence([seed, index, view, 1]))
    return [round(float(f), 4) for f in np.exp(rng.uniform(-np.log(stretch), np.log(stretch), 3))]


def _augmented(vertices: np.ndarray, faces: np.ndarray, views: Sequence[int], params: dict, *, stretch: float,
               deform: float, symmetry: str, seed: int, index: int) -> list[tuple[np.ndarray, Sequence[int], dict]]:
    """(vertices (V, 3), view indices, params) groups: unaugmented, every view sees the one mesh (one
    ray-casting scene); stretched or deformed, each view its own mesh, its factors in its params."""
    if stretch == 1.0 and not deform:
        return [(vertices, views, params)]
    groups = []
    for v in views:
        extra = {}
        if stretch != 1.0:
            extra["stretch"] = stretch_factors(stretch, seed=seed, index=index, view=v)
        if deform:
            extra["deform"] = deform_coefficients(deform, symmetry, seed=seed, index=index, view=v)
        groups.append((_reshaped(vertices, faces, extra), [v], {**params, **extra}))
    return groups


def _reshaped(vertices: np.ndarray, faces: np.ndarray, info: dict) -> np.ndarray:
    """(V, 3) vertices with a record's stretch and deformation (its ``params``) applied again."""
    if "stretch" in info:
        vertices = stretch_mesh(vertices, faces, info["stretch"])
    if "deform" in info:
        vertices = deform_mesh(vertices, faces, info["deform"])
    return vertices


def _check_augment(stretch: float, deform: float) -> None:
    if not stretch >= 1.0:
        raise ScarpError(f"--stretch must be at least 1 (1: the shapes as they are), not {stretch}")
    if not 0.0 <= deform <= 0.5:
        raise ScarpError(f"--deform must be between 0 (the shapes as they are) and 0.5, not {deform}")


def _mesh_shard(task: tuple) -> int:
    files, root, name, ups, turns, views, seed, config, split, number, folder, first, stretch, deform = task
    from scarp.io import read_mesh

    samples = []
    for offset, (path, up, turn) in enumerate(zip(files, ups, turns)):
        vertices, faces = read_mesh(path)
        vertices = normalise_mesh(vertices, faces, up=up)
        source = {"source": Path(path).relative_to(root).as_posix(), "up": up}
        if turn:
            vertices = turn_mesh(vertices, turn)
            source["turn"] = turn
        for shaped, which, params in _augmented(vertices, faces, range(views), source, stretch=stretch,
                                                deform=deform, symmetry=category(name).symmetry, seed=seed,
                                                index=first + offset):
            samples += _samples(shaped, faces, which, seed=seed, index=first + offset, config=config, name=name,
                                params=json.dumps(params), seed_of_shape=first + offset)
    write_shard(Path(folder) / split / f"shard-{number:05d}.npz", _stack(samples))
    return len(samples)


def record_mesh(meta: dict, shape_seed: int, params: str) -> tuple[np.ndarray, np.ndarray]:
    """The canonical mesh a record was drawn from: vertices (V, 3) float64 and faces (F, 3) int64.

    Args:
        meta: the dataset's ``meta.json``.
        shape_seed: the record's ``shape_seed``.
        params: the record's ``params`` (JSON).
    """
    info = json.loads(params)
    if meta.get("source") != "meshes":
        shape = make_shape(meta["category"], int(shape_seed), families=meta["recipe"].get("families", "base"))
        return _reshaped(shape.vertices, shape.faces, info), shape.faces
    from scarp.io import read_mesh

    path = Path(meta["recipe"]["folder"]) / info["source"]
    if not path.exists():
        raise ScarpError(f"{path}: the mesh of this dataset's records is gone (its path is relative to the "
                         "folder the dataset was made in; run from there)")
    vertices, faces = read_mesh(path)
    vertices = normalise_mesh(vertices, faces, up=info["up"])
    if "turn" in info:
        vertices = turn_mesh(vertices, info["turn"])
    return _reshaped(vertices, faces, info), faces


def from_meshes(*, folder: str | os.PathLike, category_name: str, out: str | os.PathLike, up: str = "z",
                y_up: Sequence[str] = (), turn: Sequence[str] = (), views: int = 4, seed: int = 0, split: str = "test",
                view: ViewConfig | None = None, stretch: float = 1.0, deform: float = 0.0, workers: int = 1,
                overwrite: bool = False,
                progress: Callable[[int], None] | None = None) -> dict:
    """Build records from every mesh under a folder (OBJ, STL, OFF, GLB, PLY with faces).

    Each mesh is normalised (:func:`normalise_mesh`) and seen ``views`` times.
    Its up axis is ``up``, or y where its file name matches a glob pattern of
    ``y_up`` (folders that mix sources mix conventions). Its front is taken
    as +x unless its name matches a ``GLOB=DEGREES`` entry of ``turn``: then
    it is turned that far about +z first (the first match counts). All records go to
    one split (``test`` by default: real objects are for evaluation).
    ``stretch`` > 1 augments the shapes of training data: each view sees the
    mesh scaled along its canonical axes (:func:`stretch_factors`, recorded in
    the record's ``params``); the full points are of the stretched shape.
    ``deform`` > 0 bends it likewise (:mod:`scarp.data.deform`).
    The recipe in ``meta.json`` keeps each file's sha256 and ``list_sha256``,
    that of the list ``sha256sum`` prints for the files in the folder.
    """
    info = category(category_name)
    view = (view or ViewConfig()).check()
    if views < 1:
        raise ScarpError(f"--views must be at least 1, not {views}")
    if split not in SPLITS:
        raise ScarpError(f"--split must be one of {', '.join(SPLITS)}, not {split!r}")
    _check_augment(stretch, deform)
    root = Path(folder)
    if not root.is_dir():
        raise ScarpError(f"{folder}: is not a folder of meshes")
    files = sorted(p for p in root.rglob("*") if p.suffix.lower() in (".obj", ".stl", ".off", ".glb", ".ply"))
    if not files:
        raise ScarpError(f"{folder}: holds no mesh files (.obj .stl .off .glb .ply)")
    ups = ["y" if any(fnmatch(p.name, pattern) for pattern in y_up) else up for p in files]
    turn_rules = parse_turns(turn)
    turns = [next((degrees for pattern, degrees in turn_rules if fnmatch(p.name, pattern)), 0.0) for p in files]
    target = _prepare(out, overwrite)
    per_shard = max(1, 256 // views)
    tasks = [(files[k:k + per_shard], root, category_name, ups[k:k + per_shard], turns[k:k + per_shard], views,
              seed, view, split, k // per_shard, str(target), k, float(stretch), float(deform))
             for k in range(0, len(files), per_shard)]
    _run(tasks, _mesh_shard, workers, progress)
    names = [p.relative_to(root).as_posix() for p in files]
    digests = [hashlib.sha256(p.read_bytes()).hexdigest() for p in files]
    listing = "".join(f"{digest}  {name}\n" for name, digest in zip(names, digests))
    meta = dict(format="scarp-records/1", source="meshes", scarp=__version__, category=category_name,
                kind=info.kind, symmetry=info.symmetry,
                counts={s: (len(files) * views if s == split else 0) for s in SPLITS},
                recipe=dict(folder=str(folder), files=names, up=up, y_up=list(y_up), turn=list(turn), views=views,
                            seed=seed, stretch=float(stretch), deform=float(deform), view=view.to_dict(),
                            sha256=digests,
                            list_sha256=hashlib.sha256(listing.encode()).hexdigest()))
    _write_meta(target, meta)
    return meta
