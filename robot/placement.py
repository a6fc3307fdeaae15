"""Where the objects of a random scene are dropped from: over the whole table, inside the arms' reach,
against and on top of each other, never interpenetrating before the drop.

Each object gets a random yaw, its resting orientation (plus a small tilt) and a centre sampled
uniformly over the table (or, with ``cluster_probability``, against an object already placed), kept
only where it lies ``edge_margin`` inside the table and its whole footprint within ``reach_radius`` of a
shoulder (an object reaching farther out cannot be pushed inward: the push starts behind it). Its
drop height puts the bottom of its bounding box ``drop_clearance`` above the highest footprint it
overlaps (footprints are the convex hulls of the bounding boxes seen from above), so overlapping
objects start stacked and fall onto each other.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from executive.config import SceneConfig, TableConfig
from robot.objects import SceneObject
from robot.transforms import make_T, rot_z, rpy_to_matrix


def local_bounds(obj: SceneObject) -> np.ndarray:
    """(2, 3) axis-aligned bounds [m] of ``obj`` in its own frame."""
    s = obj.size
    if obj.shape == "mesh":
        if obj.geometry is None:
            raise ValueError(f"mesh object {obj.name!r} has no geometry")
        return obj.geometry.bounds
    if obj.shape == "box":
        h = np.array(s[:3]) / 2
    elif obj.shape == "cylinder":
        h = np.array([s[0], s[0], s[1] / 2])
    elif obj.shape == "capsule":
        h = np.array([s[0], s[0], s[1] / 2 + s[0]])
    else:
        h = np.array([s[0]] * 3)
    return np.array([-h, h])


def box_corners(bounds: np.ndarray) -> np.ndarray:
    """(8, 3) corners of axis-aligned ``bounds``."""
    lo, hi = bounds
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def _hull_2d(points: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise) of 2-D points (monotone chain)."""
    pts = np.unique(np.round(points, 9), axis=0)
    if len(pts) <= 2:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def polygons_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two convex polygons (k x 2, ordered) overlap (separating-axis test)."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        for e in edges:
            n = np.array([-e[1], e[0]])
            pa, pb = a @ n, b @ n
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


@dataclass(frozen=True)
class Footprint:
    """An object placed for the drop: its top-view hull (world xy [m]) and the height of its top [m]."""

    polygon: np.ndarray
    top_z: float
    center_xy: np.ndarray
    radius: float  # [m] of the footprint about the centre


def in_reach(xy: np.ndarray, scene_cfg: SceneConfig, radius: float = 0.0) -> bool:
    """Whether a disc of ``radius`` [m] about world point ``xy`` lies within ``reach_radius`` of either shoulder."""
    r = scene_cfg.reach_radius - radius
    return bool(min(np.linalg.norm(np.asarray(xy) - np.asarray(s)) for s in (scene_cfg.shoulder_left_xy, scene_cfg.shoulder_right_xy)) <= r)


def inside_table(xy: np.ndarray, table: TableConfig, margin: float) -> bool:
    (x0, x1), (y0, y1) = table.x_range, table.y_range
    return bool(x0 + margin <= xy[0] <= x1 - margin and y0 + margin <= xy[1] <= y1 - margin)


def sample_free_xy(rng: np.random.Generator, table: TableConfig, scene_cfg: SceneConfig, radius: float = 0.0,
                   tries: int = 10000) -> np.ndarray:
    """A centre uniformly over the table (``edge_margin`` inside) whose disc of ``radius`` [m] lies within reach."""
    (x0, x1), (y0, y1) = table.x_range, table.y_range
    m = scene_cfg.edge_margin
    for _ in range(tries):
        xy = np.array([rng.uniform(x0 + m, x1 - m), rng.uniform(y0 + m, y1 - m)])
        if in_reach(xy, scene_cfg, radius):
            return xy
    raise ValueError(f"no object of footprint radius {radius:.3f} m fits on the table within scene.reach_radius "
                     f"({scene_cfg.reach_radius} m) of a shoulder; enlarge it or move the table")


def drop_pose(obj: SceneObject, R_rest: np.ndarray, rng: np.random.Generator, table: TableConfig,
              scene_cfg: SceneConfig, placed: list[Footprint]) -> tuple[np.ndarray, Footprint]:
    """``T_world_object`` to drop ``obj`` from, and its footprint (appended by the caller)."""
    tilt = rpy_to_matrix([rng.uniform(-1, 1) * scene_cfg.max_tilt, rng.uniform(-1, 1) * scene_cfg.max_tilt, 0.0])
    R = rot_z(rng.uniform(-np.pi, np.pi)) @ tilt @ R_rest
    corners = box_corners(local_bounds(obj)) @ R.T  # relative to the object origin, world axes
    poly_rel = _hull_2d(corners[:, :2])
    radius = float(np.max(np.linalg.norm(corners[:, :2], axis=1)))
    xy = None
    if placed and rng.random() < scene_cfg.cluster_probability:
        for _ in range(50):
            other = placed[int(rng.integers(len(placed)))]
            ang = rng.uniform(-np.pi, np.pi)
            d = (radius + other.radius) * rng.uniform(0.35, 1.0)
            cand = other.center_xy + d * np.array([np.cos(ang), np.sin(ang)])
            if inside_table(cand, table, scene_cfg.edge_margin) and in_reach(cand, scene_cfg, radius):
                xy = cand
                break
    if xy is None:
        xy = sample_free_xy(rng, table, scene_cfg, radius)
    poly = poly_rel + xy
    base = max([f.top_z for f in placed if polygons_overlap(poly, f.polygon)], default=0.0)
    z = base + scene_cfg.drop_clearance - corners[:, 2].min()
    T = make_T(R, [xy[0], xy[1], z])
    return T, Footprint(poly, float(z + corners[:, 2].max()), xy, radius)


def place_objects(objects: list[tuple[SceneObject, np.ndarray]], rng: np.random.Generator, table: TableConfig,
                  scene_cfg: SceneConfig) -> list[SceneObject]:
    """Drop poses for ``(object, R_rest)`` pairs, in order (later objects fall onto earlier ones)."""
    placed: list[Footprint] = []
    out = []
    for obj, R_rest in objects:
        T, fp = drop_pose(obj, R_rest, rng, table, scene_cfg, placed)
        placed.append(fp)
        out.append(replace(obj, T_world_object=T))
    return out
