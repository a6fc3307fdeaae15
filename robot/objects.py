"""Objects on the table: what a scene file describes, and how an object enters the MuJoCo world.

A :class:`SceneObject` is one entry of a scene file (INTERFACES.md). :func:`add_object` adds it to a
``MjSpec`` as a free body named ``object_<name>`` (see :func:`body_name`) whose geoms are
``object_<name>/<k>``; the world keeps a :class:`ObjectRecord` per object so backends and scoring can
find it (and know whether it is porous) without reading the scene file again.

Primitive shapes become one MuJoCo geom. A ``mesh`` object carries its :class:`~robot.meshes.MeshGeometry`
(read from its file by ``robot.scene`` or built by ``robot.library``): one convex mesh geom
``object_<name>/<k>`` per collision part and, when the parts are not the surface themselves, a
visual-only geom ``object_<name>/visual`` (no contacts, no mass) that the camera sees.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import mujoco
import numpy as np

from robot.meshes import CollisionMode, MeshGeometry
from robot.transforms import matrix_to_quat_wxyz

Shape = Literal["box", "cylinder", "sphere", "capsule", "mesh"]
SHAPES: tuple[str, ...] = ("box", "cylinder", "sphere", "capsule", "mesh")
#: Default density [kg/m^3] when a scene entry gives no mass (a light plastic/cardboard mix).
DEFAULT_DENSITY = 400.0
#: MuJoCo geom groups of object geoms: what is drawn (and seen by the depth camera) and the hidden
#: collision parts of a mesh whose visual surface is drawn instead.
VISIBLE_GROUP = 0
HIDDEN_COLLISION_GROUP = 3
#: Contact softness of object geoms (MuJoCo solref [time constant s, damping ratio], solimp): stiffer
#: than MuJoCo's default (0.02 s) so resting objects sink well under a millimetre into what carries
#: them and thin parts (wires, rims, lattice bars) cannot wedge into each other. The time constant
#: must stay above two physics steps.
CONTACT_SOLREF = (0.005, 1.0)
CONTACT_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
#: Weight of the object's solref/solimp against the other geom's (MuJoCo mixes them by solmix), so
#: an object resting on the (softer, default) table sinks as little as on another object.
CONTACT_SOLMIX = 20.0


def body_name(object_name: str) -> str:
    return f"object_{object_name}"


@dataclass(frozen=True)
class SceneObject:
    """One object: shape, size [m] (box: full extents; cylinder/capsule: [radius, length]; sphere:
    [radius]; mesh: the extents of its geometry, informative only), mass [kg] (None: from density),
    friction [-], porous (no suction seal can form), pose ``T_world_object`` (4x4) and, for meshes,
    the file (None for a library object not yet written), scale [m per file unit], how its
    collision parts are made (``collision``) and the loaded :class:`~robot.meshes.MeshGeometry`."""

    name: str
    shape: Shape
    size: tuple[float, ...]
    T_world_object: np.ndarray = field(repr=False)
    mass: float | None = None
    friction: float = 0.8
    porous: bool = False
    mesh: Path | None = None
    scale: float = 1.0
    family: str = ""  # object-library family, when drawn from it
    rgba: tuple[float, float, float, float] = (0.8, 0.5, 0.2, 1.0)
    collision: CollisionMode = "coacd"  # mesh only: coacd | hull | parts (see robot.meshes)
    geometry: MeshGeometry | None = field(default=None, repr=False, compare=False)  # mesh only


@dataclass(frozen=True)
class ObjectRecord:
    """What the world knows of an object it holds: ``index`` is its place in the scene (its
    segmentation id is ``index + 2``), ``scene_object`` the entry it was built from."""

    name: str
    body: str  # MuJoCo body name
    porous: bool
    family: str
    mass: float  # [kg] as compiled
    index: int = -1
    scene_object: SceneObject | None = field(default=None, repr=False, compare=False)

    @property
    def seg_id(self) -> int:
        """The object's id in segmentation images (0 background, 1 table, 2.. objects in scene order)."""
        return self.index + 2


def add_object(spec: mujoco.MjSpec, obj: SceneObject) -> mujoco.MjsBody:
    """Add ``obj`` as a free body at its pose: one geom for a primitive; for a mesh one convex mesh
    geom per collision part (mass split by volume) plus, unless the parts are the surface, a
    visual-only mesh geom. A mesh object must carry its ``geometry``."""
    body = spec.worldbody.add_body()
    body.name = body_name(obj.name)
    T = obj.T_world_object
    body.pos = T[:3, 3]
    body.quat = matrix_to_quat_wxyz(T[:3, :3])
    body.add_freejoint().name = f"{body.name}/free"
    if obj.shape == "mesh":
        _add_mesh_geoms(spec, body, obj)
        return body
    g = body.add_geom()
    g.name = f"{body.name}/0"
    s = obj.size
    if obj.shape == "box":
        g.type, g.size = mujoco.mjtGeom.mjGEOM_BOX, np.array([s[0] / 2, s[1] / 2, s[2] / 2])
    elif obj.shape == "cylinder":
        g.type, g.size = mujoco.mjtGeom.mjGEOM_CYLINDER, np.array([s[0], s[1] / 2, 0.0])
    elif obj.shape == "capsule":
        g.type, g.size = mujoco.mjtGeom.mjGEOM_CAPSULE, np.array([s[0], s[1] / 2, 0.0])
    elif obj.shape == "sphere":
        g.type, g.size = mujoco.mjtGeom.mjGEOM_SPHERE, np.array([s[0], 0.0, 0.0])
    else:
        raise ValueError(f"unknown object shape {obj.shape!r} (valid: {', '.join(SHAPES)})")
    _set_contact(g, obj)
    if obj.mass is not None:
        g.mass = obj.mass
    else:
        g.density = DEFAULT_DENSITY
    return body


#: Torsional [m] and rolling [m] friction of objects: without rolling resistance a can or a pen on
#: the perfectly flat simulated table rolls on for seconds after it is nudged.
TORSIONAL_FRICTION = 0.005
ROLLING_FRICTION = 0.001


def _set_contact(g: mujoco.MjsGeom, obj: SceneObject) -> None:
    g.friction = np.array([obj.friction, TORSIONAL_FRICTION, ROLLING_FRICTION])
    g.rgba = np.asarray(obj.rgba)
    g.condim = 6
    g.solref = np.array(CONTACT_SOLREF)
    g.solimp = np.array(CONTACT_SOLIMP)
    g.solmix = CONTACT_SOLMIX
    g.group = VISIBLE_GROUP


def _add_mesh_asset(spec: mujoco.MjSpec, name: str, mesh, inertia) -> None:
    m = spec.add_mesh()
    m.name = name
    m.uservert = np.asarray(mesh.vertices, dtype=float).ravel().tolist()
    m.userface = np.asarray(mesh.faces, dtype=int).ravel().tolist()
    m.inertia = inertia


def _add_mesh_geoms(spec: mujoco.MjSpec, body: mujoco.MjsBody, obj: SceneObject) -> None:
    geo = obj.geometry
    if geo is None:
        raise ValueError(f"mesh object {obj.name!r} has no geometry (load it with robot.scene or robot.meshes)")
    volumes = geo.part_volumes
    for k, part in enumerate(geo.parts):
        name = f"{body.name}/{k}"
        _add_mesh_asset(spec, name, part, mujoco.mjtMeshInertia.mjMESH_INERTIA_CONVEX)
        g = body.add_geom()
        g.name = name
        g.type = mujoco.mjtGeom.mjGEOM_MESH
        g.meshname = name
        _set_contact(g, obj)
        if not geo.parts_are_surface:
            g.group = HIDDEN_COLLISION_GROUP
        if obj.mass is not None:
            g.mass = float(obj.mass * volumes[k] / volumes.sum())
        else:
            g.density = DEFAULT_DENSITY
    if not geo.parts_are_surface:
        name = f"{body.name}/visual"
        # A file's surface need not be closed: its (unused) inertia is that of a shell.
        _add_mesh_asset(spec, name, geo.visual, mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL)
        g = body.add_geom()
        g.name = name
        g.type = mujoco.mjtGeom.mjGEOM_MESH
        g.meshname = name
        g.contype = g.conaffinity = 0
        g.mass = 0.0
        g.density = 0.0
        g.rgba = np.asarray(obj.rgba)
        g.group = VISIBLE_GROUP


def body_hull_points(model: mujoco.MjModel, body: str, circle: int = 16) -> np.ndarray:
    """Points ``p_body`` (N x 3) [m] in the frame of ``body`` whose convex hull is the extent of its
    geoms: mesh vertices, box corners, polygons of ``circle`` points circumscribing the end circles of
    cylinders and capsules (a sphere's equator) and the poles of capsule and sphere caps. What scoring
    needs of an object's extent, e.g. its footprint on the table."""
    bid = model.body(body).id
    ring = np.linspace(0.0, 2 * np.pi, circle, endpoint=False)
    grow = 1.0 / np.cos(np.pi / circle)  # circumscribed polygon
    unit = np.stack([np.cos(ring), np.sin(ring)], axis=1) * grow
    out = []
    for g in np.flatnonzero(model.geom_bodyid == bid):
        kind, s = mujoco.mjtGeom(int(model.geom_type[g])), model.geom_size[g]
        if kind == mujoco.mjtGeom.mjGEOM_MESH:
            k = model.geom_dataid[g]
            p = np.asarray(model.mesh_vert[model.mesh_vertadr[k]:model.mesh_vertadr[k] + model.mesh_vertnum[k]], float)
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            p = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float) * s
        elif kind in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_SPHERE):
            # Circles of radius r at the ends of the axis (one at the centre of a sphere), plus the
            # poles of a capsule's or sphere's caps: their hull holds the footprint of the geom but
            # for slivers of the caps' sides.
            r = s[0]
            half = 0.0 if kind == mujoco.mjtGeom.mjGEOM_SPHERE else s[1]
            p = np.concatenate([np.column_stack([unit * r, np.full(circle, z)]) for z in (-half, half)])
            if kind != mujoco.mjtGeom.mjGEOM_CYLINDER:
                p = np.concatenate([p, [[0.0, 0.0, -half - r], [0.0, 0.0, half + r]]])
        else:
            raise ValueError(f"body {body}: geom type {kind} has no hull points")
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, model.geom_quat[g])
        out.append(p @ R.reshape(3, 3).T + model.geom_pos[g])
    if not out:
        raise ValueError(f"body {body} has no geoms")
    return np.concatenate(out)
