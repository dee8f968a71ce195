"""``scarp train-classifier``: learn the one-pass category classifier of ``--category auto``.

It trains on the network inputs of several datasets (one per category, made
by ``scarp data synth``), exactly as :func:`scarp.inference.prepare_input`
makes them at inference, so the classifier sees what ``scarp complete``
feeds it. A run folder holds ``config.json``, ``log.jsonl`` (one line per
epoch, validation accuracy included) and ``model.safetensors``, the weights
of the epoch with the best validation accuracy and the statistics of its
training views' hidden features (:mod:`scarp.model.typicality`).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from scarp.errors import ScarpError, one_line


def _labelled_inputs(data: Sequence[str], categories: list[str], split: str, per_category: int,
                     input_points: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The network inputs and labels of ``split`` of every dataset that has it."""
    from scarp.data.records import read_meta
    from scarp.train.loop import cached_network_inputs, has_inputs

    inputs, labels = [], []
    for folder in data:
        if not has_inputs(folder, split, input_points):
            continue
        label = categories.index(read_meta(folder)["category"])
        views = cached_network_inputs(folder, split, input_points, workers=len(os.sched_getaffinity(0)),
                                      draw=per_category, seed=seed)
        inputs.append(views)
        labels.append(np.full(len(views), label))
    return np.concatenate(inputs), np.concatenate(labels)


def _features(model, inputs: np.ndarray, batch: int = 256):
    """The classifier's features (N, P, F) of network inputs (N, P, 3), and their neighbourhoods
    (N, P, K) int32."""
    import torch

    from scarp.model.classifier import invariant_features

    config = model.config
    features = index = None
    with torch.no_grad():
        for k in range(0, len(inputs), batch):
            part, near = invariant_features(torch.from_numpy(inputs[k:k + batch]), config.neighbours, config.context,
                                            with_index=True)
            if features is None:
                # Filled in place: a list joined at the end would need twice the memory.
                features = torch.empty((len(inputs),) + part.shape[1:], dtype=part.dtype)
                index = torch.empty((len(inputs),) + near.shape[1:], dtype=torch.int32)
            features[k:k + batch], index[k:k + batch] = part, near
    return features, index


def train_classifier(*, data: Sequence[str], out: str | os.PathLike, epochs: int = 30, max_minutes: float = 30.0,
                     per_category: int = 4800, batch: int = 128, lr: float = 1e-3, seed: int = 0,
                     init: str | os.PathLike | None = None, stretch: float = 1.0, context: bool = False,
                     graph: Sequence[int] = (), input_points: int = 256,
                     progress: Callable[[int, dict], None] | None = None) -> dict:
    """Train a :class:`~scarp.model.classifier.CategoryClassifier` on several datasets.

    Args:
        data: dataset folders, one or more per category; each category needs a train and a val
            split among its datasets (views of meshes, ``scarp data from-meshes --split train``,
            may add training views alone).
        out: run folder to create (must be empty or absent).
        epochs, max_minutes: stop after whichever comes first.
        per_category: training views drawn of each dataset (0: all), so that no category dominates.
        batch, lr, seed: mini-batch size, Adam learning rate, seed of the draws and the initialisation.
        init: start from this classifier (a card or a run folder) instead of random weights; the
            data must hold exactly its categories, and it keeps their order and its config.
        stretch: above 1, each training view is scaled anew in every epoch by up to this factor (or
            its inverse) along three random orthogonal axes before its features are computed: the
            anisotropic augmentation of ``scarp data synth --stretch``, here on the views themselves.
        context: a new classifier joins each point's features by its neighbourhood's
            (:class:`~scarp.model.config.ClassifierConfig`); a fine-tune keeps its start's.
        graph: the shared layers of a new classifier that also take their input's neighbourhood mean
            (:class:`~scarp.model.config.ClassifierConfig`); a fine-tune keeps its start's.
        input_points: the points of each prepared view that the classifier takes.
        progress: called with (epoch, row) after every epoch.

    Returns:
        The log row of the best epoch (``val_accuracy`` among its keys).
    """
    import torch
    from safetensors.torch import save_file

    from scarp.data.records import read_meta
    from scarp.model.classifier import CategoryClassifier
    from scarp.model.config import ClassifierConfig

    # A category may have several datasets (views of single objects, pieces of scenes).
    categories = list(dict.fromkeys(read_meta(folder)["category"] for folder in data))
    if len(categories) < 2:
        raise ScarpError(f"--data needs datasets of two categories or more; got {', '.join(categories)}")
    if not stretch >= 1:
        raise ScarpError(f"--stretch {stretch}: must be at least 1 (1: no stretching)")
    run = Path(out)
    if run.exists() and any(run.iterdir()):
        raise ScarpError(f"{out}: is not empty; choose a new run folder")
    torch.manual_seed(seed)
    start = _initial_classifier(init, categories) if init else None
    config = (ClassifierConfig(categories=tuple(categories), context=context, graph=tuple(graph))
              if start is None else start[0])
    run.mkdir(parents=True, exist_ok=True)
    categories = list(config.categories)
    model = CategoryClassifier(config)
    if start is not None:
        try:
            model.load_state_dict(start[1])
        except RuntimeError as error:
            raise ScarpError(f"--init {init}: its weights do not fit its config ({one_line(error)})") from None
    train_inputs, train_labels = _labelled_inputs(data, categories, "train", per_category, input_points, seed)
    val_inputs, val_labels = _labelled_inputs(data, categories, "val", 0, input_points, seed)
    train_features, train_index = _features(model, train_inputs)
    val_features, val_index = _features(model, val_inputs)
    train_labels, val_labels = torch.from_numpy(train_labels), torch.from_numpy(val_labels)
    (run / "config.json").write_text(json.dumps(dict(
        kind="classifier", model=model.config.to_dict(), input_points=input_points,
        options=dict(epochs=epochs, per_category=per_category, batch=batch, lr=lr, seed=seed, stretch=stretch),
        init=None if start is None else dict(path=str(init), sha256=start[2]),
        data=[str(folder) for folder in data], data_recipes=[read_meta(folder)["recipe"] for folder in data],
        train_views=len(train_labels)), indent=2))
    optimiser = torch.optim.Adam(model.parameters(), lr=lr)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, epochs)
    rng = np.random.default_rng(seed)

    def val_accuracy() -> float:
        model.eval()
        with torch.no_grad():
            predicted = torch.cat([model.classify(val_features[k:k + 512], val_index[k:k + 512])
                                   .argmax(-1) for k in range(0, len(val_labels), 512)])
        return float((predicted == val_labels).double().mean())

    def save() -> None:
        save_file({k: v.contiguous() for k, v in model.state_dict().items()}, str(run / "model.safetensors"))

    began, best = time.monotonic(), None
    with open(run / "log.jsonl", "w") as log:
        if start is not None:
            # A fine-tune keeps its start where no epoch does better on validation.
            best = dict(epoch=0, minutes=0.0, loss=None, val_accuracy=val_accuracy())
            log.write(json.dumps(best) + "\n")
            save()
        for epoch in range(1, epochs + 1):
            model.train()
            order = torch.from_numpy(rng.permutation(len(train_labels)))
            total = 0.0
            for k in range(0, len(order), batch):
                index = order[k:k + batch]
                features, near = ((train_features[index], train_index[index]) if stretch == 1 else
                                  _features(model, _stretched(train_inputs[index.numpy()], stretch, rng)))
                # A random half of each cloud's points: the pooled features must not hinge on a few.
                keep = torch.from_numpy(rng.permutation(train_features.shape[1])[:train_features.shape[1] // 2])
                loss = torch.nn.functional.cross_entropy(model.classify(features, near, keep),
                                                         train_labels[index])
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
                total += float(loss.detach()) * len(index)
            schedule.step()
            row = dict(epoch=epoch, minutes=round((time.monotonic() - began) / 60, 3),
                       loss=total / len(order), val_accuracy=val_accuracy())
            log.write(json.dumps(row) + "\n")
            log.flush()
            if progress:
                progress(epoch, row)
            if best is None or row["val_accuracy"] >= best["val_accuracy"]:
                best = row
                save()
            if row["minutes"] >= max_minutes:
                break
    _keep_statistics(model, run / "model.safetensors", train_features, train_index, train_labels.numpy())
    return best


def _keep_statistics(model, path: Path, features, index, labels: np.ndarray, batch: int = 512) -> None:
    """Add the :mod:`scarp.model.typicality` statistics of the training views' ``features`` (N, P, F)
    (neighbourhoods ``index`` (N, P, K)) under the weights saved at ``path`` (the best
    epoch's) to that file."""
    import torch
    from safetensors.torch import load_file, save_file

    from scarp.model.typicality import fit

    state = load_file(str(path))
    model.load_state_dict(state)
    model.eval()
    with torch.no_grad():
        hidden = torch.cat([model.hidden(features[k:k + batch], index[k:k + batch])
                            for k in range(0, len(features), batch)])
    statistics = fit(hidden.numpy(), labels, len(model.config.categories))
    save_file({**state, **{name: torch.from_numpy(value) for name, value in statistics.items()}}, str(path))


def _stretched(views: np.ndarray, stretch: float, rng: np.random.Generator) -> np.ndarray:
    """Views (B, P, 3) each scaled by factors log-uniform in [1/stretch, stretch] along three random
    orthogonal axes, (B, P, 3) float32."""
    from scipy.spatial.transform import Rotation

    axes = Rotation.random(len(views), random_state=rng).as_matrix()
    factors = np.exp(rng.uniform(-np.log(stretch), np.log(stretch), size=(len(views), 1, 3)))
    # Row vectors: into the axes' frame (x @ Q), scale, and back (@ Qᵀ).
    local = np.einsum("bpi,bij->bpj", views, axes) * factors
    return np.einsum("bpj,bij->bpi", local, axes).astype(np.float32)


def _initial_classifier(source: str | os.PathLike, categories: list[str]):
    """Config, float32 state dict and sha256 of the classifier that ``init`` names."""
    import torch

    from scarp.inference.classify import classifier_card, classifier_config
    from scarp.inference.weights import read_weights, sha256_of
    from scarp.model.typicality import PREFIX

    card = classifier_card(source)
    config = classifier_config(card)
    if sorted(config.categories) != sorted(categories):
        raise ScarpError(f"--init {source}: knows {', '.join(config.categories)}, but the data holds "
                         f"{', '.join(categories)}; give one dataset or more of each of its categories")
    state = {name: tensor.to(torch.float32) for name, tensor in read_weights(card["path"]).items()
             if not name.startswith(PREFIX)}
    return config, state, card.get("sha256") or sha256_of(card["path"])


def confusion_matrix(*, model, data: Sequence[str], split: str = "test", limit: int = 0, pipeline=None,
                     progress: Callable[[int], None] | None = None) -> dict:
    """Accuracy and confusion of a classifier on the network inputs of datasets' ``split``.

    Args:
        model: a :class:`~scarp.inference.classify.Classifier`.
        data: dataset folders; their categories must be among the classifier's.
        split: the split to score.
        limit: the first N views of each dataset only (0: all).
        pipeline: an :class:`~scarp.inference.classify.AutoCompleter` around ``model``: score the
            category that ``scarp complete --category auto`` ends with (the runner-up's model runs
            where the classifier is unsure) on the raw views, instead of the classifier alone.
        progress: called with the number of views done after each dataset.

    Returns:
        ``{"accuracy", "categories", "confusion", "counts", "split"}``: ``confusion[i][j]``
        counts views of ``categories[i]`` predicted as the classifier's ``classes[j]``.
    """
    from scarp.data.records import read_meta
    from scarp.train.loop import cached_network_inputs

    rows, counts, right, names = [], [], 0, []
    for folder in data:
        name = read_meta(folder)["category"]
        if name not in model.categories:
            raise ScarpError(f"{folder}: holds {name}, which the classifier does not know")
        if pipeline is None:
            views = cached_network_inputs(folder, split, model.input_points, workers=len(os.sched_getaffinity(0)))
            views = views[:limit] if limit else views
            predicted = model.probabilities(views).argmax(axis=1)
        else:
            from scarp.data.records import load_split

            views = load_split(folder, split)["partial"]
            views = views[:limit] if limit else views
            predicted = np.array([model.categories.index(c.category) for k in range(0, len(views), 64)
                                  for c in pipeline.complete(list(views[k:k + 64]), viewpoint=None)], dtype=int)
        row = np.bincount(predicted, minlength=len(model.categories))
        rows.append(row.tolist())
        counts.append(len(views))
        right += int(row[model.categories.index(name)])
        names.append(name)
        if progress:
            progress(len(views))
    return dict(accuracy=right / max(1, sum(counts)), categories=names, classes=list(model.categories),
                confusion=rows, counts=counts, split=split)
