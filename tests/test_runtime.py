"""The numpy runtime (scarp.model.numpy_runtime) against the torch networks from the same weights, in
float64 on random weights and in float32 on the shipped ones; equivariant as they are."""

import dataclasses

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from scarp.inference.weights import installed_models, read_card, read_weights, weights_folder  # noqa: E402
from scarp.model import Scarp  # noqa: E402
from scarp.model.classifier import CategoryClassifier, invariant_features  # noqa: E402
from scarp.model.config import ClassifierConfig  # noqa: E402
from scarp.model.numpy_runtime import NumpyClassifier, NumpyScarp, farthest_point_indices  # noqa: E402
from scarp.model.plain_constants import pose_constants  # noqa: E402

from test_model import SMALL, _rotation  # noqa: E402

KEYS = ("output", "canonical", "rotation", "translation", "scale", "code", "up2", "sign", "front", "shift",
        "log_scale")


def _arrays(tensors: dict) -> dict:
    return {k: v.detach().numpy() for k, v in tensors.items()}


def _random(module: torch.nn.Module, seed: int) -> torch.nn.Module:
    """``module`` with every parameter and batch-norm statistic random, so that no path sits at its
    initial value. Standard normal: smaller weights shrink the pose vectors layer by layer to ~1e-9,
    where the frame is built on rounding."""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for name, value in module.state_dict().items():
            if value.is_floating_point():
                fresh = torch.randn(value.shape, generator=generator, dtype=value.dtype)
                value.copy_(fresh.abs() + 0.5 if name.endswith("running_var") else fresh)
    return module.eval()


@pytest.mark.parametrize("change", [{}, {"rotation_head": "svd"}, {"features": "shape"}, {"features": "pose"}],
                         ids=["axis", "svd", "shape-only", "pose-only"])
def test_the_numpy_network_gives_the_torch_networks_outputs_in_float64(change):
    config = dataclasses.replace(SMALL, **change)
    constants = pose_constants(config)
    reference = _random(Scarp(config, constants), seed=1).double()
    numpy_form = NumpyScarp(config, _arrays(reference.state_dict()), _arrays(constants), dtype=np.float64)
    x = np.random.default_rng(2).normal(size=(3, config.input_points, 3)) * [1.0, 0.6, 0.3]
    with torch.no_grad():
        expected = {k: v.numpy() for k, v in reference(torch.from_numpy(x)).items()}
    got = numpy_form(x)
    for key in KEYS + (("frame",) if "frame" in expected else ()):
        # Standard normal weights make activations large, so sums cancel: 1e-8 is ~1e-9 relative. The
        # up axis comes from an eigensolver, on which numpy's and torch's LAPACKs agree to ~1e-8 in
        # float64, and the frame built on it is ill-conditioned with random weights.
        tolerance = 1e-5 if key in ("output", "canonical", "rotation") else 1e-8
        np.testing.assert_allclose(got[key], expected[key], atol=tolerance, rtol=0, err_msg=key)
    # The up axis is a line: its sign is the eigensolver's choice.
    np.testing.assert_allclose(np.abs((got["axis"] * expected["axis"]).sum(-1)), 1, atol=1e-10)


@pytest.mark.parametrize("head", ["axis", "svd"])
def test_the_numpy_network_is_equivariant_in_float64(head):
    config = dataclasses.replace(SMALL, rotation_head=head)
    constants = pose_constants(config)
    reference = _random(Scarp(config, constants), seed=3)
    network = NumpyScarp(config, _arrays(reference.state_dict()), _arrays(constants), dtype=np.float64)
    rng = np.random.default_rng(4)
    x = rng.normal(size=(3, config.input_points, 3)) * [1.0, 0.6, 0.3]
    r, t, c = _rotation(rng).numpy(), rng.normal(size=3) * 5, 3.7
    a, b = network(x), network(c * x @ r.T + t)
    # Random weights make the frame ill-conditioned where the up axis's eigenvalues nearly tie.
    tolerance = dict(atol=1e-6, rtol=0)
    np.testing.assert_allclose(b["rotation"], r @ a["rotation"], **tolerance)
    np.testing.assert_allclose(b["translation"] / c, (c * a["translation"] @ r.T + t) / c, **tolerance)
    np.testing.assert_allclose(b["scale"], c * a["scale"], rtol=1e-9)
    np.testing.assert_allclose(b["canonical"], a["canonical"], **tolerance)
    np.testing.assert_allclose(b["output"] / c, (c * a["output"] @ r.T + t) / c, **tolerance)
    np.testing.assert_allclose(a["rotation"] @ a["rotation"].transpose(0, 2, 1), np.broadcast_to(np.eye(3), (3, 3, 3)),
                               atol=1e-12)
    assert np.linalg.det(a["rotation"]).min() > 0


@pytest.mark.parametrize("context, graph", [(False, ()), (True, ()), (True, (1,)), (False, (0, 1))])
def test_the_numpy_classifier_gives_the_torch_classifiers_logits(context, graph):
    config = ClassifierConfig(categories=("a", "b", "c", "d"), widths=(16, 32), head=8, neighbours=8, context=context,
                              graph=graph)
    reference = _random(CategoryClassifier(config), seed=5).double()
    numpy_form = NumpyClassifier(config, _arrays(reference.state_dict()), dtype=np.float64)
    x = np.random.default_rng(6).normal(size=(5, 64, 3)) * [1.0, 0.5, 0.2]
    with torch.no_grad():
        expected = reference(torch.from_numpy(x)).numpy()
    np.testing.assert_allclose(numpy_form(x), expected, atol=1e-9, rtol=0)


SHIPPED_CLASSIFIERS = sorted(weights_folder().glob("classifier*.json"))


@pytest.mark.skipif(not SHIPPED_CLASSIFIERS, reason="no shipped classifier")
@pytest.mark.parametrize("path", SHIPPED_CLASSIFIERS, ids=[p.stem for p in SHIPPED_CLASSIFIERS])
def test_every_shipped_classifier_gives_the_same_probabilities_without_torch(path):
    from scarp.inference.classify import Classifier

    card = read_card(path)
    config = ClassifierConfig.from_dict(card["config"])
    state = read_weights(card["path"])
    reference = CategoryClassifier(config)
    reference.load_state_dict({name: value for name, value in state.items() if not name.startswith("typical.")})
    rng = np.random.default_rng(7)
    x = rng.normal(size=(6, card.get("input_points", 256), 3)) * [1.0, 0.5, 0.2]
    with torch.no_grad():
        expected = torch.softmax(reference.eval()(torch.from_numpy(x).float()), -1).numpy()
        hidden = reference.hidden(*invariant_features(torch.from_numpy(x).float(), config.neighbours, config.context,
                                                      with_index=True))
    probabilities, typical = Classifier.from_card(card).assess(x)
    np.testing.assert_allclose(probabilities, expected, atol=1e-5)
    if "typical.means" not in state:
        assert typical is None
        return
    # A naive Mahalanobis distance to the nearest class mean, from the torch form's hidden layer.
    means, precision = state["typical.means"].double().numpy(), state["typical.precision"].double().numpy()
    h = hidden.double().numpy()
    d = [min((v - m) @ precision @ (v - m) for m in means) for v in h]
    np.testing.assert_allclose(typical, np.minimum(1, float(state["typical.reference"][0]) / np.array(d)), rtol=1e-3)


def test_farthest_point_indices_start_farthest_from_the_centroid_and_follow_a_naive_pass():
    rng = np.random.default_rng(8)
    points = rng.normal(size=(200, 3)) * [2.0, 1.0, 0.5]
    chosen = farthest_point_indices(points, 20)
    naive = [int(np.linalg.norm(points - points.mean(axis=0), axis=1).argmax())]
    nearest = np.linalg.norm(points - points[naive[0]], axis=1)
    for _ in range(19):
        naive.append(int(nearest.argmax()))
        nearest = np.minimum(nearest, np.linalg.norm(points - points[naive[-1]], axis=1))
    assert chosen.tolist() == naive and chosen.dtype == np.int64


def test_weights_that_do_not_fit_their_config_fail_as_they_load(tmp_path):
    import json

    from safetensors.numpy import save_file

    from scarp import Completer
    from scarp.errors import ScarpError
    from scarp.inference.weights import sha256_of

    card = next(c for c in installed_models() if c["category"] == "mug")
    state = read_weights(card["path"], arrays=True)
    state["fusion.2.weight"] = state["fusion.2.weight"][:, :-1]
    save_file(state, str(tmp_path / "mug.safetensors"))
    for name in weights_folder().glob("pose-*"):
        (tmp_path / name.name).write_bytes(name.read_bytes())
    (tmp_path / "mug.json").write_text(json.dumps(dict(json.loads(weights_folder().joinpath("mug.json").read_text()),
                                                       sha256=sha256_of(tmp_path / "mug.safetensors"))))
    with pytest.raises(ScarpError, match=r"mug\.safetensors: does not fit the config of its card \("):
        Completer.load(tmp_path / "mug.json")
