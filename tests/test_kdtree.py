"""scarp.kdtree against a brute-force reference."""

import numpy as np
import pytest

from scarp.kdtree import Tree


def _naive(points, queries, k, bound=None):
    distance = np.linalg.norm(queries[:, None] - points[None], axis=-1)
    order = np.argsort(distance, axis=1, kind="stable")[:, :k]
    near = np.take_along_axis(distance, order, axis=1)
    if bound is not None:
        order = np.where(near < bound, order, len(points))
        near = np.where(near < bound, near, np.inf)
    return near, order


@pytest.mark.parametrize("dimension", [2, 3])
@pytest.mark.parametrize("k", [1, 2, 21])
@pytest.mark.parametrize("bound", [None, 0.3])
def test_tree_matches_brute_force(dimension, k, bound):
    rng = np.random.default_rng(k + dimension)
    points, queries = rng.normal(size=(300, dimension)), rng.normal(size=(120, dimension))
    distance, index = Tree(points).query(queries, k=k, bound=bound)
    near, order = _naive(points, queries, k, bound)
    shape = (120,) if k == 1 else (120, k)
    assert distance.shape == index.shape == shape and index.dtype == np.int64
    np.testing.assert_allclose(distance.reshape(120, k), near, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(index.reshape(120, k), order)


def test_more_neighbours_than_points_are_missing():
    points = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    distance, index = Tree(points).query(np.array([[0.2, 0, 0]]), k=4)
    np.testing.assert_allclose(distance, [[0.2, 0.8, np.inf, np.inf]])
    np.testing.assert_array_equal(index, [[0, 1, 2, 2]])


def test_float32_and_strided_inputs_are_measured_in_float64():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(200, 6))[:, ::2].astype(np.float32)
    queries = points[:10] + np.float32(0.01)
    distance, index = Tree(points).query(queries, k=3)
    near, order = _naive(points.astype(np.float64), queries.astype(np.float64), 3)
    assert distance.dtype == np.float64
    np.testing.assert_allclose(distance, near, atol=1e-9)
    np.testing.assert_array_equal(index, order)


def test_queries_run_one_thread_and_leave_the_environment_alone():
    import os
    import subprocess
    import sys

    # A fresh process: the runtime reads its thread count once, as pykdtree loads.
    code = ("import os, numpy as np; from threadpoolctl import threadpool_info; from scarp.kdtree import Tree; "
            "Tree(np.zeros((4, 3))).query(np.zeros((2, 3)), k=2); "
            "print([p['num_threads'] for p in threadpool_info() if 'pykdtree' in p['filepath']], "
            "os.environ.get('OMP_NUM_THREADS'))")
    env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True).stdout
    assert out.strip() == "[1] None"
