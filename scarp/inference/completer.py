"""``scarp.Completer``: complete and pose point clouds with a trained model, no CLI needed.

>>> from scarp import Completer
>>> completer = Completer.from_pretrained("mug")     # doctest: +SKIP
>>> result = completer.complete(points)              # points: (N, 3), any units, pose and position
>>> result.points, result.rotation, result.scale     # doctest: +SKIP

Each input is first cleaned (:func:`scarp.geometry.clean_cloud`: stray
points, a supporting table and loose clusters go; ``clean=False`` skips
it; a dense view is cleaned on an even thinning of it). What is left is
brought to the density of the training views (a seeded random subsample
of as many points as they had), then resampled to the network's size by
farthest-point sampling, which keeps the extreme
points and so the input's extent. It is centred and scaled in float64
before the network sees it, so millimetres, kilometres and far-off
positions give the same completion up to that similarity transform. The
network's completion is then moved rigidly onto the observed points (ICP,
whose cut-off of half the input's RMS radius keeps far pairs from pulling),
which corrects the pose by the same motion; ``refine=False`` skips it.
Where the cloud is one depth camera's view from ``viewpoint`` (by default
the origin, where a camera's own frame puts it), completion points that lie
in space the camera saw to be empty are removed
(:mod:`scarp.geometry.free_space`); ``viewpoint=None`` keeps them all.
``Completion.points`` is the network's completion; ``Completion.with_observed``
adds the observed points it was made from; ``scarp complete`` writes the
completion with every input point of the object's measured surface
(``Completion.surface``).
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from scarp.errors import ScarpError, one_line
from scarp.geometry.free_space import CAMERA_ORIGIN
from scarp.model.numpy_runtime import NumpyScarp, farthest_point_indices

MIN_POINTS = 64
TRAINING_VIEW_POINTS = 1024
"""Points of a training view, for models whose card does not say."""


@functools.cache
def _thread_pools():
    # Created once, after the libraries whose BLAS it limits have loaded.
    import scipy.spatial  # noqa: F401
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def one_blas_thread():
    """A context in which numpy's and scipy's BLAS run one thread each: the cleaning's and the
    refinement's products are small, and idle BLAS threads spin on the cores that the network
    needs (the README's example completes in about half the time)."""
    return _thread_pools().limit(limits=1, user_api="blas")


def training_view_points(card: dict) -> int:
    """Points of a training view of a model, from its card (``data.recipe``) or its run config
    (``data_recipe``; there ``data`` is the dataset's path), 1,024 where neither says."""
    data = card.get("data")
    recipe = card.get("data_recipe") or (data.get("recipe") if isinstance(data, dict) else None) or {}
    return int(recipe.get("view", {}).get("n_partial", TRAINING_VIEW_POINTS))


def explained_fraction(observed: np.ndarray, completion: np.ndarray) -> float:
    """The fraction of observed points within the completion's median point spacing of it.

    Args:
        observed: (N, 3) observed points.
        completion: (M, 3) completed points, M >= 2, in the same frame.
    """
    from scarp.kdtree import Tree

    tree = Tree(completion)
    spacing = np.median(tree.query(completion, k=2)[0][:, 1])
    return float(np.mean(tree.query(observed)[0] <= spacing))


@dataclass(frozen=True)
class Completion:
    """The result for one cloud.

    Attributes:
        points: (M, 3) completion in the input's frame and units, less the points that the camera
            saw to be empty space (``free_space``).
        canonical: (M, 3) the same points in the canonical frame (unit max radius).
        rotation: (3, 3) R, translation: (3,) t, scale: s, with ``points = s canonical Rᵀ + t``.
        category: the model's category.
        score: fraction of the kept observed points that lie within the completion's median
            point spacing of it (1 = all explained); the spacing adapts to the object's size and
            the number of output points.
        kept: (N,) bool, the input points taken for the object's (all of them without cleaning).
        plane: (4,) ``(n, d)``, ``x · n + d = 0``, of the support the cleaning removed, or None.
        probability: the classifier's probability of ``category`` under ``--category auto``, else None.
        observed: (K, 3) the observed points the network's input was drawn from (cleaned, at the
            training views' density, K <= 1,024 for the shipped models), in the input's frame and units.
        free_space: the share of the network's completion points that agree with the camera's
            view (and were kept), or None where no viewpoint applied: none given, or the cloud
            is not one camera's view from it (:func:`scarp.geometry.free_space.single_view`).
        surface: (N,) bool, the input points that are measured surface of the object: ``kept`` and
            those the cleaning dropped but that are not isolated, off the support
            (:attr:`scarp.geometry.Cleaned.surface`); what ``scarp complete`` writes after the
            completion. None: as ``kept``.
        typicality: under ``--category auto``, how typical the view is of the classifier's
            training views, in (0, 1] (:mod:`scarp.model.typicality`), else None.
    """

    points: np.ndarray
    canonical: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    scale: float
    category: str
    score: float
    kept: np.ndarray
    plane: np.ndarray | None = None
    probability: float | None = None
    observed: np.ndarray | None = None
    free_space: float | None = None
    surface: np.ndarray | None = None
    typicality: float | None = None

    @property
    def agreement(self) -> float | None:
        """How well the completion agrees with the camera's view, in [0, 1]: the geometric mean of
        :attr:`score` and :attr:`free_space`; None where no viewpoint applied."""
        return None if self.free_space is None else float(np.sqrt(self.score * self.free_space))

    @property
    def confidence(self) -> float | None:
        """How far the completion can be trusted, in [0, 1]: the geometric mean of :attr:`score`,
        :attr:`free_space` and, under ``--category auto``, :attr:`typicality` (or, for a classifier
        without its statistics, :attr:`probability`; where the category was given, of the first
        two: :attr:`agreement`); None where no viewpoint applied. A view of an object of none of the
        installed categories tends to score low (docs/results.md)."""
        if self.free_space is None:
            return None
        if self.typicality is not None:
            return float(np.cbrt(self.typicality * self.score * self.free_space))
        if self.probability is None:
            return self.agreement
        return float(np.cbrt(self.probability * self.score * self.free_space))

    @property
    def with_observed(self) -> np.ndarray:
        """(M + K, 3) the completion followed by the observed points the network saw. Where the object
        was seen, the measured points are the better estimate of its surface; ``scarp complete``
        writes every point of :attr:`surface` instead (:func:`scarp.inference.batch.written_points`)."""
        return self.points if self.observed is None else np.vstack([self.points, self.observed])


class Completer:
    """A trained model ready for inference.

    Use :meth:`from_pretrained` or :meth:`load`; then :meth:`complete`.

    Args:
        model: the network: a :class:`~scarp.model.Scarp`, or its numpy form
            (:class:`~scarp.model.numpy_runtime.NumpyScarp`).
        category: its category.
        card: its weights card (or run config).
        refine: move each completion rigidly onto the observed points (ICP,
            :func:`scarp.geometry.align_to_observed`) and correct the pose with it.
        clean: remove stray points, a supporting table and loose clusters first
            (:func:`scarp.geometry.clean_cloud`).
    """

    def __init__(self, model, category: str, card: dict, *, refine: bool = True, clean: bool = True):
        self.model = model if isinstance(model, NumpyScarp) else model.eval()
        self.category = category
        self.card = card
        self.refine = refine
        self.clean = clean
        self.view_points = training_view_points(card)

    @classmethod
    def from_pretrained(cls, category: str, *, folder: str | os.PathLike | None = None,
                        refine: bool = True, clean: bool = True) -> "Completer":
        """The installed model of a category (``weights/<category>.safetensors``); options as in the class."""
        from scarp.inference.weights import installed_models, weights_folder

        folder = Path(folder) if folder else weights_folder()
        card = folder / f"{category}.json"
        if not card.is_file():
            available = sorted(card["category"] for card in installed_models(folder))
            raise ScarpError(f"no installed model for {category!r} in {folder}; installed: {', '.join(available) or 'none'}")
        return cls.load(card, refine=refine, clean=clean)

    @classmethod
    def load(cls, path: str | os.PathLike, *, refine: bool = True, clean: bool = True) -> "Completer":
        """Load weights: a card ``.json``, the ``.safetensors`` beside one, or a ``scarp train`` run folder."""
        path = Path(path)
        if path.is_dir():
            from scarp.inference.weights import load_run

            model, saved = load_run(path)
            return cls(model, saved["category"], dict(saved, path=str(path)), refine=refine, clean=clean)
        from scarp.inference.weights import read_card

        return cls.from_card(read_card(path), refine=refine, clean=clean)

    @classmethod
    def from_card(cls, card: dict, *, refine: bool = True, clean: bool = True) -> "Completer":
        """The model of a card that :func:`~scarp.inference.weights.read_card` has read and checked:
        its numpy form (:mod:`scarp.model.numpy_runtime`, no torch) where the pose constants for its
        config are installed beside it, else the torch network."""
        from scarp.inference.weights import fit_state, read_pose_constants, read_weights
        from scarp.model.config import ScarpConfig

        if card.get("kind") != "scarp":
            raise ScarpError(f"{card['path']}: holds a {card.get('kind')} model; only scarp models complete and pose")
        config = ScarpConfig.from_dict(card["config"])
        misfit = f"{card['path']}: does not fit the config of its card"
        folder = Path(card["path"]).parent
        constants = read_pose_constants(folder, config, arrays=True)
        if constants is not None:
            try:
                network = NumpyScarp(config, read_weights(card["path"], arrays=True), constants)
            except (KeyError, ValueError) as error:
                raise ScarpError(f"{misfit} ({one_line(error)})") from None
            return cls(network, card["category"], card, refine=refine, clean=clean)
        from scarp.model import build_model

        try:
            model = build_model("scarp", config, read_pose_constants(folder, config))
            model.load_state_dict(fit_state(model, read_weights(card["path"])))
        except (RuntimeError, OSError) as error:
            raise ScarpError(f"{misfit} ({one_line(error)})") from None
        return cls(model, card["category"], card, refine=refine, clean=clean)

    def complete(self, points: np.ndarray | Sequence[np.ndarray], *,
                 viewpoint=CAMERA_ORIGIN) -> Completion | list[Completion]:
        """Complete one cloud (N, 3) or a batch: a (B, N, 3) array or a list of (N_i, 3) arrays.

        ``viewpoint`` is the camera's position (3,) in the clouds' frame, a list of one per cloud
        (None entries allowed), or None: no free-space check.

        Raises:
            ScarpError: fewer than 64 points, all points identical, or non-finite values.
        """
        single = isinstance(points, np.ndarray) and points.ndim == 2
        clouds = [points] if single else list(points)
        with one_blas_thread():
            prepared = prepare_inputs(clouds, size=self.model.config.input_points, view_points=self.view_points,
                                      clean=self.clean)
            results = self.complete_prepared(prepared, viewpoints=viewpoints_of(viewpoint, len(clouds)))
        return results[0] if single else results

    def complete_prepared(self, prepared: Sequence["Prepared"],
                          viewpoints: Sequence[np.ndarray | None] | None = None) -> list[Completion]:
        """Complete clouds already made ready by :func:`prepare_input` at this model's sizes;
        ``viewpoints``, one (3,) or None per cloud, as in :meth:`complete` (default: none)."""
        inputs = np.stack([p.local for p in prepared]).astype(np.float32)
        if isinstance(self.model, NumpyScarp):
            out = {k: v.astype(np.float64) for k, v in self.model(inputs).items()}
        else:
            import torch

            with torch.no_grad():
                out = {k: v.double().numpy() for k, v in self.model(torch.from_numpy(inputs)).items()}
        viewpoints = list(viewpoints) if viewpoints is not None else [None] * len(prepared)
        return [self._result(out, j, p, v) for j, (p, v) in enumerate(zip(prepared, viewpoints))]

    def _result(self, out: dict, j: int, prepared: "Prepared", viewpoint: np.ndarray | None) -> Completion:
        from scarp.geometry import align_to_observed
        from scarp.geometry.free_space import view_agreement

        # The network ran on the input centred and divided by its extent; so does the refinement.
        points, rotation, translation = out["output"][j], out["rotation"][j], out["translation"][j]
        if self.refine:
            fix, shift = align_to_observed(points, prepared.local.astype(np.float64))
            points, rotation, translation = points @ fix.T + shift, fix @ rotation, translation @ fix.T + shift
        centre, extent = prepared.centre, prepared.extent
        points, canonical, free_space = points * extent + centre, out["canonical"][j], None
        agree = None if viewpoint is None else view_agreement(points, prepared.seen, viewpoint)
        if agree is not None:
            if agree.any():
                points, canonical, free_space = points[agree], canonical[agree], float(agree.mean())
            else:
                free_space = 0.0
        return Completion(points=points, canonical=canonical, rotation=rotation,
                          translation=translation * extent + centre, scale=float(out["scale"][j] * extent),
                          category=self.category, score=explained_fraction(prepared.points, points),
                          kept=prepared.kept, plane=prepared.plane, observed=prepared.points, surface=prepared.surface,
                          free_space=free_space)


@dataclass(frozen=True)
class Prepared:
    """A cloud as the network sees it.

    Attributes:
        local: (size, 3) float32 network input, ``(x − centre) / extent``.
        points: (K, 3) float64 the points it was drawn from (cleaned, at the training density).
        centre: (3,) and extent: the mean and RMS radius of ``points``.
        kept: (N,) bool, the input points taken for the object's.
        plane: (4,) the support removed, or None.
        seen: (N, 3) float64 every input point, cleaned or not: what the camera saw. A table
            or a stray point the cleaning removed still shows space the camera saw to be empty.
        surface: (N,) bool, the input points that are measured surface (:attr:`Completion.surface`).
    """

    local: np.ndarray
    points: np.ndarray
    centre: np.ndarray
    extent: float
    kept: np.ndarray
    plane: np.ndarray | None
    seen: np.ndarray
    surface: np.ndarray

    def sampled(self, size: int) -> np.ndarray:
        """The network input drawn at another ``size`` (a classifier's), as ``local`` is: (size, 3) float32."""
        if size == len(self.local):
            return self.local
        return sample_points(((self.points - self.centre) / self.extent).astype(np.float32), size)


def prepare_input(cloud: np.ndarray, *, size: int, view_points: int = TRAINING_VIEW_POINTS, clean: bool = True,
                  name: str = "cloud") -> Prepared:
    """Clean a cloud, bring it to the training views' density, then farthest-point sample ``size`` points.

    Args:
        cloud: (N, 3) observed points, N >= 64, any units.
        size: points the network takes.
        view_points: points of a training view; denser inputs are randomly subsampled to it first.
        clean: run :func:`scarp.geometry.clean_cloud` first.
        name: how error messages name the cloud.

    Raises:
        ScarpError: fewer than 64 points, all points identical, or non-finite values.
    """
    return prepare_inputs([cloud], size=size, view_points=view_points, clean=clean, names=[name])[0]


def prepare_inputs(clouds: Sequence[np.ndarray], *, size: int, view_points: int = TRAINING_VIEW_POINTS,
                   clean: bool = True, names: Sequence[str] | None = None) -> list[Prepared]:
    """:func:`prepare_input` of each cloud (N_k, 3); ``names`` default to ``cloud <k>``."""
    names = list(names) if names is not None else [f"cloud {k}" for k in range(len(clouds))]
    staged = [_normalised(cloud, view_points=view_points, clean=clean, name=name) for cloud, name in zip(clouds, names)]
    return [Prepared(sample_points(local, size), *rest) for local, *rest in staged]


def sample_points(points: np.ndarray, size: int) -> np.ndarray:
    """``size`` of ``points`` (K, 3) by farthest-point sampling, some repeated where K < ``size``:
    (size, 3), in FPS order."""
    if len(points) > size:
        return points[farthest_point_indices(points, size)]
    # Too few points: repeat some; FPS order keeps the spread even.
    return points[farthest_point_indices(points, len(points))[np.arange(size) % len(points)]]


def _normalised(cloud: np.ndarray, *, view_points: int, clean: bool, name: str):
    """The steps of :func:`prepare_input` before the sampling: ``(local, points, centre, extent, kept,
    plane, seen, surface)`` with ``local`` the (K, 3) float32 ``(points − centre) / extent``."""
    from scarp.geometry import clean_cloud

    cloud = np.asarray(cloud, dtype=np.float64)
    if cloud.ndim != 2 or cloud.shape[1] != 3:
        raise ScarpError(f"{name}: expected (N, 3) points, got shape {cloud.shape}")
    if len(cloud) < MIN_POINTS:
        raise ScarpError(f"{name}: {len(cloud)} points; completion needs at least {MIN_POINTS}")
    if not np.isfinite(cloud).all():
        raise ScarpError(f"{name}: has NaN or Inf coordinates")
    seen, kept, plane = cloud, np.ones(len(cloud), dtype=bool), None
    surface = kept
    if clean:
        cleaned = clean_cloud(cloud)
        kept, plane, surface, cloud = cleaned.kept, cleaned.plane, cleaned.surface, cloud[cleaned.kept]
    if len(cloud) > view_points:
        # The network learnt on views of this many points; FPS of a denser view is another input.
        cloud = cloud[np.sort(np.random.default_rng(0).choice(len(cloud), view_points, replace=False))]
    centre = cloud.mean(axis=0)
    extent = float(np.sqrt(((cloud - centre) ** 2).sum(axis=1).mean()))
    if not extent > 1e-12 * max(1.0, np.abs(centre).max()):
        raise ScarpError(f"{name}: all points are identical; there is no shape to complete")
    local = ((cloud - centre) / extent).astype(np.float32)
    return local, cloud, centre, extent, kept, plane, seen, surface


def viewpoints_of(viewpoint, count: int) -> list[np.ndarray | None]:
    """One viewpoint (3,) or None per cloud, from what :meth:`Completer.complete` takes."""
    if viewpoint is None:
        return [None] * count
    if isinstance(viewpoint, np.ndarray) and viewpoint.shape == (3,):
        return [viewpoint.astype(np.float64)] * count
    viewpoints = [None if v is None else np.asarray(v, dtype=np.float64) for v in viewpoint]
    if len(viewpoints) == 3 and all(v is not None and v.ndim == 0 for v in viewpoints):
        return [np.array([float(v) for v in viewpoints])] * count
    if len(viewpoints) != count or any(v is not None and v.shape != (3,) for v in viewpoints):
        raise ScarpError(f"viewpoint: give one (3,) position, or one (or None) per cloud for {count} clouds")
    return viewpoints
