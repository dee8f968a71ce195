"""Robust inputs: each cleaning step against a naive reference, and completions of dirty scans."""

import numpy as np
import pytest

from conftest import REPO
from scarp.data.corrupt import with_outliers, with_table
from scarp.geometry.cleaning import (_listed_labels, clean_cloud, cluster_labels, fit_plane, object_cluster,
                                     statistical_inliers)
from scarp.io import read_points
from scarp.kdtree import Tree
from scarp.metrics import chamfer_distance

EXAMPLE = REPO / "examples" / "mug_partial.ply"


@pytest.fixture(scope="module")
def view():
    return read_points(EXAMPLE).points.astype(np.float64)


def test_statistical_inliers_match_open3d(view, rng):
    from scarp.open3d_import import import_open3d

    o3d = import_open3d()
    cloud = with_outliers(view, 0.05, rng)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud))
    _, index = pcd.remove_statistical_outlier(nb_neighbors=20, std_ratio=2.0)
    expected = np.zeros(len(cloud), dtype=bool)
    expected[index] = True
    # Open3D counts the point itself among its neighbours' distances only in some versions: allow a few.
    assert (statistical_inliers(cloud) != expected).sum() <= 0.01 * len(cloud)


def test_fit_plane_finds_the_plane_under_noise(rng):
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    a = np.cross(normal, [1.0, 0, 0])
    a /= np.linalg.norm(a)
    b = np.cross(normal, a)
    uv = rng.uniform(-1, 1, size=(600, 2))
    plane_points = uv[:, :1] * a + uv[:, 1:] * b + 0.3 * normal + 1e-3 * rng.normal(size=(600, 1)) * normal
    clutter = rng.uniform(-1, 1, size=(300, 3))
    points = np.vstack([plane_points, clutter])
    plane, inliers = fit_plane(points, threshold=5e-3, rng=rng)
    assert abs(plane[:3] @ normal) > np.cos(np.radians(0.5))
    assert abs(abs(plane[3]) - 0.3) < 2e-3
    assert inliers[:600].mean() > 0.97 and inliers[600:].mean() < 0.05


def _naive_components(points, radius):
    labels = np.arange(len(points))

    def root(i):
        while labels[i] != i:
            i = labels[i]
        return i

    for i in range(len(points)):
        for j in range(i + 1, len(points)):
            if np.linalg.norm(points[i] - points[j]) <= radius:
                labels[root(i)] = root(j)
    return np.array([root(i) for i in range(len(points))])


def test_object_cluster_against_union_find(rng):
    blobs = [rng.normal(size=(n, 3)) * 0.05 + centre for n, centre in ((200, 0.0), (30, 2.0), (2, -2.0))]
    points = np.vstack(blobs)
    roots = _naive_components(points, 0.1)
    sizes = {r: (roots == r).sum() for r in set(roots)}
    expected = np.array([sizes[r] == max(sizes.values()) or sizes[r] >= 0.05 * len(points) for r in roots])
    np.testing.assert_array_equal(object_cluster(points, radius=0.1, min_share=0.05), expected)


def _same_groups(a, b):
    """Whether two labellings (N,) split the points into the same groups."""
    pairs = set(zip(a.tolist(), b.tolist()))
    return len(pairs) == len(set(a.tolist())) == len(set(b.tolist()))


@pytest.mark.parametrize("blobs", [1, 2])
def test_cluster_labels_from_neighbour_lists_against_union_find(rng, blobs):
    # Dense blobs, where every short list lies within reach, a sparse chain and strays. One dense blob:
    # the lists give the groups. Two that touch by a link no 6-neighbour list shows: the search must run.
    dense = rng.normal(size=(150, 3)) * 0.01
    points = np.vstack([dense + [0.12 * k, 0, 0] for k in range(blobs)]
                       + [np.arange(20)[:, None] * [0.08, 0, 0] + 3.0, rng.uniform(-6, 6, size=(5, 3))])
    radius = 0.1
    distance, index = Tree(points).query(points, k=6)
    index = np.where(rng.uniform(size=index.shape) < 0.1, -1, index)    # some neighbours not among the points
    expected = _naive_components(points, radius)
    assert _same_groups(cluster_labels(points, radius=radius, listed=(distance, index)), expected)
    assert _same_groups(cluster_labels(points, radius=radius), expected)
    assert (_listed_labels(distance, index, radius=radius) is None) == (blobs == 2)
    assert len(set(expected[:150 * blobs].tolist())) == 1


def test_clean_cloud_drops_outliers_and_keeps_the_object(view, rng):
    cloud = with_outliers(view, 0.05, rng)
    cleaned = clean_cloud(cloud)
    assert cleaned.kept[: len(view)].mean() > 0.9
    assert cleaned.kept[len(view):].mean() < 0.2
    assert cleaned.plane is None


def test_clean_cloud_removes_a_table(view, rng):
    for _ in range(3):
        cloud, plane = with_table(view, rng)
        cleaned = clean_cloud(cloud)
        assert cleaned.plane is not None
        assert cleaned.plane[:3] @ plane[:3] > np.cos(np.radians(3))
        assert cleaned.kept[: len(view)].mean() > 0.85 and cleaned.kept[len(view):].mean() < 0.05


def test_clean_cloud_leaves_a_clean_view_nearly_whole(view):
    cleaned = clean_cloud(view)
    assert cleaned.plane is None and cleaned.kept.mean() > 0.9


def test_dense_views_are_cleaned_on_a_subsample(view, rng):
    dense = np.repeat(view, 20, axis=0) + 1e-4 * rng.normal(size=(20 * len(view), 3))
    cleaned = clean_cloud(dense, max_points=4096)
    assert len(cleaned.points) <= 4096 and len(cleaned.kept) == len(dense) and cleaned.kept.mean() > 0.9


@pytest.mark.parametrize("dirt", ["outliers", "table"])
def test_dirty_scans_complete_nearly_as_clean_ones(view, dirt):
    pytest.importorskip("torch")
    from scarp import Completer

    completer = Completer.from_pretrained("mug")
    unclean = Completer.from_pretrained("mug", clean=False)
    clean = completer.complete(view).points
    truth = read_points(REPO / "examples" / "mug_full.ply").points
    # Four draws of the dirt: one view's completion can land on the other front now and then.
    to_truth, to_clean, raw_to_clean = [], [], []
    for seed in range(7, 11):
        rng = np.random.default_rng(seed)
        dirty = with_outliers(view, 0.05, rng) if dirt == "outliers" else with_table(view, rng)[0]
        cleaned, raw = completer.complete(dirty).points, unclean.complete(dirty).points
        to_truth.append(chamfer_distance(cleaned, truth))
        to_clean.append(chamfer_distance(cleaned, clean))
        raw_to_clean.append(chamfer_distance(raw, clean))
    assert np.mean(to_truth) < 1.5 * chamfer_distance(clean, truth)
    assert np.mean(to_clean) < 0.5 * np.mean(raw_to_clean)


def _views(vertices, faces, count, seed):
    from scarp.data.views import ViewConfig, Viewer

    viewer = Viewer(vertices, faces, ViewConfig(range_noise=0, dropout=0, flying=0, stray=0))
    rng = np.random.default_rng(seed)
    return [viewer.view(rng).partial for _ in range(count)]


CATEGORIES = ("bowl", "bottle", "can", "mug", "basket", "plane", "car", "chair", "watercraft")


@pytest.mark.parametrize("category", CATEGORIES)
def test_flat_faces_of_every_category_are_not_taken_for_a_table(category):
    # A lid, a seat or a base is a plane, but not one the object stands on: nothing is removed.
    # Chairs are the exception: seen from below and in front, the plane of the backrest and the rear
    # legs can pass every test of a support (3 of 48 of these views, with either RANSAC draw tried).
    from scarp.data.shapes import make_shape

    wrong = 0
    for index in range(10, 16):
        shape = make_shape(category, index)
        for view in _views(shape.vertices, shape.faces, 8, seed=index):
            cleaned = clean_cloud(view)
            # The statistical step alone trims a few per cent of edge points.
            wrong += cleaned.plane is not None or cleaned.kept.mean() <= 0.7
    assert wrong <= (4 if category == "chair" else 0)


def test_a_lidded_box_seen_from_anywhere_keeps_its_faces():
    import trimesh

    box = trimesh.creation.box(extents=(1.0, 0.6, 0.25))
    lid = trimesh.creation.box(extents=(1.1, 0.7, 0.04), transform=trimesh.transformations.translation_matrix([0, 0, 0.145]))
    mesh = trimesh.util.concatenate([box, lid])
    vertices = (mesh.vertices - mesh.vertices.mean(axis=0)) / np.linalg.norm(mesh.vertices, axis=1).max()
    for view in _views(vertices, np.asarray(mesh.faces), 16, seed=5):
        cleaned = clean_cloud(view)
        assert cleaned.plane is None and cleaned.kept.mean() > 0.7


@pytest.mark.parametrize("density", [1, 3], ids=["sparse", "dense"])
def test_a_table_the_object_stands_on_is_removed_at_any_density(density):
    # A can standing on a disc: one connected cloud, so only the plane step can take the table off.
    # At three times the points the steps run on an even thinning, and every input point is then
    # judged by its nearest sample point.
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(2)
    angle, height = rng.uniform(0, 2 * np.pi, 1500 * density), rng.uniform(0, 0.5, 1500 * density)
    can = np.c_[0.1 * np.cos(angle), 0.1 * np.sin(angle), height]
    radius, turn = 0.6 * np.sqrt(rng.uniform(0, 1, 2500 * density)), rng.uniform(0, 2 * np.pi, 2500 * density)
    table = np.c_[radius * np.cos(turn), radius * np.sin(turn), np.zeros(2500 * density)]
    table = table[radius > 0.1]
    pose = Rotation.from_rotvec([0.4, -0.3, 0.2]).as_matrix()
    points = np.vstack([can, table]) @ pose.T + [0.3, -1.0, 2.0]
    cleaned = clean_cloud(points)
    assert cleaned.plane is not None and abs(cleaned.plane[:3] @ pose[:, 2]) > np.cos(np.radians(2))
    assert len(cleaned.kept) == len(points) and cleaned.kept.dtype == bool
    assert cleaned.kept[: len(can)].mean() > 0.9 and cleaned.kept[len(can):].mean() < 0.05
    # Sparse: the kept points are the object's points; dense: a thinning of them.
    assert (len(cleaned.points) < cleaned.kept.sum()) == (density > 1)
    # Every point kept lies next to a kept sample point.
    gaps = np.linalg.norm(points[cleaned.kept][:, None] - cleaned.points[None], axis=-1).min(axis=1)
    assert gaps.max() < 0.05


def test_statistical_inliers_against_a_naive_reference(rng):
    # Exactly open3d's rule, by brute force: the mean distance to the 20 nearest others, against the
    # mean of it over the cloud plus two standard deviations.
    cloud = with_outliers(rng.normal(size=(300, 3)) * [1.0, 0.5, 0.2], 0.05, rng)
    distance = np.sort(np.linalg.norm(cloud[:, None] - cloud[None], axis=-1), axis=1)[:, 1:21].mean(axis=1)
    np.testing.assert_array_equal(statistical_inliers(cloud), distance <= distance.mean() + 2 * distance.std())
    # With fewer points than neighbours every other point counts; a lone point is kept.
    few = rng.normal(size=(5, 3))
    distance = np.sort(np.linalg.norm(few[:, None] - few[None], axis=-1), axis=1)[:, 1:].mean(axis=1)
    np.testing.assert_array_equal(statistical_inliers(few), distance <= distance.mean() + 2 * distance.std())
    lone = statistical_inliers(few[:1])
    assert lone.dtype == bool and lone.tolist() == [True]


def test_a_cloud_without_spacing_is_kept_whole_as_a_mask():
    cleaned = clean_cloud(np.ones((100, 3)))
    assert cleaned.kept.dtype == bool and cleaned.kept.all() and cleaned.plane is None


def test_surface_against_a_naive_reference(view, rng):
    from scarp.geometry.cleaning import SURFACE_GAP, SURFACE_SPREAD

    cloud = with_outliers(view, 0.05, rng)
    cleaned = clean_cloud(cloud)
    # By brute force: the kept points, and any other whose mean distance to its 20 nearest others and
    # distance to the nearest are within SURFACE_SPREAD and SURFACE_GAP times their medians (no support).
    distance = np.sort(np.linalg.norm(cloud[:, None] - cloud[None], axis=-1), axis=1)
    spread, gap = distance[:, 1:21].mean(axis=1), distance[:, 1]
    lenient = (spread <= SURFACE_SPREAD * np.median(spread)) & (gap <= SURFACE_GAP * np.median(gap))
    np.testing.assert_array_equal(cleaned.surface, cleaned.kept | lenient)
    # On the clean view, more than the network takes; with outliers, none far from the view.
    alone = clean_cloud(view)
    assert alone.surface.sum() > alone.kept.sum() and alone.surface.mean() > 0.98
    gap = Tree(view).query(cloud[len(view):])[0]
    spacing = np.median(Tree(view).query(view, k=2)[0][:, 1])
    assert (gap > 10 * spacing).any() and not cleaned.surface[len(view):][gap > 10 * spacing].any()


def test_surface_leaves_a_small_far_clump_out(view, rng):
    # Ten points together, well away from the object: each one's 20 nearest reach the object.
    far = view.mean(axis=0) + 3 * np.ptp(view, axis=0)
    clump = far + 0.002 * rng.normal(size=(10, 3))
    cleaned = clean_cloud(np.vstack([view, clump]))
    assert not cleaned.kept[len(view):].any() and not cleaned.surface[len(view):].any()


def test_surface_leaves_the_table_out(view, rng):
    for _ in range(3):
        cloud, plane = with_table(view, rng)
        cleaned = clean_cloud(cloud)
        assert cleaned.surface[: len(view)].mean() > 0.85 and cleaned.surface[len(view):].mean() < 0.05
        assert (cleaned.surface >= cleaned.kept).all()


def test_surface_limits_are_the_callers(view, rng):
    cloud = with_outliers(view, 0.05, rng)
    strict = clean_cloud(cloud, surface_spread=0.0, surface_gap=0.0)
    loose = clean_cloud(cloud, surface_spread=np.inf, surface_gap=np.inf)
    # The limits change what is written, never what the network takes.
    np.testing.assert_array_equal(strict.kept, clean_cloud(cloud).kept)
    np.testing.assert_array_equal(strict.surface, strict.kept)
    assert loose.surface.all() and (clean_cloud(cloud).surface <= loose.surface).all()


def test_a_thin_part_stays_where_open3d_s_usual_rule_drops_it(rng):
    # A sheet on a unit grid with a rod two points wide off one edge, as a 160x120 camera sees a
    # bottle's neck: the rod's points are farther from their 20 nearest than the sheet's.
    grid = np.stack(np.meshgrid(np.arange(40.0), np.arange(40.0)), axis=-1).reshape(-1, 2)
    sheet = np.c_[grid, np.zeros(len(grid))]
    rod = np.vstack([np.c_[np.full(40, 19.5 + j), 40 + np.arange(40.0), np.zeros(40)] for j in range(2)])
    cloud = np.vstack([sheet, rod]) + 0.05 * rng.normal(size=(len(sheet) + len(rod), 3))
    assert statistical_inliers(cloud)[len(sheet):].mean() < 0.2
    kept = clean_cloud(cloud).kept
    assert kept[len(sheet):].mean() > 0.8 and kept[:len(sheet)].mean() > 0.99
    # A caller's own limit holds.
    assert clean_cloud(cloud, outlier_std=2.0).kept[len(sheet):].mean() < 0.2
