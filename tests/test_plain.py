"""The pose branch's plain layers (scarp.model.plain) and the numpy runtime (scarp.model.numpy_runtime):
e3nn's outputs from the same weights, for every shipped model; equivariant as e3nn's are; and what
`scarp complete` runs, without importing e3nn or torch."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("e3nn")

from scarp.inference.weights import (fit_state, installed_models, pose_constants_path,  # noqa: E402
                                     read_pose_constants, read_weights, weights_folder)
from scarp.model import Scarp, ScarpConfig  # noqa: E402
from scarp.model.plain_constants import pose_constants  # noqa: E402

from test_model import SMALL, _check_equivariance  # noqa: E402

EXAMPLE = Path(__file__).parents[1] / "examples" / "mug_partial.ply"
SHIPPED = installed_models()


def _both(config: ScarpConfig, state: dict | None = None):
    """The e3nn network and the plain one, with the same weights (``state``, else the e3nn one's own)."""
    reference = Scarp(config)
    if state is not None:
        reference.load_state_dict(fit_state(reference, state))
    plain = Scarp(config, pose_constants(config))
    plain.load_state_dict(fit_state(plain, reference.state_dict()))
    return reference.eval(), plain.eval()


@pytest.mark.parametrize("head", ["axis", "svd"])
def test_plain_layers_give_e3nns_outputs_in_float64(head):
    import dataclasses

    config = dataclasses.replace(SMALL, rotation_head=head)
    reference, plain = _both(config)
    # Random weights everywhere, so that no path is left at its initial value.
    generator = torch.Generator().manual_seed(1)
    with torch.no_grad():
        for p in reference.parameters():
            p.copy_(torch.randn(p.shape, generator=generator) * 0.3)
    plain.load_state_dict(fit_state(plain, reference.state_dict()))
    x = torch.randn(2, config.input_points, 3, dtype=torch.float64, generator=generator) * torch.tensor([1.0, 0.6, 0.3])
    with torch.no_grad():
        a, b = reference.double()(x), plain.double()(x)
    for key in ("up2", "sign", "front", "shift", "log_scale", "code", "output"):
        assert torch.allclose(a[key], b[key], atol=1e-12, rtol=0), key


@pytest.mark.parametrize("head", ["axis", "svd"])
def test_plain_layers_are_equivariant(head):
    import dataclasses

    config = dataclasses.replace(SMALL, rotation_head=head)
    _check_equivariance(Scarp(config, pose_constants(config)), np.random.default_rng(5))


@pytest.mark.skipif(not SHIPPED, reason="no shipped weights")
@pytest.mark.parametrize("card", SHIPPED, ids=[card["category"] for card in SHIPPED])
def test_every_shipped_model_runs_the_same_without_e3nn_and_without_torch(card):
    from scarp.inference.completer import prepare_input, training_view_points
    from scarp.io import read_points
    from scarp.model.numpy_runtime import NumpyScarp

    config = ScarpConfig.from_dict(card["config"])
    constants = read_pose_constants(weights_folder(), config)
    assert constants is not None, "scarp export writes the pose constants beside the weights"
    reference = Scarp(config)
    reference.load_state_dict(fit_state(reference, read_weights(card["path"])))
    plain = Scarp(config, constants)
    plain.load_state_dict(fit_state(plain, read_weights(card["path"])))
    example = prepare_input(read_points(EXAMPLE).points, size=config.input_points,
                            view_points=training_view_points(card)).local
    rng = np.random.default_rng(0)
    views = np.stack([example, example @ _rotation(rng).T, rng.normal(size=example.shape) * [1.0, 0.5, 0.2]])
    with torch.no_grad():
        a, b = reference.eval()(torch.from_numpy(views).float()), plain.eval()(torch.from_numpy(views).float())
    c = NumpyScarp(config, read_weights(card["path"], arrays=True),
                   read_pose_constants(weights_folder(), config, arrays=True))(views.astype(np.float32))
    # The README's example and a turned copy within 1e-5 (the latency issue's bar). The Gaussian blob
    # has an ill-conditioned pose, which amplifies float32 rounding: the car `9296da00` differs there
    # by 1.4e-5 (its example views by 3.5e-6), so the blob is held to 3e-5.
    for key in ("output", "rotation", "translation", "scale", "canonical"):
        for view, tolerance in ((slice(0, 2), 1e-5), (slice(2, 3), 3e-5)):
            assert (a[key][view] - b[key][view]).abs().max() < tolerance, key
            assert np.abs(a[key][view].numpy() - c[key][view]).max() < tolerance, key


def _rotation(rng):
    from scipy.spatial.transform import Rotation

    return Rotation.random(random_state=rng).as_matrix()


@pytest.mark.skipif(not SHIPPED, reason="no shipped weights")
def test_shipped_constants_are_what_e3nn_computes_now():
    for config in {ScarpConfig.from_dict(card["config"]) for card in SHIPPED}:
        shipped = read_weights(pose_constants_path(weights_folder(), config))
        fresh = pose_constants(config)
        assert shipped.keys() == fresh.keys()
        assert all(torch.allclose(shipped[k].double(), fresh[k].double(), atol=1e-12, rtol=0) for k in fresh)


def test_a_network_the_plain_layers_do_not_cover_gets_none(tmp_path):
    import dataclasses

    assert read_pose_constants(tmp_path, SMALL) is None
    full = dataclasses.replace(SMALL, product="full")
    with pytest.raises(ValueError, match="channel-wise"):
        pose_constants(full)
    (pose_constants_path(tmp_path, full)).write_bytes(b"")
    assert read_pose_constants(tmp_path, full) is None


PROBE = """
import runpy, sys
sys.argv = ["scarp", "complete", {example!r}, "-o", {out!r}]
try:
    runpy.run_module("scarp_cli.main", run_name="__main__")
except SystemExit as exit:
    assert not exit.code, exit.code
print(json.dumps(sorted(m for m in ("e3nn", "sympy", "torch") if m in sys.modules)))
"""


@pytest.mark.skipif(not SHIPPED, reason="no shipped weights")
def test_scarp_complete_of_one_file_imports_neither_e3nn_nor_torch(tmp_path):
    out = tmp_path / "full.ply"
    code = "import json\n" + PROBE.format(example=str(EXAMPLE), out=str(out))
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(result.stdout.splitlines()[-1]) == []
    assert out.is_file()
