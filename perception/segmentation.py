"""Instance segmentation of the scene cloud without learning, and the simulator's masks for ablations.

Baseline (``euclidean``): fit the table plane (world z = 0 by contract, refined by least squares),
drop the points on it, and group the rest into instances as the connected components of the graph
that joins points closer than ``cluster_tolerance`` (PCL's Euclidean cluster extraction, on a scipy
k-d tree and ``scipy.sparse.csgraph``). Objects that touch merge into one instance: the known limit
of the method, which the learned branch of the paper (UOIS-style centre votes) addresses.

``oracle``: the instances are read from the simulator's per-pixel object ids (``Capture.seg``: 0
background, 1 table, 2.. objects in scene order) at the cloud points. For ablations only: a real
sensor has no such masks.

Per-point labels use :data:`TABLE` and :data:`NOISE` for points that belong to no instance; instance
ids are 0, 1, ... (``euclidean``: by decreasing size; ``oracle``: the scene object index).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from perception.geometry import fit_table_plane

TABLE = -1  #: label of table (and background) points
NOISE = -2  #: label of object points in clusters too small to be an instance


@dataclass(frozen=True)
class Instance:
    """One object hypothesis: its id, centroid in world [m] (3,) and the indices of its cloud points."""

    id: int
    centroid: np.ndarray
    points: np.ndarray


@dataclass(frozen=True)
class Segmentation:
    """Instances plus the per-point labels (N,) (instance id, :data:`TABLE` or :data:`NOISE`) and the
    table plane ``n . x = c`` (``n`` (3,) up, ``c`` [m])."""

    instances: tuple[Instance, ...]
    labels: np.ndarray
    table_normal: np.ndarray
    table_offset: float
    method: str

    def instance(self, instance_id: int) -> Instance:
        for inst in self.instances:
            if inst.id == instance_id:
                return inst
        raise KeyError(f"no instance {instance_id}; ids: {', '.join(str(i.id) for i in self.instances)}")

    def table_height(self, points: np.ndarray) -> np.ndarray:
        """Signed distance [m] of points (..., 3) above the fitted table plane."""
        return np.asarray(points) @ self.table_normal - self.table_offset


def _instances(points: np.ndarray, labels: np.ndarray) -> tuple[Instance, ...]:
    out = []
    for i in np.unique(labels[labels >= 0]):
        idx = np.flatnonzero(labels == i)
        out.append(Instance(int(i), points[idx].mean(axis=0), idx))
    return tuple(out)


def table_mask(points: np.ndarray, distance: float, fit_window: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Which points (N,) lie on the table (within ``distance`` [m] of the fitted plane, or below it).

    Returns ``(mask, n, c)`` with the plane ``n . x = c``.
    """
    n, c = fit_table_plane(points, fit_window)
    return np.asarray(points) @ n - c < distance, n, c


def euclidean_segmentation(
    points: np.ndarray,
    table_distance: float,
    table_fit_window: float,
    cluster_tolerance: float,
    min_cluster_points: int,
) -> Segmentation:
    """Table removal and Euclidean clustering of ``points`` (N, 3) in world [m]."""
    pts = np.asarray(points, dtype=float)
    on_table, n, c = table_mask(pts, table_distance, table_fit_window)
    labels = np.full(len(pts), TABLE, dtype=np.int64)
    obj = np.flatnonzero(~on_table)
    if len(obj):
        tree = cKDTree(pts[obj])
        pairs = tree.query_pairs(cluster_tolerance, output_type="ndarray")
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(obj), len(obj)))
        _, comp = connected_components(graph, directed=False)
        sizes = np.bincount(comp)
        big = np.flatnonzero(sizes >= min_cluster_points)
        rank = np.full(len(sizes), NOISE, dtype=np.int64)
        # Ids by decreasing size; ties broken by the smallest point index (deterministic).
        first = np.full(len(sizes), len(obj))
        np.minimum.at(first, comp, np.arange(len(obj)))
        order = big[np.lexsort((first[big], -sizes[big]))]
        rank[order] = np.arange(len(order))
        labels[obj] = rank[comp]
    return Segmentation(_instances(pts, labels), labels, n, c, "euclidean")


def oracle_segmentation(points: np.ndarray, point_seg: np.ndarray, table_distance: float, table_fit_window: float) -> Segmentation:
    """Instances from the simulator's ids per cloud point (0 background, 1 table, 2.. objects).

    Instance id = scene object index (seg id - 2). For ablations only.
    """
    pts = np.asarray(points, dtype=float)
    seg = np.asarray(point_seg)
    if seg.shape != (len(pts),):
        raise ValueError(f"oracle segmentation needs one id per point: {seg.shape} ids for {len(pts)} points")
    labels = np.where(seg >= 2, seg.astype(np.int64) - 2, TABLE)
    _, n, c = table_mask(pts, table_distance, table_fit_window)
    return Segmentation(_instances(pts, labels), labels, n, c, "oracle")
