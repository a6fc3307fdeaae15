"""Objects on the table: what a scene file describes, and how an object enters the MuJoCo world.

A :class:`SceneObject` is one entry of a scene file (INTERFACES.md). :func:`add_object` adds it to a
``MjSpec`` as a free body named ``object_<name>`` (see :func:`body_name`) whose geoms are
``object_<name>/<k>``; the world keeps a :class:`ObjectRecord` per object so backends and scoring can
find it (and know whether it is porous) without reading the scene file again.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import mujoco
import numpy as np

from robot.transforms import matrix_to_quat_wxyz

Shape = Literal["box", "cylinder", "sphere", "capsule", "mesh"]
SHAPES: tuple[str, ...] = ("box", "cylinder", "sphere", "capsule", "mesh")
#: Default density [kg/m^3] when a scene entry gives no mass (a light plastic/cardboard mix).
DEFAULT_DENSITY = 400.0


def body_name(object_name: str) -> str:
    return f"object_{object_name}"


@dataclass(frozen=True)
class SceneObject:
    """One object: shape, size [m] (box: full extents; cylinder/capsule: [radius, length]; sphere:
    [radius]; mesh: unused), mass [kg] (None: from density), friction [-], porous (no suction seal
    can form), pose ``T_world_object`` (4x4) and, for meshes, the file and scale."""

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


@dataclass(frozen=True)
class ObjectRecord:
    """What the world knows of an object it holds."""

    name: str
    body: str  # MuJoCo body name
    porous: bool
    family: str
    mass: float  # [kg] as compiled


def add_object(spec: mujoco.MjSpec, obj: SceneObject) -> mujoco.MjsBody:
    """Add ``obj`` as a free body at its pose (primitive shapes; meshes are added by the scene module)."""
    body = spec.worldbody.add_body()
    body.name = body_name(obj.name)
    T = obj.T_world_object
    body.pos = T[:3, 3]
    body.quat = matrix_to_quat_wxyz(T[:3, :3])
    body.add_freejoint().name = f"{body.name}/free"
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
        raise ValueError(f"add_object handles primitives; {obj.shape!r} objects are added by robot.scene")
    g.friction = np.array([obj.friction, 0.005, 0.0001])
    g.rgba = np.asarray(obj.rgba)
    g.condim = 4
    if obj.mass is not None:
        g.mass = obj.mass
    else:
        g.density = DEFAULT_DENSITY
    return body
