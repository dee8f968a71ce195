"""``scarp train``, ``eval`` and ``export``: learn a model, score it beside the baselines, ship it."""

from __future__ import annotations

import json
from typing import Annotated, Optional

import typer

from scarp.errors import ScarpError
from scarp_cli.app import (
    JsonOpt,
    app,
    counting_progress,
    handle_errors,
    number,
    say,
    stderr_console,
)


@app.command("train")
@handle_errors
def train_command(
    category: Annotated[str, typer.Option("--category", help="Category of the dataset (checked against it).")],
    data: Annotated[str, typer.Option("--data", help="Dataset folder made by `scarp data synth`.")],
    out: Annotated[str, typer.Option("--out", help="Run folder: config, log.jsonl, checkpoint, model.")],
    max_minutes: Annotated[float, typer.Option("--max-minutes", help="Wall-clock budget of this invocation.")] = 60.0,
    cpu_minutes: Annotated[float, typer.Option("--cpu-minutes", help="CPU-time budget of this invocation, every thread counted: core-minutes, the same for runs that share a machine (0: no limit).")] = 0.0,
    max_steps: Annotated[int, typer.Option("--max-steps", help="Stop after this many steps in all (0: no limit).")] = 0,
    resume: Annotated[bool, typer.Option("--resume", help="Continue the run in --out from its checkpoint.")] = False,
    device: Annotated[str, typer.Option("--device", help="cpu or cuda.")] = "cpu",
    batch: Annotated[int, typer.Option("--batch", help="Samples per step.")] = 16,
    lr: Annotated[float, typer.Option("--lr", help="Adam learning rate.")] = 1e-3,
    seed: Annotated[int, typer.Option("--seed", help="Seed of initialisation and batch order.")] = 0,
    baseline: Annotated[Optional[str], typer.Option("--baseline", help="Train a baseline instead: naive (no pose branch) or multistage (PCA frame).")] = None,
    rotation_head: Annotated[str, typer.Option("--rotation-head", help="SCARP's rotation head, new runs only: axis (l=2 axis line and Gram-Schmidt) or svd (the paper's SVD of three vectors).")] = "axis",
    posed_weight: Annotated[float, typer.Option("--posed-weight", help="SCARP: weight of the end-to-end loss on the output in the observed pose (0: the paper's losses alone).")] = 4.0,
    features: Annotated[str, typer.Option("--features", help="SCARP, new runs only: the generator's code from both branches, or, to ablate one (Table II), from shape (PointNet++ alone) or pose (the TFN code alone).")] = "both",
    target: Annotated[str, typer.Option("--target", help="SCARP: full (complete the shape) or partial (auto-encode the view; the ablation w/o SC of Table II).")] = "full",
    init: Annotated[Optional[str], typer.Option("--init", help="Fine-tune: start a new run from these weights of the same kind (a run folder, or weights/<category>.json); their config is kept.")] = None,
    keep_best: Annotated[bool, typer.Option("--keep-best", help="Write the weights of the validation with the lowest posed CD (the --init weights and the last step included) as model.safetensors, not the last ones.")] = False,
    val_every: Annotated[int, typer.Option("--val-every", help="Validate every this many steps.")] = 200,
    val_samples: Annotated[int, typer.Option("--val-samples", help="Validate on the first this many validation records (those of --data first, then of each --mix; 0: all).")] = 128,
    mix: Annotated[Optional[list[str]], typer.Option("--mix", help="New runs: another dataset of the category (e.g. `scarp data from-meshes --split train` views of real meshes) whose train and val records join --data's; record counts set the ratio (repeat for more).")] = None,
) -> None:
    """Train SCARP (or a baseline) on a dataset: checkpoints every 2 minutes, resumable, one JSON line per logged step."""
    if device not in ("cpu", "cuda"):
        raise ScarpError(f"--device must be cpu or cuda, not {device!r}")
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from scarp.model import ScarpConfig
    from scarp.train.loop import TrainOptions, train

    config = ScarpConfig(rotation_head=rotation_head, features=features)
    options = TrainOptions(batch=batch, lr=lr, max_minutes=max_minutes, cpu_minutes=cpu_minutes, max_steps=max_steps,
                           seed=seed, device=device, posed_weight=posed_weight, target=target, keep_best=keep_best,
                           val_every=val_every, val_samples=val_samples)
    columns = (TextColumn("step {task.completed}"), BarColumn(), TimeElapsedColumn(), TextColumn("{task.description}"))
    with Progress(*columns, console=stderr_console()) as progress:
        task = progress.add_task("", total=max_steps or None)

        def report(step: int, row: dict) -> None:
            text = " ".join(f"{k} {row[k]:.4g}" for k in ("total", "shape", "posed", "rotation", "axes", "translation")
                            if k in row)
            progress.update(task, completed=step, description=text)

        result = train(data=data, out=out, category=category, kind=baseline or "scarp", config=config,
                       options=options, resume=resume, init=init, mix=mix or (), progress=report)
    pose = f", median z-axis error {result['z_median_deg']:.1f} deg" if "z_median_deg" in result else ""
    kept = f" (kept step {result['kept_step']})" if result["kept_step"] != result["step"] else ""
    say(f"step {result['step']}{kept}: validation posed CD x10^3 {result['posed_cd_x1e3']:.4g}{pose}; "
         f"model in {out}/model.safetensors")


@app.command("eval")
@handle_errors
def eval_command(
    model: Annotated[str, typer.Option("--model", help="Run folder written by `scarp train`.")],
    data: Annotated[str, typer.Option("--data", help="Dataset folder.")],
    split: Annotated[str, typer.Option("--split", help="train, val or test.")] = "test",
    limit: Annotated[int, typer.Option("--limit", help="Evaluate the first N records only (0: all).")] = 0,
    naive: Annotated[Optional[str], typer.Option("--naive", help="Run folder of baseline (b), `scarp train --baseline naive`.")] = None,
    multistage: Annotated[Optional[str], typer.Option("--multistage", help="Run folder of baseline (c), `scarp train --baseline multistage`.")] = None,
    refine: Annotated[bool, typer.Option("--refine", help="Also score every learned method after the rigid ICP refinement of `scarp complete` (columns <method>+icp), and with the observed points that `scarp complete` writes after the completion (<method>+icp+obs).")] = False,
    flips: Annotated[bool, typer.Option("--flips/--no-flips", help="With --refine, also start SCARP's ICP from the other front and keep the better start (not done by `scarp complete`).")] = False,
    corrupt: Annotated[str, typer.Option("--corrupt", help="Add to each test view first: none, outliers (2 % more points, uniform in the view's box grown by 50 %) or table (a disc of 30 % more points under the object).")] = "none",
    clean: Annotated[bool, typer.Option("--clean/--no-clean", help="Clean each view as `scarp complete` does before the learned methods see it.")] = True,
    json_out: JsonOpt = False,
) -> None:
    """Evaluate a trained model beside the baselines: (a) the partial input, (b) naive, (c) multi-stage.

    Reports CD x10^3 and F-score@0.01 in the observed pose at the true scale, EMD x10^2 of the canonical
    shape, and rotation, translation and scale errors.
    """
    from scarp.train.evaluate import METRICS, evaluate

    from scarp.data.records import read_meta

    available = read_meta(data)["counts"].get(split, 0)
    with counting_progress("eval") as progress:
        task = progress.add_task("eval", total=min(limit, available) if limit else available)
        summary = evaluate(model=model, data=data, split=split, limit=limit, naive=naive, multistage=multistage,
                           refine=refine, flips=flips, corrupt=corrupt, clean=clean,
                           progress=lambda k: progress.advance(task, k))
    if json_out:
        print(json.dumps(summary))
        return
    methods = [m for m in summary if isinstance(summary[m], dict)]
    print("\t".join(["metric", *methods]))
    for key in METRICS:
        for suffix in ("", "_median"):
            cells = [number(summary[m].get(key + suffix)) for m in methods]
            print("\t".join([key + (" (median)" if suffix else " (mean)"), *cells]))
    say(f"{summary['samples']} {summary['category']} records of split {summary['split']}, corrupt {corrupt}, "
        f"{'cleaned' if clean else 'not cleaned'}")


@app.command("export")
@handle_errors
def export_command(
    run: Annotated[str, typer.Argument(help="Run folder written by `scarp train`.")],
    evaluation: Annotated[list[str], typer.Option("--eval", help="JSON files written by `scarp eval --json` for this run; the first gives the card's headline figures (repeat the option for more).")],
    out: Annotated[str, typer.Option("--out", help="Weights folder.")] = "weights",
    float16: Annotated[bool, typer.Option("--float16/--float32", help="Store the weights as float16 (they load as float32) or as trained.")] = True,
    name: Annotated[Optional[str], typer.Option("--name", help="A classifier's name: classifier (the default, for --category auto) or classifier_scene (for --scene).")] = None,
) -> None:
    """Ship a trained run as <out>/<category>.safetensors with its JSON card (config, data, figures, sha256)."""
    from pathlib import Path

    from scarp.train.export import export_weights

    summaries = []
    for path in evaluation:
        try:
            summaries.append(json.loads(Path(path).read_text()))
        except (OSError, ValueError) as error:
            raise ScarpError(f"{path}: cannot read the evaluation JSON ({error})") from None
    say(f"wrote {export_weights(run=run, evaluation=summaries[0], more=summaries[1:], out=out, float16=float16, name=name)}")


@app.command("train-classifier")
@handle_errors
def train_classifier_command(
    data: Annotated[list[str], typer.Option("--data", help="A dataset folder of one category (repeat: one per category).")],
    out: Annotated[str, typer.Option("--out", help="Run folder: config, log.jsonl, model.")],
    epochs: Annotated[int, typer.Option("--epochs", help="Passes over the training views.")] = 30,
    max_minutes: Annotated[float, typer.Option("--max-minutes", help="Stop after the epoch that passes this wall-clock budget.")] = 30.0,
    per_category: Annotated[int, typer.Option("--per-category", help="Training views drawn of each category (0: all).")] = 4800,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the draws and the initialisation.")] = 0,
    lr: Annotated[float, typer.Option("--lr", help="Adam learning rate (cosine-annealed over the epochs).")] = 1e-3,
    init: Annotated[Optional[str], typer.Option("--init", help="Fine-tune this classifier (a card, e.g. weights/classifier.json, or a run folder) instead of starting from random weights.")] = None,
    stretch: Annotated[float, typer.Option("--stretch", help="Scale each training view anew every epoch by up to this factor (or its inverse) along three random orthogonal axes; 1: off.")] = 1.0,
    context: Annotated[bool, typer.Option("--context", help="A new classifier joins each point's features by the mean, maximum and minimum over its neighbourhood (a fine-tune keeps its start's).")] = False,
    input_points: Annotated[int, typer.Option("--input-points", help="Points of each prepared view that the classifier takes (`scarp complete` draws them from the cleaned cloud as for the models).")] = 256,
    graph: Annotated[Optional[list[int]], typer.Option("--graph", help="A shared layer (0: the first) of a new classifier that also adds a learnt projection of its input's mean over each point's neighbourhood, a graph convolution (repeat for more; a fine-tune keeps its start's).")] = None,
) -> None:
    """Train the category classifier that lets `--category auto` run one model per file.

    It learns from the training views of the datasets, prepared as `scarp complete` prepares its
    inputs, and keeps the epoch with the best validation accuracy. Views of meshes (`scarp data
    from-meshes --split train`) may join the generated datasets of their category.
    """
    from scarp.train.classify import train_classifier

    with counting_progress("epoch") as progress:
        task = progress.add_task("epoch", total=epochs)
        best = train_classifier(data=data, out=out, epochs=epochs, max_minutes=max_minutes, per_category=per_category,
                                seed=seed, lr=lr, init=init, stretch=stretch, context=context, graph=graph or (),
                                input_points=input_points,
                                progress=lambda epoch, row: progress.update(task, completed=epoch))
    say(f"epoch {best['epoch']}: validation accuracy {best['val_accuracy']:.4f}; model in {out}/model.safetensors")


@app.command("eval-classifier")
@handle_errors
def eval_classifier_command(
    data: Annotated[list[str], typer.Option("--data", help="A dataset folder of one category (repeat for more).")],
    model: Annotated[Optional[str], typer.Option("--model", help="Run folder of `scarp train-classifier`, or a classifier card (default: the installed classifier).")] = None,
    split: Annotated[str, typer.Option("--split", help="train, val or test.")] = "test",
    limit: Annotated[int, typer.Option("--limit", help="The first N views of each dataset only (0: all).")] = 0,
    pipeline: Annotated[bool, typer.Option("--pipeline", help="Score the category `scarp complete --category auto` ends with, the installed models arbitrating where the classifier is unsure.")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Score the category classifier: accuracy and confusion matrix (rows: true, columns: predicted)."""
    from scarp.inference.classify import AutoCompleter, Classifier
    from scarp.inference.weights import CLASSIFIER, installed_models, weights_folder
    from scarp.train.classify import confusion_matrix

    classifier = Classifier.load(model or weights_folder() / f"{CLASSIFIER}.json")
    auto = AutoCompleter(classifier, {c["category"]: c for c in installed_models()}) if pipeline else None
    with counting_progress("views") as progress:
        task = progress.add_task("views", total=None)
        result = confusion_matrix(model=classifier, data=data, split=split, limit=limit, pipeline=auto,
                                  progress=lambda k: progress.advance(task, k))
    result["pipeline"] = pipeline
    if json_out:
        print(json.dumps(result))
        return
    print("\t".join(["true \\ predicted", *result["classes"]]))
    for name, row in zip(result["categories"], result["confusion"]):
        print("\t".join([name, *map(str, row)]))
    say(f"accuracy {result['accuracy']:.4f} over {sum(result['counts'])} views of split {split}")
