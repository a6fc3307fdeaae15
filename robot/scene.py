"""Scenes: the objects on the table, from a scene file (INTERFACES.md) or drawn at random, and the
MuJoCo world that holds them, settled.

- :func:`load_scene` reads and validates a scene YAML file; every problem raises :class:`SceneError`
  with one line naming the file, the entry and the problem. Mesh files (OBJ/STL, relative to the
  scene file) are read and given collision parts then (``robot.meshes``).
- :func:`save_scene` writes one, meshes of library objects (and copies of mesh files) into
  ``meshes/`` beside it, so it loads again anywhere.
- :func:`random_scene` draws ``n`` library objects and their drop poses (``robot.placement``).
- :func:`build_scene_world` compiles the world with the objects and, if the scene says so, settles
  them (``robot.settle``); :func:`settled_scene` reads the poses back as a scene.
- :func:`export_scene_xml` writes a standalone ``scene.xml`` with its meshes beside it (``meshes/mjcf/``).

Extensions of the scene format (optional keys, all written by :func:`save_scene`): ``family`` (the
library family), ``rgba`` (colour) and, for meshes, ``collision: coacd | hull | parts``.
"""

from __future__ import annotations

import dataclasses
import math
import re
import shutil
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import yaml

from executive.commands.common import UsageError
from executive.config import ConfigError, PgsConfig, TableConfig, load_config
from robot.library import draw_objects
from robot.meshes import COLLISION_MODES, MeshError, load_mesh_file, write_obj, write_parts_obj
from robot.objects import SHAPES, SceneObject, body_name
from robot.placement import local_bounds, place_objects
from robot.settle import SettleResult, settle
from robot.transforms import T_to_pose, pose_to_T, quat_wxyz_to_matrix
from robot.world import World

MAX_OBJECTS = 60
ENTRY_KEYS: tuple[str, ...] = ("name", "shape", "size", "mesh", "scale", "mass", "friction", "porous", "pose",
                               "family", "rgba", "collision")
TOP_KEYS: tuple[str, ...] = ("objects", "table", "settle")
TABLE_KEYS: tuple[str, ...] = ("size", "center")
POSE_KEYS: tuple[str, ...] = ("xyz", "rpy", "quat")
SIZE_COUNT = {"box": 3, "cylinder": 2, "capsule": 2, "sphere": 1}
SIZE_MEANING = {"box": "full extents [x, y, z]", "cylinder": "[radius, length]", "capsule": "[radius, length]",
                "sphere": "[radius]"}
NAME_RE = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
MAX_SIZE = 1.0  # [m] any primitive dimension
MAX_MASS = 20.0  # [kg]
FRICTION_RANGE = (0.05, 2.0)
MAX_HEIGHT = 1.0  # [m] an object centre above the table top
MJCF_MESH_DIR = "meshes/mjcf"  # beside scene.xml: one OBJ per MuJoCo mesh asset


class SceneError(UsageError, ValueError):
    """A scene file or value is malformed; the message is one line naming the entry and the problem.

    A ValueError, and a ``UsageError`` so every ``pgs`` command that loads a scene ends with
    ``pgs: error: <message>`` and exit status 2."""


@dataclass(frozen=True)
class Scene:
    """Objects in scene order (segmentation ids 2, 3, ...), the table (None: the config's) and
    whether to drop and settle them in physics before use."""

    objects: tuple[SceneObject, ...]
    table: TableConfig | None = None
    settle: bool = False

    def __post_init__(self):
        names = [o.name for o in self.objects]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise SceneError(f"duplicate object names: {', '.join(dup)}")


# ------------------------------------------------------------------------------------------------
# Reading and validating
# ------------------------------------------------------------------------------------------------
def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _numbers(v, n: int | None = None) -> bool:
    return isinstance(v, (list, tuple)) and (n is None or len(v) == n) and all(_is_number(x) for x in v)


def _table_from(data, where: str, cfg: PgsConfig) -> TableConfig:
    if not isinstance(data, Mapping):
        raise SceneError(f"{where}: table: expected a mapping of {', '.join(TABLE_KEYS)}, got {data!r}")
    for k in data:
        if k not in TABLE_KEYS:
            raise SceneError(f"{where}: table: unknown key {k!r} (valid: {', '.join(TABLE_KEYS)})")
    for k in TABLE_KEYS:
        if k not in data:
            raise SceneError(f"{where}: table: missing key {k!r}")
        if not _numbers(data[k], 2):
            raise SceneError(f"{where}: table: {k} needs 2 numbers [m], got {data[k]!r}")
    base = cfg.world.table
    try:
        return TableConfig(size=tuple(float(v) for v in data["size"]), center=tuple(float(v) for v in data["center"]),
                           thickness=base.thickness, friction=base.friction)
    except ConfigError as e:
        raise SceneError(f"{where}: table: {e}") from None


def _pose_from(pose, fail) -> np.ndarray:
    if not isinstance(pose, Mapping):
        fail(f"pose: expected {{xyz: [x, y, z], rpy: [r, p, y]}} or {{xyz, quat: [w, x, y, z]}}, got {pose!r}")
    for k in pose:
        if k not in POSE_KEYS:
            fail(f"pose: unknown key {k!r} (valid: {', '.join(POSE_KEYS)})")
    if "xyz" not in pose:
        fail("pose: missing key 'xyz'")
    if not _numbers(pose["xyz"], 3):
        fail(f"pose: xyz needs 3 numbers [m], got {pose['xyz']!r}")
    if "rpy" in pose and "quat" in pose:
        fail("pose: give rpy or quat, not both")
    if "rpy" in pose and not _numbers(pose["rpy"], 3):
        fail(f"pose: rpy needs 3 numbers [rad], got {pose['rpy']!r}")
    if "quat" in pose:
        q = pose["quat"]
        if not _numbers(q, 4) or np.linalg.norm(np.asarray(q, float)) < 1e-9:
            fail(f"pose: quat needs 4 numbers [w, x, y, z], not all zero, got {q!r}")
        pose = dict(pose, quat=list(np.asarray(q, float) / np.linalg.norm(np.asarray(q, float))))
    return pose_to_T(pose)


def _object_from(entry, i: int, where: str, base_dir: Path, table: TableConfig, cfg: PgsConfig) -> SceneObject:
    label = f"objects[{i}]"
    if isinstance(entry, Mapping) and isinstance(entry.get("name"), str):
        label += f" {entry['name']!r}"

    def fail(problem: str):
        raise SceneError(f"{where}: {label}: {problem}")

    if not isinstance(entry, Mapping):
        fail(f"expected a mapping with keys name, shape, size, pose, got {entry!r}")
    for k in entry:
        if k not in ENTRY_KEYS:
            fail(f"unknown key {k!r} (valid: {', '.join(ENTRY_KEYS)})")
    for k in ("name", "shape", "pose"):
        if k not in entry:
            fail(f"missing key {k!r}")
    name = entry["name"]
    if not isinstance(name, str) or not NAME_RE.match(name):
        fail(f"bad name {name!r}: use 1-64 letters, digits, '_' or '-'")
    shape = entry["shape"]
    if shape not in SHAPES:
        fail(f"bad shape {shape!r} (valid: {', '.join(SHAPES)})")
    if shape == "mesh":
        for k in ("size",):
            if k in entry:
                fail(f"{k} is not used by shape mesh (scale the file with scale)")
        if "mesh" not in entry:
            fail("missing key 'mesh' (an OBJ or STL file, relative to the scene file)")
    else:
        for k in ("mesh", "scale", "collision"):
            if k in entry:
                fail(f"{k} is only used by shape mesh")
        if "size" not in entry:
            fail(f"missing key 'size' ({shape}: {SIZE_MEANING[shape]} [m])")
        size = entry["size"]
        n = SIZE_COUNT[shape]
        if not _numbers(size, n) or not all(0.0 < v <= MAX_SIZE for v in size):
            fail(f"bad size {size!r}: {shape} needs {n} number{'s' if n > 1 else ''} in (0, {MAX_SIZE}] m ({SIZE_MEANING[shape]})")
    mass = entry.get("mass")
    if mass is not None and (not _is_number(mass) or not 0.0 < mass <= MAX_MASS):
        fail(f"bad mass {mass!r}: must be in (0, {MAX_MASS}] kg")
    friction = entry.get("friction", 0.8)
    if not _is_number(friction) or not FRICTION_RANGE[0] <= friction <= FRICTION_RANGE[1]:
        fail(f"bad friction {friction!r}: must be in [{FRICTION_RANGE[0]}, {FRICTION_RANGE[1]}]")
    porous = entry.get("porous", False)
    if not isinstance(porous, bool):
        fail(f"bad porous {porous!r}: must be true or false")
    family = entry.get("family", "")
    if not isinstance(family, str):
        fail(f"bad family {family!r}: must be a string")
    rgba = entry.get("rgba", SceneObject.__dataclass_fields__["rgba"].default)
    if not _numbers(rgba, 4) or not all(0.0 <= v <= 1.0 for v in rgba):
        fail(f"bad rgba {rgba!r}: needs 4 numbers in [0, 1]")
    T = _pose_from(entry["pose"], fail)
    kwargs = dict(name=name, shape=shape, T_world_object=T, mass=None if mass is None else float(mass),
                  friction=float(friction), porous=porous, family=family, rgba=tuple(float(v) for v in rgba))
    if shape != "mesh":
        return _on_table(SceneObject(size=tuple(float(v) for v in entry["size"]), **kwargs), table, fail)
    mesh = entry["mesh"]
    if not isinstance(mesh, str) or not mesh:
        fail(f"bad mesh {mesh!r}: must be a file path (OBJ or STL) relative to the scene file")
    scale = entry.get("scale", 1.0)
    if not _is_number(scale) or not 0.0 < scale <= 100.0:
        fail(f"bad scale {scale!r}: must be in (0, 100]")
    collision = entry.get("collision", "coacd")
    if collision not in COLLISION_MODES:
        fail(f"bad collision {collision!r} (valid: {', '.join(COLLISION_MODES)})")
    path = (base_dir / mesh).resolve()
    try:
        geometry = load_mesh_file(path, float(scale), collision, cfg.scene.coacd_threshold)
    except MeshError as e:
        fail(f"unreadable mesh {mesh!r}: {e}")
    ext = geometry.extents
    if np.any(ext > MAX_SIZE) or np.any(ext <= 0.0):
        fail(f"bad size: mesh {mesh!r} at scale {scale} is {ext[0]:.3f} x {ext[1]:.3f} x {ext[2]:.3f} m "
             f"(each extent must be in (0, {MAX_SIZE}] m; is the file in mm? set scale: 0.001)")
    return _on_table(SceneObject(size=tuple(round(float(e), 6) for e in ext), mesh=path, scale=float(scale),
                                 collision=collision, geometry=geometry, **kwargs), table, fail)


def _on_table(obj: SceneObject, table: TableConfig, fail) -> SceneObject:
    """``obj`` if the centre of its bounding box lies over the table and not below its top."""
    T = obj.T_world_object
    x, y, z = T[:3, :3] @ local_bounds(obj).mean(axis=0) + T[:3, 3]
    (x0, x1), (y0, y1) = table.x_range, table.y_range
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        fail(f"off the table: centre ({x:.3f}, {y:.3f}) is outside x [{x0:.3f}, {x1:.3f}], y [{y0:.3f}, {y1:.3f}] m")
    if not -0.001 <= z <= MAX_HEIGHT:
        fail(f"off the table: centre height z = {z:.3f} m is outside [0, {MAX_HEIGHT}] m above the table top")
    return obj


def scene_from_dict(data, where: str = "scene", base_dir: str | Path = ".", cfg: PgsConfig | None = None) -> Scene:
    """A validated :class:`Scene` from parsed YAML; mesh paths are relative to ``base_dir``."""
    cfg = cfg or load_config()
    if not isinstance(data, Mapping):
        raise SceneError(f"{where}: expected a mapping with keys {', '.join(TOP_KEYS)}")
    for k in data:
        if k not in TOP_KEYS:
            raise SceneError(f"{where}: unknown key {k!r} (valid: {', '.join(TOP_KEYS)})")
    if "objects" not in data:
        raise SceneError(f"{where}: missing key 'objects'")
    entries = data["objects"]
    if not isinstance(entries, list) or not 1 <= len(entries) <= MAX_OBJECTS:
        raise SceneError(f"{where}: objects must be a list of 1 to {MAX_OBJECTS} entries")
    table = _table_from(data["table"], where, cfg) if data.get("table") is not None else None
    settle_flag = data.get("settle", False)
    if not isinstance(settle_flag, bool):
        raise SceneError(f"{where}: settle must be true or false, got {settle_flag!r}")
    seen: dict[str, int] = {}
    objects = []
    for i, entry in enumerate(entries):
        if isinstance(entry, Mapping) and isinstance(entry.get("name"), str) and entry["name"] in seen:
            raise SceneError(f"{where}: objects[{i}] {entry['name']!r}: duplicate name (also objects[{seen[entry['name']]}])")
        obj = _object_from(entry, i, where, Path(base_dir), table or cfg.world.table, cfg)
        seen[obj.name] = i
        objects.append(obj)
    return Scene(tuple(objects), table, settle_flag)


def load_scene(path: str | Path, cfg: PgsConfig | None = None) -> Scene:
    """Read and validate a scene file (INTERFACES.md); raises :class:`SceneError` (one line).

    Objects without a ``table`` entry are checked against ``cfg.world.table`` (default: the shipped
    config's).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise SceneError(f"{path}: cannot read scene file ({e.strerror})") from None
    except UnicodeDecodeError:
        raise SceneError(f"{path}: not a text file") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise SceneError(f"{path}: not valid YAML{where}") from None
    return scene_from_dict(data, str(path), path.parent, cfg)


# ------------------------------------------------------------------------------------------------
# Writing
# ------------------------------------------------------------------------------------------------
def _r(v: float, digits: int = 6) -> float:
    return round(float(v), digits)


def scene_to_dict(scene: Scene, mesh_paths: Mapping[str, str] | None = None) -> dict:
    """Plain data of ``scene``; ``mesh_paths`` gives the (relative) file of each mesh object."""
    entries = []
    for o in scene.objects:
        e: dict = {"name": o.name, "shape": o.shape}
        if o.shape == "mesh":
            path = (mesh_paths or {}).get(o.name, str(o.mesh) if o.mesh is not None else None)
            if path is None:
                raise SceneError(f"object {o.name!r}: a library mesh needs a file to be written to (use save_scene)")
            e["mesh"] = path
            if o.scale != 1.0:
                e["scale"] = _r(o.scale, 9)
            e["collision"] = o.collision
        else:
            e["size"] = [_r(v) for v in o.size]
        if o.mass is not None:
            e["mass"] = _r(o.mass)
        e["friction"] = _r(o.friction, 4)
        e["porous"] = bool(o.porous)
        if o.family:
            e["family"] = o.family
        e["rgba"] = [_r(c, 3) for c in o.rgba]
        e["pose"] = T_to_pose(o.T_world_object)
        entries.append(e)
    out: dict = {"objects": entries}
    if scene.table is not None:
        out["table"] = {"size": [_r(v) for v in scene.table.size], "center": [_r(v) for v in scene.table.center]}
    out["settle"] = bool(scene.settle)
    return out


def save_scene(scene: Scene, path: str | Path) -> Path:
    """Write ``scene`` as YAML; meshes go to ``meshes/`` beside it: a library object's convex parts
    as ``meshes/<name>.obj`` (``collision: parts``), a mesh file as a copy ``meshes/<name>.<ext>``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mesh_paths = {}
    objects = []
    for o in scene.objects:
        objects.append(o)
        if o.shape != "mesh":
            continue
        if o.collision == "parts" or o.mesh is None:
            if o.geometry is None:
                raise SceneError(f"object {o.name!r}: mesh object without geometry")
            rel = f"meshes/{o.name}.obj"
            write_parts_obj(o.geometry, path.parent / rel)  # in metres: the file needs no scale
            objects[-1] = replace(o, collision="parts", scale=1.0)
        else:
            rel = f"meshes/{o.name}{o.mesh.suffix.lower()}"
            dst = path.parent / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            if Path(o.mesh).resolve() != dst.resolve():
                shutil.copyfile(o.mesh, dst)
        mesh_paths[o.name] = rel
    data = scene_to_dict(replace(scene, objects=tuple(objects)), mesh_paths)
    header = "# PGS scene (INTERFACES.md scene file): poses in world [m, rad], table top z = 0\n"
    path.write_text(header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=120))
    return path


# ------------------------------------------------------------------------------------------------
# Random scenes, worlds, settling
# ------------------------------------------------------------------------------------------------
def random_scene(n: int, rng: np.random.Generator, cfg: PgsConfig) -> Scene:
    """``n`` library objects (families weighted by ``cfg.scene.family_weights``) at drop poses over
    the table of ``cfg`` (see ``robot.placement``), to be settled (``settle=True``)."""
    if not 1 <= n <= MAX_OBJECTS:
        raise SceneError(f"object count {n} is outside [1, {MAX_OBJECTS}]")
    weights = {f.name: getattr(cfg.scene.family_weights, f.name) for f in dataclasses.fields(cfg.scene.family_weights)}
    drawn = draw_objects(n, rng, weights)
    pairs = [(lib.obj, lib.rest_rotation(rng)) for lib in drawn]
    return Scene(tuple(place_objects(pairs, rng, cfg.world.table, cfg.scene)), None, True)


def config_for_scene(cfg: PgsConfig, scene: Scene) -> PgsConfig:
    """``cfg`` with the scene's table, if it has one."""
    if scene.table is None or scene.table == cfg.world.table:
        return cfg
    return replace(cfg, world=replace(cfg.world, table=scene.table))


def compile_scene_world(cfg: PgsConfig, scene: Scene) -> World:
    """The world with ``scene``'s objects at their poses in the file (not settled)."""
    return World.build(config_for_scene(cfg, scene), scene.objects)


def settle_world(world: World, rng: np.random.Generator | None = None) -> SettleResult:
    """Drop and settle ``world``'s objects in place (``rng`` places any object that fell off the table
    again; default seed 0) and make the settled poses its initial state (``robot.settle``)."""
    cfg = world.cfg
    return settle(world, cfg.scene, cfg.world.table, rng if rng is not None else np.random.default_rng(0))


def build_scene_world(cfg: PgsConfig, scene: Scene, rng: np.random.Generator | None = None) -> World:
    """The world with ``scene``'s objects, settled first if ``scene.settle``: a World at rest whose
    ``objects`` holds an ObjectRecord per object, in scene order. (:func:`compile_scene_world` and
    :func:`settle_world` are the two steps, for callers that want the SettleResult.)"""
    world = compile_scene_world(cfg, scene)
    if scene.settle and scene.objects:
        settle_world(world, rng)
    return world


def settled_scene(world: World) -> Scene:
    """The world's objects at their current poses, as a scene that needs no settling."""
    m, d = world.model, world.data
    objects = []
    for rec in world.objects.values():
        if rec.scene_object is None:
            raise SceneError(f"object {rec.name!r} has no scene entry (build the world with robot.scene or World.build)")
        bid = m.body(rec.body).id
        T = np.eye(4)
        T[:3, :3] = quat_wxyz_to_matrix(d.xquat[bid])
        T[:3, 3] = d.xpos[bid]
        objects.append(replace(rec.scene_object, T_world_object=T))
    return Scene(tuple(objects), world.cfg.world.table, False)


def export_scene_xml(world: World, out_dir: str | Path) -> Path:
    """Write ``scene.xml``, a standalone MJCF of the whole world at its initial state, with each
    object mesh as ``meshes/mjcf/<mesh name>.obj`` beside it (``MjModel.from_xml_path`` loads it)."""
    import xml.etree.ElementTree as ET

    import trimesh

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    object_bodies = {rec.body for rec in world.objects.values()}
    files = {}
    for mesh in world.spec.meshes:
        if mesh.name.split("/")[0] not in object_bodies or len(mesh.uservert) == 0:
            continue
        stem = mesh.name.replace("/", "_")
        v = np.asarray(mesh.uservert, float).reshape(-1, 3)
        f = np.asarray(mesh.userface, int).reshape(-1, 3)
        write_obj([trimesh.Trimesh(v, f, process=False)], out / MJCF_MESH_DIR / f"{stem}.obj", names=[stem])
        files[mesh.name] = f"{MJCF_MESH_DIR}/{stem}.obj"
    root = ET.fromstring(world.spec.to_xml())
    for el in root.iter("mesh"):
        name = el.get("name")
        if name in files:
            for attr in ("vertex", "face", "normal", "texcoord"):
                el.attrib.pop(attr, None)
            el.set("file", files[name])
    ET.indent(root, space="  ")
    path = out / "scene.xml"
    path.write_text(ET.tostring(root, encoding="unicode") + "\n")
    return path


__all__ = [
    "Scene", "SceneError", "SettleResult", "body_name", "build_scene_world", "compile_scene_world", "config_for_scene",
    "export_scene_xml", "load_scene", "random_scene", "save_scene", "scene_from_dict", "scene_to_dict", "settle_world",
    "settled_scene",
]
