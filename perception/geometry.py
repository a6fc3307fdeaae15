"""Small vectorized geometry helpers shared by the proposal modules (frames, voxels, table plane)."""

from __future__ import annotations

import numpy as np

DOWN = np.array([0.0, 0.0, -1.0])


def normalize(v: np.ndarray, axis: int = -1, eps: float = 1e-12) -> np.ndarray:
    """``v`` scaled to unit length along ``axis`` (zero vectors stay zero)."""
    n = np.linalg.norm(v, axis=axis, keepdims=True)
    return v / np.maximum(n, eps)


def orthonormal_basis(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors ``e1, e2`` (each (..., 3)) with ``e1 x e2 = z`` for unit ``z`` (..., 3).

    ``e1`` is world x projected onto the plane normal to ``z`` (world y where z is nearly along x), so
    for ``z`` straight down the frame ``[e1, e2, z]`` is the top-down pick ``rpy = [pi, 0, 0]``.
    """
    z = np.asarray(z, dtype=float)
    ref = np.broadcast_to(np.array([1.0, 0.0, 0.0]), z.shape).copy()
    near_x = np.abs(z[..., 0]) > 0.9
    ref[near_x] = np.array([0.0, 1.0, 0.0])
    e1 = normalize(ref - np.sum(ref * z, axis=-1, keepdims=True) * z)
    e2 = np.cross(z, e1)
    return e1, e2


def frames_from_axes(x: np.ndarray, y: np.ndarray, z: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Homogeneous transforms (..., 4, 4) with rotation columns ``x, y, z`` and origin ``p``."""
    T = np.zeros(x.shape[:-1] + (4, 4))
    T[..., :3, 0], T[..., :3, 1], T[..., :3, 2], T[..., :3, 3] = x, y, z, p
    T[..., 3, 3] = 1.0
    return T


def voxel_downsample(
    points: np.ndarray, voxel: float, labels: np.ndarray | None = None, values: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Centroids of the points in each occupied voxel [m] (one per voxel and label when ``labels`` is given).

    Returns ``(points (M, 3), labels (M,) or None, values (M, ...) or None)``: ``values`` per point
    (e.g. normals) are averaged over each voxel. Keeping labels apart means a voxel straddling two
    objects yields one centroid per object instead of a point between them.
    """
    pts = np.asarray(points, dtype=float)
    if len(pts) == 0:
        return (pts.reshape(0, 3), None if labels is None else np.asarray(labels)[:0],
                None if values is None else np.asarray(values)[:0])
    keys = np.floor(pts / voxel).astype(np.int64)
    if labels is not None:
        keys = np.column_stack([keys, np.asarray(labels, dtype=np.int64)])
    keys -= keys.min(axis=0)
    dims = keys.max(axis=0) + 1
    if np.prod(dims.astype(float)) < 2.0**62:  # one integer per voxel: a fast 1-D unique
        _, inverse, counts = np.unique(np.ravel_multi_index(keys.T, dims), return_inverse=True, return_counts=True)
    else:
        _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    out = np.zeros((len(counts), 3))
    np.add.at(out, inverse, pts)
    out /= counts[:, None]
    out_labels = out_values = None
    if labels is not None:
        out_labels = np.empty(len(counts), dtype=np.asarray(labels).dtype)
        out_labels[inverse] = labels
    if values is not None:
        vals = np.asarray(values, dtype=float)
        out_values = np.zeros((len(counts),) + vals.shape[1:])
        np.add.at(out_values, inverse, vals)
        out_values /= counts.reshape((-1,) + (1,) * (vals.ndim - 1))
    return out, out_labels, out_values


def fit_table_plane(points: np.ndarray, window: float, iterations: int = 3) -> tuple[np.ndarray, float]:
    """The table plane ``n . x = c`` (unit ``n`` up) fitted by least squares to the points near ``z = 0``.

    The world's z = 0 is the table top (INTERFACES.md); the fit only refines it for a sensor offset or a
    slight tilt. Starts from the points with ``|z| < window`` [m] and refits to the inliers of the previous
    plane. Returns ``(n (3,), c [m])``; with fewer than 3 candidate points, the nominal plane ``z = 0``.
    """
    pts = np.asarray(points, dtype=float)
    n, c = np.array([0.0, 0.0, 1.0]), 0.0
    for _ in range(iterations):
        near = np.abs(pts @ n - c) < window
        if near.sum() < 3:
            break
        q = pts[near]
        centre = q.mean(axis=0)
        _, vecs = np.linalg.eigh(np.cov((q - centre).T))
        n_new = vecs[:, 0] * np.sign(vecs[2, 0] or 1.0)
        if n_new[2] < 0.95:  # not a table (a wall or a big box face): keep the nominal plane
            break
        n, c = n_new, float(n_new @ centre)
        window = max(window / 2.0, 1e-3)
    return n, c


def rotation_angles(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Geodesic angles [rad] between rotation matrices, broadcasting (..., 3, 3) against (..., 3, 3)."""
    tr = np.einsum("...ij,...ij->...", Ra, Rb)  # trace(Ra^T Rb)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))
