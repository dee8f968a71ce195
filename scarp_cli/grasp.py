"""``scarp grasp`` and ``grasp-eval``: parallel-jaw grasps on scans, and the paper's grasp error."""

from __future__ import annotations

import json
from typing import Annotated, Optional

import typer

from scarp.errors import ScarpError
from scarp_cli.app import FormatOpt, JsonOpt, app, counting_progress, handle_errors, say
from scarp_cli.inference import CategoryOpt, WeightsOpt


def _vector(text: Optional[str]) -> Optional[tuple[float, float, float]]:
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not any(values):
        raise ScarpError(f"--up takes three comma-separated numbers, not all zero, e.g. 0,0,1; got {text!r}")
    return values


@app.command("grasp")
@handle_errors
def grasp_command(
    input: Annotated[str, typer.Argument(help="A point cloud file, or '-' for stdin.")],
    out: Annotated[Optional[str], typer.Option("-o", "--out", help="JSON file to write. Default: scan.ply gives scan.grasps.json beside it, '-' gives stdout.")] = None,
    complete: Annotated[bool, typer.Option("--complete", help="Propose on the scan's completion (followed by the scan's points, as scarp complete writes it) instead of the scan alone.")] = False,
    category: CategoryOpt = "auto",
    weights: WeightsOpt = None,
    count: Annotated[int, typer.Option("--count", help="Grasps to return at most.")] = 30,
    units: Annotated[float, typer.Option("--units", help="Metres per unit of the input (0.001 for millimetres); the gripper is a Franka Panda hand.")] = 1.0,
    up: Annotated[Optional[str], typer.Option("--up", help="The scene's up direction as x,y,z; grasps from above then score higher.")] = None,
    format: FormatOpt = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace an output that exists.")] = False,
    scene: Annotated[bool, typer.Option("--scene", help="The scan is a tabletop scene (with --complete): grasps on each object's completion, dropped where they hit the table or another object.")] = False,
) -> None:
    """Propose parallel-jaw grasps on a scan: 4x4 gripper poses with scores, best first.

    \b
    scarp grasp scan.ply --complete          writes scan.grasps.json
    scarp render scan.ply --grasps scan.grasps.json -o grasps.png
    scarp grasp table.ply --scene --complete grasps for every object on the table
    """
    options = dict(input=input, out=out, category=category, weights=weights, count=count, metres_per_unit=units,
                   format=format, overwrite=overwrite)
    if scene:
        if not complete:
            raise ScarpError("--scene proposes grasps on each object's completion; add --complete")
        from scarp.scene.files import grasp_scene_file

        record = grasp_scene_file(**options)
    else:
        from scarp.grasp.files import grasp_file

        record = grasp_file(complete=complete, up=_vector(up), **options)
    where = "stdout" if record["out"] == "-" else record["out"]
    if scene:
        dropped = sum(o["dropped"] for o in record["objects"])
        say(f"{len(record['grasps'])} grasps on {len(record['objects'])} objects ({dropped} dropped: they hit the "
            f"table or another object): wrote {where}")
        return
    say(f"{len(record['grasps'])} grasps" + (f" on the {record['category']} completion" if complete else "")
        + f": wrote {where}")


@app.command("grasp-eval")
@handle_errors
def grasp_eval_command(
    data: Annotated[list[str], typer.Option("--data", help="Dataset folders of tabletop categories (repeat the option for several).")],
    split: Annotated[str, typer.Option("--split", help="train, val or test.")] = "test",
    limit: Annotated[int, typer.Option("--limit", help="The first N records of each dataset only (0: all).")] = 0,
    category: Annotated[Optional[str], typer.Option("--category", help="Only the datasets of this category.")] = None,
    weights: WeightsOpt = None,
    sim: Annotated[bool, typer.Option("--sim", help="Also execute the top 1 and top 5 grasps of each input in physics (MuJoCo, on the true mesh; needs scarp[sim]) and report the share that hold.")] = False,
    json_out: JsonOpt = False,
) -> None:
    """The paper's grasp error: grasps proposed on the partial view, SCARP's completion and the true
    object, checked against the true object (C: collides, I: would not grasp it), GE = (C + I) / N.

    With --sim, a Panda-sized hand also closes, lifts 10 cm and shakes at each of the top grasps;
    "held@k" is the share of the top k that still hold the object. Convex pieces of the meshes are
    cached in $SCARP_CACHE/convex (default ~/.cache/scarp/convex).

    One row per category, then their average.
    """
    from scarp.data.records import read_meta
    from scarp.grasp.evaluate import METHODS, TOP, average, grasp_eval

    if sim:
        from scarp.grasp.sim import require

        require()

    folders = [d for d in data if category is None or read_meta(d)["category"] == category]
    if not folders:
        raise ScarpError(f"none of the --data folders holds {category} records")
    summaries = []
    with counting_progress("grasp-eval") as progress:
        for folder in folders:
            counts = read_meta(folder)["counts"].get(split, 0)
            task = progress.add_task(folder, total=min(limit, counts) if limit else counts)
            summaries.append(grasp_eval(data=folder, split=split, limit=limit, weights=weights, sim=sim,
                                        progress=lambda k, task=task: progress.advance(task, k)))
    rows = summaries + ([average(summaries)] if len(summaries) > 1 else [])
    if json_out:
        for row in rows:
            print(json.dumps({"category": row["category"], **{m: row[m] for m in METHODS}}))
        return
    tops = TOP if sim else ()
    print("category\t" + "\t".join(f"{m} GE\t{m} C\t{m} I" + "".join(f"\t{m} held@{top}" for top in tops)
                                    for m in METHODS))
    for row in rows:
        print(row["category"] + "".join(f"\t{100 * row[m]['ge']:.1f}%\t{row[m]['c']:.2f}\t{row[m]['i']:.2f}"
                                        + "".join(f"\t{100 * row[m][f'success_{top}']:.1f}%" for top in tops)
                                        for m in METHODS))
