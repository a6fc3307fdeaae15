"""Surface normals of a point cloud by PCA over each point's nearest neighbours.

The normal is the eigenvector of the smallest eigenvalue of the neighbourhood covariance, turned
toward the viewpoint (the camera) or, without one, up (+z world). When per-point labels are given
(instances), only neighbours with the same label count, so normals at an object's rim do not lean
onto the table or a neighbour. A neighbourhood that is nearly a line (a pen seen by a sparse cloud)
has no defined plane: its normal is the viewing direction made normal to that line.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from perception.geometry import normalize


@dataclass(frozen=True)
class Normals:
    """Unit normals (N, 3) pointing out of the surface toward the viewer, and the surface variation
    ``lambda_min / sum(lambda)`` (N,) [-] (0 on a plane, 1/3 for isotropic scatter)."""

    normals: np.ndarray
    curvature: np.ndarray


def estimate_normals(
    points: np.ndarray,
    k: int,
    max_radius: float,
    viewpoint: np.ndarray | None = None,
    labels: np.ndarray | None = None,
    tree: cKDTree | None = None,
) -> Normals:
    """PCA normals of ``points`` (N, 3) [m] in world.

    Args:
        k: neighbours per point (the point itself included).
        max_radius: neighbours farther than this [m] are ignored.
        viewpoint: camera position in world (3,); normals are turned toward it. None: toward +z.
        labels: optional per-point labels (N,); neighbours with another label are ignored.
        tree: a ``cKDTree`` of ``points`` to reuse.
    """
    pts = np.asarray(points, dtype=float)
    n = len(pts)
    if n == 0:
        return Normals(np.zeros((0, 3)), np.zeros(0))
    tree = tree or cKDTree(pts)
    k = min(k, n)
    dist, idx = tree.query(pts, k=k, distance_upper_bound=max_radius)
    if k == 1:
        dist, idx = dist[:, None], idx[:, None]
    valid = np.isfinite(dist)
    idx = np.where(valid, idx, 0)
    if labels is not None:
        lab = np.asarray(labels)
        valid &= lab[idx] == lab[:, None]
    w = valid.astype(float)
    count = w.sum(axis=1)
    nb = pts[idx]  # (N, k, 3)
    mean = np.einsum("nk,nkd->nd", w, nb) / np.maximum(count, 1.0)[:, None]
    d = (nb - mean[:, None, :]) * w[..., None]
    cov = np.einsum("nki,nkj->nij", d, d) / np.maximum(count, 1.0)[:, None, None]
    evals, evecs = np.linalg.eigh(cov)  # ascending
    normal = evecs[:, :, 0]
    toward = (np.asarray(viewpoint, dtype=float)[None, :] - pts) if viewpoint is not None else np.tile([0.0, 0.0, 1.0], (n, 1))
    toward = normalize(toward)
    # Degenerate neighbourhoods: too few points, or a line (second eigenvalue tiny against the first).
    line = (evals[:, 1] < 0.05 * evals[:, 2]) & (count >= 2)
    few = count < 3
    if np.any(line):
        axis = evecs[line, :, 2]
        t = toward[line]
        normal[line] = normalize(t - np.sum(t * axis, axis=1, keepdims=True) * axis)
    normal[few] = toward[few]
    flip = np.sum(normal * toward, axis=1) < 0.0
    normal[flip] *= -1.0
    total = np.maximum(evals.sum(axis=1), 1e-30)
    curvature = np.where(few | line, 0.0, evals[:, 0] / total)
    return Normals(normalize(normal), curvature)
