"""Synthetic scenes for the proposal tests: trimesh objects on the table, seen by a ray-cast overhead
camera like the depth sensor (same height and field of view), or sampled over their whole surface."""

from __future__ import annotations

import numpy as np
import trimesh

from perception.raycast import intrinsics, look_down_camera, render_view
from perception.observation import Observation

CAMERA = (0.60, 0.0, 1.30)  # [m] the shipped overhead sensor position
TABLE = ((0.15, 0.57), (-0.68, 0.68))  # [m] x and y ranges of the shipped table


def box(size, xy=(0.4, 0.0), yaw=0.0, z=0.0) -> trimesh.Trimesh:
    """A box of full extents ``size`` [m] standing on the table (bottom at z) at ``xy``, turned by ``yaw``."""
    m = trimesh.creation.box(extents=size)
    T = trimesh.transformations.rotation_matrix(yaw, [0, 0, 1])
    T[:3, 3] = [xy[0], xy[1], z + size[2] / 2]
    m.apply_transform(T)
    return m


def pen(radius=0.005, length=0.14, xy=(0.4, 0.0), yaw=0.0) -> trimesh.Trimesh:
    """A cylinder lying on the table along its ``yaw`` direction."""
    m = trimesh.creation.cylinder(radius=radius, height=length, sections=32)
    T = trimesh.transformations.rotation_matrix(yaw, [0, 0, 1]) @ trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0])
    T[:3, 3] = [xy[0], xy[1], radius]
    m.apply_transform(T)
    return m


def overhead_observation(meshes, n_points=16384, pixel_size=None, rng=None, noise=0.0) -> Observation:
    """The overhead view of ``meshes`` on the table as an :class:`Observation` with oracle ids.

    The image is sized so the table yields a little more than ``n_points`` valid pixels, which are then
    subsampled to ``n_points`` (as the sensor's cloud). ``noise`` [m]: Gaussian noise along the rays.
    """
    rng = rng or np.random.default_rng(0)
    K_full = intrinsics(1032, 772, 45.0)
    T = look_down_camera(CAMERA)
    # Table area in pixels at full resolution -> scale to about 1.3 n_points valid pixels.
    area_m2 = (TABLE[0][1] - TABLE[0][0]) * (TABLE[1][1] - TABLE[1][0])
    px_m = K_full[0, 0] / CAMERA[2]
    scale = np.sqrt(1.3 * n_points / (area_m2 * px_m**2)) if pixel_size is None else pixel_size
    w, h = int(1032 * scale), int(772 * scale)
    K = intrinsics(w, h, 45.0)
    view = render_view([m.triangles for m in meshes], K, T, w, h, TABLE)
    rows, cols = np.nonzero(view.valid)
    pick = rng.choice(len(rows), size=min(n_points, len(rows)), replace=False)
    rows, cols = rows[pick], cols[pick]
    pts = view.xyz_world[rows, cols].astype(float)
    if noise > 0:
        ray = pts - np.asarray(CAMERA)
        ray /= np.linalg.norm(ray, axis=1, keepdims=True)
        pts = pts + ray * rng.normal(0.0, noise, size=(len(pts), 1))
        full = view.xyz_world.astype(float)
        ray_img = full - np.asarray(CAMERA)
        ray_img /= np.linalg.norm(ray_img, axis=-1, keepdims=True)
        full = full + ray_img * rng.normal(0.0, noise, size=full.shape[:2] + (1,))
        full[rows, cols] = pts
        view = type(view)(view.depth, full, view.seg, view.K, view.T_world_camera)
    return Observation(points=pts, viewpoint=np.asarray(CAMERA), point_seg=view.seg[rows, cols], depth=view.depth,
                       K=K, T_world_camera=T, xyz_image=view.xyz_world.astype(float), cloud_pixel=np.column_stack([rows, cols]))


def surface_observation(meshes, spacing=0.002, rng=None, table=True) -> Observation:
    """Points over the whole surface of each mesh (bottom faces on the table left out), with their exact
    face normals, plus a table grid."""
    rng = rng or np.random.default_rng(0)
    parts, seg, normals = [], [], []
    for k, m in enumerate(meshes):
        n = max(int(m.area / spacing**2), 50)
        pts, face = trimesh.sample.sample_surface(m, n, seed=int(rng.integers(1 << 30)))
        keep = ~((m.face_normals[face][:, 2] < -0.99) & (pts[:, 2] < 1e-4))
        parts.append(pts[keep])
        normals.append(m.face_normals[face][keep])
        seg.append(np.full(keep.sum(), k + 2))
    if table:
        xs = np.arange(TABLE[0][0], TABLE[0][1], 3 * spacing)
        ys = np.arange(-0.2, 0.2, 3 * spacing)
        g = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
        covered = np.zeros(len(g), dtype=bool)
        for m in meshes:
            lo, hi = m.bounds[0][:2], m.bounds[1][:2]
            covered |= np.all((g >= lo) & (g <= hi), axis=1) & (m.bounds[0][2] < 1e-4)
        g = g[~covered]
        parts.append(np.column_stack([g, np.zeros(len(g))]))
        normals.append(np.tile([0.0, 0.0, 1.0], (len(g), 1)))
        seg.append(np.ones(len(g), dtype=int))
    return Observation(points=np.vstack(parts), viewpoint=np.asarray(CAMERA), normals=np.vstack(normals),
                       point_seg=np.concatenate(seg))
