"""Synthetic scenes for the proposal tests: trimesh objects on the table, seen by a ray-cast overhead
camera like the depth sensor (same height and field of view), or sampled over their whole surface."""

from __future__ import annotations

import numpy as np
import trimesh

from perception.observation import Observation
from perception.synthetic_view import overhead_observation

from executive.config import load_config

_WORLD = load_config().world
CAMERA = tuple(_WORLD.camera.position)  # [m] the shipped overhead sensor
TABLE = (_WORLD.table.x_range, _WORLD.table.y_range)  # [m] x and y ranges of the shipped table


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


def ring(r_in=0.008, r_out=0.02, height=0.008, xy=(0.4, 0.0)) -> trimesh.Trimesh:
    """A ring (washer) lying flat on the table at ``xy``."""
    m = trimesh.creation.annulus(r_min=r_in, r_max=r_out, height=height, sections=48)
    m.apply_translation([xy[0], xy[1], height / 2])
    return m


def overhead(meshes, n_points=16384, rng=None, noise=0.0) -> Observation:
    """The shipped overhead sensor's view of ``meshes`` on the table (ray cast), as an Observation."""
    cam = _WORLD.camera
    return overhead_observation(meshes, CAMERA, cam.fovy_deg, cam.resolution, TABLE[0], TABLE[1], n_points, rng, noise)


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
