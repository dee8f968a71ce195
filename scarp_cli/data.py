"""``scarp data synth``, ``data from-meshes`` and ``render``: datasets of partial views and pictures."""

from __future__ import annotations

from typing import Annotated, Optional

import typer

from scarp.errors import ScarpError
from scarp_cli.app import SampleOpt, app, counting_progress, handle_errors, say

data_app = typer.Typer(help="Build datasets of partial views: procedural shapes or a folder of meshes.",
                       no_args_is_help=True)
app.add_typer(data_app, name="data")

PoseOpt = Annotated[str, typer.Option("--pose", help="so3: uniformly random rotation; tabletop: upright, random yaw, small tilt.")]
MethodOpt = Annotated[str, typer.Option("--method", help="raycast: a depth camera's view; halfspace: ConDor's random-plane cut.")]


WorkersOpt = Annotated[int, typer.Option("--workers", help="Processes (0: one per core).")]
NoiseOpt = Annotated[float, typer.Option("--noise", help="Range noise, std relative to the range.")]
DropoutOpt = Annotated[float, typer.Option("--dropout", help="Fraction of pixels dropped.")]
FlyingOpt = Annotated[float, typer.Option("--flying", help="Fraction of depth-edge pixels that become flying pixels.")]
StrayOpt = Annotated[float, typer.Option("--stray", help="Largest fraction of stray points in a view (each view draws its own).")]
StretchOpt = Annotated[float, typer.Option("--stretch", help="Shape augmentation for training data: each view sees the shape scaled along each canonical axis by a log-uniform factor in [1/S, S] (1: as it is).")]
DeformOpt = Annotated[float, typer.Option("--deform", help="Shape augmentation for training data: each view sees the shape bent by a smooth free-form deformation whose control points move by this standard deviation (radius 1; 0: as it is; symmetries about z are kept).")]
FamiliesOpt = Annotated[str, typer.Option("--families", help="base: the category's generator; wide: half the shapes from extra families (flat bottles, ramekins, tins, armchairs, office chairs, sailing ships, jets, vans...); wide2: half from a second set (deep bowls, squeeze tubes, faceted revolved bodies, longships, liners); wide3: half from a third (tall cans, sloped bottles, tall mugs); docs/data.md.")]
MeshesYUpOpt = Annotated[Optional[list[str]], typer.Option("--y-up", help="With --meshes: meshes whose file name matches this glob are y-up (repeat for more).")]


def _workers(workers: int) -> int:
    import os

    if workers < 0:
        raise ScarpError(f"--workers must be 0 (one per core) or more, not {workers}")
    return workers or len(os.sched_getaffinity(0))


def _view_config(*, n_partial: int, n_full: int, pose: str, method: str, resolution: int, noise: float,
                 dropout: float, flying: float, stray: float):
    from scarp.data.views import ViewConfig

    return ViewConfig(n_partial=n_partial, n_full=n_full, pose=pose, method=method, resolution=resolution,
                      range_noise=noise, dropout=dropout, flying=flying, stray=stray).check()


@data_app.command("synth")
@handle_errors
def data_synth_command(
    category: Annotated[str, typer.Option("--category", help="bowl bottle can mug basket plane car chair watercraft.")],
    n: Annotated[int, typer.Option("--n", help="Samples in all splits together (80/10/10 train/val/test by shape).")],
    out: Annotated[str, typer.Option("--out", help="Dataset folder to create.")],
    seed: Annotated[int, typer.Option("--seed", help="Master seed; equal seeds give equal bytes.")] = 0,
    workers: WorkersOpt = 0,
    views_per_shape: Annotated[int, typer.Option("--views-per-shape", help="Views drawn of each shape.")] = 2,
    n_partial: Annotated[int, typer.Option("--n-partial", help="Points per partial view.")] = 1024,
    n_full: Annotated[int, typer.Option("--n-full", help="Points on each full shape.")] = 2048,
    pose: PoseOpt = "so3",
    method: MethodOpt = "raycast",
    resolution: Annotated[int, typer.Option("--resolution", help="Depth image width and height, pixels.")] = 128,
    noise: NoiseOpt = 0.003,
    dropout: DropoutOpt = 0.1,
    flying: FlyingOpt = 0.2,
    stray: StrayOpt = 0.03,
    stretch: StretchOpt = 1.0,
    deform: DeformOpt = 0.0,
    families: FamiliesOpt = "base",
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace a non-empty --out.")] = False,
    ray: Annotated[Optional[str], typer.Option("--ray", help="Generate the shards as Ray tasks: local, auto or ray://host:port (every node must see --out). Needs pip install 'scarp[ray]'.")] = None,
) -> None:
    """Generate procedural shapes of a category and ray-cast partial views of them in random poses.

    The defaults imitate a depth camera: range noise, dropped pixels, flying
    pixels at depth edges and a few stray points; `--noise 0 --dropout 0
    --flying 0 --stray 0` gives clean views.
    """
    from scarp.data.synth import Recipe, synthesize

    view = _view_config(n_partial=n_partial, n_full=n_full, pose=pose, method=method, resolution=resolution,
                        noise=noise, dropout=dropout, flying=flying, stray=stray)
    recipe = Recipe(category=category, n=n, seed=seed, views_per_shape=views_per_shape, view=view,
                    stretch=stretch, deform=deform, families=families).check()
    with counting_progress(f"synth {category}") as progress:
        task = progress.add_task("synth", total=n)
        meta = synthesize(recipe=recipe, out=out, workers=_workers(workers), overwrite=overwrite, ray=ray,
                          progress=lambda k: progress.advance(task, k))
    say(f"wrote {out}: " + ", ".join(f"{k} {v}" for k, v in meta["counts"].items()))


@data_app.command("from-meshes")
@handle_errors
def data_from_meshes_command(
    folder: Annotated[str, typer.Argument(help="Folder of meshes (OBJ, STL, OFF, GLB, PLY), searched recursively.")],
    category: Annotated[str, typer.Option("--category", help="Category the meshes belong to.")],
    out: Annotated[str, typer.Option("--out", help="Dataset folder to create.")],
    up: Annotated[str, typer.Option("--up", help="The meshes' up axis: z, or y (turned to +z).")] = "z",
    y_up: Annotated[Optional[list[str]], typer.Option("--y-up", help="Meshes whose file name matches this glob are y-up whatever --up says (repeat for more).")] = None,
    turn: Annotated[Optional[list[str]], typer.Option("--turn", help="GLOB=DEGREES: meshes whose file name matches GLOB are turned that far about the up axis (counter-clockwise seen from above) to bring their front to +x (repeat for more; the first match counts).")] = None,
    views: Annotated[int, typer.Option("--views", help="Views per mesh.")] = 4,
    split: Annotated[str, typer.Option("--split", help="Split the records go to.")] = "test",
    seed: Annotated[int, typer.Option("--seed", help="Seed of poses and views.")] = 0,
    workers: WorkersOpt = 0,
    n_partial: Annotated[int, typer.Option("--n-partial", help="Points per partial view.")] = 1024,
    n_full: Annotated[int, typer.Option("--n-full", help="Points on each full shape.")] = 2048,
    pose: PoseOpt = "so3",
    method: MethodOpt = "raycast",
    resolution: Annotated[int, typer.Option("--resolution", help="Depth image width and height, pixels.")] = 128,
    noise: NoiseOpt = 0.0,
    dropout: DropoutOpt = 0.0,
    flying: FlyingOpt = 0.0,
    stray: StrayOpt = 0.0,
    stretch: StretchOpt = 1.0,
    deform: DeformOpt = 0.0,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace a non-empty --out.")] = False,
) -> None:
    """Normalise a folder of meshes to the canonical convention and record partial views of each.

    Meshes are centred on their surface centroid, scaled to unit max radius and
    turned so their up axis is +z. Their front (+x) is kept as it is. The views
    are clean unless the sensor options ask otherwise: these are test sets.
    """
    from scarp.data.synth import from_meshes

    view = _view_config(n_partial=n_partial, n_full=n_full, pose=pose, method=method, resolution=resolution, noise=noise,
                        dropout=dropout, flying=flying, stray=stray)
    with counting_progress(f"meshes {category}") as progress:
        task = progress.add_task("meshes", total=None)
        meta = from_meshes(folder=folder, category_name=category, out=out, up=up, y_up=y_up or (), turn=turn or (),
                           views=views, seed=seed, split=split, view=view, stretch=stretch, deform=deform,
                           workers=_workers(workers), overwrite=overwrite, progress=lambda k: progress.advance(task, k))
    say(f"wrote {out}: {len(meta['recipe']['files'])} meshes, " +
         ", ".join(f"{k} {v}" for k, v in meta["counts"].items()))


@data_app.command("scene")
@handle_errors
def data_scene_command(
    out: Annotated[str, typer.Option("--out", help="Folder to create: scene_NNNN.ply, scene_NNNN.npz (truth), meta.json.")],
    n: Annotated[int, typer.Option("--n", help="Scenes to draw.")] = 20,
    seed: Annotated[int, typer.Option("--seed", help="Master seed; scene k is drawn from [seed, k].")] = 0,
    objects: Annotated[tuple[int, int], typer.Option("--objects", help="Fewest and most objects per scene.")] = (2, 5),
    lying: Annotated[float, typer.Option("--lying", help="Probability that a bottle or can lies on its side.")] = 0.2,
    width: Annotated[int, typer.Option("--width", help="Depth image width, pixels.")] = 320,
    height: Annotated[int, typer.Option("--height", help="Depth image height, pixels.")] = 240,
    noise: NoiseOpt = 0.002,
    dropout: DropoutOpt = 0.05,
    meshes: Annotated[Optional[str], typer.Option("--meshes", help="Draw the objects from the meshes of FOLDER/<category>/ (e.g. ../shared/real_objects) instead of generated shapes.")] = None,
    y_up: MeshesYUpOpt = None,
    families: FamiliesOpt = "base",
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Write into a non-empty --out.")] = False,
) -> None:
    """Generate tabletop scenes: two to five test-split objects of the tabletop categories on a table,
    seen by one depth camera, in the camera's frame, in metres, with per-object truth."""
    from scarp.data.scene import SceneConfig, load_library, write_scenes

    config = SceneConfig(objects=objects, lying=lying, width=width, height=height, range_noise=noise,
                         dropout=dropout, families=families).check()
    library = load_library(meshes, y_up=y_up or ()) if meshes else None
    with counting_progress("scenes") as progress:
        task = progress.add_task("scenes", total=n)
        write_scenes(out=out, n=n, seed=seed, config=config, library=library, overwrite=overwrite,
                     progress=lambda k: progress.advance(task, k))
    say(f"wrote {n} scenes to {out}")


@data_app.command("scene-pieces")
@handle_errors
def data_scene_pieces_command(
    out: Annotated[str, typer.Option("--out", help="Folder to create: <category>/meta.json and, in <category>/<split>/, the cached network inputs that `scarp train-classifier` reads.")],
    train: Annotated[int, typer.Option("--train", help="Scenes drawn from the training shapes.")] = 300,
    val: Annotated[int, typer.Option("--val", help="Scenes drawn from the validation shapes.")] = 40,
    seed: Annotated[int, typer.Option("--seed", help="Master seed.")] = 1,
    meshes: Annotated[Optional[str], typer.Option("--meshes", help="Draw every split's objects from the meshes of FOLDER/<category>/ instead of generated shapes (training meshes only, e.g. data/meshes/links/train).")] = None,
    y_up: MeshesYUpOpt = None,
    families: FamiliesOpt = "base",
) -> None:
    """Classifier training data from generated scenes: every piece the scene segmentation finds, and
    each object's pieces together, as `scarp complete --scene` feeds them to the classifier. Pass the
    category folders to `scarp train-classifier --data` beside the `scarp data synth` datasets."""
    from scarp.data.scene import SceneConfig, load_library
    from scarp.train.scene_pieces import write_scene_pieces

    config = SceneConfig(families=families).check()
    library = load_library(meshes, y_up=y_up or ()) if meshes else None
    with counting_progress("scenes") as progress:
        task = progress.add_task("scenes", total=train + val)
        counts = write_scene_pieces(out=out, scenes={"train": train, "val": val}, seed=seed, config=config,
                                    library=library, progress=lambda k: progress.advance(task, k))
    say(f"wrote {out}: " + ", ".join(f"{name} {count}" for name, count in counts.items()))


@app.command("render")
@handle_errors
def render_command(
    files: Annotated[list[str], typer.Argument(help="Clouds or meshes. With --grid, each is a panel; join files with '+' to overlay them in one panel.")],
    output: Annotated[str, typer.Option("-o", "--output", help="PNG file to write.")],
    grid: Annotated[Optional[int], typer.Option("--grid", help="Lay panels out in a grid with this many columns.")] = None,
    titles: Annotated[Optional[str], typer.Option("--titles", help="Comma-separated panel captions.")] = None,
    elevation: Annotated[float, typer.Option("--elev", help="Camera elevation, degrees.")] = 20.0,
    azimuth: Annotated[float, typer.Option("--azim", help="Camera azimuth, degrees.")] = -60.0,
    up: Annotated[str, typer.Option("--up", help="Axis drawn upwards: z or y.")] = "z",
    point_size: Annotated[float, typer.Option("--point-size", help="Marker size.")] = 1.0,
    sample: SampleOpt = None,
    grasps: Annotated[Optional[str], typer.Option("--grasps", help="A `scarp grasp` JSON file: its grasps are drawn over every panel.")] = None,
    top: Annotated[int, typer.Option("--top", help="With --grasps, draw this many of the best grasps.")] = 5,
) -> None:
    """Draw point clouds into a PNG, headless: e.g. a partial view in blue and its completion in red.

    Without --grid all files overlay in one panel, coloured blue, red, green, ...; grasps come last.
    """
    from scarp.io import read_points
    from scarp.viz import render_panels

    groups = [f.split("+") for f in files] if grid else [files]
    panels = [[read_points(p, sample=sample or 4096).points for p in group] for group in groups]
    if grasps:
        import numpy as np

        from scarp.grasp.files import read_grasps

        outlines = read_grasps(grasps)[0][:top]
        if outlines:
            panels = [panel + [np.vstack(outlines)] for panel in panels]
    captions = titles.split(",") if titles else None
    if captions is not None and len(captions) != len(panels):
        raise ScarpError(f"--titles gives {len(captions)} captions for {len(panels)} panels")
    render_panels(panels, output, titles=captions, columns=grid, elevation=elevation, azimuth=azimuth, up=up,
                  point_size=point_size)
    say(f"wrote {output}")
