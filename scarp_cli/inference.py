"""``scarp complete``, ``pose``, ``canonicalize`` and ``models``: the trained models on files."""

from __future__ import annotations

import json
from typing import Annotated, Optional

import typer

from scarp.errors import ScarpError
from scarp_cli.app import (
    EXIT_BAD_INPUT,
    EXIT_PARTIAL,
    FormatOpt,
    JsonOpt,
    SampleOpt,
    app,
    counting_progress,
    handle_errors,
    say,
)

CategoryOpt = Annotated[str, typer.Option("--category", help="A category with installed weights, or auto: the installed classifier picks the category (when it is unsure, the likeliest few run and the completion that agrees best with the camera, or without a viewpoint explains the points better, wins); without a classifier every installed model runs.")]
WeightsOpt = Annotated[Optional[str], typer.Option("--weights", help="Your own model: a weights card (.json), its .safetensors, or a `scarp train` run folder.")]
GlobOpt = Annotated[str, typer.Option("--glob", help="Files to take from folder inputs (searched recursively).")]
RefineOpt = Annotated[bool, typer.Option("--refine/--no-refine", help="Move the completion rigidly onto the observed points (ICP) and correct the pose with it.")]
RayOpt = Annotated[Optional[str], typer.Option("--ray", help="Run on Ray: local (start one here), auto (the cluster this node belongs to) or ray://host:port. Needs pip install 'scarp[ray]'.")]
CleanOpt = Annotated[bool, typer.Option("--clean/--no-clean", help="First remove stray points, a supporting table and loose clusters from each input.")]
SceneOpt = Annotated[bool, typer.Option("--scene", help="Each input is a tabletop scene: find the table and every object on it, then name, complete and pose each (auto picks among the tabletop categories).")]
ViewpointOpt = Annotated[str, typer.Option("--viewpoint", help="Where the camera was, so that completion points in space it saw to be empty are dropped: auto (a PCD's VIEWPOINT, else the origin, as in a depth camera's own frame), none (keep every point, e.g. for merged scans) or X,Y,Z in the input's frame and units. A cloud that is not one view from there is left as it is. With --scene, each object's free_space is its share of points that the whole scene does not contradict, and none is dropped.")]
CategoriesOpt = Annotated[Optional[str], typer.Option("--categories", help="With --category auto: only these categories are candidates, comma-separated (e.g. mug,bowl,can for what is on your table).")]
GravityOpt = Annotated[bool, typer.Option("--gravity/--no-gravity", help="With --scene: take the table's normal as the up axis of objects that stand on it (not of those lying down).")]


def _categories(text: str | None) -> tuple[str, ...] | None:
    return None if text is None else tuple(name.strip() for name in text.split(",") if name.strip())


def _finish_batch(summary, what: str) -> None:
    if len(summary.written) == 1 and summary.written[0] != "-":
        say(f"scarp: wrote {summary.written[0]}")
    elif len(summary.written) > 1:
        import os

        say(f"scarp: wrote {len(summary.written)} files under {os.path.commonpath(summary.written)}")
    for note in summary.notes:
        say(f"scarp: {note}")
    for source, message in summary.failures:
        say(f"scarp: failed: {message if message.startswith(source) else source + ': ' + message}")
    say(f"scarp: {summary.done} {what}, {summary.skipped} skipped, {len(summary.failures)} failed")
    if summary.failures:
        raise typer.Exit(EXIT_PARTIAL if summary.done else EXIT_BAD_INPUT)


@app.command("complete")
@handle_errors
def complete_command(
    inputs: Annotated[list[str], typer.Argument(help="Files, folders (recursive) or '-' for stdin.")],
    out: Annotated[Optional[str], typer.Option("-o", "--out", help="Output file, folder (mirrors the input tree) or '-' for stdout. Default: scan.ply gives scan.completed.ply beside it, a folder scans/ gives scans.completed/, '-' gives stdout.")] = None,
    category: CategoryOpt = "auto",
    weights: WeightsOpt = None,
    merge: Annotated[bool, typer.Option("--merge", help="With --scene: also write scene_completed.<ext>, the scene's points and every completion in one file.")] = False,
    observed: Annotated[bool, typer.Option("--observed/--completion-only", help="Write the completion followed by the measured surface: every input point the cleaning kept and those it dropped that are not isolated and not on the table (with --scene: the observed points the network saw, at most 1,024), the better estimate where the object was seen; --completion-only writes the network's points alone (a fixed count).")] = True,
    format: Annotated[Optional[str], typer.Option("--format", help="Format of '-' input and of the outputs (default: as the input).")] = None,
    pose_json: Annotated[bool, typer.Option("--pose-json", help="Write the pose beside each output as <output>.pose.json.")] = False,
    skip_existing: Annotated[bool, typer.Option("--skip-existing", help="Leave outputs that exist alone.")] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace outputs that exist.")] = False,
    glob: GlobOpt = "*",
    sample: SampleOpt = None,
    workers: Annotated[int, typer.Option("--workers", help="Threads reading the input files.")] = 1,
    jobs: Annotated[int, typer.Option("--jobs", help="Processes completing batches of 32 files side by side (0: one per core; 1: all in this one).")] = 0,
    refine: RefineOpt = True,
    clean: CleanOpt = True,
    ray: RayOpt = None,
    scene: SceneOpt = False,
    gravity: GravityOpt = True,
    viewpoint: ViewpointOpt = "auto",
    categories: CategoriesOpt = None,
    min_confidence: Annotated[float, typer.Option("--min-confidence", help="Write the scan unchanged where the completion's confidence (0-1: how well it agrees with the observed points and the space the camera saw to be empty, and under auto how typical the view is of the classifier's training views; in the --pose-json file; none without a viewpoint) is below this. Completions below 0.5 are reported on stderr in any case.")] = 0.0,
) -> None:
    """Complete partial point clouds: the whole object, in the pose and units it was observed in.

    \b
    scarp complete scan.ply                  writes scan.completed.ply
    scarp complete scans/                    writes scans.completed/, mirroring the tree
    cat scan.ply | scarp complete - --format ply > full.ply
    scarp complete table.ply --scene -o out/ writes out/object_NN.ply and out/scene.json

    Failed files are reported and skipped; the exit code is 1 if some failed, 2 if all did.
    """
    from scarp.inference.files import complete_files, expand_inputs, parse_viewpoint

    viewpoint = parse_viewpoint(viewpoint)
    total = len(expand_inputs(inputs, glob=glob))
    if scene:
        from scarp.scene.files import complete_scenes

        if out is None:
            raise ScarpError("--scene writes a folder per scene; give it with -o FOLDER")
        if ray or pose_json or skip_existing or not clean or categories or min_confidence:
            raise ScarpError("--scene does not take --ray, --pose-json (scene.json has every pose), "
                             "--skip-existing, --no-clean, --categories or --min-confidence")
        with counting_progress("scene") as progress:
            task = progress.add_task("scene", total=total)
            summary = complete_scenes(inputs=inputs, out=out, category=category, weights=weights, merge=merge,
                                      observed=observed, format=format, glob=glob, sample=sample, refine=refine,
                                      gravity=gravity, overwrite=overwrite, viewpoint=viewpoint,
                                      progress=lambda k: progress.advance(task, k))
        _finish_batch(summary, "scenes completed")
        return
    if merge:
        raise ScarpError("--merge is for --scene (the scene and its completions in one file); a single "
                         "object's output holds its measured points already")
    with counting_progress("complete") as progress:
        task = progress.add_task("complete", total=total)
        summary = complete_files(inputs=inputs, out=out, category=category, weights=weights,
                                 observed=observed, format=format, pose_json=pose_json,
                                 skip_existing=skip_existing, overwrite=overwrite, glob=glob, sample=sample,
                                 workers=workers, jobs=jobs, refine=refine, clean=clean, ray=ray,
                                 viewpoint=viewpoint, among=_categories(categories), min_confidence=min_confidence,
                                 progress=lambda k: progress.advance(task, k))
    _finish_batch(summary, "completed")


@app.command("pose")
@handle_errors
def pose_command(
    inputs: Annotated[list[str], typer.Argument(help="Files, folders (recursive) or '-' for stdin.")],
    category: CategoryOpt = "auto",
    weights: WeightsOpt = None,
    json_out: Annotated[bool, typer.Option("--json", help="One JSON object per input: file rotation quaternion translation scale matrix category probability score free_space confidence.")] = False,
    format: FormatOpt = None,
    glob: GlobOpt = "*",
    sample: SampleOpt = None,
    refine: RefineOpt = True,
    clean: CleanOpt = True,
    ray: RayOpt = None,
    scene: SceneOpt = False,
    gravity: GravityOpt = True,
    viewpoint: ViewpointOpt = "auto",
    categories: CategoriesOpt = None,
) -> None:
    """Print the pose of each object: rotation, quaternion (w, x, y, z), translation, scale, 4x4 matrix.

    With --scene, one line per object found on the table, with its id.
    """
    from scarp.inference.files import Summary, parse_viewpoint, pose_files

    viewpoint = parse_viewpoint(viewpoint)
    summary = Summary()
    if scene:
        from scarp.scene.files import pose_scenes

        if ray or not clean or categories:
            raise ScarpError("--scene does not take --ray, --no-clean or --categories")
        records = pose_scenes(inputs=inputs, category=category, weights=weights, glob=glob, format=format,
                              sample=sample, refine=refine, gravity=gravity, viewpoint=viewpoint, summary=summary)
    else:
        records = pose_files(inputs=inputs, category=category, weights=weights, glob=glob, format=format,
                             sample=sample, refine=refine, clean=clean, ray=ray, viewpoint=viewpoint,
                             among=_categories(categories), summary=summary)
    for record in records:
        if json_out:
            print(json.dumps(record), flush=True)
        else:
            w, x, y, z = record["quaternion"]
            t = record["translation"]
            which = f"\tobject {record['id']}" if "id" in record else ""
            print(f"{record['file']}{which}\t{record['category']}\tscore {record['score']:.3f}"
                  + ("" if record["confidence"] is None else f"\tconfidence {record['confidence']:.3f}")
                  + f"\tscale {record['scale']:.6g}"
                  f"\tt ({t[0]:.6g}, {t[1]:.6g}, {t[2]:.6g})\tq ({w:.4f}, {x:.4f}, {y:.4f}, {z:.4f})", flush=True)
    _finish_batch(summary, "posed")


@app.command("canonicalize")
@handle_errors
def canonicalize_command(
    input: Annotated[str, typer.Argument(help="A point cloud file, or '-' for stdin.")],
    out: Annotated[Optional[str], typer.Option("-o", "--out", help="Output file for the observed points in the canonical frame. Default: scan.ply gives scan.canonical.ply beside it, '-' gives stdout.")] = None,
    category: CategoryOpt = "auto",
    weights: WeightsOpt = None,
    completed: Annotated[bool, typer.Option("--completed", help="Also write the canonical completion, as <out>_completed.")] = False,
    format: FormatOpt = None,
    sample: SampleOpt = None,
    refine: RefineOpt = True,
    clean: CleanOpt = True,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace an output that exists.")] = False,
    viewpoint: ViewpointOpt = "auto",
) -> None:
    """Map the observed points into the category's canonical frame (centroid 0, unit radius, +z up, +x front).

    \b
    scarp canonicalize scan.ply              writes scan.canonical.ply
    """
    from scarp.inference.files import canonicalize_file, parse_viewpoint

    record = canonicalize_file(input=input, out=out, category=category, weights=weights, completed=completed,
                               format=format, sample=sample, refine=refine, clean=clean, overwrite=overwrite,
                               viewpoint=parse_viewpoint(viewpoint))
    where = "stdout" if record["out"] == "-" else record["out"]
    say(f"{record['category']} (score {record['score']:.3f}), scale {record['scale']:.6g}: wrote {where}")


@app.command("models")
@handle_errors
def models_command(json_out: JsonOpt = False) -> None:
    """List the installed models with their evaluation figures."""
    from pathlib import Path

    from scarp.inference.weights import SCENE_CLASSIFIER
    from scarp.inference.weights import installed_models, weights_folder

    every = installed_models(kind=None)
    cards = [card for card in every if card.get("kind") == "scarp"]
    classifiers = [card for card in every if card.get("kind") == "classifier"]
    if json_out:
        for card in cards + classifiers:
            print(json.dumps({k: card.get(k) for k in ("category", "kind", "parameters", "sha256", "path", "evaluation")}))
        return
    if not cards:
        say(f"no models installed in {weights_folder()}")
    for card in cards:
        # `scarp complete` refines by default, so its figures are the refined ones where the card has them.
        evaluation = card["evaluation"]
        scarp_row = evaluation.get("scarp+icp") or evaluation.get("scarp", {})
        figures = ", ".join(f"{k} {scarp_row[k]:.3g}" for k in ("cd_x1e3", "z_axis_deg_median") if k in scarp_row)
        print(f"{card['category']}\t{card['parameters']:,} parameters\t{figures}\t{card['path']}")
    for card in classifiers:
        use = "auto --scene" if Path(card["path"]).stem == SCENE_CLASSIFIER else "auto"
        print(f"{use}\tclassifier of {len(card['categories'])} categories\t"
              f"accuracy {card['evaluation']['accuracy']:.3g} ({card['evaluation']['split']})\t{card['path']}")
