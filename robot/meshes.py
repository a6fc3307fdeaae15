"""Mesh geometry of objects: a visual surface and the convex parts MuJoCo collides with.

MuJoCo collides a mesh geom as its convex hull, so a concave object needs several convex parts. A
:class:`MeshGeometry` holds both, in the object's own frame [m]:

- objects of the library (``robot.library``) are built from convex parts (boxes, frustums of a
  revolution, prisms of an extrusion, wire segments), so the parts *are* the surface
  (``parts_are_surface``) and are what the camera sees;
- a mesh file from a scene (OBJ or STL) is the visual surface; its collision parts come from an
  approximate convex decomposition (CoACD, cached on disk by content), from its convex hull, or,
  for an OBJ whose ``o`` objects are already convex, from those objects (``collision: parts``).

:func:`write_parts_obj` writes one OBJ with an ``o part_<k>`` object per part, which
:func:`load_mesh_file` reads back exactly with ``collision="parts"``.
"""

from __future__ import annotations

import hashlib
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import trimesh

CollisionMode = Literal["coacd", "hull", "parts"]
COLLISION_MODES: tuple[str, ...] = ("coacd", "hull", "parts")
MESH_SUFFIXES: tuple[str, ...] = (".obj", ".stl")
#: Parts smaller than this [m^3] are dropped from a decomposition (MuJoCo rejects degenerate hulls).
MIN_PART_VOLUME = 1e-9


class MeshError(ValueError):
    """A mesh file cannot be used; the message is one short line (the reason, without the path)."""


@dataclass(frozen=True)
class MeshGeometry:
    """An object's shape in its own frame [m].

    ``visual``: the surface drawn and seen by the camera when ``parts_are_surface`` is false;
    ``parts``: convex, watertight meshes MuJoCo collides with (and draws when ``parts_are_surface``).
    """

    visual: trimesh.Trimesh
    parts: tuple[trimesh.Trimesh, ...]
    parts_are_surface: bool

    @classmethod
    def from_parts(cls, parts: list[trimesh.Trimesh] | tuple[trimesh.Trimesh, ...]) -> "MeshGeometry":
        """A shape that is exactly the union of convex ``parts``."""
        parts = tuple(parts)
        if not parts:
            raise MeshError("no parts")
        return cls(visual=trimesh.util.concatenate(list(parts)), parts=parts, parts_are_surface=True)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) axis-aligned bounds [m] in the object frame (of the parts and the visual)."""
        b = np.array([p.bounds for p in self.parts] + [self.visual.bounds])
        return np.array([b[:, 0].min(axis=0), b[:, 1].max(axis=0)])

    @property
    def extents(self) -> np.ndarray:
        """(3,) extents [m] of :attr:`bounds`."""
        b = self.bounds
        return b[1] - b[0]

    @property
    def part_volumes(self) -> np.ndarray:
        """(n,) volume [m^3] of each convex part."""
        return np.array([abs(float(p.volume)) for p in self.parts])

    def transformed(self, T: np.ndarray) -> "MeshGeometry":
        """The same shape with every vertex mapped by the 4x4 ``T`` (e.g. re-centring)."""
        parts = tuple(p.copy().apply_transform(T) for p in self.parts)
        return MeshGeometry(self.visual.copy().apply_transform(T), parts, self.parts_are_surface)


# ------------------------------------------------------------------------------------------------
# Reading
# ------------------------------------------------------------------------------------------------
def _read(path: Path, split_objects: bool) -> list[trimesh.Trimesh]:
    if not path.is_file():
        raise MeshError("file not found")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise MeshError(f"unsupported mesh type {path.suffix!r} (valid: {', '.join(MESH_SUFFIXES)})")
    try:
        loaded = trimesh.load(path, force="scene", process=False, split_objects=split_objects, group_material=False)
    except Exception as e:  # trimesh raises many kinds of parse errors
        raise MeshError(f"cannot read mesh ({type(e).__name__})") from None
    items = sorted(loaded.geometry.items(), key=lambda kv: _natural_key(kv[0]))
    meshes = [g for _, g in items if isinstance(g, trimesh.Trimesh) and len(g.faces) > 0]
    if not meshes:
        raise MeshError("no triangles in the file")
    return meshes


def _natural_key(name: str) -> list:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def _convex_part(mesh: trimesh.Trimesh) -> trimesh.Trimesh | None:
    try:
        hull = mesh.convex_hull
    except Exception:  # qhull fails on flat or degenerate point sets
        return None
    return hull if abs(hull.volume) >= MIN_PART_VOLUME else None


def load_mesh_file(
    path: str | Path,
    scale: float = 1.0,
    collision: CollisionMode = "coacd",
    coacd_threshold: float = 0.05,
    cache_dir: Path | None = None,
) -> MeshGeometry:
    """The geometry of an OBJ/STL file, vertices multiplied by ``scale`` (file units -> m).

    ``collision``: ``coacd`` (approximate convex decomposition, cached under ``cache_dir``, default
    :func:`default_cache_dir`), ``hull`` (one convex hull) or ``parts`` (each ``o`` object of the OBJ
    is one convex part, and the parts are the surface). Raises :class:`MeshError`.
    """
    path = Path(path)
    if collision not in COLLISION_MODES:
        raise MeshError(f"unknown collision mode {collision!r} (valid: {', '.join(COLLISION_MODES)})")
    meshes = _read(path, split_objects=(collision == "parts"))
    S = np.diag([scale, scale, scale, 1.0])
    meshes = [m.copy().apply_transform(S) for m in meshes]
    if collision == "parts":
        parts = [_convex_part(m) for m in meshes]
        if any(p is None for p in parts):
            raise MeshError("a part has no volume (collision: parts needs solid convex objects)")
        return MeshGeometry.from_parts(parts)
    visual = trimesh.util.concatenate(meshes) if len(meshes) > 1 else meshes[0]
    if collision == "hull":
        hull = _convex_part(visual)
        if hull is None:
            raise MeshError("the mesh has no volume")
        return MeshGeometry(visual, (hull,), parts_are_surface=False)
    parts = convex_decomposition(visual, coacd_threshold, cache_dir)
    return MeshGeometry(visual, parts, parts_are_surface=False)


# ------------------------------------------------------------------------------------------------
# Convex decomposition (CoACD), cached by content
# ------------------------------------------------------------------------------------------------
def default_cache_dir() -> Path:
    """``$PGS_CACHE_DIR`` or ``~/.cache/pgs``, subfolder ``coacd``."""
    root = os.environ.get("PGS_CACHE_DIR") or os.path.join(os.path.expanduser("~"), ".cache", "pgs")
    return Path(root) / "coacd"


def convex_decomposition(mesh: trimesh.Trimesh, threshold: float = 0.05,
                         cache_dir: Path | None = None) -> tuple[trimesh.Trimesh, ...]:
    """Convex parts of ``mesh`` by CoACD (``threshold``: concavity tolerance [-], smaller = more parts).

    The result is deterministic (CoACD's seed is fixed) and cached as ``<sha256>.npz`` keyed by the
    vertices, faces, threshold and CoACD version, since a decomposition takes seconds.
    """
    import coacd

    cache_dir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    mesh = mesh.copy()
    mesh.merge_vertices()  # STL stores every triangle's corners apart; CoACD wants a connected surface
    v = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    f = np.ascontiguousarray(mesh.faces, dtype=np.int64)
    key = hashlib.sha256(v.tobytes() + f.tobytes() + f"{threshold:.6g}|{coacd.__version__ if hasattr(coacd, '__version__') else ''}".encode()).hexdigest()
    cached = cache_dir / f"{key}.npz"
    if cached.is_file():
        try:
            with np.load(cached) as z:
                n = int(z["n"])
                return tuple(trimesh.Trimesh(z[f"v{k}"], z[f"f{k}"], process=False) for k in range(n))
        except Exception:
            pass  # a damaged cache entry is recomputed below
    coacd.set_log_level("error")
    raw = coacd.run_coacd(coacd.Mesh(v, f), threshold=threshold, seed=0)
    parts = [p for p in (_convex_part(trimesh.Trimesh(pv, pf, process=False)) for pv, pf in raw) if p is not None]
    if not parts:
        hull = _convex_part(mesh)
        if hull is None:
            raise MeshError("the mesh has no volume")
        parts = [hull]
    try:
        cache_dir.mkdir(parents=True, exist_ok=True)
        arrays = {"n": np.array(len(parts))}
        for k, p in enumerate(parts):
            arrays[f"v{k}"], arrays[f"f{k}"] = np.asarray(p.vertices), np.asarray(p.faces)
        tmp = cached.with_suffix(f".{os.getpid()}.tmp.npz")
        np.savez(tmp, **arrays)
        os.replace(tmp, cached)
    except OSError:
        pass  # caching is an optimisation; a read-only home still works
    return tuple(parts)


# ------------------------------------------------------------------------------------------------
# Writing
# ------------------------------------------------------------------------------------------------
def write_obj(meshes: list[trimesh.Trimesh] | tuple[trimesh.Trimesh, ...], path: str | Path,
              names: list[str] | None = None) -> Path:
    """Write ``meshes`` to one OBJ file, each as an object ``o <name>`` (default ``part_<k>``).

    Vertices are written with 9 significant digits (sub-nanometre at table scale), faces 1-based.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    names = names or [f"part_{k}" for k in range(len(meshes))]
    lines = ["# PGS object mesh: one convex part per object (o)", ]
    base = 1
    for name, m in zip(names, meshes):
        lines.append(f"o {name}")
        lines.extend(f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in np.asarray(m.vertices))
        lines.extend(f"f {a + base} {b + base} {c + base}" for a, b, c in np.asarray(m.faces))
        base += len(m.vertices)
    path.write_text("\n".join(lines) + "\n")
    return path


def write_parts_obj(geometry: MeshGeometry, path: str | Path) -> Path:
    """Write the convex parts of ``geometry`` so ``load_mesh_file(path, collision="parts")`` gives them back."""
    return write_obj(list(geometry.parts), path)
