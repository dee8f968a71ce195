"""Agreement of points with what one depth camera saw: the space it saw to be empty.

A camera at ``viewpoint`` that recorded ``seen`` (row vectors, in the same frame) saw empty space
along each of its rays up to the point the ray hit, and past the object wherever no ray hit it. A
point ``p`` contradicts the view when

- its ray passes beside the seen points, further than ``silhouette`` ray spacings from every seen
  ray: the camera saw past the object there; or
- its ray runs within ``ray`` spacings of seen rays that all hit a surface further away than ``p``
  by more than ``margin`` times the seen points' RMS radius: ``p`` floats in front of what was seen.

In a scene, the seen points are the whole depth image, so a point whose ray passes beside every seen
ray inside the image saw past everything there; outside the image's edges the camera did not look,
and an object's own size sets the margin (:func:`scene_agreement`).

Rays are compared in the pinhole (gnomonic) projection onto the plane normal to the seen points'
mean direction from the viewpoint. Only distances in that plane and ratios of lengths enter, so the
verdicts are unchanged when the points and the viewpoint move, turn and scale together. The ray
spacing is the median distance between neighbouring seen rays, so the tests follow the camera's
resolution, whatever it is.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

CAMERA_ORIGIN = np.zeros(3)
"""The viewpoint of a cloud in its depth camera's own frame."""
MAX_HALF_ANGLE_DEG = 60.0
"""A single view's points lie within this angle of their mean direction from the camera."""
HIDDEN, SILHOUETTE, RAY, MARGIN = 0.02, 2.0, 1.5, 0.05
"""The defaults of :func:`single_view` and :func:`free_space_agreement`, chosen on camera-frame views
of ``../shared/train_meshes`` (docs/model.md)."""


def _projection(seen: np.ndarray, viewpoint: np.ndarray):
    """(3, 3) orthonormal basis whose third row is the seen points' mean direction, or None when
    the directions do not agree enough for one camera's field of view."""
    directions = seen - viewpoint
    directions = directions / np.linalg.norm(directions, axis=1, keepdims=True).clip(1e-300)
    axis = directions.mean(axis=0)
    if np.linalg.norm(axis) < 1e-9:
        return None
    axis = axis / np.linalg.norm(axis)
    if np.min(directions @ axis) < np.cos(np.radians(MAX_HALF_ANGLE_DEG)):
        return None
    helper = np.eye(3)[np.argmin(np.abs(axis))]
    first = np.cross(axis, helper)
    first /= np.linalg.norm(first)
    return np.stack([first, np.cross(axis, first), axis])


def _pixels(points: np.ndarray, viewpoint: np.ndarray, basis: np.ndarray):
    """Image-plane coordinates (N, 2), range along the ray (N,) and whether each point is in front."""
    local = (points - viewpoint) @ basis.T
    ahead = local[:, 2] > 1e-12 * np.abs(local).max(initial=1.0)
    depth = np.where(ahead, local[:, 2], 1.0)
    return local[:, :2] / depth[:, None], np.linalg.norm(local, axis=1), ahead


def _seen_rays(seen: np.ndarray, viewpoint: np.ndarray):
    from scarp.kdtree import Tree

    basis = _projection(seen, viewpoint)
    if basis is None:
        return None
    pixels, ranges, ahead = _pixels(seen, viewpoint, basis)
    if not ahead.all():
        return None
    tree = Tree(pixels)
    nearest = tree.query(pixels, k=2)[0][:, 1]
    spacing = float(np.median(nearest))
    if not spacing > 0:
        return None
    return basis, tree, pixels, ranges, spacing, nearest


def _rms_radius(points: np.ndarray) -> float:
    return float(np.sqrt(((points - points.mean(axis=0)) ** 2).sum(axis=1).mean()))


def single_view(seen: np.ndarray, viewpoint: np.ndarray, *, hidden: float = HIDDEN, margin: float = MARGIN) -> bool:
    """Whether ``seen`` looks like one depth camera's view from ``viewpoint``.

    All points must lie in front of the camera within 60° of their mean direction, and at most
    ``hidden`` of them may lie behind another seen point on nearly the same ray (a camera records
    only the first hit). A cloud merged from several views, or a wrong viewpoint, fails.

    Args:
        seen: (N, 3) observed points, N >= 3.
        viewpoint: (3,) the camera's position in the points' frame.
        hidden: largest share of points hidden behind others.
        margin: how much further than another point on its ray a point must be to count as
            hidden, in units of the points' RMS radius.
    """
    seen, viewpoint = np.asarray(seen, dtype=np.float64), np.asarray(viewpoint, dtype=np.float64)
    return _one_view(seen, viewpoint, hidden=hidden, margin=margin) is not None


def _one_view(seen: np.ndarray, viewpoint: np.ndarray, *, hidden: float, margin: float):
    """:func:`_seen_rays` where ``seen`` passes :func:`single_view`, else None."""
    rays = _seen_rays(seen, viewpoint)
    if rays is None:
        return None
    _, tree, pixels, ranges, spacing, nearest = rays
    # Rays within half a spacing of another are few in one camera's view: only theirs are listed,
    # each list long enough to hold every ray that near (the bound is strict, so a hair wider).
    reach = 0.5 * spacing
    close = np.flatnonzero(nearest <= reach)
    behind = np.zeros(len(seen), dtype=bool)
    if len(close):
        k = 4
        while True:
            k *= 2
            distance, index = tree.query(pixels[close], k=k, bound=reach * (1 + 1e-9))
            if np.isinf(distance[:, -1]).all() or k >= len(seen):
                break
        near = distance <= reach
        front = np.where(near, ranges[np.where(near, index, 0)], np.inf).min(axis=1)
        behind[close] = ranges[close] > front + margin * _rms_radius(seen)
    return rays if behind.mean() <= hidden else None


def free_space_agreement(points: np.ndarray, seen: np.ndarray, viewpoint: np.ndarray, *,
                         silhouette: float = SILHOUETTE, ray: float = RAY, margin: float = MARGIN,
                         size: float | None = None, within_view: bool = False) -> np.ndarray:
    """Which points agree with the camera's view: neither beside its silhouette nor in front of it.

    Args:
        points: (M, 3) points to test, e.g. a completion, in the frame of ``seen``.
        seen: (N, 3) the camera's points of the object, N >= 3.
        viewpoint: (3,) the camera's position in the same frame.
        silhouette: how far outside the seen rays, in ray spacings, a point's ray may pass.
        ray: how close, in ray spacings, a seen ray must be to a point's ray to vouch for its range.
        margin: how far in front of the seen surface a point may lie, in units of ``size``.
        size: the length ``margin`` is a share of; None: the seen points' RMS radius.
        within_view: a ray beside every seen ray contradicts its point only inside the convex hull
            of the seen rays on the image plane, as where ``seen`` is a whole depth image.

    Returns:
        (M,) bool, True where the point agrees. Points behind the camera agree (it saw nothing
        there), and so does every point when ``seen`` does not fit one camera's field of view.
    """
    points = np.asarray(points, dtype=np.float64)
    seen, viewpoint = np.asarray(seen, dtype=np.float64), np.asarray(viewpoint, dtype=np.float64)
    rays = _seen_rays(seen, viewpoint)
    image = _image(rays) if within_view and rays is not None else None
    if rays is None or (within_view and image is None):
        return np.ones(len(points), dtype=bool)
    return _agreement(points, viewpoint, rays, silhouette=silhouette, ray=ray,
                      margin=margin * (_rms_radius(seen) if size is None else size), image=image)


def scene_agreement(objects: Sequence[tuple[np.ndarray, np.ndarray]], scene: np.ndarray,
                    viewpoint: np.ndarray) -> list[np.ndarray] | None:
    """:func:`free_space_agreement` of each object of a scene at the defaults, with the whole scene
    as what the camera saw (``within_view``) and the RMS radius of the object's own observed points
    as ``size``; None where the scene is not :func:`single_view` from ``viewpoint``. The rays are
    built once for all the objects.

    Args:
        objects: (points (M_k, 3) to test, e.g. its completion; its observed points (K_k, 3)) per
            object.
        scene: (N, 3) every point of the depth image.
        viewpoint: (3,) the camera's position in the same frame.

    Returns:
        One (M_k,) bool per object, True where the point agrees; None where the image spans no
        area either (a single row of pixels).
    """
    scene, viewpoint = np.asarray(scene, dtype=np.float64), np.asarray(viewpoint, dtype=np.float64)
    rays = _one_view(scene, viewpoint, hidden=HIDDEN, margin=MARGIN)
    image = None if rays is None else _image(rays)
    if image is None:
        return None
    return [_agreement(np.asarray(points, dtype=np.float64), viewpoint, rays, silhouette=SILHOUETTE, ray=RAY,
                       margin=MARGIN * _rms_radius(np.asarray(observed, dtype=np.float64)), image=image)
            for points, observed in objects]


def view_agreement(points: np.ndarray, seen: np.ndarray, viewpoint: np.ndarray) -> np.ndarray | None:
    """:func:`free_space_agreement` at its defaults where ``seen`` is :func:`single_view` from
    ``viewpoint``, else None; the seen rays are built once for both tests.

    Args:
        points: (M, 3), seen: (N, 3), viewpoint: (3,), as in :func:`free_space_agreement`.
    """
    points = np.asarray(points, dtype=np.float64)
    seen, viewpoint = np.asarray(seen, dtype=np.float64), np.asarray(viewpoint, dtype=np.float64)
    rays = _one_view(seen, viewpoint, hidden=HIDDEN, margin=MARGIN)
    if rays is None:
        return None
    return _agreement(points, viewpoint, rays, silhouette=SILHOUETTE, ray=RAY, margin=MARGIN * _rms_radius(seen))


def _image(rays) -> np.ndarray | None:
    """The facets (F, 3) of the convex hull of the seen rays (:func:`_seen_rays`) on the image plane:
    ``(a, b, c)`` with ``a x + b y + c <= 0`` inside; None where the rays span no area (one row)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        return ConvexHull(rays[2]).equations
    except QhullError:
        return None


def _agreement(points, viewpoint, rays, *, silhouette: float, ray: float, margin: float,
               image: np.ndarray | None = None) -> np.ndarray:
    """(M,) agreement of ``points`` with the seen ``rays`` (:func:`_seen_rays`); ``margin`` is a
    length; with ``image`` (:func:`_image`), a ray beside the seen ones counts only inside it."""
    agree = np.ones(len(points), dtype=bool)
    if not len(points):
        return agree
    basis, tree, _, seen_ranges, spacing, _ = rays
    pixels, ranges, ahead = _pixels(points, viewpoint, basis)
    # One query serves both tests: the seen rays nearest first, out to the wider of the two reaches.
    distance, index = tree.query(pixels[ahead], k=16, bound=max(silhouette, ray) * spacing)
    outside = distance[:, 0] > silhouette * spacing
    if image is not None:
        outside &= (pixels[ahead] @ image[:, :2].T + image[:, 2] <= 1e-12 * spacing).all(axis=1)
    vouching = np.where(distance <= ray * spacing, np.append(seen_ranges, np.inf)[index], np.inf)
    nearest = vouching.min(axis=1)
    in_front = np.isfinite(nearest) & (ranges[ahead] < nearest - margin)
    agree[np.flatnonzero(ahead)] = ~(outside | in_front)
    return agree
