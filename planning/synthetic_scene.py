"""Box clutter on the table and the point cloud an overhead sensor would see of it.

For planning tests and benchmarks without the scene/sensor modules: :func:`box_clutter` places
non-overlapping boxes (random sizes and yaws) on the clearing area as
:class:`~robot.objects.SceneObject` s (so the same scene can be built in MuJoCo) and samples a
world-frame cloud of what a camera above the table sees: the boxes' tops, their sides, and the table.
Pick targets for them come from :func:`pick_targets`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from executive.config import PgsConfig
from robot.objects import SceneObject
from robot.transforms import make_T, rot_z

#: Gripper pick depth below a box top [m] and the lowest gripper TCP height (fingers reach 22 mm past it).
GRIP_DEPTH = 0.015
GRIP_MIN_Z = 0.03


@dataclass(frozen=True)
class Clutter:
    """Boxes on the table (``objects``), and the cloud (N x 3 world [m]) a top-down sensor sees of them."""

    objects: tuple[SceneObject, ...]
    cloud: np.ndarray = field(repr=False)


def box_clutter(cfg: PgsConfig, n: int, rng: np.random.Generator, points: int = 16384,
                size_range=((0.03, 0.045), (0.03, 0.10), (0.02, 0.07)), gap: float = 0.005) -> Clutter:
    """``n`` non-overlapping boxes (full sizes drawn from ``size_range`` per axis) on the clearing area."""
    t = cfg.world.table
    (x0, x1), (y0, y1) = t.x_range, t.y_range
    placed: list[tuple[np.ndarray, float]] = []  # (centre xy, bounding radius)
    objects = []
    tries = 0
    while len(objects) < n and tries < 200 * n:
        tries += 1
        size = np.array([rng.uniform(*r) for r in size_range])
        radius = 0.5 * float(np.hypot(size[0], size[1]))
        c = np.array([rng.uniform(x0 + radius, x1 - radius), rng.uniform(y0 + radius, y1 - radius)])
        if any(np.linalg.norm(c - pc) < radius + pr + gap for pc, pr in placed):
            continue
        yaw = rng.uniform(-np.pi, np.pi)
        placed.append((c, radius))
        T = make_T(rot_z(yaw), [c[0], c[1], size[2] / 2])
        objects.append(SceneObject(f"box_{len(objects)}", "box", tuple(float(s) for s in size), T,
                                   rgba=(0.3 + 0.7 * rng.random(), 0.3 + 0.7 * rng.random(), 0.3, 1.0)))
    return Clutter(tuple(objects), visible_cloud(cfg, objects, points, rng))


def visible_cloud(cfg: PgsConfig, objects, points: int, rng: np.random.Generator) -> np.ndarray:
    """Points on the box tops and sides (area-weighted) and on the table, ``points`` in all."""
    t = cfg.world.table
    (x0, x1), (y0, y1) = t.x_range, t.y_range
    faces = []  # (area, sampler)
    for obj in objects:
        sx, sy, sz = obj.size
        T = obj.T_world_object
        faces.append((sx * sy, T, np.array([0, 0, sz / 2]), np.array([sx, 0, 0]), np.array([0, sy, 0])))
        for sign in (-1, 1):
            faces.append((sy * sz, T, np.array([sign * sx / 2, 0, 0]), np.array([0, sy, 0]), np.array([0, 0, sz])))
            faces.append((sx * sz, T, np.array([0, sign * sy / 2, 0]), np.array([sx, 0, 0]), np.array([0, 0, sz])))
    table_area = (x1 - x0) * (y1 - y0)
    areas = np.array([f[0] for f in faces] + [table_area])
    counts = rng.multinomial(points, areas / areas.sum())
    out = []
    for (area, T, centre, u, v), k in zip(faces, counts[:-1]):
        a, b = rng.uniform(-0.5, 0.5, (2, k))
        local = centre + a[:, None] * u + b[:, None] * v
        out.append(local @ T[:3, :3].T + T[:3, 3])
    k = counts[-1]
    out.append(np.column_stack([rng.uniform(x0, x1, k), rng.uniform(y0, y1, k), np.zeros(k)]))
    return np.vstack(out).astype(np.float32)


def pick_targets(obj: SceneObject, tool_kind: str) -> np.ndarray:
    """A top-down TCP pose (4x4) for ``obj``: the suction cup on the top face's centre, or the gripper
    closing across the box's narrower side ``GRIP_DEPTH`` below its top."""
    T = obj.T_world_object
    sx, sy, sz = obj.size
    yaw_box = float(np.arctan2(T[1, 0], T[0, 0]))
    top = T[:3, 3] + T[:3, 2] * sz / 2
    if tool_kind == "suction":
        return make_T(rot_z(yaw_box) @ np.diag([1.0, -1.0, -1.0]), top)
    # rpy [pi, 0, yaw] puts the TCP y (closing direction) along the box's y at yaw = the box's yaw:
    # close across the shorter horizontal side.
    yaw = yaw_box if sy <= sx else yaw_box + np.pi / 2
    R = rot_z(yaw) @ np.diag([1.0, -1.0, -1.0])
    z = max(top[2] - GRIP_DEPTH, GRIP_MIN_Z)
    return make_T(R, [top[0], top[1], z])
