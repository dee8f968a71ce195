"""The ``wide``, ``wide2`` and ``wide3`` recipes' extra shape families and the free-form deformation."""

import json
from math import comb

import numpy as np
import pytest
from scipy.spatial import cKDTree

from conftest import run_scarp
from scarp.data.deform import deform_coefficients, deform_mesh
from scarp.data.records import load_split
from scarp.data.shapes import CATEGORIES, WIDE_SHARE, area_centroid, make_shape, tabletop, wide
from scarp.data.shapes.build import rotation_z
from scarp.data.synth import Recipe, record_mesh, synthesize
from scarp.errors import ScarpError

SEEDS = range(24)


def _self_match(points: np.ndarray, moved: np.ndarray) -> float:
    return float(cKDTree(points).query(moved)[0].max())


def _canonical(shape) -> None:
    v = shape.vertices
    np.testing.assert_allclose(area_centroid(v, shape.faces), 0, atol=1e-4)
    assert np.linalg.norm(v, axis=1).max() == pytest.approx(1.0, abs=1e-12)
    assert shape.front[0] > 0.2 and abs(shape.front[1]) < 1e-9
    assert _self_match(v, v * [1, -1, 1]) < 1e-6
    assert np.isfinite(v).all() and shape.faces.max() < len(v)


@pytest.mark.parametrize("recipe,name", [(r, n) for r, families in wide.RECIPES.items() for n in families])
def test_wide_families_are_canonical_and_drawn_beside_base_shapes(recipe, name):
    drawn = []
    for seed in SEEDS:
        shape = make_shape(name, seed, families=recipe)
        _canonical(shape)
        family = shape.params.get("family")
        drawn.append(family)
        if family is None:
            # The seeds left to the base generator give its shape, byte for byte.
            np.testing.assert_array_equal(shape.vertices, make_shape(name, seed).vertices)
        else:
            assert make_shape(name, seed, families=recipe).params == shape.params
    assert set(drawn) - {None} == {f.__name__ for f in wide.RECIPES[recipe][name]}
    share = sum(f is not None for f in drawn) / len(drawn)
    assert abs(share - WIDE_SHARE) < 0.3


def test_wide_families_vary():
    seen = [make_shape("chair", seed, families="wide").params for seed in SEEDS]
    office = [p for p in seen if p.get("family") == "office_chair"]
    assert len(office) >= 2 and office[0] != office[1]


def test_basket_has_no_extra_family():
    assert "basket" not in wide.FAMILIES
    np.testing.assert_array_equal(make_shape("basket", 3, families="wide").vertices,
                                  make_shape("basket", 3).vertices)


def test_a_category_without_a_second_family_draws_base_shapes_in_wide2():
    assert "chair" not in wide.FAMILIES2
    np.testing.assert_array_equal(make_shape("chair", 5, families="wide2").vertices, make_shape("chair", 5).vertices)


@pytest.mark.parametrize("name", ["bowl", "bottle", "can", "mug", "basket"])
def test_a_faceted_body_has_as_many_sides_as_it_records(name):
    family = wide.faceted(getattr(tabletop, name))
    parts, params, _ = family(np.random.default_rng(3))
    body = parts[0].vertices
    # Points off the axis: each ring of the revolved profile has one vertex per section.
    ring = body[np.hypot(body[:, 0], body[:, 1]) > 0.05]
    directions = np.unique(np.round(ring[:, :2] / np.linalg.norm(ring[:, :2], axis=1, keepdims=True), 6), axis=0)
    assert 6 <= params["sections"] <= 16 and len(directions) == params["sections"]


def test_unknown_families_are_refused():
    with pytest.raises(ScarpError, match="--families must be one of base, wide, wide2"):
        make_shape("chair", 0, families="all")
    with pytest.raises(ScarpError, match="--families"):
        Recipe(category="chair", n=4, families="most").check()


def _naive_lattice(vertices: np.ndarray, lattice: np.ndarray) -> np.ndarray:
    """Triple sum of quadratic Bernstein weights times control displacements, one vertex at a time."""
    out = np.array(vertices, dtype=np.float64)
    for n, p in enumerate(vertices):
        u = np.clip((p + 1) / 2, 0, 1)
        for i in range(3):
            for j in range(3):
                for k in range(3):
                    w = 1.0
                    for axis, index in zip(range(3), (i, j, k)):
                        w *= comb(2, index) * u[axis] ** index * (1 - u[axis]) ** (2 - index)
                    out[n] += w * lattice[i, j, k]
    return out


def _back_to_canonical(vertices: np.ndarray, faces: np.ndarray, kept) -> np.ndarray:
    centred = vertices - area_centroid(vertices, faces) * kept
    return centred / np.linalg.norm(centred, axis=1).max()


def test_deformation_matches_a_naive_lattice_and_keeps_the_mirror_plane():
    shape = make_shape("chair", 5)
    coefficients = deform_coefficients(0.1, "none", seed=0, index=5, view=1)
    assert len(coefficients) == 81
    out = deform_mesh(shape.vertices, shape.faces, coefficients)
    reference = _naive_lattice(shape.vertices, np.array(coefficients).reshape(3, 3, 3, 3))
    np.testing.assert_allclose(out, _back_to_canonical(reference, shape.faces, [1, 0, 1]), atol=1e-12)
    assert np.abs(out - shape.vertices).max() > 0.02
    assert _self_match(out, out * [1, -1, 1]) < 1e-6
    np.testing.assert_allclose(area_centroid(out, shape.faces), 0, atol=1e-4)


@pytest.mark.parametrize("name", ["bowl", "basket"])
def test_deformation_keeps_a_symmetry_about_z(name):
    shape = make_shape(name, 2)
    angle = np.pi if CATEGORIES[name].symmetry == "2-fold-z" else 2 * np.pi / 48
    coefficients = deform_coefficients(0.1, CATEGORIES[name].symmetry, seed=0, index=2, view=0)
    assert len(coefficients) == 8
    out = deform_mesh(shape.vertices, shape.faces, coefficients)
    u = (shape.vertices[:, 2] + 1) / 2
    basis = np.stack([comb(3, k) * u ** k * (1 - u) ** (3 - k) for k in range(4)], axis=1)
    radial = 1 + basis @ np.array(coefficients[:4])
    reference = shape.vertices * np.stack([radial, radial, np.ones_like(u)], axis=1)
    reference[:, 2] += basis @ np.array(coefficients[4:])
    np.testing.assert_allclose(out, _back_to_canonical(reference, shape.faces, [0, 0, 1]), atol=1e-12)
    assert np.abs(out - shape.vertices).max() > 0.02
    assert _self_match(out, out @ rotation_z(angle).T) < 1e-6
    np.testing.assert_allclose(area_centroid(out, shape.faces), 0, atol=1e-4)


def test_deformation_streams_are_their_own():
    a = deform_coefficients(0.05, "none", seed=0, index=3, view=0)
    assert a == deform_coefficients(0.05, "none", seed=0, index=3, view=0)
    assert a != deform_coefficients(0.05, "none", seed=0, index=3, view=1)
    shape = make_shape("plane", 1)
    np.testing.assert_allclose(deform_mesh(shape.vertices, shape.faces, [0.0] * 81), shape.vertices, atol=1e-12)


def test_synth_with_wide_families_and_deformation_records_its_meshes(tmp_path):
    from scarp.io.mesh import sample_mesh

    plain = Recipe(category="watercraft", n=12, seed=4, shard_size=12)
    synthesize(recipe=plain, out=tmp_path / "p")
    recipe = Recipe(category="watercraft", n=12, seed=4, shard_size=12, families="wide", deform=0.08)
    meta = synthesize(recipe=recipe, out=tmp_path / "w")
    assert meta["recipe"]["families"] == "wide" and meta["recipe"]["deform"] == 0.08
    assert json.loads((tmp_path / "p" / "meta.json").read_text())["recipe"].keys().isdisjoint({"families", "deform"})
    families = set()
    for split in ("train", "val", "test"):
        if not (tmp_path / "w" / split / "shard-00000.npz").exists():
            continue
        a, b = load_split(tmp_path / "p", split), load_split(tmp_path / "w", split)
        # Families and deformation draw from streams of their own: the poses are those of the plain recipe.
        np.testing.assert_array_equal(a["rotation"], b["rotation"])
        for seed, params, full in zip(b["shape_seed"], b["params"], b["full"]):
            info = json.loads(str(params))
            families.add(info.get("family"))
            assert len(info["deform"]) == 81
            vertices, faces = record_mesh(meta, int(seed), str(params))
            assert cKDTree(sample_mesh(vertices, faces, 20000, seed=0)).query(full)[0].max() < 0.03
    assert None in families and len(families) > 1


@pytest.mark.parametrize("args,words", [
    (["--families", "all"], "--families must be one of base, wide, wide2"),
    (["--deform", "0.9"], "--deform must be between 0"),
    (["--deform", "-0.1"], "--deform must be between 0"),
])
def test_cli_refuses_bad_augmentation(tmp_path, args, words):
    done = run_scarp("data", "synth", "--category", "chair", "--n", "4", *args, "--out", str(tmp_path / "d"))
    assert done.returncode == 2 and words in done.stderr.decode()
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize("name,family,low,high", [("can", "tall_can", 3.0, 5.5), ("mug", "tall_mug", 1.9, 2.8)])
def test_the_third_recipe_reaches_taller_cans_and_mugs_than_the_base_one(name, family, low, high):
    def height_over_radius(shape):
        # The half-width across the mirror plane is the body's radius: a mug's handle lies in y = 0.
        return np.ptp(shape.vertices[:, 2]) / np.abs(shape.vertices[:, 1]).max()

    shapes = [make_shape(name, seed, families="wide3") for seed in range(40)]
    tall = [height_over_radius(s) for s in shapes if s.params.get("family", "").endswith(family)]
    base = [height_over_radius(s) for s in shapes if "family" not in s.params]
    assert len(tall) >= 5 and len(base) >= 5
    assert low - 0.05 < min(tall) and max(tall) < high + 0.1
    assert max(base) < low + 0.05


def test_sloped_bottles_taper_over_a_longer_shoulder_than_base_bottles():
    def shoulder(generate, seed):
        parts, params, _ = generate(np.random.default_rng(seed))
        v = parts[0].vertices
        r, z = np.hypot(v[:, 0], v[:, 1]), v[:, 2]
        # From the top of the body (the last height still near full radius) to the first height above
        # it that is as narrow as the neck.
        body_top = z[r > 0.85 * r.max()].max()
        return z[(z > body_top) & (r < 1.15 * params["neck"]) & (r > 0.5 * params["neck"])].min() - body_top

    sloped = [shoulder(wide.sloped_bottle, s) for s in range(12)]
    base = [shoulder(tabletop.bottle, s) for s in range(12)]
    assert np.median(sloped) > 1.5 * np.median(base) and min(sloped) > 0.8
