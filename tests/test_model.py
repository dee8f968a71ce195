"""SCARP network: equivariance in float64 at initialisation and after training steps; a training smoke test."""

import dataclasses
import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("e3nn")

from scarp.model import Scarp, ScarpConfig, count_parameters  # noqa: E402
from scarp.model.ops import farthest_point_sample  # noqa: E402
from scarp.train.losses import chamfer_l2, density_aware_chamfer, scarp_losses  # noqa: E402

SMALL = ScarpConfig(input_points=64, pose_levels=(32, 16, 8), pose_widths=(8, 4, 2), neighbours=8, code=16,
                    shape_features=32, pointnet_width=8, generator_features=(32, 32, 16, 3),
                    generator_degrees=(2, 4, 8))
TOLERANCE = 1e-4
HEADS = pytest.mark.parametrize("head", ["axis", "svd"])


def _rotation(rng):
    from scipy.spatial.transform import Rotation

    return torch.from_numpy(Rotation.random(random_state=rng).as_matrix())


def _check_equivariance(model, rng):
    model = model.double().eval()
    x = torch.from_numpy(rng.normal(size=(3, SMALL.input_points, 3)) * [1.0, 0.6, 0.3])
    r, t, c = _rotation(rng), torch.from_numpy(rng.normal(size=3) * 5), 3.7
    with torch.no_grad():
        a, b = model(x), model(c * x @ r.T + t)
    assert (b["rotation"] - r @ a["rotation"]).abs().max() < TOLERANCE
    assert (b["translation"] - (c * a["translation"] @ r.T + t)).abs().max() < TOLERANCE * c
    assert (b["scale"] - c * a["scale"]).abs().max() < TOLERANCE * c
    assert (b["canonical"] - a["canonical"]).abs().max() < TOLERANCE
    assert (b["output"] - (c * a["output"] @ r.T + t)).abs().max() < TOLERANCE * c
    assert torch.allclose(a["rotation"] @ a["rotation"].transpose(1, 2), torch.eye(3, dtype=torch.float64), atol=1e-9)
    assert torch.linalg.det(a["rotation"]).min() > 0


@HEADS
@pytest.mark.parametrize("product", ["channelwise", "full"])
def test_equivariance_at_initialisation(head, product):
    torch.manual_seed(0)
    _check_equivariance(Scarp(dataclasses.replace(SMALL, rotation_head=head, product=product)),
                        np.random.default_rng(0))


@pytest.mark.parametrize("features", ["shape", "pose"])
def test_ablated_networks_stay_equivariant_and_drop_their_branch(features):
    torch.manual_seed(0)
    model = Scarp(dataclasses.replace(SMALL, features=features))
    _check_equivariance(model, np.random.default_rng(2))
    assert (model.shape is None) == (features == "pose")
    width = SMALL.shape_features if features == "shape" else SMALL.code
    assert model.fusion[0].in_features == width
    assert count_parameters(model) < count_parameters(Scarp(SMALL))


def test_unknown_features_is_a_clear_error():
    from scarp.errors import ScarpError
    from scarp.model import build_model

    with pytest.raises(ScarpError, match="features must be one of"):
        ScarpConfig(features="neither")
    with pytest.raises(ScarpError, match="ablation of SCARP"):
        build_model("naive", dataclasses.replace(SMALL, features="pose"))


@HEADS
def test_equivariance_after_training_steps(head):
    torch.manual_seed(1)
    model = Scarp(dataclasses.replace(SMALL, rotation_head=head))
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-2)
    rng = np.random.default_rng(1)
    for _ in range(3):
        rotation = torch.stack([_rotation(rng).float() for _ in range(4)])
        full = torch.from_numpy(rng.normal(size=(4, 64, 3)).astype(np.float32)) * 0.4
        observed = full @ rotation.transpose(1, 2)
        batch = dict(full=full, full_observed=observed, rotation=rotation, translation=torch.zeros(4, 3),
                     scale=torch.ones(4))
        losses = scarp_losses(model(observed), batch, symmetric=False, posed_weight=4.0)
        assert "posed" in losses
        assert all(torch.isfinite(v) for v in losses.values())
        optimiser.zero_grad()
        losses["total"].backward()
        optimiser.step()
    _check_equivariance(model, np.random.default_rng(2))


def test_svd_head_returns_the_polar_factor():
    from scarp.model.pose import rotation_from_frame

    rng = np.random.default_rng(5)
    rotations = torch.stack([_rotation(rng) for _ in range(8)])
    a = torch.from_numpy(rng.normal(size=(8, 3, 3)))
    spd = a @ a.transpose(1, 2) + 0.1 * torch.eye(3, dtype=torch.float64)
    # R·P with P symmetric positive definite: the nearest rotation is R itself.
    assert (rotation_from_frame(rotations @ spd) - rotations).abs().max() < 1e-9
    reflected = rotations @ torch.diag(torch.tensor([1.0, 1.0, -1.0], dtype=torch.float64))
    assert torch.linalg.det(rotation_from_frame(reflected)).min() > 0


def test_unknown_rotation_head_is_a_clear_error():
    from scarp.errors import ScarpError

    with pytest.raises(ScarpError, match="rotation head"):
        ScarpConfig(rotation_head="quaternion")


def test_building_the_model_does_not_import_dynamo():
    import subprocess
    import sys

    code = ("import sys, torch; from scarp.model import Scarp; Scarp(); "
            "print('torch._dynamo' in sys.modules, torch.compiler.disable.__module__)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.split() == ["False", "torch.compiler"]


def _naive_farthest_points(points: np.ndarray, count: int) -> list[int]:
    """Farthest-point sampling one point at a time, in float64, as its definition reads."""
    chosen = [int(np.argmax(np.linalg.norm(points - points.mean(axis=0), axis=1)))]
    while len(chosen) < count:
        nearest = np.min([((points - points[c]) ** 2).sum(axis=1) for c in chosen], axis=0)
        chosen.append(int(np.argmax(nearest)))
    return chosen


def test_farthest_point_sampling_of_rows_of_different_sizes_is_each_rows_own():
    rng = np.random.default_rng(3)
    rows = [rng.normal(size=(n, 3)) * [3.0, 2.0, 1.0] for n in (40, 64, 51)]
    lengths = torch.tensor([len(r) for r in rows])
    padded = torch.zeros(3, 64, 3, dtype=torch.float64)
    for j, r in enumerate(rows):
        padded[j, : len(r)] = torch.from_numpy(r)
    padded[0, 40:] = 100.0  # padding far away is never chosen
    batch = farthest_point_sample(padded, 25, lengths)
    for j, r in enumerate(rows):
        assert batch[j].tolist() == _naive_farthest_points(r, 25)
        assert torch.equal(batch[j], farthest_point_sample(torch.from_numpy(r)[None], 25)[0])
    with pytest.raises(ValueError, match="cannot sample 41 of 40"):
        farthest_point_sample(padded, 41, lengths)


def test_farthest_point_sampling_commutes_with_rotation():
    rng = np.random.default_rng(3)
    x = torch.from_numpy(rng.normal(size=(2, 100, 3)))
    r = _rotation(rng)
    assert torch.equal(farthest_point_sample(x, 20), farthest_point_sample(x @ r.T + 1.5, 20))


def test_torch_losses_match_the_metrics():
    from scarp.metrics import chamfer_distance
    from scarp.metrics import density_aware_chamfer as dcd_numpy

    rng = np.random.default_rng(4)
    x, y = rng.normal(size=(50, 3)) * 0.05, rng.normal(size=(70, 3)) * 0.05
    tx, ty = torch.from_numpy(x)[None], torch.from_numpy(y)[None]
    assert float(chamfer_l2(tx, ty)) == pytest.approx(chamfer_distance(x, y), rel=1e-9)
    assert float(density_aware_chamfer(tx, ty)) == pytest.approx(dcd_numpy(x, y), rel=1e-9)


def test_kd_tree_search_matches_a_dense_search_and_the_shape_loss_its_parts():
    from scarp.train.losses import _nearest_indices, shape_loss

    rng = np.random.default_rng(6)
    x, y = torch.from_numpy(rng.normal(size=(3, 300, 3))), torch.from_numpy(rng.normal(size=(3, 200, 3)))
    ixy, iyx = _nearest_indices(x, y)
    d = torch.cdist(x, y)
    assert torch.equal(ixy, d.argmin(dim=2)) and torch.equal(iyx, d.argmin(dim=1))
    expected = density_aware_chamfer(x, y) + chamfer_l2(x, y)
    assert torch.allclose(shape_loss(x, y), expected, rtol=1e-12)


def test_training_mixes_datasets_of_one_category(tmp_path):
    import trimesh

    from scarp.data.records import load_split
    from scarp.data.synth import Recipe, from_meshes, synthesize
    from scarp.data.views import ViewConfig
    from scarp.errors import ScarpError
    from scarp.train.export import export_weights
    from scarp.train.loop import TrainOptions, _Split, train

    view = ViewConfig(n_partial=128, n_full=256)
    synthesize(recipe=Recipe(category="can", n=20, view=view), out=tmp_path / "data")
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    trimesh.creation.cylinder(radius=0.3, height=1.0).export(meshes / "tin.obj")
    from_meshes(folder=meshes, category_name="can", out=tmp_path / "tins", views=5, split="train", view=view)
    split = _Split([tmp_path / "data", tmp_path / "tins"], "train", SMALL.input_points, "cpu")
    generated, tins = load_split(tmp_path / "data", "train"), load_split(tmp_path / "tins", "train")
    assert split.size == len(generated["scale"]) + 5
    np.testing.assert_array_equal(split.full[-5:].numpy(), tins["full"])
    np.testing.assert_allclose(split.rotation[:-5].numpy(), generated["rotation"], atol=1e-7)
    # The mesh dataset has no val split: validation is the generated one's alone.
    assert _Split([tmp_path / "data", tmp_path / "tins"], "val", SMALL.input_points, "cpu").size == \
        len(load_split(tmp_path / "data", "val")["scale"])

    options = TrainOptions(batch=4, max_steps=2, val_samples=0)
    train(data=tmp_path / "data", out=tmp_path / "run", options=options, config=SMALL, mix=[str(tmp_path / "tins")])
    with pytest.raises(ScarpError, match="--val-samples must be 0"):
        train(data=tmp_path / "data", out=tmp_path / "neg", options=TrainOptions(val_samples=-1), config=SMALL)
    saved = json.loads((tmp_path / "run" / "config.json").read_text())
    assert [entry["path"] for entry in saved["mix"]] == [str(tmp_path / "tins")]
    card = export_weights(run=tmp_path / "run", evaluation=dict(category="can"), out=tmp_path / "w")
    card = json.loads(card.read_text())
    assert card["data"]["mixed"][0]["recipe"]["files"] == ["tin.obj"]
    synthesize(recipe=Recipe(category="mug", n=10, view=view), out=tmp_path / "mugs")
    with pytest.raises(ScarpError, match="holds mug records, not can"):
        train(data=tmp_path / "data", out=tmp_path / "bad", options=options, config=SMALL, mix=[str(tmp_path / "mugs")])
    with pytest.raises(ScarpError, match="--mix is for new runs"):
        train(data=tmp_path / "data", out=tmp_path / "run", options=options, resume=True, mix=[str(tmp_path / "tins")])


def test_default_config_fits_the_budget():
    model = Scarp(ScarpConfig())
    assert count_parameters(model) <= 8_000_000
    assert model.output_points == 1024


def test_training_smoke_and_resume(tmp_path):
    from scarp.data.synth import Recipe, synthesize
    from scarp.data.views import ViewConfig
    from scarp.train.loop import TrainOptions, train

    data = tmp_path / "data"
    synthesize(recipe=Recipe(category="mug", n=40, view=ViewConfig(n_partial=128, n_full=256)), out=data)
    options = TrainOptions(batch=4, max_steps=3, log_every=1, val_every=2, val_samples=4)
    first = train(data=data, out=tmp_path / "run", options=options, config=SMALL)
    assert first["step"] == 3
    again = train(data=data, out=tmp_path / "run", options=TrainOptions(max_steps=5), resume=True)
    assert again["step"] == 5
    rows = [json.loads(line) for line in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    steps = [r["step"] for r in rows if "total" in r]
    assert steps == [1, 2, 3, 4, 5] and all(np.isfinite(r["total"]) for r in rows if "total" in r)
    assert (tmp_path / "run" / "model.safetensors").is_file()
    # A CPU-time budget ends a run before its steps do, and each logged row says what it spent.
    budget = dataclasses.replace(options, max_steps=10_000, cpu_minutes=0.01)
    short = train(data=data, out=tmp_path / "short", options=budget, config=SMALL)
    rows = [json.loads(line) for line in (tmp_path / "short" / "log.jsonl").read_text().splitlines()]
    spent = [r["cpu_minutes"] for r in rows if "total" in r]
    # Each row's figure is the CPU time before its step, rounded to three decimals.
    assert 0 < short["step"] < 10_000 and spent == sorted(spent) and spent[-1] <= 0.01

    from scarp.train.evaluate import evaluate

    for kind in ("naive", "multistage"):
        train(data=data, out=tmp_path / kind, kind=kind, options=options, config=SMALL)
    summary = evaluate(model=tmp_path / "run", data=data, split="train", limit=6, batch=4,
                       naive=tmp_path / "naive", multistage=tmp_path / "multistage")
    assert summary["samples"] == 6
    for key in ("cd_x1e3", "fscore", "emd_x1e2", "rotation_deg", "z_axis_deg", "translation", "scale"):
        assert np.isfinite(summary["scarp"][key])
    for method in ("partial", "naive", "multistage"):
        assert set(summary[method]) == {"cd_x1e3", "cd_x1e3_median", "fscore", "fscore_median"}

    from scarp.inference.weights import sha256_of
    from scarp.train.export import export_weights

    card = json.loads(export_weights(run=tmp_path / "run", evaluation=summary, out=tmp_path / "weights").read_text())
    assert card["sha256"] == sha256_of(tmp_path / "weights" / "mug.safetensors")
    assert card["training"]["steps"] == 5 and card["evaluation"]["samples"] == 6 and card["kind"] == "scarp"

    from safetensors.torch import load_file

    from scarp.errors import ScarpError

    # Fine-tuning starts from the weights given, whatever config the call passes.
    still = TrainOptions(batch=4, max_steps=1, lr=1e-30, val_samples=4)
    weights_of = {"run": tmp_path / "run" / "model.safetensors", "mug.json": tmp_path / "weights" / "mug.safetensors"}
    for source in (tmp_path / "run", tmp_path / "weights" / "mug.json"):
        out = tmp_path / f"tuned_{source.name}"
        train(data=data, out=out, options=still, init=str(source), config=ScarpConfig())
        start, tuned = load_file(str(weights_of[source.name])), load_file(str(out / "model.safetensors"))
        # A step moves the normalisation statistics, but at this rate no weight; e3nn's
        # Clebsch-Gordan buffers are the network's own, not the float16 file's rounding of them.
        saved = json.loads((out / "config.json").read_text())
        network = Scarp(ScarpConfig.from_dict(saved["model"]))
        learned = [k for k, _ in network.named_parameters()]
        assert learned and all(torch.allclose(start[k].float(), tuned[k], atol=1e-6) for k in learned)
        fresh = network.state_dict()
        coefficients = [k for k in fresh if "_w3j_" in k]
        assert coefficients and all(torch.equal(tuned[k], fresh[k]) for k in coefficients)
        assert saved["init"]["sha256"] == sha256_of(weights_of[source.name])
    # The export stored float16, which loads as the float32 weights rounded.
    run_weights = load_file(str(weights_of["run"]))
    exported = load_file(str(weights_of["mug.json"]))
    assert all(exported[k].dtype == torch.float16 for k in learned)
    assert all(torch.allclose(exported[k].float(), run_weights[k], rtol=1e-3, atol=1e-4) for k in learned)
    with pytest.raises(ScarpError, match="holds a scarp model"):
        train(data=data, out=tmp_path / "wrong", kind="multistage", options=still, init=str(tmp_path / "run"))
    with pytest.raises(ScarpError, match="--init starts a new run"):
        train(data=data, out=tmp_path / "run", options=still, init=str(tmp_path / "run"), resume=True)


def test_keep_best_ships_the_weights_of_the_best_validation(tmp_path):
    from safetensors.torch import load_file

    from scarp.data.synth import Recipe, synthesize
    from scarp.data.views import ViewConfig
    from scarp.inference.weights import load_run
    from scarp.train.loop import TrainOptions, _Split, train, validate

    data = tmp_path / "data"
    synthesize(recipe=Recipe(category="mug", n=40, view=ViewConfig(n_partial=128, n_full=256)), out=data)
    train(data=data, out=tmp_path / "start", options=TrainOptions(batch=4, max_steps=2, val_samples=4), config=SMALL)
    # A rate this high makes some steps worse than others, so which one is kept matters.
    options = TrainOptions(batch=4, max_steps=6, log_every=1, val_every=1, val_samples=4, lr=0.05, keep_best=True)
    result = train(data=data, out=tmp_path / "run", options=options, init=str(tmp_path / "start"))
    rows = [json.loads(line) for line in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    cds = {row["step"]: row["val"]["posed_cd_x1e3"] for row in rows if "val" in row and "kept" not in row}
    assert set(cds) == set(range(7)), "the --init weights (step 0) and every step are validated"
    assert result["kept_step"] == min(cds, key=cds.get)
    model, saved = load_run(tmp_path / "run")
    kept = validate(model, _Split([data], "val", saved["model"]["input_points"], torch.device("cpu")), 4)
    assert kept["posed_cd_x1e3"] == pytest.approx(min(cds.values()), rel=1e-5)
    if result["kept_step"] == 0:
        start = load_file(str(tmp_path / "start" / "model.safetensors"))
        assert all(torch.equal(start[k], v) for k, v in load_file(str(tmp_path / "run" / "model.safetensors")).items())


def test_pca_frame_is_a_deterministic_proper_rotation():
    from scarp.model import pca_frame

    rng = np.random.default_rng(5)
    x = torch.from_numpy(rng.normal(size=(4, 200, 3)) * [3.0, 2.0, 1.0])
    x = x + 0.3 * x ** 2  # skewed, so the sign rule has something to decide
    x = x - x.mean(dim=1, keepdim=True)
    frame = pca_frame(x)
    assert torch.allclose(frame.transpose(1, 2) @ frame, torch.eye(3, dtype=x.dtype).expand(4, 3, 3), atol=1e-9)
    assert torch.linalg.det(frame).min() > 0
    r = _rotation(rng)
    moved = pca_frame(x @ r.T)
    # The PCA frame rotates with the cloud, so the cloud's coordinates in it do not change.
    assert torch.allclose(x @ frame, (x @ r.T) @ moved, atol=1e-8)


def test_baselines_complete_in_the_observed_frame():
    from scarp.model import ShapeOnly

    torch.manual_seed(0)
    x = torch.randn(2, SMALL.input_points, 3) * 0.1 + 50.0
    for frame in ("observed", "pca"):
        out = ShapeOnly(SMALL, frame).eval()(x)
        assert out["output"].shape == (2, 64, 3)
        assert (out["output"] - x.mean(dim=1, keepdim=True)).abs().max() < 1.0


def test_rotation_errors_know_a_two_fold_symmetry():
    from scipy.spatial.transform import Rotation

    from scarp.train.evaluate import HALF_TURN, rotation_errors

    truth = Rotation.random(random_state=3).as_matrix()
    turned = truth @ HALF_TURN
    z, plain = rotation_errors(turned, truth)
    assert z == pytest.approx(0, abs=1e-6) and plain == pytest.approx(180, abs=1e-4)
    assert rotation_errors(turned, truth, two_fold=True)[1] == pytest.approx(0, abs=1e-4)
    tilt = truth @ Rotation.from_euler("x", 10, degrees=True).as_matrix()
    assert rotation_errors(tilt @ HALF_TURN, truth, two_fold=True) == pytest.approx((10, 10), abs=1e-4)


def test_auto_encoding_ablation_learns_the_canonical_view(tmp_path):
    from scarp.data.records import load_split
    from scarp.data.synth import Recipe, synthesize
    from scarp.data.views import ViewConfig
    from scarp.errors import ScarpError
    from scarp.train.evaluate import evaluate
    from scarp.train.loop import TrainOptions, _Split, canonical_partial, train

    data = tmp_path / "data"
    synthesize(recipe=Recipe(category="mug", n=12, view=ViewConfig(n_partial=96, n_full=192)), out=data)
    records = load_split(data, "train")
    k = 3
    naive = np.array([np.linalg.solve(records["rotation"][k], (p - records["translation"][k]) / records["scale"][k])
                      for p in records["partial"][k].astype(np.float64)])
    assert np.abs(canonical_partial(records)[k] - naive).max() < 1e-5
    split = _Split([data], "train", SMALL.input_points, "cpu", target="partial")
    assert split.full.shape == split.full_observed.shape == records["partial"].shape

    options = TrainOptions(batch=4, max_steps=1, val_samples=4, target="partial")
    train(data=data, out=tmp_path / "no_sc", options=options, config=SMALL)
    before = evaluate(model=tmp_path / "no_sc", data=data, split="train", limit=4, batch=4)
    train(data=data, out=tmp_path / "no_sc", options=dataclasses.replace(options, max_steps=50), resume=True)
    after = evaluate(model=tmp_path / "no_sc", data=data, split="train", limit=4, batch=4)
    # Its canonical CD is against the canonical view, which 50 steps on four clouds learn well.
    assert after["scarp"]["canonical_cd_x1e3"] < 0.5 * before["scarp"]["canonical_cd_x1e3"]
    with pytest.raises(ScarpError, match="ablation of SCARP"):
        train(data=data, out=tmp_path / "naive", kind="naive", options=options, config=SMALL)
    with pytest.raises(ScarpError, match="--target must be"):
        train(data=data, out=tmp_path / "bad", options=TrainOptions(target="half"), config=SMALL)
