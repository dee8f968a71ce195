"""``scarp`` commands. Each parses its arguments and calls one library function.

Results go to stdout (one JSON object per line with ``--json``); messages
for people go to stderr. Exit codes: 0 success, 1 some batch items failed,
2 bad input or usage with nothing written.
"""

from __future__ import annotations

import functools
import json
import sys
from typing import Annotated, Callable, Optional

import typer

from scarp import __version__
from scarp.errors import ScarpError

app = typer.Typer(
    name="scarp",
    help="Point clouds of objects in arbitrary poses: distances, completion and pose.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)

EXIT_PARTIAL = 1
EXIT_BAD_INPUT = 2

FormatOpt = Annotated[Optional[str], typer.Option("--format", help="Format of a '-' (stdin) input: ply, pcd, xyz, csv, npy, ...")]
SampleOpt = Annotated[Optional[int], typer.Option("--sample", help="Points drawn from a mesh input (default 16384).")]
SeedOpt = Annotated[int, typer.Option("--seed", help="Seed of mesh sampling.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object instead of plain text.")]
WorkersOpt = Annotated[int, typer.Option("--workers", help="Threads for nearest-neighbour queries; -1 uses all cores.")]


def _say(message: str) -> None:
    print(message, file=sys.stderr)


def _handle_errors(command: Callable) -> Callable:
    """Turn ScarpError into a one-line message and exit code 2, Ctrl-C into 130."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except ScarpError as error:
            _say(f"scarp: error: {error}")
            raise typer.Exit(EXIT_BAD_INPUT) from None
        except KeyboardInterrupt:
            _say("scarp: interrupted")
            raise typer.Exit(130) from None

    return wrapper


def _number(value: float | None) -> str:
    return "null" if value is None else f"{value:.9g}"


def _version(value: bool) -> None:
    if value:
        print(f"scarp {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """Point clouds of objects in arbitrary poses: distances, completion and pose."""


@app.command("cd")
@_handle_errors
def cd_command(
    a: Annotated[str, typer.Argument(help="First cloud or mesh (X), or '-' for stdin.")],
    b: Annotated[str, typer.Argument(help="Second cloud or mesh (Y).")],
    l1: Annotated[bool, typer.Option("--l1", help="CD-L1 = (mean nn(x,Y) + mean nn(y,X)) / 2 instead of CD-L2.")] = False,
    one_sided: Annotated[bool, typer.Option("--one-sided", help="Only the X->Y term: mean nn(x,Y)^p.")] = False,
    scale: Annotated[float, typer.Option("--scale", help="Multiply the result, e.g. 1000 for the tables' CDx10^3.")] = 1.0,
    json_out: JsonOpt = False,
    format: FormatOpt = None,
    sample: SampleOpt = None,
    seed: SeedOpt = 0,
    workers: WorkersOpt = -1,
) -> None:
    """Chamfer distance between A and B (default CD-L2 = mean nn(x,Y)^2 + mean nn(y,X)^2).

    The number is the last line of stdout; its definition goes to stderr.
    """
    from scarp.metrics.files import chamfer_files

    result = chamfer_files(a=a, b=b, l1=l1, one_sided=one_sided, scale=scale, format=format, sample=sample,
                           seed=seed, workers=workers)
    if json_out:
        print(json.dumps(result))
    else:
        _say(result["definition"])
        print(_number(result["cd"]))


@app.command("emd")
@_handle_errors
def emd_command(
    a: Annotated[str, typer.Argument(help="First cloud or mesh (X), or '-' for stdin.")],
    b: Annotated[str, typer.Argument(help="Second cloud or mesh (Y), with as many points as A.")],
    approx: Annotated[bool, typer.Option("--approx", help="Bound EMD by bisection for large clouds; prints the bounds.")] = False,
    json_out: JsonOpt = False,
    format: FormatOpt = None,
    sample: SampleOpt = None,
    seed: SeedOpt = 0,
) -> None:
    """Earth Mover's distance: min over bijections of mean ||x - phi(x)||, exact by assignment.

    A and B must hold the same number of points. Exact up to 16384 points;
    --approx gives an upper bound with a proven lower bound beside it.
    """
    from scarp.metrics.files import emd_files

    result = emd_files(a=a, b=b, approximate=approx, format=format, sample=sample, seed=seed)
    if json_out:
        print(json.dumps(result))
    else:
        _say(result["definition"])
        if not result["exact"]:
            _say(f"approximate: the exact EMD lies in [{result['lower']:.6g}, {result['upper']:.6g}]")
        print(_number(result["emd"]))


@app.command("metrics")
@_handle_errors
def metrics_command(
    a: Annotated[str, typer.Argument(help="First cloud (prediction X), or a folder with --pairs.")],
    b: Annotated[str, typer.Argument(help="Second cloud (reference Y), or a folder with --pairs.")],
    pairs: Annotated[bool, typer.Option("--pairs", help="A and B are folders: match files by relative path.")] = False,
    out: Annotated[Optional[str], typer.Option("--out", help="With --pairs, also write the rows to a .csv or .jsonl file.")] = None,
    threshold: Annotated[float, typer.Option("--threshold", help="F-score distance tau.")] = 0.01,
    alpha: Annotated[float, typer.Option("--alpha", help="DCD temperature alpha.")] = 1000.0,
    n_lambda: Annotated[float, typer.Option("--n-lambda", help="DCD count exponent n_lambda.")] = 1.0,
    emd: Annotated[str, typer.Option("--emd", help="EMD mode: auto (exact up to 16384 points), exact, approx, skip.")] = "auto",
    json_out: JsonOpt = False,
    format: FormatOpt = None,
    sample: SampleOpt = None,
    seed: SeedOpt = 0,
    workers: WorkersOpt = -1,
) -> None:
    """All metrics: cd_l2 cd_l1 dcd emd fscore hausdorff (see docs/metrics.md).

    EMD needs equal sizes; otherwise it is null, with a warning.
    """
    from scarp.metrics import files

    options = dict(alpha=alpha, n_lambda=n_lambda, threshold=threshold, emd=emd, sample=sample, seed=seed,
                   workers=workers)
    if not pairs:
        if out is not None:
            raise ScarpError("--out writes the rows of --pairs; for one pair redirect --json instead")
        row = files.metrics_files(a=a, b=b, format=format, **options)
        if row["emd"] is None and emd != "skip":
            _say("scarp: warning: the clouds differ in size, so EMD is null")
        if json_out:
            print(json.dumps({k: row[k] for k in files.METRIC_KEYS}))
        else:
            for key in files.METRIC_KEYS:
                print(f"{key:<10} {_number(row[key])}")
        return
    raise typer.Exit(_metrics_pairs(files, a, b, out=out, json_out=json_out, options=options))


def _metrics_pairs(files, dir_a: str, dir_b: str, *, out: str | None, json_out: bool, options: dict) -> int:
    from rich.progress import Progress

    from scarp.io.tables import TABLE_FORMATS, write_table

    if out is not None and not out.lower().endswith(tuple("." + k for k in TABLE_FORMATS)):
        raise ScarpError(f"{out}: --out must end in .csv or .jsonl")
    pairing = files.match_folders(dir_a, dir_b)
    for key in pairing.only_a:
        _say(f"scarp: warning: {key} is only in {dir_a}")
    for key in pairing.only_b:
        _say(f"scarp: warning: {key} is only in {dir_b}")
    if not pairing.pairs:
        raise ScarpError(f"no files of {dir_a} and {dir_b} share a relative path")
    keys = ("pair", *files.METRIC_KEYS)
    if not json_out:
        print("\t".join(keys))
    rows = []
    with Progress(transient=True, console=_stderr_console()) as progress:
        task = progress.add_task("metrics", total=len(pairing.pairs))
        for row in files.pair_rows(pairing, **options):
            rows.append(row)
            if row["error"]:
                progress.console.print(f"scarp: error: {row['error']}", markup=False, highlight=False)
            _print_row(row, keys, json_out)
            progress.advance(task)
    failed = sum(1 for row in rows if row["error"])
    if failed == len(rows):
        _say(f"scarp: error: all {failed} pairs failed; nothing written")
        return EXIT_BAD_INPUT
    mean = files.mean_row(rows)
    _print_row(mean, keys, json_out)
    if out is not None:
        write_table(out, rows + [mean])
    if failed or pairing.only_a or pairing.only_b:
        _say(f"scarp: {failed} of {len(rows)} pairs failed, {len(pairing.only_a) + len(pairing.only_b)} "
             "files had no partner")
        return EXIT_PARTIAL
    return 0


def _print_row(row: dict, keys: tuple[str, ...], json_out: bool) -> None:
    if json_out:
        print(json.dumps(row), flush=True)
    else:
        print("\t".join([row["pair"]] + [_number(row[k]) for k in keys[1:]]), flush=True)


def _stderr_console():
    from rich.console import Console

    return Console(stderr=True)


@app.command("info")
@_handle_errors
def info_command(json_out: JsonOpt = False) -> None:
    """Versions, readable formats and threads of this installation."""
    from scarp.info import system_info

    info = system_info()
    if json_out:
        print(json.dumps(info))
        return
    print(f"scarp {info['scarp']} on Python {info['python']}")
    for name, version in info["packages"].items():
        print(f"  {name:<12} {version or 'not installed'}")
    print(f"threads: {info['threads']} usable of {info['cpus']} CPUs")
    print("formats:")
    for name, entry in info["formats"].items():
        print(f"  {name:<5} {'read/write' if entry['write'] else 'read'}  {entry['description']}")


data_app = typer.Typer(help="Build datasets of partial views: procedural shapes or a folder of meshes.",
                       no_args_is_help=True)
app.add_typer(data_app, name="data")

PoseOpt = Annotated[str, typer.Option("--pose", help="so3: uniformly random rotation; tabletop: upright, random yaw, small tilt.")]
MethodOpt = Annotated[str, typer.Option("--method", help="raycast: a depth camera's view; halfspace: ConDor's random-plane cut.")]


def _view_config(*, n_partial: int, n_full: int, pose: str, method: str, resolution: int, noise: float,
                 dropout: float):
    from scarp.data.views import ViewConfig

    return ViewConfig(n_partial=n_partial, n_full=n_full, pose=pose, method=method, resolution=resolution,
                      range_noise=noise, dropout=dropout).check()


def _counting_progress(label: str):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    return Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                    console=_stderr_console())


@data_app.command("synth")
@_handle_errors
def data_synth_command(
    category: Annotated[str, typer.Option("--category", help="bowl bottle can mug basket plane car chair watercraft.")],
    n: Annotated[int, typer.Option("--n", help="Samples in all splits together (80/10/10 train/val/test by shape).")],
    out: Annotated[str, typer.Option("--out", help="Dataset folder to create.")],
    seed: Annotated[int, typer.Option("--seed", help="Master seed; equal seeds give equal bytes.")] = 0,
    workers: Annotated[int, typer.Option("--workers", help="Processes.")] = 1,
    views_per_shape: Annotated[int, typer.Option("--views-per-shape", help="Views drawn of each shape.")] = 2,
    n_partial: Annotated[int, typer.Option("--n-partial", help="Points per partial view.")] = 1024,
    n_full: Annotated[int, typer.Option("--n-full", help="Points on each full shape.")] = 2048,
    pose: PoseOpt = "so3",
    method: MethodOpt = "raycast",
    resolution: Annotated[int, typer.Option("--resolution", help="Depth image width and height, pixels.")] = 128,
    noise: Annotated[float, typer.Option("--noise", help="Range noise, std relative to the range.")] = 0.0,
    dropout: Annotated[float, typer.Option("--dropout", help="Fraction of pixels dropped.")] = 0.0,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace a non-empty --out.")] = False,
) -> None:
    """Generate procedural shapes of a category and ray-cast partial views of them in random poses."""
    from scarp.data.synth import Recipe, synthesize

    view = _view_config(n_partial=n_partial, n_full=n_full, pose=pose, method=method, resolution=resolution,
                        noise=noise, dropout=dropout)
    recipe = Recipe(category=category, n=n, seed=seed, views_per_shape=views_per_shape, view=view).check()
    with _counting_progress(f"synth {category}") as progress:
        task = progress.add_task("synth", total=n)
        meta = synthesize(recipe=recipe, out=out, workers=workers, overwrite=overwrite,
                          progress=lambda k: progress.advance(task, k))
    _say(f"wrote {out}: " + ", ".join(f"{k} {v}" for k, v in meta["counts"].items()))


@data_app.command("from-meshes")
@_handle_errors
def data_from_meshes_command(
    folder: Annotated[str, typer.Argument(help="Folder of meshes (OBJ, STL, OFF, GLB, PLY), searched recursively.")],
    category: Annotated[str, typer.Option("--category", help="Category the meshes belong to.")],
    out: Annotated[str, typer.Option("--out", help="Dataset folder to create.")],
    up: Annotated[str, typer.Option("--up", help="The meshes' up axis: z, or y (turned to +z).")] = "z",
    views: Annotated[int, typer.Option("--views", help="Views per mesh.")] = 4,
    split: Annotated[str, typer.Option("--split", help="Split the records go to.")] = "test",
    seed: Annotated[int, typer.Option("--seed", help="Seed of poses and views.")] = 0,
    workers: Annotated[int, typer.Option("--workers", help="Processes.")] = 1,
    n_partial: Annotated[int, typer.Option("--n-partial", help="Points per partial view.")] = 1024,
    n_full: Annotated[int, typer.Option("--n-full", help="Points on each full shape.")] = 2048,
    pose: PoseOpt = "so3",
    method: MethodOpt = "raycast",
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace a non-empty --out.")] = False,
) -> None:
    """Normalise a folder of meshes to the canonical convention and record partial views of each.

    Meshes are centred on their surface centroid, scaled to unit max radius and
    turned so their up axis is +z. Their front (+x) is kept as it is.
    """
    from scarp.data.synth import from_meshes

    view = _view_config(n_partial=n_partial, n_full=n_full, pose=pose, method=method, resolution=128, noise=0.0,
                        dropout=0.0)
    with _counting_progress(f"meshes {category}") as progress:
        task = progress.add_task("meshes", total=None)
        meta = from_meshes(folder=folder, category_name=category, out=out, up=up, views=views, seed=seed,
                           split=split, view=view, workers=workers, overwrite=overwrite,
                           progress=lambda k: progress.advance(task, k))
    _say(f"wrote {out}: {len(meta['recipe']['files'])} meshes, " +
         ", ".join(f"{k} {v}" for k, v in meta["counts"].items()))


@app.command("render")
@_handle_errors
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
) -> None:
    """Draw point clouds into a PNG, headless: e.g. a partial view in blue and its completion in red.

    Without --grid all files overlay in one panel, coloured blue, red, green, ...
    """
    from scarp.io import read_points
    from scarp.viz import render_panels

    groups = [f.split("+") for f in files] if grid else [files]
    panels = [[read_points(p, sample=sample or 4096).points for p in group] for group in groups]
    captions = titles.split(",") if titles else None
    if captions is not None and len(captions) != len(panels):
        raise ScarpError(f"--titles gives {len(captions)} captions for {len(panels)} panels")
    render_panels(panels, output, titles=captions, columns=grid, elevation=elevation, azimuth=azimuth, up=up,
                  point_size=point_size)
    _say(f"wrote {output}")


@app.command("train")
@_handle_errors
def train_command(
    category: Annotated[str, typer.Option("--category", help="Category of the dataset (checked against it).")],
    data: Annotated[str, typer.Option("--data", help="Dataset folder made by `scarp data synth`.")],
    out: Annotated[str, typer.Option("--out", help="Run folder: config, log.jsonl, checkpoint, model.")],
    max_minutes: Annotated[float, typer.Option("--max-minutes", help="Wall-clock budget of this invocation.")] = 60.0,
    max_steps: Annotated[int, typer.Option("--max-steps", help="Stop after this many steps in all (0: no limit).")] = 0,
    resume: Annotated[bool, typer.Option("--resume", help="Continue the run in --out from its checkpoint.")] = False,
    device: Annotated[str, typer.Option("--device", help="cpu or cuda.")] = "cpu",
    batch: Annotated[int, typer.Option("--batch", help="Samples per step.")] = 16,
    lr: Annotated[float, typer.Option("--lr", help="Adam learning rate.")] = 1e-3,
    seed: Annotated[int, typer.Option("--seed", help="Seed of initialisation and batch order.")] = 0,
    baseline: Annotated[Optional[str], typer.Option("--baseline", help="Train a baseline instead: naive (no pose branch) or multistage (PCA frame).")] = None,
    rotation_head: Annotated[str, typer.Option("--rotation-head", help="SCARP's rotation head, new runs only: axis (l=2 axis line and Gram-Schmidt) or svd (the paper's SVD of three vectors).")] = "axis",
) -> None:
    """Train SCARP (or a baseline) on a dataset: checkpoints every 2 minutes, resumable, one JSON line per logged step."""
    if device not in ("cpu", "cuda"):
        raise ScarpError(f"--device must be cpu or cuda, not {device!r}")
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from scarp.model import ScarpConfig
    from scarp.train.loop import TrainOptions, train

    config = ScarpConfig(rotation_head=rotation_head)
    options = TrainOptions(batch=batch, lr=lr, max_minutes=max_minutes, max_steps=max_steps, seed=seed,
                           device=device)
    columns = (TextColumn("step {task.completed}"), BarColumn(), TimeElapsedColumn(), TextColumn("{task.description}"))
    with Progress(*columns, console=_stderr_console()) as progress:
        task = progress.add_task("", total=max_steps or None)

        def report(step: int, row: dict) -> None:
            text = " ".join(f"{k} {row[k]:.4g}" for k in ("total", "shape", "rotation", "axes", "translation")
                            if k in row)
            progress.update(task, completed=step, description=text)

        result = train(data=data, out=out, category=category, kind=baseline or "scarp", config=config,
                       options=options, resume=resume, progress=report)
    pose = f", median z-axis error {result['z_median_deg']:.1f} deg" if "z_median_deg" in result else ""
    _say(f"step {result['step']}: validation posed CD x10^3 {result['posed_cd_x1e3']:.4g}{pose}; "
         f"model in {out}/model.safetensors")


@app.command("eval")
@_handle_errors
def eval_command(
    model: Annotated[str, typer.Option("--model", help="Run folder written by `scarp train`.")],
    data: Annotated[str, typer.Option("--data", help="Dataset folder.")],
    split: Annotated[str, typer.Option("--split", help="train, val or test.")] = "test",
    limit: Annotated[int, typer.Option("--limit", help="Evaluate the first N records only (0: all).")] = 0,
    naive: Annotated[Optional[str], typer.Option("--naive", help="Run folder of baseline (b), `scarp train --baseline naive`.")] = None,
    multistage: Annotated[Optional[str], typer.Option("--multistage", help="Run folder of baseline (c), `scarp train --baseline multistage`.")] = None,
    refine: Annotated[bool, typer.Option("--refine", help="Also score every learned method after the rigid ICP refinement of `scarp complete` (columns <method>+icp).")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Evaluate a trained model beside the baselines: (a) the partial input, (b) naive, (c) multi-stage.

    Reports CD x10^3 and F-score@0.01 in the observed pose at the true scale, EMD x10^2 of the canonical
    shape, and rotation, translation and scale errors.
    """
    from scarp.train.evaluate import METRICS, evaluate

    with _counting_progress("eval") as progress:
        task = progress.add_task("eval", total=limit or None)
        summary = evaluate(model=model, data=data, split=split, limit=limit, naive=naive, multistage=multistage,
                           refine=refine, progress=lambda k: progress.advance(task, k))
    if json_out:
        print(json.dumps(summary))
        return
    methods = [m for m in summary if isinstance(summary[m], dict)]
    print("\t".join(["metric", *methods]))
    for key in METRICS:
        for suffix in ("", "_median"):
            cells = [_number(summary[m].get(key + suffix)) for m in methods]
            print("\t".join([key + (" (median)" if suffix else " (mean)"), *cells]))
    _say(f"{summary['samples']} {summary['category']} records of split {summary['split']}")


@app.command("export")
@_handle_errors
def export_command(
    run: Annotated[str, typer.Argument(help="Run folder written by `scarp train`.")],
    evaluation: Annotated[str, typer.Option("--eval", help="JSON file written by `scarp eval --json` for this run.")],
    out: Annotated[str, typer.Option("--out", help="Weights folder.")] = "weights",
) -> None:
    """Ship a trained run as <out>/<category>.safetensors with its JSON card (config, data, figures, sha256)."""
    from pathlib import Path

    from scarp.train.export import export_weights

    try:
        summary = json.loads(Path(evaluation).read_text())
    except (OSError, ValueError) as error:
        raise ScarpError(f"{evaluation}: cannot read the evaluation JSON ({error})") from None
    _say(f"wrote {export_weights(run=run, evaluation=summary, out=out)}")


CategoryOpt = Annotated[str, typer.Option("--category", help="A category with installed weights, or auto: every installed model runs and the one whose completion explains the points best wins.")]
WeightsOpt = Annotated[Optional[str], typer.Option("--weights", help="Your own model: a weights card (.json), its .safetensors, or a `scarp train` run folder.")]
GlobOpt = Annotated[str, typer.Option("--glob", help="Files to take from folder inputs (searched recursively).")]
RefineOpt = Annotated[bool, typer.Option("--refine/--no-refine", help="Move the completion rigidly onto the observed points (ICP) and correct the pose with it.")]


def _finish_batch(summary, what: str) -> None:
    for source, message in summary.failures:
        _say(f"scarp: failed: {message if message.startswith(source) else source + ': ' + message}")
    _say(f"scarp: {summary.done} {what}, {summary.skipped} skipped, {len(summary.failures)} failed")
    if summary.failures:
        raise typer.Exit(EXIT_PARTIAL if summary.done else EXIT_BAD_INPUT)


@app.command("complete")
@_handle_errors
def complete_command(
    inputs: Annotated[list[str], typer.Argument(help="Files, folders (recursive) or '-' for stdin.")],
    out: Annotated[str, typer.Option("-o", "--out", help="Output file, folder (mirrors the input tree) or '-' for stdout.")],
    category: CategoryOpt = "auto",
    weights: WeightsOpt = None,
    merge: Annotated[bool, typer.Option("--merge", help="Add the observed points to the output.")] = False,
    format: Annotated[Optional[str], typer.Option("--format", help="Format of '-' input and of the outputs (default: as the input).")] = None,
    pose_json: Annotated[bool, typer.Option("--pose-json", help="Write the pose beside each output as <output>.pose.json.")] = False,
    skip_existing: Annotated[bool, typer.Option("--skip-existing", help="Leave outputs that exist alone.")] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace outputs that exist.")] = False,
    glob: GlobOpt = "*",
    sample: SampleOpt = None,
    workers: Annotated[int, typer.Option("--workers", help="Threads reading the input files.")] = 1,
    refine: RefineOpt = True,
) -> None:
    """Complete partial point clouds: the whole object, in the pose and units it was observed in.

    Failed files are reported and skipped; the exit code is 1 if any failed.
    """
    from scarp.inference.files import complete_files

    with _counting_progress("complete") as progress:
        task = progress.add_task("complete", total=None)
        summary = complete_files(inputs=inputs, out=out, category=category, weights=weights, merge=merge,
                                 format=format, pose_json=pose_json, skip_existing=skip_existing,
                                 overwrite=overwrite, glob=glob, sample=sample, workers=workers,
                                 refine=refine, progress=lambda k: progress.advance(task, k))
    _finish_batch(summary, "completed")


@app.command("pose")
@_handle_errors
def pose_command(
    inputs: Annotated[list[str], typer.Argument(help="Files, folders (recursive) or '-' for stdin.")],
    category: CategoryOpt = "auto",
    weights: WeightsOpt = None,
    json_out: Annotated[bool, typer.Option("--json", help="One JSON object per input: file rotation quaternion translation scale matrix category score.")] = False,
    format: FormatOpt = None,
    glob: GlobOpt = "*",
    sample: SampleOpt = None,
    refine: RefineOpt = True,
) -> None:
    """Print the pose of each object: rotation, quaternion (w, x, y, z), translation, scale, 4x4 matrix."""
    from scarp.inference.files import Summary, pose_files

    summary = Summary()
    for record in pose_files(inputs=inputs, category=category, weights=weights, glob=glob, format=format,
                             sample=sample, refine=refine, summary=summary):
        if json_out:
            print(json.dumps(record), flush=True)
        else:
            w, x, y, z = record["quaternion"]
            t = record["translation"]
            print(f"{record['file']}\t{record['category']}\tscore {record['score']:.3f}\tscale {record['scale']:.6g}"
                  f"\tt ({t[0]:.6g}, {t[1]:.6g}, {t[2]:.6g})\tq ({w:.4f}, {x:.4f}, {y:.4f}, {z:.4f})", flush=True)
    _finish_batch(summary, "posed")


@app.command("canonicalize")
@_handle_errors
def canonicalize_command(
    input: Annotated[str, typer.Argument(help="A point cloud file, or '-' for stdin.")],
    out: Annotated[str, typer.Option("-o", "--out", help="Output file for the observed points in the canonical frame.")],
    category: CategoryOpt = "auto",
    weights: WeightsOpt = None,
    completed: Annotated[bool, typer.Option("--completed", help="Also write the canonical completion, as <out>_completed.")] = False,
    format: FormatOpt = None,
    sample: SampleOpt = None,
    refine: RefineOpt = True,
) -> None:
    """Map the observed points into the category's canonical frame (centroid 0, unit radius, +z up, +x front)."""
    from scarp.inference.files import canonicalize_file

    record = canonicalize_file(input=input, out=out, category=category, weights=weights, completed=completed,
                               format=format, sample=sample, refine=refine)
    _say(f"{record['category']} (score {record['score']:.3f}), scale {record['scale']:.6g}: wrote {out}")


@app.command("models")
@_handle_errors
def models_command(json_out: JsonOpt = False) -> None:
    """List the installed models with their evaluation figures."""
    from scarp.inference.weights import installed_models, weights_folder

    cards = installed_models()
    if json_out:
        for card in cards:
            print(json.dumps({k: card[k] for k in ("category", "kind", "parameters", "sha256", "path", "evaluation")}))
        return
    if not cards:
        _say(f"no models installed in {weights_folder()}")
    for card in cards:
        scarp_row = card["evaluation"].get("scarp", {})
        figures = ", ".join(f"{k} {scarp_row[k]:.3g}" for k in ("cd_x1e3", "z_axis_deg_median") if k in scarp_row)
        print(f"{card['category']}\t{card['parameters']:,} parameters\t{figures}\t{card['path']}")


if __name__ == "__main__":
    app()
