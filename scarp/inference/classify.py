"""``--category auto`` in one pass: predict the category, then run that category's model only.

:class:`Classifier` runs a trained
:class:`~scarp.model.classifier.CategoryClassifier` (``weights/classifier.json``
and its ``.safetensors``) in its numpy form
(:class:`~scarp.model.numpy_runtime.NumpyClassifier`). :class:`AutoCompleter` prepares each cloud once,
asks the classifier, and completes it with the most probable installed
category's model; where that probability is below ``threshold`` it also
runs the second most probable one and keeps the completion that explains the
observed points better. Category models load on first use.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

import numpy as np

from scarp.errors import ScarpError, one_line
from scarp.geometry.free_space import CAMERA_ORIGIN


class Classifier:
    """A category classifier ready for inference.

    Args:
        model: a :class:`~scarp.model.numpy_runtime.NumpyClassifier`.
        card: its card (or run config).
    """

    def __init__(self, model, card: dict):
        self.model = model
        self.card = card
        self.categories = list(model.config.categories)
        self.input_points = int(card.get("input_points", 256))

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Classifier":
        """Load a card ``.json`` (or the ``.safetensors`` beside it) or a ``scarp train-classifier`` run folder."""
        return cls.from_card(classifier_card(path))

    @classmethod
    def from_card(cls, card: dict) -> "Classifier":
        """The classifier of a checked card (or of a run's config with ``path`` set to its weights)."""
        from scarp.inference.weights import read_weights
        from scarp.model.numpy_runtime import NumpyClassifier

        config = classifier_config(card)
        try:
            model = NumpyClassifier(config, read_weights(card["path"], arrays=True))
        except (KeyError, ValueError) as error:
            raise ScarpError(f"{card['path']}: does not fit the config of its card ({one_line(error)})") from None
        return cls(model, card)

    def probabilities(self, inputs: np.ndarray, batch: int = 256) -> np.ndarray:
        """Class probabilities (B, C), in :attr:`categories` order, of network inputs (B, P, 3)."""
        from scarp.model.numpy_runtime import softmax

        return np.concatenate([softmax(self.model(np.asarray(inputs[k:k + batch], dtype=np.float32)).astype(np.float64),
                                       axis=1) for k in range(0, len(inputs), batch)])


def classifier_card(path: str | os.PathLike) -> dict:
    """The card of a classifier (``.json`` or the ``.safetensors`` beside it, checked), or a
    ``scarp train-classifier`` run folder's config with ``path`` set to its weights."""
    import json

    from scarp.inference.weights import read_card

    path = Path(path)
    if not path.is_dir():
        return read_card(path)
    if not (path / "config.json").is_file() or not (path / "model.safetensors").is_file():
        raise ScarpError(f"{path}: needs config.json and model.safetensors, as `scarp train-classifier` writes them")
    try:
        config = json.loads((path / "config.json").read_text())
    except ValueError as error:
        raise ScarpError(f"{path / 'config.json'}: not JSON ({error})") from None
    return dict(config, path=str(path / "model.safetensors"))


def classifier_config(card: dict):
    """The :class:`~scarp.model.config.ClassifierConfig` of a classifier's card; ScarpError for another kind."""
    from scarp.model.config import ClassifierConfig

    if card.get("kind") != "classifier":
        raise ScarpError(f"{card['path']}: holds a {card.get('kind')} model, not a category classifier")
    return ClassifierConfig.from_dict(card.get("config") or card["model"])


class AutoCompleter:
    """Classify once, complete with the predicted category's model; the API of :class:`Completer`.

    Args:
        classifier: a :class:`Classifier`.
        cards: the installed scarp model cards, by category.
        refine, clean: as in :class:`~scarp.inference.completer.Completer`.
        threshold: below this probability of the best category, the second one runs too. At 0.5
            it runs for about 1 % of the generated validation views; at 0.9 it ran for 13 %, and its
            completion won too often where the classifier had been right (category accuracy 0.931
            against 0.964 at 0.5 and 0.966 for the classifier alone, 900 validation views).
    """

    def __init__(self, classifier: Classifier, cards: dict[str, dict], *, refine: bool = True, clean: bool = True,
                 threshold: float = 0.5):
        from scarp.inference.completer import training_view_points

        usable = [name for name in classifier.categories if name in cards]
        if not usable:
            raise ScarpError("--category auto: the classifier knows none of the installed models' categories")
        shapes = {(card["config"]["input_points"], training_view_points(card)) for card in cards.values()}
        if len(shapes) != 1:
            raise ScarpError("--category auto: the installed models differ in their inputs; pick --category")
        (self.input_points, self.view_points), = shapes
        self.classifier, self.cards, self.threshold = classifier, cards, threshold
        self.refine, self.clean = refine, clean
        self.usable = np.array([name in cards for name in classifier.categories])
        self._models: dict = {}

    def model(self, category: str):
        """The :class:`Completer` of ``category``, loaded on first use."""
        from scarp.inference.completer import Completer

        if category not in self._models:
            self._models[category] = Completer.from_card(self.cards[category], refine=self.refine, clean=self.clean)
        return self._models[category]

    def candidates(self, probabilities: np.ndarray) -> list[list[tuple[str, float]]]:
        """For each row of (B, C) probabilities, the installed categories to run, with their
        probabilities renormalised over the installed ones: the best, and the second below threshold."""
        masked = probabilities * self.usable
        masked = masked / masked.sum(axis=1, keepdims=True).clip(1e-300)
        chosen = []
        for row in masked:
            order = [k for k in np.argsort(-row) if self.usable[k]]
            keep = order[:1] if row[order[0]] >= self.threshold or len(order) < 2 else order[:2]
            chosen.append([(self.classifier.categories[k], float(row[k])) for k in keep])
        return chosen

    def complete(self, points: np.ndarray | Sequence[np.ndarray], *, viewpoint=CAMERA_ORIGIN):
        """As :meth:`Completer.complete`; each completion's ``probability`` is its category's."""
        from scarp.inference.completer import one_blas_thread

        with one_blas_thread():
            return self._complete(points, viewpoint)

    def _complete(self, points, viewpoint):
        from dataclasses import replace

        from scarp.inference.completer import prepare_inputs, viewpoints_of

        single = isinstance(points, np.ndarray) and points.ndim == 2
        clouds = [points] if single else list(points)
        prepared = prepare_inputs(clouds, size=self.input_points, view_points=self.view_points, clean=self.clean)
        choices = self.candidates(self.classifier.probabilities(np.stack([p.local for p in prepared])))
        best: list = [None] * len(clouds)
        for category in sorted({name for options in choices for name, _ in options}):
            members = [k for k, options in enumerate(choices) if category in dict(options)]
            viewpoints = viewpoints_of(viewpoint, len(clouds))
            run = self.model(category).complete_prepared([prepared[k] for k in members],
                                                         viewpoints=[viewpoints[k] for k in members])
            for k, completion in zip(members, run):
                completion = replace(completion, probability=dict(choices[k])[category])
                if best[k] is None or completion.score > best[k].score:
                    best[k] = completion
        return best[0] if single else best
