"""Conversions between the Chamfer conventions of other libraries agree."""

import numpy as np
import pytest

from scarp.open3d_import import import_open3d
from scarp.metrics import chamfer_as, chamfer_distance


@pytest.fixture
def pair(rng):
    return rng.normal(size=(400, 3)), rng.normal(size=(400, 3)) + 0.05


def test_conversion_factors(pair):
    x, y = pair
    l2, l1 = chamfer_distance(x, y), chamfer_distance(x, y, norm=1)
    assert chamfer_as(x, y, "pytorch3d") == pytest.approx(l2, rel=1e-12)
    assert chamfer_as(x, y, "kaolin") == pytest.approx(l2, rel=1e-12)
    assert chamfer_as(x, y, "point-cloud-utils") == pytest.approx(2 * l1, rel=1e-12)
    assert chamfer_as(x, y, "open3d") == pytest.approx(l1, rel=1e-12)
    assert chamfer_as(x, y, "pdal") == pytest.approx(len(x) * l2, rel=1e-12)


def test_each_convention_against_its_definition_on_clouds_of_different_sizes(rng):
    # Unequal sizes tell a sum over each cloud from N times a mean, and a mean of both
    # directions from a mean over all pairs.
    x, y = rng.normal(size=(300, 3)), rng.normal(size=(520, 3)) * 1.3 + 0.1
    d = np.linalg.norm(x[:, None] - y[None], axis=-1)
    xy, yx = d.min(axis=1), d.min(axis=0)
    assert chamfer_as(x, y, "pytorch3d") == pytest.approx((xy ** 2).mean() + (yx ** 2).mean(), rel=1e-12)
    assert chamfer_as(x, y, "kaolin") == pytest.approx((xy ** 2).mean() + (yx ** 2).mean(), rel=1e-12)
    assert chamfer_as(x, y, "point-cloud-utils") == pytest.approx(xy.mean() + yx.mean(), rel=1e-12)
    assert chamfer_as(x, y, "open3d") == pytest.approx((xy.mean() + yx.mean()) / 2, rel=1e-12)
    assert chamfer_as(x, y, "pdal") == pytest.approx((xy ** 2).sum() + (yx ** 2).sum(), rel=1e-12)
    assert chamfer_as(x, y, "pdal") != pytest.approx(len(x) * chamfer_distance(x, y), rel=1e-3)


def test_pdal_sum_grows_with_n_while_cd_l2_does_not(pair):
    x, y = pair
    x2, y2 = np.vstack([x, x]), np.vstack([y, y])
    assert chamfer_as(x2, y2, "pdal") == pytest.approx(2 * chamfer_as(x, y, "pdal"), rel=1e-12)
    assert chamfer_distance(x2, y2) == pytest.approx(chamfer_distance(x, y), rel=1e-12)


def test_open3d_distances_match(pair):
    o3d = import_open3d()
    x, y = pair
    a = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(x))
    b = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(y))
    d1, d2 = np.asarray(a.compute_point_cloud_distance(b)), np.asarray(b.compute_point_cloud_distance(a))
    assert chamfer_as(x, y, "open3d") == pytest.approx((d1.mean() + d2.mean()) / 2, rel=1e-9)
    assert chamfer_distance(x, y) == pytest.approx((d1 ** 2).mean() + (d2 ** 2).mean(), rel=1e-9)


def test_point_cloud_utils_matches(pair):
    pcu = pytest.importorskip("point_cloud_utils")
    x, y = pair
    assert chamfer_as(x, y, "point-cloud-utils") == pytest.approx(pcu.chamfer_distance(x, y), rel=1e-6)


def test_an_unknown_convention_names_the_known_ones(rng):
    from scarp.errors import ScarpError
    from scarp.metrics.conventions import chamfer_as

    with pytest.raises(ScarpError, match=r"^unknown convention 'torch'; choose from pytorch3d, kaolin, "
                                         r"point-cloud-utils, open3d, pdal$"):
        chamfer_as(rng.normal(size=(4, 3)), rng.normal(size=(4, 3)), "torch")
