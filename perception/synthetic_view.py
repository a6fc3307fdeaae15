"""Overhead observations of trimesh objects on the table by ray casting, without the simulator.

The camera is the configured overhead depth sensor (``world.camera``: position, vertical field of
view, looking straight down with image x along world -y), rendered at ``image_scale`` of its native
resolution; the cloud is a random subset of the valid pixels (as the sensor's). Used by the proposal tests and benchmarks, and to check labels on meshes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from perception.observation import Observation
from perception.raycast import intrinsics, look_down_camera, render_view


def overhead_observation(
    meshes: Sequence,
    camera_position: Sequence[float],
    fovy_deg: float,
    resolution: tuple[int, int],
    table_x: tuple[float, float],
    table_y: tuple[float, float],
    n_points: int = 16384,
    rng: np.random.Generator | None = None,
    noise: float = 0.0,
    image_scale: float = 1.0,
) -> Observation:
    """An :class:`Observation` of ``meshes`` (trimesh, world frame) on the table ``z = 0``.

    Args:
        camera_position: optical centre in world [m]; fovy_deg: vertical field of view;
        resolution: the sensor's native (width, height) [px], rendered at ``image_scale`` of it.
        table_x, table_y: the table rectangle [m].
        noise: Gaussian noise [m] along each pixel's ray (0: ideal depth).

    The observation carries the oracle ids (``point_seg``: 1 table, 2.. meshes in order), the depth
    image, ``K``, ``T_world_camera`` and the organized XYZ image (with the same noise).
    """
    rng = rng if rng is not None else np.random.default_rng(0)
    cam = np.asarray(camera_position, dtype=float)
    T = look_down_camera(cam)
    W0, H0 = resolution
    w, h = max(int(W0 * image_scale), 8), max(int(H0 * image_scale), 8)
    K = intrinsics(w, h, fovy_deg)
    view = render_view([m.triangles for m in meshes], K, T, w, h, (tuple(table_x), tuple(table_y)))
    xyz = view.xyz_world.astype(float)
    if noise > 0:
        ray = xyz - cam
        ray /= np.linalg.norm(ray, axis=-1, keepdims=True)
        xyz = xyz + ray * rng.normal(0.0, noise, size=xyz.shape[:2] + (1,))
    rows, cols = np.nonzero(view.valid)
    pick = np.sort(rng.choice(len(rows), size=min(n_points, len(rows)), replace=False))
    rows, cols = rows[pick], cols[pick]
    depth = np.where(view.valid, ((xyz - cam) @ T[:3, 2]), 0.0).astype(np.float32)
    return Observation(points=xyz[rows, cols], viewpoint=cam, point_seg=view.seg[rows, cols].astype(np.int64), depth=depth,
                       K=K, T_world_camera=T, xyz_image=xyz, cloud_pixel=np.column_stack([rows, cols]))
