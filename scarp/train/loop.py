"""``scarp train``: multi-task training of SCARP with checkpoints, resume and a JSONL log.

A run folder holds ``config.json`` (model config, data, options), ``log.jsonl``
(one object per logged step, validation included), ``checkpoint.pt`` (model,
optimiser, step, RNG state; loaded with ``weights_only=True``) and, at the
end, ``model.safetensors``: the last weights, or with ``keep_best`` those of the
validation with the lowest posed CD (``best.safetensors`` holds them meanwhile,
and the checkpoint their CD, so a resumed run competes with its earlier best).
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from scarp.errors import ScarpError


@dataclass(frozen=True)
class TrainOptions:
    """Options of a training run.

    Attributes:
        batch: samples per step.
        lr: Adam learning rate.
        max_minutes: wall-clock budget of this invocation.
        cpu_minutes: CPU-time budget of this invocation, every thread counted (core-minutes with
            one thread), so that runs sharing a machine get the same compute; 0: none.
        max_steps: stop after this many steps in all (0: no limit).
        log_every, val_every, checkpoint_minutes: cadence of logging, validation and checkpoints.
        val_samples: validation samples used at each validation (0: all).
        seed: seed of initialisation and batch order.
        device: ``cpu`` or ``cuda``.
        posed_weight: weight of SCARP's end-to-end loss on its output in the observed pose.
        target: what the generator learns to output: ``full`` (shape completion) or ``partial``
            (the ablation "w/o SC" of Table II: auto-encode the observed points, while the pose
            heads keep their own losses).
        keep_best: ship the weights of the best validation (lowest posed CD, the final one
            included) rather than the last; validation is of ``val_samples`` samples of the
            validation split, never of the test split.
    """

    batch: int = 16
    lr: float = 1e-3
    max_minutes: float = 60.0
    cpu_minutes: float = 0.0
    max_steps: int = 0
    log_every: int = 10
    val_every: int = 200
    checkpoint_minutes: float = 2.0
    val_samples: int = 128
    seed: int = 0
    device: str = "cpu"
    posed_weight: float = 4.0
    target: str = "full"
    keep_best: bool = False


def _prepared_view(args) -> np.ndarray:
    from scarp.inference.completer import prepare_input

    view, count, view_points = args
    prepared = prepare_input(view, size=count, view_points=view_points)
    return (prepared.local.astype(np.float64) * prepared.extent + prepared.centre).astype(np.float32)


def network_inputs(partial: np.ndarray, count: int, *, workers: int = 1) -> np.ndarray:
    """The views (S, P, 3) as ``scarp complete`` prepares them for the network (cleaned, at
    the views' density, farthest-point sampled), in their own frame and units: (S, count, 3)."""
    jobs = [(view, count, partial.shape[1]) for view in partial.astype(np.float64)]
    if workers > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # spawn: a child forked after torch ran its OpenMP threads hangs in pykdtree's queries,
        # which bind to torch's OpenMP runtime where torch loaded first.
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            return np.stack(list(pool.map(_prepared_view, jobs, chunksize=64)))
    return np.stack([_prepared_view(job) for job in jobs])


def input_cache_name(count: int) -> str:
    """The file name of the cached network inputs of ``count`` points of a split: it names the
    cleaning's outlier rule (:data:`scarp.geometry.cleaning.OUTLIER_STD`), so that inputs
    cleaned by another rule are made anew rather than read."""
    from scarp.geometry.cleaning import OUTLIER_STD

    return f"inputs-{count}-std{OUTLIER_STD:g}.npy"


def has_inputs(folder: str | os.PathLike, split: str, count: int) -> bool:
    """Whether :func:`cached_network_inputs` can give ``split`` of ``folder``: it holds shards of
    it, or only the cached inputs, as ``scarp data scene-pieces`` writes them."""
    from scarp.data.records import has_split

    return has_split(folder, split) or (Path(folder) / split / input_cache_name(count)).is_file()


def cached_network_inputs(folder: str | os.PathLike, split: str, count: int, *, workers: int = 1,
                          draw: int = 0, seed: int = 0) -> np.ndarray:
    """:func:`network_inputs` of a split, cached beside its shards (:func:`input_cache_name`).

    Cleaning every view takes minutes for a large split, and each run on the
    same records needs the same inputs; the first run fills the cache with
    every core. ``draw`` > 0 takes that many views at random (``seed``), in
    their order, cached with ``-draw<draw>-seed<seed>`` in the name unless
    the whole split's inputs are cached already.
    """
    from scarp.data.records import load_split
    from scarp.io.atomic import atomic_write

    whole = Path(folder) / split / input_cache_name(count)
    path, views = whole, None
    if draw:
        drawn = whole.with_name(f"{whole.stem}-draw{draw}-seed{seed}.npy")
        if drawn.is_file():
            return np.load(drawn)
        if whole.is_file():
            inputs = np.load(whole)
            return inputs[_drawn(len(inputs), draw, seed)] if len(inputs) > draw else inputs
        views = load_split(folder, split)["partial"]
        if len(views) > draw:
            path, views = drawn, views[_drawn(len(views), draw, seed)]
    if path.is_file():
        return np.load(path)
    views = load_split(folder, split)["partial"] if views is None else views
    inputs = network_inputs(views, count, workers=workers)
    atomic_write(path, lambda stream: np.save(stream, inputs))
    return inputs


def _drawn(total: int, draw: int, seed: int) -> np.ndarray:
    """(draw,) the sorted indices of ``draw`` of ``total`` views drawn by ``seed``."""
    return np.sort(np.random.default_rng(seed).choice(total, draw, replace=False))


def canonical_partial(records: dict) -> np.ndarray:
    """The views of ``records`` in the canonical frame: ``(partial − t) R / s``, (S, P, 3) float32."""
    shifted = records["partial"].astype(np.float64) - records["translation"][:, None]
    return (shifted @ records["rotation"] / records["scale"][:, None, None]).astype(np.float32)


class _Split:
    """One split of one or more datasets, their records one after another, on ``device``."""

    def __init__(self, folders: Sequence[str], split: str, input_points: int, device, target: str = "full"):
        import torch

        from scarp.data.records import has_split, load_split

        parts = {key: [] for key in ("inputs", "full", "full_observed", "rotation", "translation", "scale")}
        for folder in folders:
            if not has_split(folder, split):
                continue
            data = load_split(folder, split)
            parts["inputs"].append(cached_network_inputs(folder, split, input_points,
                                                         workers=len(os.sched_getaffinity(0))))
            # "full" and "full_observed" are what the generator learns, whatever the target.
            if target == "partial":
                parts["full"].append(canonical_partial(data))
                parts["full_observed"].append(data["partial"])
            else:
                parts["full"].append(data["full"])
                parts["full_observed"].append(data["full_observed"])
            for key in ("rotation", "translation", "scale"):
                parts[key].append(data[key].astype(np.float32))
        if not parts["inputs"]:
            raise ScarpError(f"no dataset of {', '.join(map(str, folders))} has a {split} split")
        for key, arrays in parts.items():
            setattr(self, key, torch.from_numpy(np.concatenate(arrays)).to(device))
        self.size = len(self.scale)

    def batch(self, index, targets: int | None = None, rng: np.random.Generator | None = None):
        """Samples ``index``; ``targets`` random points of each full shape (all when None)."""
        import torch

        full, observed = self.full[index], self.full_observed[index]
        if targets is not None and targets < full.shape[1]:
            keep = torch.from_numpy(rng.permutation(full.shape[1])[:targets]).to(full.device)
            full, observed = full[:, keep], observed[:, keep]
        return dict(points=self.inputs[index], full=full, full_observed=observed, rotation=self.rotation[index],
                    translation=self.translation[index], scale=self.scale[index])


def train(*, data: str | os.PathLike, out: str | os.PathLike, category: str | None = None, kind: str = "scarp",
          options: TrainOptions = TrainOptions(), config=None, resume: bool = False, init: str | None = None,
          mix: Sequence[str] = (), progress: Callable[[int, dict], None] | None = None) -> dict:
    """Train (or resume) a SCARP model on a dataset folder.

    Args:
        data: folder made by ``scarp data synth``.
        mix: new runs only: more datasets of the same category (e.g. views of meshes, ``scarp data
            from-meshes --split train``, or ``--split val``) whose train and val records join
            ``data``'s; steps draw from all training records alike, so their counts set the ratio.
        out: run folder.
        category: expected category; checked against the dataset's.
        options: :class:`TrainOptions`.
        kind: ``scarp``, or a baseline: ``naive`` or ``multistage`` (new runs only).
        config: a :class:`~scarp.model.ScarpConfig` (new runs only).
        resume: continue the run in ``out`` from its checkpoint.
        init: new runs only: start from these weights (a run folder, or installed weights: a card
            or its ``.safetensors``) of the same kind; the config is theirs, ``config`` is ignored.
        progress: called with (step, losses) at every logged step.

    Returns:
        The last validation metrics.
    """
    import torch

    from scarp.data.records import read_meta
    from scarp.model import MODEL_KINDS, ScarpConfig, build_model, count_parameters
    from scarp.train.losses import completion_losses, scarp_losses

    meta = read_meta(data)
    if category is not None and meta["category"] != category:
        raise ScarpError(f"{data} holds {meta['category']} records, not {category}")
    if resume and mix:
        raise ScarpError("--mix is for new runs; --resume takes the datasets the run was started with")
    for folder in mix:
        other = read_meta(folder)["category"]
        if other != meta["category"]:
            raise ScarpError(f"--mix {folder}: holds {other} records, not {meta['category']}")
    if options.device == "cuda" and not torch.cuda.is_available():
        raise ScarpError("--device cuda: no CUDA device is available to torch here")
    if options.batch < 1 or options.lr <= 0 or options.max_minutes <= 0 or options.val_every < 1:
        raise ScarpError("--batch, --lr, --max-minutes and --val-every must be positive")
    if options.val_samples < 0:
        raise ScarpError(f"--val-samples must be 0 (all) or more, not {options.val_samples}")
    if options.cpu_minutes < 0:
        raise ScarpError(f"--cpu-minutes must be 0 (no limit) or more, not {options.cpu_minutes}")
    if options.target not in ("full", "partial"):
        raise ScarpError(f"--target must be full or partial, not {options.target!r}")
    if options.target != "full" and kind != "scarp":
        raise ScarpError("--target partial is an ablation of SCARP; train the baselines on the full shapes")
    if options.posed_weight < 0:
        raise ScarpError(f"--posed-weight must be >= 0, not {options.posed_weight}")
    run = Path(out)
    checkpoint_path = run / "checkpoint.pt"
    if resume and init:
        raise ScarpError("--init starts a new run; --resume continues one from its own checkpoint")
    if resume:
        if not checkpoint_path.is_file():
            raise ScarpError(f"{out}: no checkpoint.pt to resume from")
        saved = json.loads((run / "config.json").read_text())
        mix = [entry["path"] for entry in saved.get("mix", [])]
        config = ScarpConfig.from_dict(saved["model"])
        kind = saved["kind"]
        # Runs from before the posed loss existed resume without it.
        options = TrainOptions(**{"posed_weight": 0.0, **saved["options"], "max_minutes": options.max_minutes,
                                  "cpu_minutes": options.cpu_minutes, "max_steps": options.max_steps,
                                  "device": options.device,
                                  "keep_best": options.keep_best or saved["options"].get("keep_best", False)})
    else:
        if run.exists() and any(run.iterdir()):
            raise ScarpError(f"{out}: is not empty; pass --resume to continue the run there")
        start_state = None
        if init:
            start_state, config, init_kind, init_sha = _initial_weights(init)
            if init_kind != kind:
                raise ScarpError(f"--init {init}: holds a {init_kind} model, but this run trains {kind}")
        run.mkdir(parents=True, exist_ok=True)
        config = config or ScarpConfig()
    if kind not in MODEL_KINDS:
        raise ScarpError(f"model kind must be one of {', '.join(MODEL_KINDS)}, not {kind!r}")
    device = torch.device(options.device)
    torch.manual_seed(options.seed)
    model = build_model(kind, config).to(device)
    optimiser = torch.optim.Adam(model.parameters(), lr=options.lr)
    step = 0
    best = dict(cd=float("inf"), step=-1)
    rng = np.random.default_rng(options.seed)
    if resume:
        state = torch.load(checkpoint_path, map_location=device, weights_only=True)
        model.load_state_dict(state["model"])
        optimiser.load_state_dict(state["optimiser"])
        step = int(state["step"])
        best = dict(cd=float(state.get("best_cd", float("inf"))), step=int(state.get("best_step", -1)))
        rng = np.random.default_rng([options.seed, step])
    else:
        if start_state is not None:
            model.load_state_dict(start_state)
        (run / "config.json").write_text(json.dumps(dict(
            init=dict(path=str(init), sha256=init_sha) if init else None,
            kind=kind, model=config.to_dict(), options=options.__dict__, data=str(data), data_recipe=meta["recipe"],
            mix=[dict(path=str(folder), recipe=read_meta(folder)["recipe"]) for folder in mix],
            category=meta["category"], symmetry=meta["symmetry"], parameters=count_parameters(model)), indent=2))
    symmetric = meta["symmetry"] == "continuous-z"
    train_split = _Split([data, *mix], "train", config.input_points, device, options.target)
    val_split = _Split([data, *mix], "val", config.input_points, device, options.target)
    log = open(run / "log.jsonl", "a")
    start = last_checkpoint = time.monotonic()
    cpu_start = time.process_time()
    metrics: dict = {}

    def save() -> None:
        temporary = checkpoint_path.with_suffix(".tmp")
        torch.save(dict(model=model.state_dict(), optimiser=optimiser.state_dict(), step=step,
                        best_cd=best["cd"], best_step=best["step"]), temporary)
        os.replace(temporary, checkpoint_path)

    def write_weights(path: Path) -> None:
        from safetensors.torch import save_file

        temporary = path.with_suffix(".tmp")
        save_file({k: v.contiguous().cpu() for k, v in model.state_dict().items()}, str(temporary))
        os.replace(temporary, path)

    def validated() -> dict:
        result = validate(model, val_split, options.val_samples)
        if options.keep_best and result["posed_cd_x1e3"] < best["cd"]:
            best.update(cd=result["posed_cd_x1e3"], step=step)
            write_weights(run / "best.safetensors")
        return result

    if options.keep_best and init and step == 0:
        # The weights fine-tuned from compete too: a run that only got worse ships them unchanged.
        log.write(json.dumps({"step": 0, "minutes": 0.0, "val": validated()}) + "\n")
    try:
        while True:
            elapsed = (time.monotonic() - start) / 60
            cpu = (time.process_time() - cpu_start) / 60
            if (elapsed >= options.max_minutes or (options.max_steps and step >= options.max_steps)
                    or (options.cpu_minutes and cpu >= options.cpu_minutes)):
                break
            model.train()
            index = torch.from_numpy(rng.integers(train_split.size, size=options.batch)).to(device)
            # As many targets as outputs: the loss's neighbour search is the costliest part of a step.
            batch = train_split.batch(index, targets=model.output_points, rng=rng)
            out = model(batch["points"])
            if kind == "scarp":
                losses = scarp_losses(out, batch, symmetric=symmetric, posed_weight=options.posed_weight)
            else:
                losses = completion_losses(out, batch)
            optimiser.zero_grad()
            losses["total"].backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
            optimiser.step()
            step += 1
            if step % options.log_every == 0:
                row = {"step": step, "minutes": round(elapsed, 3), "cpu_minutes": round(cpu, 3),
                       **{k: float(v.detach()) for k, v in losses.items()}}
                log.write(json.dumps(row) + "\n")
                log.flush()
                if progress:
                    progress(step, row)
            if step % options.val_every == 0:
                metrics = validated()
                log.write(json.dumps({"step": step, "minutes": round(elapsed, 3), "val": metrics}) + "\n")
                log.flush()
            if time.monotonic() - last_checkpoint > 60 * options.checkpoint_minutes:
                save()
                last_checkpoint = time.monotonic()
    finally:
        save()
        log.close()
    metrics = validated()
    save()
    with open(run / "log.jsonl", "a") as log:
        log.write(json.dumps({"step": step, "final": True, "val": metrics}) + "\n")
    if options.keep_best and best["step"] != step and (run / "best.safetensors").is_file():
        from safetensors.torch import load_file

        model.load_state_dict(load_file(str(run / "best.safetensors")))
        metrics = validate(model, val_split, options.val_samples)
        with open(run / "log.jsonl", "a") as log:
            log.write(json.dumps({"step": step, "kept": best["step"], "val": metrics}) + "\n")
    write_weights(run / "model.safetensors")
    return dict(metrics, step=step, kept_step=best["step"] if options.keep_best else step)


def _initial_weights(source: str):
    """State dict, config, kind and sha256 of ``--init``: a run folder or installed weights (float16
    weights train on in float32)."""
    from scarp.inference.weights import load_run, sha256_of
    from scarp.model import ScarpConfig

    model, saved = load_run(source)
    sha256 = saved.get("sha256") or sha256_of(Path(source) / "model.safetensors")
    return model.state_dict(), ScarpConfig.from_dict(saved["model"]), saved["kind"], sha256


def validate(model, split: _Split, count: int) -> dict:
    """Mean posed CD-L2 x 10³ (in the true scale) on the first ``count`` samples (0: all); for SCARP also the
    median up-axis and geodesic errors (degrees) and the canonical CD-L2."""
    import torch

    from scarp.train.losses import chamfer_l2, geodesic_angle, up_axis_angle

    model.eval()
    index = torch.arange(min(count, split.size) if count else split.size)
    with torch.no_grad():
        batch = split.batch(index)
        out = model(batch["points"])
        scale = batch["scale"][:, None, None]
        metrics = dict(posed_cd_x1e3=1e3 * float(chamfer_l2(out["output"] / scale, batch["full_observed"] / scale).mean()))
        if "rotation" in out:
            metrics.update(
                z_median_deg=float(up_axis_angle(out["rotation"], batch["rotation"]).median()),
                geodesic_median_deg=float(geodesic_angle(out["rotation"], batch["rotation"]).median()),
                canonical_cd_l2=float(chamfer_l2(out["canonical"], batch["full"]).mean()),
            )
        return metrics
