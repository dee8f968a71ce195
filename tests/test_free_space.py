"""The free-space check: against a naive reference, on a sphere seen by a camera, and equivariance."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from scarp.geometry.free_space import free_space_agreement, single_view


def sphere_view(rng, *, radius=1.0, centre=(0.0, 0.0, 5.0), pixels=48):
    """A pinhole camera at the origin looking down +z at a sphere: the first hit of each pixel's ray.

    Returns the seen points (N, 3) and the full sphere's surface (M, 3)."""
    centre = np.asarray(centre)
    u, v = np.meshgrid(np.linspace(-0.3, 0.3, pixels), np.linspace(-0.3, 0.3, pixels))
    rays = np.stack([u.ravel(), v.ravel(), np.ones(u.size)], axis=1)
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    along = rays @ centre
    disc = along ** 2 - (centre @ centre - radius ** 2)
    hit = disc > 0
    seen = rays[hit] * (along[hit] - np.sqrt(disc[hit]))[:, None]
    full = rng.normal(size=(2000, 3))
    full = centre + radius * full / np.linalg.norm(full, axis=1, keepdims=True)
    return seen, full


def naive_agreement(points, seen, viewpoint, silhouette, ray, margin, size=None, within_view=False):
    """Point by point, with explicit angles from the seen points' mean direction; ``within_view``
    by a Delaunay triangulation of the seen rays (inside some triangle: inside their hull)."""
    from scipy.spatial import Delaunay

    d = (seen - viewpoint) / np.linalg.norm(seen - viewpoint, axis=1, keepdims=True)
    axis = d.mean(axis=0) / np.linalg.norm(d.mean(axis=0))

    def pixel(p):
        w = p - viewpoint
        forward = w @ axis
        return (w - forward * axis) / forward, np.linalg.norm(w), forward > 0

    seen_pixels = np.array([pixel(s)[0] for s in seen])
    seen_ranges = np.linalg.norm(seen - viewpoint, axis=1)
    gaps = [np.sort(np.linalg.norm(seen_pixels - q, axis=1))[1] for q in seen_pixels]
    spacing = np.median(gaps)
    rms = np.sqrt(((seen - seen.mean(axis=0)) ** 2).sum(axis=1).mean()) if size is None else size
    # The pixels in the plane's own 2-D coordinates (any orthonormal pair normal to the axis).
    first = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    plane = np.stack([first / np.linalg.norm(first), np.cross(axis, first / np.linalg.norm(first))], axis=1)
    image = Delaunay(seen_pixels @ plane)
    out = []
    for p in points:
        q, r, ahead = pixel(p)
        if not ahead:
            out.append(True)
            continue
        dist = np.linalg.norm(seen_pixels - q, axis=1)
        outside = dist.min() > silhouette * spacing
        if within_view:
            outside = outside and image.find_simplex(q @ plane) >= 0
        near = dist <= ray * spacing
        in_front = near.any() and r < seen_ranges[near].min() - margin * rms
        out.append(not (outside or in_front))
    return np.array(out)


def test_agreement_matches_a_naive_reference():
    rng = np.random.default_rng(0)
    seen, full = sphere_view(rng, pixels=24)
    points = np.vstack([full[:300], rng.uniform([-2, -2, 2], [2, 2, 8], size=(300, 3))])
    fast = free_space_agreement(points, seen, np.zeros(3), silhouette=2.0, ray=1.5, margin=0.05)
    slow = naive_agreement(points, seen, np.zeros(3), 2.0, 1.5, 0.05)
    # Far fewer than all of them agree, so the comparison is not trivially all True.
    assert 0.2 < slow.mean() < 0.9
    assert (fast == slow).mean() > 0.99


def sphere_before_wall(rng, pixels=40):
    """A camera at the origin seeing a sphere (radius 1 at z = 5) in front of a wall at z = 8, over
    pixels u, v in [-0.3, 0.3]: the seen points (N, 3), the sphere's (M, 3) and its full surface."""
    u, v = np.meshgrid(np.linspace(-0.3, 0.3, pixels), np.linspace(-0.3, 0.3, pixels))
    rays = np.stack([u.ravel(), v.ravel(), np.ones(u.size)], axis=1)
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    centre = np.array([0.0, 0.0, 5.0])
    along = rays @ centre
    disc = along ** 2 - (centre @ centre - 1.0)
    hit = disc > 0
    ranges = np.where(hit, along - np.sqrt(np.where(hit, disc, 0)), 8.0 / rays[:, 2])
    full = rng.normal(size=(1500, 3))
    return rays * ranges[:, None], (rays * ranges[:, None])[hit], centre + full / np.linalg.norm(full, axis=1,
                                                                                                 keepdims=True)


def test_a_scene_as_the_view_matches_a_naive_reference():
    rng = np.random.default_rng(7)
    scene, sphere_seen, full = sphere_before_wall(rng, pixels=28)
    size = np.sqrt(((sphere_seen - sphere_seen.mean(axis=0)) ** 2).sum(axis=1).mean())
    # Points on the sphere, in front of it and of the wall, and beyond the image's edges (|u| > 0.3).
    points = np.vstack([full[:200], rng.uniform([-2.5, -2.5, 2], [2.5, 2.5, 9], size=(400, 3))])
    fast = free_space_agreement(points, scene, np.zeros(3), size=size, within_view=True)
    slow = naive_agreement(points, scene, np.zeros(3), 2.0, 1.5, 0.05, size=size, within_view=True)
    assert 0.2 < slow.mean() < 0.9
    assert (fast == slow).mean() > 0.99
    # Beyond the edges the camera did not look: those points agree only within the view.
    u = np.abs(points[:, :2] / points[:, 2:]).max(axis=1)
    beyond = u > 0.35
    assert beyond.sum() > 20
    assert fast[beyond].all()
    assert not free_space_agreement(points[beyond], scene, np.zeros(3), size=size).any()


def test_the_scene_does_not_contradict_the_object_it_holds_but_space_it_saw_through():
    from scarp.geometry.free_space import scene_agreement

    rng = np.random.default_rng(8)
    scene, sphere_seen, full = sphere_before_wall(rng)
    in_front = np.array([[0.0, 0.0, 3.0], [0.3, 0.2, 3.5]])       # between the camera and the sphere
    beside = np.array([[1.3, 0.0, 5.0], [0.0, -1.5, 6.0]])        # in front of the wall, beside the sphere
    behind = np.array([[0.0, 0.0, 5.5], [2.2, 0.0, 9.0]])         # hidden by the sphere, by the wall
    agree = scene_agreement([(full, sphere_seen), (np.vstack([in_front, beside, behind]), sphere_seen)],
                            scene, np.zeros(3))
    assert agree[0].mean() > 0.99
    assert agree[1].tolist() == [False, False, False, False, True, True]
    # A merged scan (two sides seen) is no one view, and one row of pixels spans no image: no verdicts.
    assert scene_agreement([(full, sphere_seen)], np.vstack([scene, full]), np.zeros(3)) is None
    row = np.stack([np.linspace(-0.6, 0.6, 200), np.zeros(200), np.full(200, 2.0)], axis=1)
    assert scene_agreement([(0.5 * row[:10], row[:20])], row, np.zeros(3)) is None
    assert free_space_agreement(0.5 * row[:10], row, np.zeros(3), within_view=True).all()


@pytest.mark.parametrize("seed", [9, 10])
def test_scene_agreement_is_invariant_when_everything_moves_together(seed):
    from scarp.geometry.free_space import scene_agreement

    rng = np.random.default_rng(seed)
    scene, sphere_seen, full = sphere_before_wall(rng)
    points = np.vstack([full, rng.uniform([-2.5, -2.5, 2], [2.5, 2.5, 9], size=(500, 3))])
    before = scene_agreement([(points, sphere_seen)], scene, np.zeros(3))[0]
    rotation = Rotation.random(random_state=seed).as_matrix()
    shift, scale = rng.normal(size=3) * 10, 0.003

    def move(x):
        return scale * np.asarray(x, dtype=np.float64) @ rotation.T + shift

    after = scene_agreement([(move(points), move(sphere_seen))], move(scene), move(np.zeros(3)))[0]
    assert 0.3 < before.mean() < 0.95
    assert (before == after).all()


def test_the_whole_sphere_agrees_and_free_space_does_not():
    rng = np.random.default_rng(1)
    seen, full = sphere_view(rng)
    viewpoint = np.zeros(3)
    assert free_space_agreement(full, seen, viewpoint).mean() > 0.99
    beside = np.array([[2.0, 0.0, 5.0], [0.0, -1.6, 5.5]])       # the camera saw past the sphere there
    in_front = np.array([[0.0, 0.0, 3.0], [0.2, 0.1, 3.5]])       # between the camera and the surface
    behind = np.array([[0.0, 0.0, 5.5], [0.1, 0.0, 7.0]])         # hidden by the seen surface
    assert not free_space_agreement(beside, seen, viewpoint).any()
    assert not free_space_agreement(in_front, seen, viewpoint).any()
    assert free_space_agreement(behind, seen, viewpoint).all()


def test_a_view_is_one_view_and_a_merged_scan_is_not():
    rng = np.random.default_rng(2)
    seen, full = sphere_view(rng)
    assert single_view(seen, np.zeros(3))
    assert not single_view(full, np.zeros(3))                     # both sides: points hide others
    assert not single_view(seen, seen.mean(axis=0))               # a viewpoint inside the cloud
    assert not single_view(seen, np.array([8.0, 0.0, 5.0]))       # from the side, rays cross the cap twice
    # Where the cloud says it is not a view, no point is refused.
    assert free_space_agreement(np.array([[9.0, 9.0, 9.0]]), seen, seen.mean(axis=0)).all()


def test_the_share_of_hidden_points_matches_a_naive_count():
    rng = np.random.default_rng(5)
    seen, _ = sphere_view(rng)
    # Some points again further along about the same rays (hidden behind the first hit), some nearer
    # (hiding it); off the ray by up to about a ray spacing, so some pairs are within half a spacing.
    pick = rng.choice(len(seen), 60, replace=False)
    again = seen[pick] * np.append(np.full(45, 1.15), rng.uniform(0.9, 0.999, size=15))[:, None]
    cloud = np.vstack([seen, again + rng.normal(scale=0.06, size=again.shape) * [1, 1, 0]])
    directions = cloud / np.linalg.norm(cloud, axis=1, keepdims=True)
    axis = directions.mean(axis=0) / np.linalg.norm(directions.mean(axis=0))
    pixels = cloud / (cloud @ axis)[:, None]
    gaps = np.linalg.norm(pixels[:, None] - pixels[None], axis=2)
    spacing = np.median(np.sort(gaps, axis=1)[:, 1])
    ranges = np.linalg.norm(cloud, axis=1)
    gap = 0.05 * np.sqrt(((cloud - cloud.mean(axis=0)) ** 2).sum(axis=1).mean())
    behind = ((gaps <= 0.5 * spacing) & (ranges[:, None] > ranges[None] + gap)).any(axis=1)
    offsets = gaps[len(seen):, :len(seen)].min(axis=1) / spacing
    assert (offsets < 0.5).sum() > 10 and (offsets > 0.5).sum() > 10
    assert 0.02 < behind.mean() < 0.1
    assert single_view(cloud, np.zeros(3), hidden=behind.mean())
    assert not single_view(cloud, np.zeros(3), hidden=behind.mean() - 1e-9)


@pytest.mark.parametrize("seed", [3, 4])
def test_agreement_is_invariant_when_everything_moves_together(seed):
    rng = np.random.default_rng(seed)
    seen, full = sphere_view(rng)
    points = np.vstack([full, rng.uniform([-2, -2, 2], [2, 2, 8], size=(500, 3))])
    before = free_space_agreement(points, seen, np.zeros(3))
    rotation = Rotation.random(random_state=seed).as_matrix()
    shift, scale = rng.normal(size=3) * 10, 0.003

    def move(x):
        return scale * np.asarray(x, dtype=np.float64) @ rotation.T + shift

    after = free_space_agreement(move(points), move(seen), move(np.zeros(3)))
    assert (before == after).all()
    assert single_view(move(seen), move(np.zeros(3)))


def _camera_frame_view(category="mug", seed=5):
    """A clean ray-cast view of a generated shape, shifted so that the camera sits at the origin."""
    from scarp.data.shapes import make_shape
    from scarp.data.views import ViewConfig, Viewer

    shape = make_shape(category, seed)
    view = Viewer(shape.vertices, shape.faces, ViewConfig(range_noise=0, dropout=0, flying=0, stray=0)).view(
        np.random.default_rng(seed))
    return view.partial.astype(np.float64) - view.eye, view.eye


def test_the_completion_loses_only_points_in_space_the_camera_saw_empty():
    from scarp import Completer

    points, _ = _camera_frame_view()
    completer = Completer.from_pretrained("mug")
    kept = completer.complete(points)
    every = completer.complete(points, viewpoint=None)
    assert every.free_space is None and kept.free_space is not None
    assert 0.3 < kept.free_space <= 1.0
    assert len(kept.points) == round(kept.free_space * len(every.points))
    assert len(kept.canonical) == len(kept.points)
    assert free_space_agreement(kept.points, points, np.zeros(3)).all()
    # The same cloud in another frame, told where its camera is, loses the same points.
    shift = np.array([0.3, -2.0, 1.0])
    moved = completer.complete(points + shift, viewpoint=shift)
    assert moved.free_space == pytest.approx(kept.free_space, abs=0.02)
    # Told nothing true about its camera, a cloud outside one camera's view keeps every point.
    assert completer.complete(points, viewpoint=points.mean(axis=0)).free_space is None


def test_pcd_viewpoint_is_read_and_used(tmp_path):
    from conftest import run_scarp
    from pypcd4 import PointCloud as Pcd

    from scarp.io import read_points

    points, _ = _camera_frame_view()
    shift = np.array([1.0, 2.0, -3.0])
    pcd = Pcd.from_xyz_points((points + shift).astype(np.float32))
    pcd.metadata.viewpoint = (*shift, 1.0, 0.0, 0.0, 0.0)
    pcd.save(str(tmp_path / "view.pcd"))
    assert np.allclose(read_points(tmp_path / "view.pcd").viewpoint, shift)
    for option, expect_free_space in (("auto", True), ("none", False), ("0,0,0", False)):
        done = run_scarp("pose", str(tmp_path / "view.pcd"), "--json", "--category", "mug", "--viewpoint", option)
        assert done.returncode == 0, done.stderr.decode()
        import json

        assert (json.loads(done.stdout)["free_space"] is not None) == expect_free_space, option


@pytest.mark.parametrize("option", ["1,2", "a,b,c", "nan,0,0", "somewhere"])
def test_a_bad_viewpoint_is_a_usage_error(option, tmp_path):
    from conftest import REPO, run_scarp

    done = run_scarp("complete", str(REPO / "examples" / "mug_partial.ply"), "-o", str(tmp_path / "x.ply"),
                     "--viewpoint", option)
    assert done.returncode == 2
    assert "--viewpoint" in done.stderr.decode()
    assert not (tmp_path / "x.ply").exists()


def test_categories_narrow_auto_to_the_named_ones(tmp_path):
    import json

    from conftest import REPO, run_scarp

    example = str(REPO / "examples" / "mug_partial.ply")
    done = run_scarp("pose", example, "--json", "--categories", "bowl,can")
    assert done.returncode == 0, done.stderr.decode()
    assert json.loads(done.stdout)["category"] in ("bowl", "can")
    for bad in (["--categories", "mug,spoon"], ["--categories", "mug", "--category", "mug"], ["--categories", ","]):
        done = run_scarp("pose", example, *bad)
        assert done.returncode == 2 and "--categories" in done.stderr.decode(), bad


def _two_walls():
    """Seen points of a wall at z = 2 left of u = 0 and one at z = 1 right of it, 48 x 48 pixels."""
    u, v = np.meshgrid(np.linspace(-0.3, 0.3, 48), np.linspace(-0.3, 0.3, 48))
    depth = np.where(u < 0, 2.0, 1.0)
    return np.stack([u * depth, v * depth, depth], axis=-1).reshape(-1, 3)


def test_only_rays_within_reach_of_a_point_can_show_it_to_be_in_front():
    # A wall at z = 2 seen left of u = 0 and a nearer one at z = 1 right of it, on a 48 x 48 pixel
    # grid. A point at z = 1.5 on a ray two pixels left of the step lies in front of the far wall:
    # the rays within 1.5 pixels of it all hit that wall, so it is free space; the near wall's rays,
    # two pixels off, must not hide it.
    seen = _two_walls()
    u = np.linspace(-0.3, 0.3, 48)
    ray = np.array([u[np.flatnonzero(u < 0)[-2]], u[24], 1.0])
    points = np.stack([1.5 * ray, 2.5 * ray])
    agree = free_space_agreement(points, seen, np.zeros(3))
    assert agree.tolist() == [False, True]


def test_points_behind_the_camera_and_views_without_evidence_contradict_nothing():
    seen = _two_walls()
    points = np.array([[0.0, 0.0, -1.0], [0.05, 0.0, 0.5], [3.0, 0.0, 1.0]])
    agree = free_space_agreement(points, seen, np.zeros(3))
    assert agree.dtype == bool and agree.tolist() == [True, False, False]
    # Every pixel seen twice: no spacing between rays, so no evidence; nor from a cloud around the camera.
    for no_view in (np.repeat(seen, 2, axis=0), np.random.default_rng(0).normal(size=(500, 3))):
        agree = free_space_agreement(points, no_view, np.zeros(3))
        assert agree.dtype == bool and agree.all()


def test_float32_clouds_are_judged_as_float64_ones():
    rng = np.random.default_rng(1)
    seen, full = sphere_view(rng, pixels=24)
    points = np.vstack([full[:200], rng.uniform([-2, -2, 2], [2, 2, 8], size=(200, 3))])
    wide = free_space_agreement(points, seen, np.zeros(3))
    narrow = free_space_agreement(points.astype(np.float32), seen.astype(np.float32), np.zeros(3, np.float32))
    assert np.array_equal(wide, narrow) and not wide.all()
    assert single_view(seen.astype(np.float32), np.zeros(3, np.float32)) == single_view(seen, np.zeros(3))


def test_confidence_is_the_geometric_mean_of_score_free_space_and_probability():
    from dataclasses import replace

    from scarp import Completer

    points, _ = _camera_frame_view()
    completer = Completer.from_pretrained("mug")
    seen = completer.complete(points)
    assert 0 < seen.free_space < 1 and 0 < seen.score < 1
    assert seen.agreement == pytest.approx(np.sqrt(seen.score * seen.free_space), rel=1e-12)
    # The category given: no probability, the agreement alone.
    assert seen.confidence == seen.agreement
    chosen = replace(seen, probability=0.6)
    assert chosen.confidence == pytest.approx((0.6 * seen.score * seen.free_space) ** (1 / 3), rel=1e-12)
    assert chosen.agreement == seen.agreement
    blind = completer.complete(points, viewpoint=None)
    assert blind.confidence is None and blind.agreement is None


def test_min_confidence_writes_the_scan_unchanged_and_says_so(tmp_path):
    import json

    from conftest import run_scarp

    from scarp.io import read_points, write_points

    points, _ = _camera_frame_view()
    write_points(tmp_path / "view.ply", points.astype(np.float32))
    given = read_points(tmp_path / "view.ply").points
    outputs = {}
    for threshold in ("0", "1"):
        out = tmp_path / f"out{threshold}.ply"
        done = run_scarp("complete", str(tmp_path / "view.ply"), "-o", str(out), "--category", "mug", "--pose-json",
                         "--min-confidence", threshold)
        assert done.returncode == 0, done.stderr.decode()
        record = json.loads((tmp_path / f"out{threshold}.ply.pose.json").read_text())
        outputs[threshold] = (read_points(out).points, record, done.stderr.decode())
    points0, record0, _ = outputs["0"]
    points1, record1, stderr1 = outputs["1"]
    assert record0["written"] == "completion" and len(points0) > len(given)
    assert record1["written"] == "scan" and np.array_equal(points1, given)
    assert record0["confidence"] == record1["confidence"] < 1
    assert f"low confidence {record1['confidence']:.2f}" in stderr1 and "wrote the scan unchanged" in stderr1
    done = run_scarp("complete", str(tmp_path / "view.ply"), "--min-confidence", "1.5")
    assert done.returncode == 2 and "--min-confidence must lie in [0, 1], not 1.5" in done.stderr.decode()
