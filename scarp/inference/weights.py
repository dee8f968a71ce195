"""Installed model weights: ``<category>.safetensors`` beside its ``<category>.json`` card.

The folder is ``$SCARP_WEIGHTS`` if set, else ``weights/`` at the top of
the scarp checkout (an editable install), else ``<prefix>/share/scarp/weights``
(where ``pip install .`` puts them). Weights load without pickle (safetensors), and a
missing card or a sha256 that does not match the card is an error.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path

from scarp.errors import ScarpError, one_line

CLASSIFIER = "classifier"
"""Stem of the classifier's card and weights in the weights folder."""

SCENE_CLASSIFIER = "classifier_scene"
"""Stem of the classifier that ``--scene`` uses where it is installed: trained on the pieces that the
scene segmentation cuts as well as on whole views (docs/scenes.md)."""

CLASSIFIERS = (CLASSIFIER, SCENE_CLASSIFIER)


def weights_folder() -> Path:
    """``$SCARP_WEIGHTS``, the checkout's ``weights/``, or ``<prefix>/share/scarp/weights``."""
    if os.environ.get("SCARP_WEIGHTS"):
        return Path(os.environ["SCARP_WEIGHTS"])
    checkout = Path(__file__).resolve().parents[2] / "weights"
    return checkout if checkout.is_dir() else Path(sys.prefix) / "share" / "scarp" / "weights"


def sha256_of(path: str | os.PathLike) -> str:
    """Hex sha256 of a file, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def read_weights(path: str | os.PathLike, *, arrays: bool = False) -> dict:
    """The tensors of a ``.safetensors`` file by name, as torch tensors or, with ``arrays``, numpy
    arrays (no torch needed).

    Raises:
        ScarpError: the file is missing, truncated or not safetensors.
    """
    from safetensors import SafetensorError

    if arrays:
        from safetensors.numpy import load_file
    else:
        from safetensors.torch import load_file
    try:
        return load_file(str(path))
    except (SafetensorError, OSError, ValueError) as error:
        raise ScarpError(f"{path}: not a readable safetensors file ({one_line(error, 160)}); "
                         "it may be truncated: train or export it again") from None


def load_run(folder: str | os.PathLike):
    """The model of a run folder (``config.json`` + ``model.safetensors``), or of installed weights
    (a card or its ``.safetensors``, float16 loaded as float32), in eval mode, and its run config
    (for a card: ``kind``, ``category``, ``model``, ``options``, ``data_recipe`` and ``sha256`` from it)."""
    from scarp.model import ScarpConfig, build_model

    run = Path(folder)
    if run.is_file():
        card = read_card(run)
        saved = dict(kind=card["kind"], category=card.get("category"), model=card["config"],
                     options=card.get("training", {}).get("options", {}), data_recipe=card["data"]["recipe"],
                     sha256=card["sha256"])
        state = {k: v.float() if v.is_floating_point() else v for k, v in read_weights(card["path"]).items()}
    else:
        if not (run / "config.json").is_file() or not (run / "model.safetensors").is_file():
            raise ScarpError(f"{folder}: needs config.json and model.safetensors, as `scarp train` writes them, "
                             "or give a weights card")
        try:
            saved = json.loads((run / "config.json").read_text())
        except ValueError as error:
            raise ScarpError(f"{run / 'config.json'}: not JSON ({error})") from None
        state = read_weights(run / "model.safetensors")
    try:
        model = build_model(saved["kind"], ScarpConfig.from_dict(saved["model"]))
        model.load_state_dict(fit_state(model, state))
    except (KeyError, TypeError, RuntimeError) as error:
        raise ScarpError(f"{folder}: its weights do not fit its config ({one_line(error)})") from None
    return model.eval(), saved


def fit_state(model, state: dict) -> dict:
    """``state``, read from a file, as ``model`` takes it: the model's own keys only, and the buffers
    of its e3nn layers (Clebsch-Gordan coefficients, output masks) as the model computed them,
    since a float16 file rounds them. A key the model needs and ``state`` lacks stays missing, for
    ``load_state_dict`` to report."""
    own = model.state_dict()
    computed = {f"{name}.{key}" if name else key for name, module in model.named_modules()
                if type(module).__module__.startswith("e3nn") for key, _ in module.named_buffers()}
    return {k: own[k] if k in computed else state[k] for k in own if k in computed or k in state}


def pose_constants_path(folder: str | os.PathLike, config) -> Path:
    """Where ``scarp export`` puts the plain pose layers' constants for networks of ``config``."""
    from scarp.model.config import constants_key

    return Path(folder) / f"pose-{constants_key(config)}.safetensors"


def read_pose_constants(folder: str | os.PathLike, config, *, arrays: bool = False) -> dict | None:
    """The constants of :mod:`scarp.model.plain` for ``config`` in ``folder``, checked against their
    card, as tensors or (``arrays``) numpy arrays; None where they are not there or do not cover the
    network, which then runs on e3nn's layers."""
    from scarp.model.config import supports

    path = pose_constants_path(folder, config)
    if not supports(config) or not path.is_file():
        return None
    return read_weights(read_card(path)["path"], arrays=arrays)


def read_card(path: str | os.PathLike, *, verify: bool = True) -> dict:
    """The card of a weights file, checked against the file's sha256.

    Args:
        path: a card ``.json``, or the ``.safetensors`` beside one.
        verify: compare the sha256 of the weights with the card's.

    Returns:
        The card, with ``path`` set to the weights file.
    """
    path = Path(path)
    card_path = path if path.suffix == ".json" else path.with_suffix(".json")
    if not card_path.is_file():
        raise ScarpError(f"{path}: no card {card_path.name} beside it; weights need their card (see weights/README.md)")
    try:
        card = json.loads(card_path.read_text())
        weights = card_path.parent / card["weights"]
    except (ValueError, KeyError) as error:
        raise ScarpError(f"{card_path}: not a scarp weights card ({error})") from None
    if not weights.is_file():
        raise ScarpError(f"{card_path}: its weights file {weights.name} is missing")
    if verify and sha256_of(weights) != card.get("sha256"):
        raise ScarpError(f"{weights}: sha256 does not match its card; the file is corrupt or was replaced")
    return dict(card, path=str(weights))


def installed_models(folder: str | os.PathLike | None = None, *, kind: str | None = "scarp") -> list[dict]:
    """The cards of the models of ``kind`` (None: every kind, the category classifier included)
    in the weights folder, checksums verified."""
    folder = Path(folder) if folder else weights_folder()
    cards = [read_card(card) for card in sorted(folder.glob("*.json"))] if folder.is_dir() else []
    return [card for card in cards if kind is None or card.get("kind") == kind]
