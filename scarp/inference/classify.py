"""``--category auto`` in one pass: predict the category, then run that category's model only.

:class:`Classifier` runs a trained
:class:`~scarp.model.classifier.CategoryClassifier` (``weights/classifier.json``
and its ``.safetensors``) in its numpy form
(:class:`~scarp.model.numpy_runtime.NumpyClassifier`). :class:`AutoCompleter` prepares each cloud once,
asks the classifier, and completes it with the most probable installed
category's model. Where that completion could be checked against the camera
(``free_space``, :mod:`scarp.geometry.free_space`) and the probability is below
``camera_threshold``, the next most probable categories run too and the
candidate with the best :func:`evidence` is kept; without the camera's
evidence, the second runs below ``threshold`` and the one that explains the
observed points better (``score``) is kept. Category models load on first use.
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
        return self.assess(inputs, batch)[0]

    def assess(self, inputs: np.ndarray, batch: int = 256) -> tuple[np.ndarray, np.ndarray | None]:
        """Class probabilities (B, C) of network inputs (B, P, 3) and how typical each is of the
        training views, (B,) in (0, 1] (:mod:`scarp.model.typicality`; None for a classifier whose
        weights do not hold its statistics)."""
        from scarp.model.numpy_runtime import softmax
        from scarp.model.typicality import typicality

        hidden = np.concatenate([self.model.hidden(np.asarray(inputs[k:k + batch], dtype=np.float32))
                                 for k in range(0, len(inputs), batch)])
        probabilities = softmax(self.model.logits(hidden).astype(np.float64), axis=1)
        statistics = self.model.statistics
        return probabilities, None if statistics is None else typicality(hidden, statistics)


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


AGREEMENT_WEIGHT = 8.0
"""The weight of the log agreement against the log probability in :func:`evidence`. Chosen with
``camera_threshold`` 0.9 and three candidates on views of ../shared/train_meshes
(docs/scripts/candidate_views.py; docs/results.md), as the lowest mean output / scan ratio among
rules that run extra candidates for at most about a fifth of those views (a threshold of 0.8 ties
there; the threshold stayed)."""


def evidence(probability: float, agreement: float, weight: float = AGREEMENT_WEIGHT) -> float:
    """How well a candidate category is supported: ``log probability + weight × log agreement``
    (:attr:`~scarp.inference.completer.Completion.agreement`), both clipped at 1e-12; the
    greater, the better."""
    return float(np.log(max(probability, 1e-12)) + weight * np.log(max(agreement, 1e-12)))


class AutoCompleter:
    """Classify once, complete with the predicted category's model; the API of :class:`Completer`.

    Args:
        classifier: a :class:`Classifier`.
        cards: the installed scarp model cards, by category.
        refine, clean: as in :class:`~scarp.inference.completer.Completer`.
        threshold: without the camera's evidence, below this probability of the best category the
            second one runs too and the better ``score`` wins. At 0.5 it runs for about 1 % of the
            generated validation views (no camera); at 0.9 it ran for 13 %, and the score chose
            wrong too often where the classifier had been right (category accuracy 0.931 against
            0.964 at 0.5 and 0.966 for the classifier alone, 900 validation views).
        camera_threshold, camera_top: where the best category's completion has the camera's
            evidence (``free_space``), below ``camera_threshold`` the ``camera_top`` most probable
            categories run and the best :func:`evidence` wins.
    """

    def __init__(self, classifier: Classifier, cards: dict[str, dict], *, refine: bool = True, clean: bool = True,
                 threshold: float = 0.5, camera_threshold: float = 0.9, camera_top: int = 3):
        from scarp.inference.completer import training_view_points

        usable = [name for name in classifier.categories if name in cards]
        if not usable:
            raise ScarpError("--category auto: the classifier knows none of the installed models' categories")
        shapes = {(card["config"]["input_points"], training_view_points(card)) for card in cards.values()}
        if len(shapes) != 1:
            raise ScarpError("--category auto: the installed models differ in their inputs; pick --category")
        (self.input_points, self.view_points), = shapes
        self.classifier, self.cards, self.threshold = classifier, cards, threshold
        self.camera_threshold, self.camera_top = camera_threshold, camera_top
        self.refine, self.clean = refine, clean
        self.usable = np.array([name in cards for name in classifier.categories])
        self._models: dict = {}

    def model(self, category: str):
        """The :class:`Completer` of ``category``, loaded on first use."""
        from scarp.inference.completer import Completer

        if category not in self._models:
            self._models[category] = Completer.from_card(self.cards[category], refine=self.refine, clean=self.clean)
        return self._models[category]

    def candidates(self, probabilities: np.ndarray, seen: Sequence[bool] | None = None
                   ) -> list[list[tuple[str, float]]]:
        """For each row of (B, C) probabilities, the installed categories to run, most probable first,
        with probabilities renormalised over the installed ones: the best; below ``threshold`` the
        second too; where ``seen`` (B,) says the camera's evidence applies, below
        ``camera_threshold`` the ``camera_top`` best."""
        masked = probabilities * self.usable
        masked = masked / masked.sum(axis=1, keepdims=True).clip(1e-300)
        seen = [False] * len(masked) if seen is None else seen
        chosen = []
        for row, camera in zip(masked, seen):
            order = [k for k in np.argsort(-row) if self.usable[k]]
            count = 1
            if camera and row[order[0]] < self.camera_threshold:
                count = self.camera_top
            elif row[order[0]] < self.threshold:
                count = 2
            chosen.append([(self.classifier.categories[k], float(row[k])) for k in order[:count]])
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
        inputs = np.stack([p.sampled(self.classifier.input_points) for p in prepared])
        probabilities, typical = self.classifier.assess(inputs)
        viewpoints = viewpoints_of(viewpoint, len(clouds))
        first = self._run(prepared, viewpoints, [options[:1] for options in self.candidates(probabilities)])
        # Whether the camera's evidence applies is a matter of the view alone: the first completion tells.
        seen = [runs[0].free_space is not None for runs in first]
        choices = self.candidates(probabilities, seen)
        rest = self._run(prepared, viewpoints, [options[1:] for options in choices])
        best = []
        for camera, runs in zip(seen, (a + b for a, b in zip(first, rest))):
            if camera:
                best.append(max(runs, key=lambda c: evidence(c.probability, c.agreement)))
            else:
                best.append(max(runs, key=lambda c: c.score))
        if typical is not None:
            best = [replace(c, typicality=float(t)) for c, t in zip(best, typical)]
        return best[0] if single else best

    def _run(self, prepared, viewpoints, choices) -> list[list]:
        """For each prepared cloud, its completions by the categories of ``choices`` (one list of
        ``(category, probability)`` per cloud), each model run once on all the clouds it serves."""
        from dataclasses import replace

        done: list[list] = [[] for _ in prepared]
        for category in sorted({name for options in choices for name, _ in options}):
            members = [k for k, options in enumerate(choices) if category in dict(options)]
            run = self.model(category).complete_prepared([prepared[k] for k in members],
                                                         viewpoints=[viewpoints[k] for k in members])
            for k, completion in zip(members, run):
                done[k].append(replace(completion, probability=dict(choices[k])[category]))
        return done
