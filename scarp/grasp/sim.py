"""Grasps in physics: a free-floating Panda-sized parallel-jaw hand closes, lifts and shakes, in MuJoCo.

Needs the ``sim`` extra (``pip install 'scarp[sim]'``: MuJoCo and CoACD).
Frames and lengths follow :mod:`scarp.grasp` (row vectors, metres, +z up
in the world). A trial:

1. the object stays at its true pose, as the camera saw it (gravity is
   compensated), until the fingers have closed; a table (``table`` given)
   is an obstacle for the hand;
2. the open hand appears at the grasp pose. If a finger or the palm is then
   in the object, or below the table top, the trial fails ("starts in
   collision"), as the grasp error counts it;
3. the fingers close under position control, each limited to
   :attr:`SimConfig.force` (the Panda hand's continuous force);
4. the hand lifts :attr:`SimConfig.lift` against gravity and turns by
   :attr:`SimConfig.shake_deg` about four seeded axes through the grasp;
5. the grasp holds if both fingers still touch the object.

The object collides as the convex pieces of :func:`convex_pieces` (MuJoCo
collides convex hulls), with :attr:`SimConfig.density` and friction
:attr:`SimConfig.friction`. Each trial is deterministic given its seed.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scarp.errors import ScarpError
from scarp.grasp.gripper import PANDA, Gripper

OUTCOMES = ("held", "dropped", "starts in collision")


@dataclass(frozen=True)
class SimConfig:
    """What a trial simulates.

    Attributes:
        density: of the object's pieces, kg/m³ (water's: a filled container, or a hollow one's walls).
        friction: sliding friction between the fingers, the object and the table.
        force: the largest force of each finger, N (the Panda hand's continuous force is 70 N).
        lift: how far the hand lifts, metres.
        shake_deg: the angle of each of the four turns of the shake, degrees.
        timestep: of the simulation, seconds.
        penetration: how deep, metres, the open hand may touch the object at the start and still start.
    """

    density: float = 1000.0
    friction: float = 0.8
    force: float = 70.0
    lift: float = 0.10
    shake_deg: float = 15.0
    timestep: float = 0.002
    penetration: float = 0.0005


@dataclass(frozen=True)
class Trial:
    """The outcome of one grasp.

    Attributes:
        outcome: one of :data:`OUTCOMES`.
        lifted: how far the object's centre of mass rose, metres (0 for a trial that did not start).
    """

    outcome: str
    lifted: float

    @property
    def held(self) -> bool:
        return self.outcome == "held"


def import_mujoco():
    """MuJoCo, or a :class:`ScarpError` that says how to install it."""
    try:
        import mujoco
    except ImportError as error:
        raise ScarpError(f"the grasp simulation needs MuJoCo ({error}); "
                         "install it with pip install 'scarp[sim]'") from None
    return mujoco


def require() -> None:
    """Raise a :class:`ScarpError` that says how to install them unless MuJoCo and CoACD are there."""
    import importlib.util

    import_mujoco()
    if importlib.util.find_spec("coacd") is None:
        raise ScarpError("the grasp simulation needs CoACD; install it with pip install 'scarp[sim]'")


def _import_coacd():
    # coacd's and open3d's C++ libraries clash when coacd loads first (open3d then fails with
    # std::bad_cast), so open3d is loaded before it.
    from scarp.open3d_import import import_open3d

    import_open3d()
    try:
        import coacd
    except ImportError as error:
        raise ScarpError(f"the grasp simulation needs CoACD ({error}); "
                         "install it with pip install 'scarp[sim]'") from None
    coacd.set_log_level("error")
    return coacd


DECOMPOSITION = dict(threshold=0.05, max_convex_hull=24, resolution=40, mcts_iterations=30, mcts_max_depth=2,
                     mcts_nodes=8, merge=True, decimate=True, max_ch_vertex=64, seed=0)
"""CoACD's settings: concavity 0.05 of the mesh's size, at most 24 pieces of at most 64 vertices."""


def _decompose(vertices: np.ndarray, faces: np.ndarray, preprocess: str) -> list[np.ndarray]:
    coacd = _import_coacd()
    parts = coacd.run_coacd(coacd.Mesh(vertices, faces), preprocess_mode=preprocess, **DECOMPOSITION)
    return [np.asarray(p[0], dtype=np.float64) for p in parts]


def _decompose_apart(vertices: np.ndarray, faces: np.ndarray) -> list[np.ndarray]:
    """CoACD in a child process: it crashes on some meshes that are not manifold, and then only the
    child ends. Tried first as the mesh is, then on CoACD's manifold remeshing of it (slower)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    for preprocess in ("off", "on"):
        try:
            with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
                pieces = [p for p in pool.submit(_decompose, vertices, faces, preprocess).result() if len(p) >= 4]
        except BrokenProcessPool:
            continue
        if pieces:
            return pieces
    raise ScarpError("CoACD could not split the mesh into convex pieces; is it empty, flat or broken?")


def default_cache() -> Path:
    """Where convex pieces are cached: ``$SCARP_CACHE/convex``, default ``~/.cache/scarp/convex``."""
    return Path(os.environ.get("SCARP_CACHE", Path.home() / ".cache" / "scarp")) / "convex"


def convex_pieces(vertices: np.ndarray, faces: np.ndarray, *,
                  cache: str | os.PathLike | None = None) -> list[np.ndarray]:
    """The mesh split into convex pieces by CoACD, cached by the mesh's bytes.

    Args:
        vertices: (V, 3) float64 mesh vertices, in the frame the pieces are wanted in.
        faces: (F, 3) int triangles.
        cache: folder of the cache (default :func:`default_cache`).

    Returns:
        the vertices (K_i, 3) float64 of each piece; its convex hull is the piece.
    """
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3 or not len(faces):
        raise ScarpError(f"a mesh needs (V, 3) vertices and (F, 3) faces, got {vertices.shape} and {faces.shape}")
    settings = repr(sorted(DECOMPOSITION.items())).encode()
    key = hashlib.sha256(vertices.tobytes() + faces.tobytes() + settings).hexdigest()
    path = Path(cache if cache is not None else default_cache()) / f"{key[:32]}.npz"
    if path.exists():
        with np.load(path) as stored:
            return np.split(stored["vertices"], stored["offsets"][1:-1])
    pieces = _decompose_apart(vertices, faces)
    from scarp.io.atomic import atomic_write

    path.parent.mkdir(parents=True, exist_ok=True)
    offsets = np.cumsum([0] + [len(p) for p in pieces])
    atomic_write(path, lambda stream: np.savez(stream, vertices=np.vstack(pieces), offsets=offsets))
    return pieces


def _inertia(pieces: list[np.ndarray], density: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass (3,) and inertia tensor (3, 3) about it of the union of the pieces' hulls."""
    import trimesh

    mass, moment, inertia = 0.0, np.zeros(3), np.zeros((3, 3))
    hulls = []
    for piece in pieces:
        with np.errstate(invalid="ignore", divide="ignore"):  # a flat piece has no volume, so no centre
            hull = trimesh.convex.convex_hull(piece)
            volume = hull.volume
        if volume > 1e-12:
            hulls.append(hull)
            mass += density * hull.volume
            moment += density * hull.volume * hull.center_mass
    if mass <= 0:
        raise ScarpError("the object's convex pieces have no volume")
    centre = moment / mass
    for hull in hulls:
        offset = hull.center_mass - centre
        m = density * hull.volume
        inertia += density * hull.moment_inertia + m * (offset @ offset * np.eye(3) - np.outer(offset, offset))
    return mass, centre, inertia


def _numbers(values) -> str:
    return " ".join(f"{v:.9g}" for v in np.ravel(values))


def _quaternion(rotation: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of a rotation matrix (3, 3)."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(rotation).as_quat()
    return np.array([w, x, y, z])


class GraspSimulator:
    """One object, ready for many trials.

    Args:
        pieces: the vertices (K_i, 3) of each convex piece, world frame, metres (:func:`convex_pieces`).
        table: height of a table top under the object (world z), or None for an object in free space.
        gripper: the hand's geometry.
        config: what a trial simulates.
    """

    FAR = np.array([0.0, 0.0, 10.0])
    """Where the hand rests in the model until a trial puts it at its grasp."""

    def __init__(self, pieces: list[np.ndarray], *, table: float | None = None, gripper: Gripper = PANDA,
                 config: SimConfig = SimConfig()):
        mujoco = import_mujoco()
        self.gripper, self.config, self.table = gripper, config, table
        self.model = mujoco.MjModel.from_xml_string(self._xml(pieces))
        self.data = mujoco.MjData(self.model)
        self._mujoco = mujoco
        self._body = {name: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
                      for name in ("object", "hand", "left", "right")}
        self._hand = int(self.model.jnt_qposadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, "hand")])

    def _xml(self, pieces: list[np.ndarray]) -> str:
        g, c = self.gripper, self.config
        mass, centre, inertia = _inertia(pieces, c.density)
        # Each finger travels half the opening, from open (0) to touching the other (the joint's range).
        half, t, w, f = g.max_opening / 2, g.finger_thickness / 2, g.finger_width / 2, g.finger_length / 2
        px, py, pz = (s / 2 for s in g.palm)
        meshes = "\n".join(f'<mesh name="piece{k}" vertex="{_numbers(p)}"/>' for k, p in enumerate(pieces))
        geoms = "\n".join(f'<geom name="piece{k}" type="mesh" mesh="piece{k}"/>' for k in range(len(pieces)))
        full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
        table = (f'<geom name="table" type="plane" size="2 2 0.01" pos="0 0 {self.table:.9g}"/>'
                 if self.table is not None else "")
        finger = (f'<inertial pos="0 0 {-f:.9g}" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>'
                  f'<joint name="{{0}}" type="slide" axis="{{1}} 0 0" range="0 {half:.9g}" damping="300"/>'
                  f'<geom name="{{0}}" type="box" size="{t:.9g} {w:.9g} {f:.9g}" pos="{{2}} 0 {-f:.9g}"/>')
        return f"""<mujoco model="grasp">
<compiler inertiafromgeom="false"/>
<option timestep="{c.timestep}" integrator="implicitfast" cone="elliptic" impratio="10"/>
<default><geom friction="{c.friction} 0.005 0.0001" condim="4" solref="0.004 1" solimp="0.95 0.99 0.001"/></default>
<asset>{meshes}</asset>
<worldbody>
{table}
<body name="object" gravcomp="1">
<freejoint name="object"/>
<inertial pos="{_numbers(centre)}" mass="{mass:.9g}" fullinertia="{_numbers(full)}"/>
{geoms}
</body>
<body name="target" mocap="true" pos="{_numbers(self.FAR)}"/>
<body name="hand" pos="{_numbers(self.FAR)}" gravcomp="1">
<freejoint name="hand"/>
<inertial pos="0 0 {-2 * f - pz:.9g}" mass="0.7" diaginertia="2e-3 2e-3 2e-3"/>
<geom name="palm" type="box" size="{px:.9g} {py:.9g} {pz:.9g}" pos="0 0 {-2 * f - pz:.9g}"/>
<body name="left" gravcomp="1">{finger.format("left", 1, -half - t)}</body>
<body name="right" gravcomp="1">{finger.format("right", -1, half + t)}</body>
</body>
</worldbody>
<equality><weld body1="hand" body2="target" solref="0.01 1"/></equality>
<contact><exclude body1="left" body2="right"/></contact>
<actuator>
<position name="left" joint="left" kp="3000" ctrlrange="0 {half:.9g}" forcerange="{-c.force} {c.force}"/>
<position name="right" joint="right" kp="3000" ctrlrange="0 {half:.9g}" forcerange="{-c.force} {c.force}"/>
</actuator>
</mujoco>"""

    def _hand_in_table(self, rotation: np.ndarray, translation: np.ndarray) -> bool:
        if self.table is None:
            return False
        lowest = np.inf
        for low, high in list(self.gripper.boxes(self.gripper.max_opening).values())[:3]:
            corners = np.array(np.meshgrid(*zip(low, high), indexing="ij")).reshape(3, -1).T
            lowest = min(lowest, float((corners @ rotation.T + translation)[:, 2].min()))
        return lowest < self.table - self.config.penetration

    def _starts_in_object(self) -> bool:
        m, d = self.model, self.data
        hand = {self._body["hand"], self._body["left"], self._body["right"]}
        for contact in d.contact[: d.ncon]:
            bodies = {int(m.geom_bodyid[contact.geom1]), int(m.geom_bodyid[contact.geom2])}
            if self._body["object"] in bodies and bodies & hand and contact.dist < -self.config.penetration:
                return True
        return False

    def _touching(self) -> set[str]:
        m, d = self.model, self.data
        names = {self._body["left"]: "left", self._body["right"]: "right"}
        out = set()
        for contact in d.contact[: d.ncon]:
            bodies = (int(m.geom_bodyid[contact.geom1]), int(m.geom_bodyid[contact.geom2]))
            if self._body["object"] in bodies:
                out.update(names[b] for b in bodies if b in names)
        return out

    def _run(self, seconds: float, target=None) -> None:
        """Step for ``seconds``; ``target(u)`` gives the hand's (position, quaternion) at each step's end,
        u going from 0 to 1 over the phase (None: the hand stays)."""
        count = int(round(seconds / self.model.opt.timestep))
        for k in range(count):
            if target is not None:
                self.data.mocap_pos[0], self.data.mocap_quat[0] = target((k + 1) / count)
            self._mujoco.mj_step(self.model, self.data)

    def trial(self, matrix: np.ndarray, *, seed: int = 0) -> Trial:
        """Simulate one grasp.

        Args:
            matrix: (4, 4) the grasp pose ``[[R, t], [0, 1]]`` (:mod:`scarp.grasp`), world frame, metres.
            seed: seed of the shake's axes.
        """
        mujoco, m, d, c = self._mujoco, self.model, self.data, self.config
        matrix = np.asarray(matrix, dtype=np.float64)
        if matrix.shape != (4, 4) or not np.isfinite(matrix).all():
            raise ScarpError(f"a grasp is a finite (4, 4) matrix, got shape {matrix.shape}")
        rotation, translation = matrix[:3, :3], matrix[:3, 3]
        mujoco.mj_resetData(m, d)
        quaternion = _quaternion(rotation)
        d.mocap_pos[0], d.mocap_quat[0] = translation, quaternion
        d.qpos[self._hand:self._hand + 7] = np.concatenate([translation, quaternion])
        m.body_gravcomp[self._body["object"]] = 1.0
        mujoco.mj_forward(m, d)
        if self._hand_in_table(rotation, translation) or self._starts_in_object():
            return Trial("starts in collision", 0.0)
        start = d.xipos[self._body["object"]].copy()
        d.ctrl[:] = self.gripper.max_opening / 2
        self._run(0.5)
        m.body_gravcomp[self._body["object"]] = 0.0
        self._run(0.5, lambda u: (translation + [0.0, 0.0, c.lift * u], quaternion))
        from scipy.spatial.transform import Rotation

        rng = np.random.default_rng(seed)
        lifted_to = translation + [0.0, 0.0, c.lift]
        for _ in range(4):
            axis = rng.normal(size=3)
            turn = np.radians(c.shake_deg) * axis / np.linalg.norm(axis)
            self._run(0.15, lambda u: (lifted_to, _quaternion(Rotation.from_rotvec(np.sin(np.pi * u) * turn)
                                                              .as_matrix() @ rotation)))
        self._run(0.2)
        lifted = float(d.xipos[self._body["object"]][2] - start[2])
        return Trial("held" if self._touching() == {"left", "right"} else "dropped", lifted)
