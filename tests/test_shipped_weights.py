"""The shipped weights on the README's example: a real mug, never trained on."""

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("e3nn")

from conftest import REPO, run_scarp  # noqa: E402
from scarp import Completer  # noqa: E402
from scarp.io import read_points  # noqa: E402
from scarp.metrics import chamfer_distance  # noqa: E402

EXAMPLES = REPO / "examples"


@pytest.mark.slow
def test_completion_is_closer_to_the_full_mug_than_the_partial_view():
    completer = Completer.from_pretrained("mug", folder=REPO / "weights")
    partial = read_points(EXAMPLES / "mug_partial.ply").points
    full = read_points(EXAMPLES / "mug_full.ply").points
    result = completer.complete(partial)
    assert chamfer_distance(result.points, full) < chamfer_distance(partial, full)


@pytest.mark.slow
def test_readme_main_job(tmp_path):
    done = run_scarp("complete", str(EXAMPLES / "mug_partial.ply"), "-o", str(tmp_path / "mug_full.ply"),
                     cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    written = read_points(tmp_path / "mug_full.ply").points
    partial = read_points(EXAMPLES / "mug_partial.ply").points
    # The completion's 1,024 points, then the observed ones the network saw, taken from the input.
    assert 1024 + 64 <= len(written) <= 1024 + min(1024, len(partial))
    assert np.isin(written[1024:], partial).all(axis=1).all()
    assert chamfer_distance(written, read_points(EXAMPLES / "mug_full.ply").points) < chamfer_distance(
        written[:1024], read_points(EXAMPLES / "mug_full.ply").points)


@pytest.mark.slow
def test_shipped_classifier_knows_every_shipped_model_and_names_the_readme_mug():
    from scarp.inference.classify import Classifier
    from scarp.inference.completer import prepare_input
    from scarp.inference.weights import installed_models

    folder = REPO / "weights"
    cards = installed_models(folder)
    classifier = Classifier.load(folder / "classifier.json")
    assert {card["category"] for card in cards} <= set(classifier.categories)
    local = prepare_input(read_points(EXAMPLES / "mug_partial.ply").points, size=classifier.input_points).local
    probabilities = classifier.probabilities(local[None])[0]
    assert classifier.categories[probabilities.argmax()] == "mug" and probabilities.max() > 0.5
    listed = run_scarp("models")
    assert listed.returncode == 0
    assert {line.split("\t")[0] for line in listed.stdout.decode().splitlines()} == \
        {card["category"] for card in cards} | {"auto", "auto --scene"}
    scene = Classifier.load(folder / "classifier_scene.json")
    assert scene.categories == classifier.categories
