"""The one-pass category classifier of ``--category auto``: invariance, training, routing."""

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("e3nn")

from conftest import run_scarp  # noqa: E402
from scarp.errors import ScarpError  # noqa: E402
from scarp.inference.weights import read_weights  # noqa: E402
from scarp.model.classifier import (CategoryClassifier, context_features, invariant_features,  # noqa: E402
                                    neighbourhood_mean)
from scarp.model.config import ClassifierConfig  # noqa: E402


def _similarity(rng):
    from scipy.spatial.transform import Rotation

    return Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix(), 10 ** rng.uniform(-3, 3), rng.normal(size=3) * 100


def _cloud(rng, n=200):
    x = rng.normal(size=(n, 3)) * [3.0, 2.0, 1.0]
    return x + 0.3 * x ** 2


def test_features_do_not_change_under_a_similarity_transform(rng):
    x = torch.from_numpy(np.stack([_cloud(rng) for _ in range(3)]))
    r, s, t = _similarity(rng)
    moved = s * x @ torch.from_numpy(r).T + torch.from_numpy(t)
    a, b = invariant_features(x), invariant_features(moved)
    assert a.shape == (3, 200, 14) and a.dtype == torch.float64
    assert torch.allclose(a, b, atol=1e-7)


def test_features_against_a_naive_reference(rng):
    x = _cloud(rng, 60)
    features = invariant_features(torch.from_numpy(x[None]), neighbours=8)[0].numpy()
    c = x - x.mean(axis=0)
    c = c / np.sqrt((c ** 2).sum(axis=1).mean())
    values, axes = np.linalg.eigh(c.T @ c / len(c))
    for i in (0, 17, 59):
        near = c[np.argsort(np.linalg.norm(c - c[i], axis=1))[:8]]
        local_values, local_axes = np.linalg.eigh(np.cov(near.T, bias=True))
        expected = [np.linalg.norm(c[i]), *np.abs(c[i] @ axes), *(local_values / local_values.sum()),
                    np.sqrt(local_values.sum()), *np.abs(local_axes[:, 0] @ axes), *(values / values.sum())]
        np.testing.assert_allclose(features[i], expected, atol=1e-9)


def test_context_features_against_a_naive_reference(rng):
    x = _cloud(rng, 60)
    plain = invariant_features(torch.from_numpy(x[None]), neighbours=8)[0].numpy()
    features = invariant_features(torch.from_numpy(x[None]), neighbours=8, context=True)[0].numpy()
    assert features.shape == (60, 70)
    near = [np.argsort(np.linalg.norm(x - x[i], axis=1))[:8] for i in range(60)]
    means = np.array([plain[n].mean(axis=0) for n in near])
    for i in (0, 17, 59):
        expected = [plain[i], means[i], plain[near[i]].max(axis=0), plain[near[i]].min(axis=0), means[near[i]].mean(axis=0)]
        np.testing.assert_allclose(features[i], np.concatenate(expected), atol=1e-9)


def test_context_features_do_not_change_under_a_similarity_transform(rng):
    x = torch.from_numpy(np.stack([_cloud(rng) for _ in range(2)]))
    r, s, t = _similarity(rng)
    moved = s * x @ torch.from_numpy(r).T + torch.from_numpy(t)
    assert torch.allclose(invariant_features(x, context=True), invariant_features(moved, context=True), atol=1e-7)


def test_context_features_do_not_depend_on_the_order_of_the_neighbours(rng):
    features = torch.from_numpy(rng.normal(size=(2, 30, 4)))
    index = torch.from_numpy(rng.integers(0, 30, size=(2, 30, 5)))
    shuffled = index[..., torch.from_numpy(rng.permutation(5))]
    assert torch.allclose(context_features(features, index), context_features(features, shuffled))


@pytest.mark.parametrize("context, graph", [(False, ()), (True, ()), (True, (1,)), (False, (0, 2))])
def test_classifier_logits_are_invariant_in_float64(rng, context, graph):
    torch.manual_seed(0)
    config = ClassifierConfig(categories=("mug", "bowl", "can"), context=context, graph=graph)
    model = CategoryClassifier(config).double().eval()
    x = torch.from_numpy(_cloud(rng)[None])
    r, s, t = _similarity(rng)
    moved = s * x @ torch.from_numpy(r).T + torch.from_numpy(t)
    assert torch.allclose(model(x), model(moved), atol=1e-8)


def test_neighbourhood_mean_against_a_naive_loop(rng):
    values = torch.from_numpy(rng.normal(size=(2, 12, 5)))
    index = torch.from_numpy(rng.integers(0, 12, size=(2, 12, 4))).to(torch.int32)
    expected = np.array([[values[b, index[b, i].long()].numpy().mean(axis=0) for i in range(12)] for b in range(2)])
    np.testing.assert_allclose(neighbourhood_mean(values, index).numpy(), expected, atol=1e-12)


@pytest.mark.parametrize("graph", [(), (1,), (2,)])
def test_pooling_some_points_equals_pooling_them_after_every_layer(rng, graph):
    torch.manual_seed(1)
    model = CategoryClassifier(ClassifierConfig(categories=("mug", "bowl"), widths=(8, 16, 32), head=8,
                                                context=True, graph=graph)).double().eval()
    features, index = invariant_features(torch.from_numpy(_cloud(rng)[None]), 16, True, with_index=True)
    keep = torch.from_numpy(rng.permutation(features.shape[1])[:50])
    # Naive: every layer on every point, then the pooling of the kept points alone.
    x = model.scale(features[0]).unsqueeze(0)
    for k in range(3):
        y = model.points[2 * k](x)
        if k in graph:
            y = y + model.graph[str(k)](torch.stack([x[0, row.long()].mean(dim=0) for row in index[0]])[None])
        x = torch.relu(y)
    x = x[:, keep]
    expected = model.head[:2](torch.cat([x.amax(dim=1), x.mean(dim=1)], dim=-1))
    assert torch.allclose(model.hidden(features, index, keep), expected, atol=1e-12)


def test_graph_layers_need_the_neighbourhoods_and_must_exist():
    with pytest.raises(ScarpError, match="graph \\[3\\]: must name distinct shared layers, 0 to 2"):
        ClassifierConfig(categories=("a", "b"), graph=(3,))
    model = CategoryClassifier(ClassifierConfig(categories=("a", "b"), graph=(1,)))
    with pytest.raises(ScarpError, match="need the neighbourhoods"):
        model.hidden(torch.zeros(1, 32, 14))


@pytest.fixture(scope="module")
def datasets(tmp_path_factory):
    from scarp.data.synth import Recipe, synthesize
    from scarp.data.views import ViewConfig

    root = tmp_path_factory.mktemp("classes")
    for category in ("mug", "bowl"):
        synthesize(recipe=Recipe(category=category, n=40, view=ViewConfig(n_partial=128, n_full=256)),
                   out=root / category)
    return [str(root / "mug"), str(root / "bowl")]


def test_training_export_and_confusion(datasets, tmp_path):
    from scarp.inference.classify import Classifier
    from scarp.inference.weights import sha256_of
    from scarp.train.classify import confusion_matrix, train_classifier
    from scarp.train.export import export_weights

    best = train_classifier(data=datasets, out=tmp_path / "run", epochs=3, batch=8)
    rows = [json.loads(line) for line in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    assert [row["epoch"] for row in rows] == [1, 2, 3] and best["val_accuracy"] == max(r["val_accuracy"] for r in rows)
    # The typicality statistics of the training views are kept beside the weights: half score 1.
    from scarp.train.loop import cached_network_inputs

    state = read_weights(tmp_path / "run" / "model.safetensors")
    assert state["typical.means"].shape == (2, 128) and state["typical.precision"].shape == (128, 128)
    train = np.concatenate([cached_network_inputs(folder, "train", 256) for folder in datasets])
    typical = Classifier.load(tmp_path / "run").assess(train)[1]
    assert np.mean(typical == 1) == pytest.approx(0.5, abs=0.05) and typical.min() > 0
    result = confusion_matrix(model=Classifier.load(tmp_path / "run"), data=datasets, split="test")
    assert result["categories"] == ["mug", "bowl"] and result["classes"] == ["mug", "bowl"]
    assert [sum(row) for row in result["confusion"]] == result["counts"]
    right = result["confusion"][0][0] + result["confusion"][1][1]
    assert result["accuracy"] == pytest.approx(right / sum(result["counts"]))
    card = json.loads(export_weights(run=tmp_path / "run", evaluation=result, out=tmp_path / "weights").read_text())
    assert card["kind"] == "classifier" and card["sha256"] == sha256_of(tmp_path / "weights" / "classifier.safetensors")
    loaded = Classifier.load(tmp_path / "weights" / "classifier.json")
    probabilities = loaded.probabilities(np.random.default_rng(0).normal(size=(5, 256, 3)))
    assert probabilities.shape == (5, 2) and np.allclose(probabilities.sum(axis=1), 1)


def test_cached_inputs_are_made_anew_for_another_outlier_limit(datasets, monkeypatch):
    import scarp.geometry.cleaning as cleaning
    from scarp.data.records import load_split
    from scarp.train.loop import cached_network_inputs, network_inputs

    before = cached_network_inputs(datasets[0], "val", 64)
    monkeypatch.setattr(cleaning, "OUTLIER_STD", 1.0)
    after = cached_network_inputs(datasets[0], "val", 64)
    np.testing.assert_array_equal(after, network_inputs(load_split(datasets[0], "val")["partial"], 64))
    assert not np.array_equal(before, after)


@pytest.mark.parametrize("per_category", [0, 5])
def test_a_folder_of_cached_inputs_alone_is_trained_on(datasets, tmp_path, per_category):
    """``scarp data scene-pieces`` writes a category's cached inputs without shards."""
    from scarp.train.classify import train_classifier
    from scarp.train.loop import cached_network_inputs, input_cache_name

    inputs = cached_network_inputs(datasets[1], "train", 256)[:7]
    pieces = tmp_path / "pieces" / "bowl"
    (pieces / "train").mkdir(parents=True)
    np.save(pieces / "train" / input_cache_name(256), inputs)
    (pieces / "meta.json").write_text(json.dumps(dict(kind="scene-pieces", category="bowl", recipe={})))
    train_classifier(data=datasets + [str(pieces)], out=tmp_path / "run", epochs=1, batch=8, per_category=per_category)
    shards = sum(len(cached_network_inputs(folder, "train", 256)) for folder in datasets)
    expected = shards + len(inputs) if per_category == 0 else 3 * per_category
    assert json.loads((tmp_path / "run" / "config.json").read_text())["train_views"] == expected


def test_fine_tune_starts_from_its_init(datasets, tmp_path):
    from scarp.inference.classify import Classifier
    from scarp.inference.weights import sha256_of
    from scarp.data.synth import Recipe, synthesize
    from scarp.data.views import ViewConfig
    from scarp.train.classify import confusion_matrix, train_classifier

    train_classifier(data=datasets, out=tmp_path / "first", epochs=2, batch=8)
    start = Classifier.load(tmp_path / "first")
    # Data in the other order: the fine-tune keeps the init's class order.
    best = train_classifier(data=datasets[::-1], out=tmp_path / "tuned", epochs=1, batch=8, init=tmp_path / "first")
    rows = [json.loads(line) for line in (tmp_path / "tuned" / "log.jsonl").read_text().splitlines()]
    assert [row["epoch"] for row in rows] == [0, 1]
    # Epoch 0 is the init as it is, scored on the same validation views.
    assert rows[0]["val_accuracy"] == confusion_matrix(model=start, data=datasets, split="val")["accuracy"]
    assert best["val_accuracy"] == max(row["val_accuracy"] for row in rows)
    if best["epoch"] == 0:
        tuned = read_weights(tmp_path / "tuned" / "model.safetensors")
        assert all(torch.equal(tuned[name], tensor)
                   for name, tensor in read_weights(tmp_path / "first" / "model.safetensors").items()
                   if not name.startswith("typical."))
    config = json.loads((tmp_path / "tuned" / "config.json").read_text())
    assert config["model"]["categories"] == start.categories
    assert config["init"]["sha256"] == sha256_of(tmp_path / "first" / "model.safetensors")
    synthesize(recipe=Recipe(category="can", n=10, view=ViewConfig(n_partial=128, n_full=256)), out=tmp_path / "can")
    with pytest.raises(ScarpError, match="knows mug, bowl, but the data holds mug, can;"):
        train_classifier(data=[datasets[0], str(tmp_path / "can")], out=tmp_path / "other", init=tmp_path / "first")


def test_stretched_views_against_a_naive_reference():
    from scipy.spatial.transform import Rotation

    from scarp.train.classify import _stretched

    views = np.random.default_rng(1).normal(size=(4, 50, 3)).astype(np.float32)
    out = _stretched(views, 1.5, np.random.default_rng(7))
    # The same draws, in the order _stretched takes them.
    rng = np.random.default_rng(7)
    axes = Rotation.random(4, random_state=rng).as_matrix()
    factors = np.exp(rng.uniform(-np.log(1.5), np.log(1.5), size=(4, 1, 3)))
    for b in range(4):
        matrix = axes[b] @ np.diag(factors[b, 0]) @ axes[b].T
        np.testing.assert_allclose(out[b], views[b].astype(np.float64) @ matrix.T, atol=1e-5)
    assert not np.allclose(out, views, atol=1e-2)


def test_training_with_stretch_records_it_and_refuses_a_shrink(datasets, tmp_path):
    from scarp.train.classify import train_classifier

    train_classifier(data=datasets, out=tmp_path / "run", epochs=1, batch=8, stretch=1.4)
    assert json.loads((tmp_path / "run" / "config.json").read_text())["options"]["stretch"] == 1.4
    with pytest.raises(ScarpError, match="--stretch 0.5: must be at least 1"):
        train_classifier(data=datasets, out=tmp_path / "other", stretch=0.5)
    assert not (tmp_path / "other").exists()
    with pytest.raises(ScarpError, match="graph \\[1, 1\\]: must name distinct shared layers"):
        train_classifier(data=datasets, out=tmp_path / "other", graph=(1, 1))
    assert not (tmp_path / "other").exists()


def test_a_context_classifier_trains_and_its_fine_tune_keeps_the_context(datasets, tmp_path):
    from scarp.inference.classify import Classifier
    from scarp.train.classify import train_classifier

    train_classifier(data=datasets, out=tmp_path / "run", epochs=1, batch=8, context=True)
    assert json.loads((tmp_path / "run" / "config.json").read_text())["model"]["context"] is True
    loaded = Classifier.load(tmp_path / "run")
    assert loaded.model.config.context
    assert loaded.probabilities(np.random.default_rng(0).normal(size=(3, 256, 3))).shape == (3, 2)
    train_classifier(data=datasets, out=tmp_path / "tuned", epochs=1, batch=8, init=tmp_path / "run")
    assert json.loads((tmp_path / "tuned" / "config.json").read_text())["model"]["context"] is True


def test_a_graph_classifier_trains_loads_and_keeps_its_graph_in_a_fine_tune(datasets, tmp_path):
    from scarp.inference.classify import Classifier
    from scarp.train.classify import train_classifier

    train_classifier(data=datasets, out=tmp_path / "run", epochs=1, batch=8, context=True, graph=(1,))
    loaded = Classifier.load(tmp_path / "run")
    assert loaded.model.config.graph == (1,)
    assert "typical.means" in read_weights(tmp_path / "run" / "model.safetensors")
    assert loaded.probabilities(np.random.default_rng(0).normal(size=(3, 256, 3))).shape == (3, 2)
    train_classifier(data=datasets, out=tmp_path / "tuned", epochs=1, batch=8, init=tmp_path / "run")
    assert json.loads((tmp_path / "tuned" / "config.json").read_text())["model"]["graph"] == [1]


def test_a_classifier_trains_on_the_input_size_it_is_given(datasets, tmp_path):
    from scarp.inference.classify import Classifier
    from scarp.train.classify import train_classifier

    train_classifier(data=datasets, out=tmp_path / "run", epochs=1, batch=8, input_points=96)
    assert json.loads((tmp_path / "run" / "config.json").read_text())["input_points"] == 96
    assert Classifier.load(tmp_path / "run").input_points == 96


def test_training_refuses_one_category_twice(datasets, tmp_path):
    from scarp.train.classify import train_classifier

    with pytest.raises(ScarpError, match="two categories or more"):
        train_classifier(data=[datasets[0], datasets[0]], out=tmp_path / "run")


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    """Two small random SCARP models (mug, bowl) and a random classifier of mug, bowl and can."""
    from safetensors.torch import save_file

    from scarp.inference.weights import sha256_of
    from scarp.model import Scarp
    from test_inference import SMALL

    folder = tmp_path_factory.mktemp("weights")
    for seed, category in enumerate(("mug", "bowl")):
        torch.manual_seed(seed)
        save_file(Scarp(SMALL).state_dict(), str(folder / f"{category}.safetensors"))
        card = dict(category=category, kind="scarp", weights=f"{category}.safetensors", parameters=0,
                    sha256=sha256_of(folder / f"{category}.safetensors"), config=SMALL.to_dict(),
                    evaluation={"scarp": {"cd_x1e3": 1.0}})
        (folder / f"{category}.json").write_text(json.dumps(card))
    config = ClassifierConfig(categories=("mug", "bowl", "can"), widths=(8, 8), head=8)
    torch.manual_seed(0)
    save_file(CategoryClassifier(config).state_dict(), str(folder / "classifier.safetensors"))
    card = dict(kind="classifier", weights="classifier.safetensors", sha256=sha256_of(folder / "classifier.safetensors"),
                config=config.to_dict(), input_points=SMALL.input_points, categories=list(config.categories),
                evaluation={"accuracy": 0.5, "split": "test"})
    (folder / "classifier.json").write_text(json.dumps(card))
    return folder


def _auto(weights, **options):
    from scarp.inference.classify import AutoCompleter, Classifier
    from scarp.inference.weights import installed_models

    cards = {card["category"]: card for card in installed_models(weights)}
    return AutoCompleter(Classifier.load(weights / "classifier.json"), cards, **options)


def test_candidates_renormalise_over_installed_models_and_add_the_runner_up(weights):
    auto = _auto(weights, threshold=0.9)
    chosen = auto.candidates(np.array([[0.1, 0.1, 0.8], [0.45, 0.5, 0.05], [0.95, 0.05, 0.0]]))
    assert chosen[0] == [("mug", pytest.approx(0.5)), ("bowl", pytest.approx(0.5))]
    assert [name for name, _ in chosen[1]] == ["bowl", "mug"]
    assert chosen[2] == [("mug", pytest.approx(0.95))]
    # By default the runner-up runs below even odds only.
    assert [[name for name, _ in row] for row in _auto(weights).candidates(np.array([[0.3, 0.2, 0.5]]))] == [["mug"]]


def test_with_the_cameras_evidence_more_candidates_run_below_the_camera_threshold(weights):
    # mug and bowl are installed (can is not): at most two candidates.
    auto = _auto(weights, threshold=0.7, camera_threshold=0.9, camera_top=3)
    rows = np.array([[0.8, 0.2, 0.0], [0.95, 0.05, 0.0], [0.6, 0.35, 0.05]])
    assert [[name for name, _ in options] for options in auto.candidates(rows)] == [["mug"], ["mug"], ["mug", "bowl"]]
    seen = auto.candidates(rows, [True, False, True])
    assert [[name for name, _ in options] for options in seen] == [["mug", "bowl"], ["mug"], ["mug", "bowl"]]
    assert [name for name, _ in auto.candidates(rows[1:2], [True])[0]] == ["mug"]


def test_evidence_weighs_the_agreement_against_the_probability():
    from scarp.inference.classify import AGREEMENT_WEIGHT, evidence

    assert evidence(0.5, 0.8) == pytest.approx(np.log(0.5) + AGREEMENT_WEIGHT * np.log(0.8))
    # A less probable category whose completion agrees better with the camera wins...
    assert evidence(0.3, 0.9) > evidence(0.6, 0.8)
    # ...but not on a hair's difference in agreement.
    assert evidence(0.3, 0.801) < evidence(0.6, 0.8)
    assert np.isfinite(evidence(0.0, 0.0))


def test_auto_keeps_the_candidate_with_the_best_evidence_where_the_camera_saw(weights):
    from scarp.inference.classify import evidence
    from scarp.inference.completer import prepare_inputs

    # The front of a ball seen by a camera at the origin: one view, so the camera's evidence applies.
    directions = np.random.default_rng(5).normal(size=(4000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    view = directions[directions[:, 2] < -0.2] * 0.1 + [0.02, -0.01, 1.0]
    auto = _auto(weights, camera_threshold=1.01, camera_top=3)
    result = auto.complete(view, viewpoint=np.zeros(3))
    assert result.free_space is not None
    prepared = prepare_inputs([view], size=auto.input_points, view_points=auto.view_points)
    options = auto.candidates(auto.classifier.probabilities(prepared[0].local[None]), [True])[0]
    assert len(options) == 2
    runs = {name: auto.model(name).complete_prepared(prepared, viewpoints=[np.zeros(3)])[0] for name, _ in options}
    best = max(options, key=lambda o: evidence(o[1], runs[o[0]].agreement))
    assert result.category == best[0] and result.probability == pytest.approx(best[1])
    np.testing.assert_allclose(result.points, runs[best[0]].points, atol=1e-12)


def test_auto_completion_is_the_chosen_models_own(weights):
    from scarp import Completer
    from scarp.inference.completer import prepare_input

    auto = _auto(weights)
    x = np.random.default_rng(3).normal(size=(300, 3)) * [0.05, 0.03, 0.02]
    result = auto.complete(x)
    local = prepare_input(x, size=auto.input_points, view_points=auto.view_points).local
    options = auto.candidates(auto.classifier.probabilities(local[None]))[0]
    assert result.category in dict(options) and result.probability == pytest.approx(dict(options)[result.category])
    own = Completer.load(weights / f"{result.category}.json").complete(x)
    np.testing.assert_allclose(result.points, own.points, atol=1e-9)
    assert len(auto.complete([x, x[::-1]])) == 2


def test_a_classifier_of_more_points_than_the_models_gets_its_own_draw(weights, tmp_path):
    import shutil

    from scarp.inference.classify import AutoCompleter, Classifier
    from scarp.inference.completer import prepare_input
    from scarp.inference.weights import installed_models

    for name in ("mug.json", "mug.safetensors", "bowl.json", "bowl.safetensors", "classifier.safetensors"):
        shutil.copy(weights / name, tmp_path / name)
    card = json.loads((weights / "classifier.json").read_text())
    (tmp_path / "classifier.json").write_text(json.dumps(dict(card, input_points=128)))
    classifier = Classifier.load(tmp_path / "classifier.json")
    auto = AutoCompleter(classifier, {c["category"]: c for c in installed_models(tmp_path)})
    x = np.random.default_rng(4).normal(size=(500, 3)) * [0.05, 0.03, 0.02]
    prepared = prepare_input(x, size=auto.input_points, view_points=auto.view_points)
    assert auto.input_points == 64 and prepared.local.shape == (64, 3)
    expected = auto.candidates(classifier.probabilities(prepared.sampled(128)[None]))[0]
    result = auto.complete(x, viewpoint=None)
    assert result.probability == pytest.approx(dict(expected)[result.category])


def test_each_category_runs_its_own_weights_loaded_once(weights):
    from scarp import Completer

    auto = _auto(weights)
    x = np.random.default_rng(4).normal(size=(300, 3)) * [0.05, 0.03, 0.02]
    for category in ("mug", "bowl"):
        own = Completer.load(weights / f"{category}.json").complete(x)
        other = Completer.load(weights / f"{({'mug', 'bowl'} - {category}).pop()}.json").complete(x)
        mine = auto.model(category).complete(x).points
        np.testing.assert_allclose(mine, own.points, atol=1e-9)
        assert np.abs(mine - other.points).max() > 1e-5
        assert auto.model(category) is auto.model(category)


def test_pose_json_reports_category_and_probability(weights, tmp_path, monkeypatch):
    from scarp.io import write_points

    monkeypatch.setenv("SCARP_WEIGHTS", str(weights))
    write_points(tmp_path / "scan.ply", np.random.default_rng(4).normal(size=(300, 3)) * [0.05, 0.03, 0.02])
    done = run_scarp("pose", str(tmp_path / "scan.ply"), "--json")
    assert done.returncode == 0, done.stderr
    record = json.loads(done.stdout)
    assert record["category"] in ("mug", "bowl") and 0 < record["probability"] <= 1
    listed = run_scarp("models")
    assert listed.returncode == 0 and b"auto\tclassifier of 3 categories" in listed.stdout


def test_pipeline_confusion_counts_the_categories_auto_ends_with(weights, datasets):
    from scarp.train.classify import confusion_matrix

    auto = _auto(weights)
    result = confusion_matrix(model=auto.classifier, data=datasets, limit=5, pipeline=auto)
    assert result["counts"] == [5, 5] and [sum(row) for row in result["confusion"]] == [5, 5]
    # can has no installed model, so auto never ends there.
    assert all(row[result["classes"].index("can")] == 0 for row in result["confusion"])


def test_scene_mode_takes_the_scene_classifier_where_installed(weights, tmp_path, monkeypatch):
    import shutil

    from scarp.inference.batch import completers
    from scarp.scene.files import scene_models
    from scarp.train.export import export_weights

    monkeypatch.setenv("SCARP_WEIGHTS", str(weights))
    default = completers(category="auto", weights=None)[0]
    assert scene_models(category="auto", weights=None)[0].classifier.card["path"] == default.classifier.card["path"]
    folder = tmp_path / "weights"
    shutil.copytree(weights, folder)
    card = json.loads((folder / "classifier.json").read_text())
    shutil.copy(folder / "classifier.safetensors", folder / "classifier_scene.safetensors")
    (folder / "classifier_scene.json").write_text(json.dumps(dict(card, weights="classifier_scene.safetensors")))
    monkeypatch.setenv("SCARP_WEIGHTS", str(folder))
    scene = scene_models(category="auto", weights=None)[0]
    assert scene.classifier.card["path"].endswith("classifier_scene.safetensors")
    assert completers(category="auto", weights=None)[0].classifier.card["path"].endswith("classifier.safetensors")
    # Scenes stand on a table: only the tabletop categories are candidates.
    assert set(scene.cards) <= {"bowl", "bottle", "can", "mug", "basket"}
    with pytest.raises(ScarpError, match="--name of a classifier"):
        run = tmp_path / "run"
        run.mkdir()
        (run / "model.safetensors").write_bytes(b"")
        (run / "config.json").write_text(json.dumps({"kind": "classifier"}))
        export_weights(run=run, evaluation={"accuracy": 1.0}, name="other")


def test_auto_reports_typicality_where_the_classifier_holds_its_statistics(weights, tmp_path):
    import shutil

    from safetensors.numpy import load_file, save_file

    from scarp.inference.classify import Classifier
    from scarp.inference.completer import prepare_inputs
    from scarp.inference.weights import sha256_of
    from scarp.model.typicality import fit

    directions = np.random.default_rng(5).normal(size=(4000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    view = directions[directions[:, 2] < -0.2] * 0.1 + [0.02, -0.01, 1.0]
    before = _auto(weights).complete(view, viewpoint=np.zeros(3))
    assert before.typicality is None
    assert before.confidence == pytest.approx(np.cbrt(before.probability * before.score * before.free_space))
    # The same classifier with statistics of some random clouds' hidden features.
    folder = tmp_path / "weights"
    shutil.copytree(weights, folder)
    classifier = Classifier.load(folder / "classifier.json")
    hidden = classifier.model.hidden(np.random.default_rng(1).normal(size=(60, 256, 3)).astype(np.float32))
    state = load_file(folder / "classifier.safetensors")
    save_file({**state, **fit(hidden, np.arange(60) % 3, 3)}, folder / "classifier.safetensors")
    card = json.loads((folder / "classifier.json").read_text())
    (folder / "classifier.json").write_text(json.dumps({**card, "sha256": sha256_of(folder / "classifier.safetensors")}))
    auto = _auto(folder)
    result = auto.complete(view, viewpoint=np.zeros(3))
    prepared = prepare_inputs([view], size=auto.input_points, view_points=auto.view_points)
    assert result.typicality == pytest.approx(auto.classifier.assess(prepared[0].local[None])[1][0])
    assert 0 < result.typicality <= 1 and result.category == before.category
    assert result.confidence == pytest.approx(np.cbrt(result.typicality * result.score * result.free_space))
