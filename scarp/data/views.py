"""Partial observations as a depth camera sees them, by ray casting.

The object takes a pose ``(R, t, s)`` (``x = s q Rᵀ + t``) and a pinhole
camera looks at it from a random direction and distance. Rays are cast
against the canonical mesh with Open3D's RaycastingScene, so self-occlusion
comes from the ray casting itself; the hits are then mapped to the observed
frame. A ConDor-style half-space cut is available for comparison.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from scarp.errors import ScarpError
from scarp.open3d_import import import_open3d
from scarp.geometry import random_rotation
from scarp.geometry.transforms import apply_pose


@dataclass(frozen=True)
class ViewConfig:
    """How observations are drawn.

    Attributes:
        n_partial: points kept of each partial view.
        n_full: points sampled uniformly on the full surface.
        pose: ``so3`` (uniform random rotation) or ``tabletop`` (upright,
            random yaw, tilt up to ``tilt_deg``, camera above the table).
        tilt_deg: largest tilt of a tabletop pose.
        method: ``raycast`` (depth camera) or ``halfspace`` (ConDor's cut of
            the full points by a random plane through the centroid).
        fov_deg: horizontal field of view of the camera.
        resolution: image width and height in pixels. A view with fewer hits
            than ``n_partial`` is cast again, same pose, at up to 4x the resolution.
        distance: (near, far) camera distance, in units of the object's radius.
        range_noise: standard deviation of the range noise, relative to the range.
        dropout: fraction of pixels dropped at random.
        flying: fraction of the pixels at a depth edge (a hit beside a miss)
            that become flying pixels: pushed back along their ray by up to
            one object radius, as time-of-flight and stereo sensors mix the
            depths of an edge with the background's.
        stray: the largest fraction of stray points in a view; each view
            replaces a fraction drawn uniformly in [0, stray] of its points by
            points uniform in its bounding box grown by 50 %.
        scale: (low, high) of the object's scale s, drawn log-uniformly.
        max_tries: views drawn before giving up on a shape.
    """

    n_partial: int = 1024
    n_full: int = 2048
    pose: str = "so3"
    tilt_deg: float = 10.0
    method: str = "raycast"
    fov_deg: float = 50.0
    resolution: int = 128
    distance: tuple[float, float] = (2.5, 4.0)
    range_noise: float = 0.003
    dropout: float = 0.1
    flying: float = 0.2
    stray: float = 0.03
    scale: tuple[float, float] = (0.05, 0.5)
    max_tries: int = 20

    def check(self) -> "ViewConfig":
        """Raise ScarpError for a parameter outside its range; return self."""
        if self.n_partial < 1 or self.n_full < 1:
            raise ScarpError(f"point counts must be positive, got n_partial={self.n_partial}, n_full={self.n_full}")
        if self.pose not in ("so3", "tabletop"):
            raise ScarpError(f"pose must be so3 or tabletop, not {self.pose!r}")
        if self.method not in ("raycast", "halfspace"):
            raise ScarpError(f"view method must be raycast or halfspace, not {self.method!r}")
        if not 1 <= self.fov_deg < 180 or self.resolution < 8:
            raise ScarpError("fov_deg must lie in [1, 180) and resolution be at least 8")
        if not 1 < self.distance[0] <= self.distance[1]:
            raise ScarpError(f"camera distance must satisfy 1 < near <= far (object radii), not {self.distance}")
        if self.range_noise < 0 or not 0 <= self.dropout < 1:
            raise ScarpError("range_noise must be >= 0 and dropout in [0, 1)")
        if not 0 <= self.flying <= 1 or not 0 <= self.stray < 0.5:
            raise ScarpError("flying must lie in [0, 1] and stray in [0, 0.5)")
        if not 0 < self.scale[0] <= self.scale[1]:
            raise ScarpError(f"scale range must be positive and ordered, not {self.scale}")
        return self

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class View:
    """One observation of a shape.

    Attributes:
        partial: (n_partial, 3) float32 observed points, in the observed pose.
        partial_canonical: (n_partial, 3) float64 the same points in the canonical frame, before
            range noise (flying pixels and stray points are where they were observed).
        rotation: (3, 3) R.
        translation: (3,) t.
        scale: s.
        eye: (3,) camera position in the observed frame.
    """

    partial: np.ndarray
    partial_canonical: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    scale: float
    eye: np.ndarray


def draw_pose(rng: np.random.Generator, config: ViewConfig) -> tuple[np.ndarray, np.ndarray, float]:
    """A random pose: R (3, 3), t (3,) and s, as ``config.pose`` asks."""
    if config.pose == "so3":
        rotation = random_rotation(rng)
    else:
        from scarp.data.shapes.build import rotation_x, rotation_z

        tilt = np.radians(config.tilt_deg) * np.sqrt(rng.random())
        axis_angle = rng.uniform(0, 2 * np.pi)
        rotation = rotation_z(rng.uniform(0, 2 * np.pi)) @ rotation_z(axis_angle) @ rotation_x(tilt) @ rotation_z(-axis_angle)
    scale = float(np.exp(rng.uniform(np.log(config.scale[0]), np.log(config.scale[1]))))
    translation = rng.uniform(-1.0, 1.0, size=3)
    return rotation, translation, scale


def _camera_direction(rng: np.random.Generator, config: ViewConfig) -> np.ndarray:
    if config.pose == "tabletop":
        elevation = np.radians(rng.uniform(10, 70))
        azimuth = rng.uniform(0, 2 * np.pi)
        return np.array([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
    direction = rng.normal(size=3)
    return direction / np.linalg.norm(direction)


class Viewer:
    """Draws partial views of one mesh; build once per shape, call :meth:`view` per view.

    Args:
        vertices: (V, 3) canonical-frame vertices (unit max radius).
        faces: (F, 3) triangle indices.
        config: a :class:`ViewConfig`.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, config: ViewConfig):
        o3d = import_open3d()

        self.config = config.check()
        self.vertices, self.faces = vertices, faces
        self._scene = o3d.t.geometry.RaycastingScene()
        self._scene.add_triangles(o3d.core.Tensor(vertices.astype(np.float32)),
                                  o3d.core.Tensor(faces.astype(np.uint32)))

    def view(self, rng: np.random.Generator, full: np.ndarray | None = None) -> View:
        """Draw a pose and a view with at least ``n_partial`` points, retrying up to ``max_tries``.

        Args:
            rng: random generator (the view's seed).
            full: (M, 3) canonical surface points, needed by the half-space method.
        """
        for _ in range(self.config.max_tries):
            rotation, translation, scale = draw_pose(rng, self.config)
            direction = _camera_direction(rng, self.config)
            distance = rng.uniform(*self.config.distance)
            eye = translation + scale * distance * direction
            if self.config.method == "raycast":
                resolution = self.config.resolution
                hits = self._cast(rotation, translation, scale, eye, rng, resolution)
                if 0 < len(hits) < self.config.n_partial:
                    # A thin object covers few pixels: look again with a denser sensor, same pose.
                    resolution = int(min(4 * resolution, resolution * np.sqrt(1.3 * self.config.n_partial / len(hits))))
                    hits = self._cast(rotation, translation, scale, eye, rng, resolution + 1)
            else:
                normal = rng.normal(size=3)
                hits = full[full @ normal > 0]
            if len(hits) >= self.config.n_partial:
                keep = rng.choice(len(hits), self.config.n_partial, replace=False)
                canonical = hits[keep]
                observed = apply_pose(canonical, rotation, translation, scale)
                if self.config.method == "raycast" and self.config.range_noise > 0:
                    # Range noise moves each point along its ray.
                    ray = observed - eye
                    observed = eye + ray * (1 + self.config.range_noise * rng.normal(size=(len(ray), 1)))
                if self.config.stray > 0:
                    observed, canonical = self._add_stray(observed, canonical, rotation, translation, scale, rng)
                return View(observed.astype(np.float32), canonical, rotation, translation, scale, eye)
        raise ScarpError(f"no view with {self.config.n_partial} points in {self.config.max_tries} tries; "
                         "raise the resolution or lower n_partial")

    def _add_stray(self, observed, canonical, rotation, translation, scale, rng):
        """Replace a random share of the points by points uniform in the view's box grown by 50 %."""
        count = int(round(rng.uniform(0, self.config.stray) * len(observed)))
        if count == 0:
            return observed, canonical
        low, high = observed.min(axis=0), observed.max(axis=0)
        middle, half = (low + high) / 2, 0.75 * (high - low)
        stray = rng.uniform(middle - half, middle + half, size=(count, 3))
        which = rng.choice(len(observed), count, replace=False)
        observed, canonical = observed.copy(), canonical.copy()
        observed[which] = stray
        canonical[which] = (stray - translation) @ rotation / scale
        return observed, canonical

    def _cast(self, rotation, translation, scale, eye, rng, resolution: int) -> np.ndarray:
        """Canonical-frame hits (K, 3) of a resolution² pinhole image from ``eye`` (observed frame)."""
        o3d = import_open3d()

        eye_c = (eye - translation) @ rotation / scale
        up_world = np.array([0.0, 0.0, 1.0]) if self.config.pose == "tabletop" else rng.normal(size=3)
        up_c = up_world @ rotation
        if abs(np.dot(up_c, eye_c) / (np.linalg.norm(up_c) * np.linalg.norm(eye_c))) > 0.99:
            up_c = np.cross(eye_c, [1.0, 0.0, 0.0] if abs(eye_c[0]) < abs(eye_c[1]) else [0.0, 1.0, 0.0])
        look = rng.normal(scale=0.1, size=3)
        rays = o3d.t.geometry.RaycastingScene.create_rays_pinhole(
            fov_deg=self.config.fov_deg, center=o3d.core.Tensor(look.astype(np.float32)),
            eye=o3d.core.Tensor(eye_c.astype(np.float32)), up=o3d.core.Tensor(up_c.astype(np.float32)),
            width_px=resolution, height_px=resolution)
        rays = rays.numpy().reshape(-1, 6)
        t_hit = self._scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(np.float64)
        hit = np.isfinite(t_hit)
        if self.config.flying > 0:
            image = hit.reshape(resolution, resolution)
            padded = np.pad(image, 1, constant_values=False)
            edge = image & ~(padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:])
            flying = edge.ravel() & (rng.random(len(t_hit)) < self.config.flying)
            # Pushed back by up to one object radius (1 in the canonical frame) along the unit ray.
            length = np.linalg.norm(rays[:, 3:], axis=1).astype(np.float64)
            t_hit[flying] += rng.uniform(0, 1, size=int(flying.sum())) / length[flying]
        keep = hit
        if self.config.dropout > 0:
            keep = hit & (rng.random(len(t_hit)) >= self.config.dropout)
        rays, t_hit = rays[keep].astype(np.float64), t_hit[keep]
        return rays[:, :3] + rays[:, 3:] * t_hit[:, None]

    def distance_to_surface(self, points: np.ndarray) -> np.ndarray:
        """(N,) unsigned distance of canonical points (N, 3) to the mesh."""
        o3d = import_open3d()

        return self._scene.compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()
