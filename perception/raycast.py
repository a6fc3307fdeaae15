"""Ray casting against triangle meshes in numpy (Moller-Trumbore), and pinhole views of mesh scenes.

Used where the simulator is not: the opposite contact of a grasp on an object mesh (training labels),
and synthetic depth views of trimesh scenes (tests, benchmarks; the same image conventions as the
depth sensor: OpenCV camera frame, z along the optical axis, ``depth`` = camera z).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Ray-triangle pairs per batch (memory bound: ~10 arrays of this many float64 triples).
_PAIRS_PER_BATCH = 400_000


def first_hits(origins: np.ndarray, directions: np.ndarray, triangles: np.ndarray, t_min: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Distance along each ray to its first triangle hit, and that triangle's index.

    Args:
        origins, directions: rays (R, 3) (directions need not be unit; ``t`` is in their units).
        triangles: (F, 3, 3) vertices.
        t_min: hits closer than this are ignored (leaving a surface the ray starts on).

    Returns ``(t (R,), face (R,))`` with ``t = inf`` and ``face = -1`` where a ray hits nothing.
    """
    o = np.asarray(origins, dtype=float)
    d = np.asarray(directions, dtype=float)
    tri = np.asarray(triangles, dtype=float)
    n_rays, n_faces = len(o), len(tri)
    best_t = np.full(n_rays, np.inf)
    best_f = np.full(n_rays, -1, dtype=np.int64)
    if n_rays == 0 or n_faces == 0:
        return best_t, best_f
    v0 = tri[:, 0]
    e1 = tri[:, 1] - v0
    e2 = tri[:, 2] - v0
    step = max(1, _PAIRS_PER_BATCH // n_faces)
    for a in range(0, n_rays, step):
        oo, dd = o[a:a + step, None, :], d[a:a + step, None, :]
        p = np.cross(dd, e2[None])
        det = np.einsum("rfk,fk->rf", p, e1)
        ok = np.abs(det) > 1e-15
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = oo - v0[None]
        u = np.einsum("rfk,rfk->rf", s, p) * inv
        q = np.cross(s, e1[None])
        v = np.einsum("rfk,rfk->rf", dd, q) * inv
        t = np.einsum("fk,rfk->rf", e2, q) * inv
        hit = ok & (u >= 0.0) & (v >= 0.0) & (u + v <= 1.0) & (t > t_min)
        t = np.where(hit, t, np.inf)
        f = np.argmin(t, axis=1)
        tf = t[np.arange(len(f)), f]
        better = tf < best_t[a:a + step]
        best_t[a:a + step][better] = tf[better]
        best_f[a:a + step][better] = f[better]
    return best_t, best_f


@dataclass(frozen=True)
class PinholeView:
    """A rendered view: ``depth`` (H, W) [m] camera z (0 = no hit), ``xyz_world`` (H, W, 3) (NaN = no
    hit), ``seg`` (H, W) int32 (0 background, 1 table, 2.. meshes in order), ``K`` (3, 3),
    ``T_world_camera`` (4, 4) (OpenCV frame)."""

    depth: np.ndarray
    xyz_world: np.ndarray
    seg: np.ndarray
    K: np.ndarray
    T_world_camera: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        return self.depth > 0.0


def look_down_camera(position: Sequence[float]) -> np.ndarray:
    """``T_world_camera`` of a camera at ``position`` looking straight down, image x along world -y
    and image y (down) along world -x, as the overhead sensor (robot/world.py)."""
    R = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # columns: camera x, y, z in world
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, np.asarray(position, dtype=float)
    return T


def intrinsics(width: int, height: int, fovy_deg: float) -> np.ndarray:
    """Pinhole ``K`` with square pixels and the principal point at the image centre."""
    f = 0.5 * height / np.tan(np.radians(fovy_deg) / 2.0)
    return np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


def render_view(
    triangle_sets: Sequence[np.ndarray],
    K: np.ndarray,
    T_world_camera: np.ndarray,
    width: int,
    height: int,
    table: tuple[tuple[float, float], tuple[float, float]] | None = None,
) -> PinholeView:
    """Ray-cast a pinhole view of meshes (each (F, 3, 3) world vertices) over an optional table.

    ``table`` is ``((x0, x1), (y0, y1))`` of the rectangle z = 0 [m]. Each mesh is tested only against
    the pixels inside its projected bounding box.
    """
    K = np.asarray(K, dtype=float)
    R, c = T_world_camera[:3, :3], T_world_camera[:3, 3]
    rows, cols = np.mgrid[0:height, 0:width]
    d_cam = np.stack([(cols - K[0, 2]) / K[0, 0], (rows - K[1, 2]) / K[1, 1], np.ones_like(cols, dtype=float)], axis=-1)
    d_world = d_cam @ R.T  # (H, W, 3); t along it is the camera z
    depth = np.full((height, width), np.inf)
    seg = np.zeros((height, width), dtype=np.int32)
    if table is not None:
        (x0, x1), (y0, y1) = table
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -c[2] / d_world[..., 2]
        p = c + t[..., None] * d_world
        on = (t > 0) & (p[..., 0] >= x0) & (p[..., 0] <= x1) & (p[..., 1] >= y0) & (p[..., 1] <= y1)
        depth[on] = t[on]
        seg[on] = 1
    for k, tri in enumerate(triangle_sets):
        tri = np.asarray(tri, dtype=float)
        corners = tri.reshape(-1, 3)
        cam = (corners - c) @ R
        if np.any(cam[:, 2] <= 1e-6):
            r0, r1, c0, c1 = 0, height, 0, width
        else:
            px = cam[:, :2] / cam[:, 2:3] * K[[0, 1], [0, 1]] + K[:2, 2]
            c0, r0 = np.maximum(np.floor(px.min(axis=0)).astype(int) - 1, 0)
            c1, r1 = np.minimum(np.ceil(px.max(axis=0)).astype(int) + 2, [width, height])
        if r1 <= r0 or c1 <= c0:
            continue
        dirs = d_world[r0:r1, c0:c1].reshape(-1, 3)
        t, _ = first_hits(np.broadcast_to(c, dirs.shape), dirs, tri)
        t = t.reshape(r1 - r0, c1 - c0)
        sub_d, sub_s = depth[r0:r1, c0:c1], seg[r0:r1, c0:c1]
        closer = t < sub_d
        sub_d[closer] = t[closer]
        sub_s[closer] = k + 2
    hit = np.isfinite(depth)
    t_hit = np.where(hit, depth, 0.0)
    xyz = np.where(hit[..., None], c + t_hit[..., None] * d_world, np.nan)
    return PinholeView(np.where(hit, depth, 0.0).astype(np.float32), xyz.astype(np.float32), seg, K, np.asarray(T_world_camera, dtype=float))
