"""Instance segmentation of the scene cloud without learning, and the simulator's masks for ablations.

The default method, ``depth_edges`` (perception/depth_edges.py), cuts the organized depth image at
depth jumps and concave creases; this module holds the data types, the Euclidean baseline and the oracle.

Baseline (``euclidean``): fit the table plane (world z = 0 by contract, refined by least squares),
drop the points on it, and group the rest into instances as the connected components of the graph
that joins points closer than ``cluster_tolerance`` (PCL's Euclidean cluster extraction, on a scipy
k-d tree and ``scipy.sparse.csgraph``); with the organized XYZ image, on its denser points. Objects that touch merge into one instance: the known limit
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

from perception.geometry import fit_table_plane, voxel_downsample
from perception.normals import estimate_normals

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
    table plane ``n . x = c`` (``n`` (3,) up, ``c`` [m]).

    When the clusters were found on an organized XYZ image, ``dense_points`` (M, 3) are its object
    voxels and ``dense_labels`` (M,) their instance ids (NOISE for clusters without cloud points):
    a finer picture of the objects than the cloud for contact and collision tests. ``pixel_labels``
    (H, W) is the label of every image pixel (instance id, TABLE off the objects, NOISE) when the
    method labels pixels (``depth_edges``).
    """

    instances: tuple[Instance, ...]
    labels: np.ndarray
    table_normal: np.ndarray
    table_offset: float
    method: str
    dense_points: np.ndarray | None = None
    dense_labels: np.ndarray | None = None
    pixel_labels: np.ndarray | None = None

    def instance(self, instance_id: int) -> Instance:
        for inst in self.instances:
            if inst.id == instance_id:
                return inst
        raise KeyError(f"no instance {instance_id}; ids: {', '.join(str(i.id) for i in self.instances)}")

    @property
    def table_z(self) -> float:
        """[m] World z of the fitted table plane at x = y = 0 (its height where push frames stand)."""
        return float(self.table_offset) / max(float(self.table_normal[2]), 1e-6)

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


def _cluster(points: np.ndarray, tolerance: float, normals: np.ndarray | None = None,
             concave_deg: float = 180.0) -> tuple[np.ndarray, np.ndarray]:
    """Connected components of the graph joining points closer than ``tolerance``: (labels, sizes).

    With ``normals``, an edge is cut where the surface folds concavely by more than ``concave_deg``
    between its ends (LCCP's convexity criterion, Stein et al. 2014: (n_i - n_j) . (x_i - x_j) < 0 is
    concave): touching objects meet in such a crease, while an object's own faces fold convexly.
    """
    tree = cKDTree(points)
    pairs = tree.query_pairs(tolerance, output_type="ndarray")
    if normals is not None and len(pairs):
        i, j = pairs[:, 0], pairs[:, 1]
        ni, nj = normals[i], normals[j]
        concave = np.einsum("pd,pd->p", ni - nj, points[i] - points[j]) < 0.0
        bent = np.einsum("pd,pd->p", ni, nj) < np.cos(np.radians(concave_deg))
        pairs = pairs[~(concave & bent)]
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(points), len(points)))
    _, comp = connected_components(graph, directed=False)
    return comp, np.bincount(comp)


def _merge_side_fragments(vox: np.ndarray, comp: np.ndarray, radius: float, share: float = 0.8) -> np.ndarray:
    """Join each cluster whose points mostly lie under another cluster's (within ``radius`` in x, y
    and lower) to that cluster; components relabelled 0..k-1."""
    comp = comp.copy()
    for _ in range(4):  # a stack of rows joins its top one row per pass
        pairs = cKDTree(vox[:, :2]).query_pairs(radius, output_type="ndarray")
        if len(pairs) == 0:
            break
        i, j = pairs[:, 0], pairs[:, 1]
        low = np.where(vox[i, 2] < vox[j, 2], i, j)
        high = np.where(vox[i, 2] < vox[j, 2], j, i)
        cross = comp[low] != comp[high]
        low, high = low[cross], high[cross]
        if len(low) == 0:
            break
        n_comp = int(comp.max()) + 1
        sizes = np.bincount(comp, minlength=n_comp)
        # Per (lower cluster, upper cluster): how many of the lower cluster's points lie under it.
        key = comp[low] * n_comp + comp[high]
        uniq_pairs = np.unique(np.column_stack([low, key]), axis=0)
        keys, counts = np.unique(uniq_pairs[:, 1], return_counts=True)
        c_low, c_high = keys // n_comp, keys % n_comp
        frac = counts / sizes[c_low]
        ok = frac >= share
        if not ok.any():
            break
        c_low, c_high, frac = c_low[ok], c_high[ok], frac[ok]
        order = np.lexsort((-frac, c_low))  # per lower cluster, the upper one covering most of it first
        c_low, c_high = c_low[order], c_high[order]
        first = np.r_[True, c_low[1:] != c_low[:-1]]
        best = np.full(n_comp, -1)
        best[c_low[first]] = c_high[first]
        parent = np.arange(n_comp)
        parent[best >= 0] = best[best >= 0]
        for _ in range(n_comp):  # follow chains to their roots (no cycles: each joins a higher cluster)
            nxt = parent[parent]
            if np.array_equal(nxt, parent):
                break
            parent = nxt
        _, comp = np.unique(parent[comp], return_inverse=True)
    return comp


def _rank_by_size(comp: np.ndarray, sizes: np.ndarray, min_points: int) -> np.ndarray:
    """Instance id per component: 0, 1, ... by decreasing size (ties: smallest member index), NOISE if small."""
    big = np.flatnonzero(sizes >= min_points)
    first = np.full(len(sizes), len(comp))
    np.minimum.at(first, comp, np.arange(len(comp)))
    order = big[np.lexsort((first[big], -sizes[big]))]
    rank = np.full(len(sizes), NOISE, dtype=np.int64)
    rank[order] = np.arange(len(order))
    return rank


def _map_labels(values: np.ndarray, keys: np.ndarray, mapped: np.ndarray) -> np.ndarray:
    """``mapped[keys == v]`` for each value (NOISE where a value is negative or not a key)."""
    out = np.full(len(values), NOISE, dtype=np.int64)
    pos = np.searchsorted(keys, values)
    ok = (values >= 0) & (pos < len(keys))
    ok[ok] &= keys[pos[ok]] == values[ok]
    out[ok] = mapped[pos[ok]]
    return out


def euclidean_segmentation(
    points: np.ndarray,
    table_distance: float,
    table_fit_window: float,
    cluster_tolerance: float,
    min_cluster_points: int,
    xyz_image: np.ndarray | None = None,
    image_voxel: float = 0.0025,
    image_cluster_tolerance: float = 0.005,
    side_merge_radius: float = 0.003,
    concave_cut_deg: float = 180.0,
    viewpoint: np.ndarray | None = None,
) -> Segmentation:
    """Table removal and Euclidean clustering of ``points`` (N, 3) in world [m].

    With ``xyz_image`` (H, W, 3) (the organized points the cloud was drawn from, NaN where invalid),
    the clusters are found on the image's object points, voxelized to ``image_voxel``, with the
    tighter ``image_cluster_tolerance`` (the image is much denser than a 16,384-point cloud, whose
    random gaps would split thin objects such as pens and whose spacing would merge objects a few
    millimetres apart); each cloud point then takes the cluster of its nearest image voxel. A steep
    side face seen nearly edge-on shows as pixel rows far apart in height; a cluster lying (80 % of
    it) within ``side_merge_radius`` in x, y under another cluster's points is that object's side and
    joins it. With ``concave_cut_deg`` < 180, image edges across a concave crease sharper than that
    are cut (normals by PCA, turned toward ``viewpoint``), which separates many touching objects.
    """
    pts = np.asarray(points, dtype=float)
    on_table, n, c = table_mask(pts, table_distance, table_fit_window)
    labels = np.full(len(pts), TABLE, dtype=np.int64)
    obj = np.flatnonzero(~on_table)
    if len(obj) == 0:
        return Segmentation((), labels, n, c, "euclidean")
    if xyz_image is not None:
        img = np.asarray(xyz_image, dtype=float).reshape(-1, 3)
        img = img[np.all(np.isfinite(img), axis=1)]
        # The cloud is cropped to the table volume; so are the image points (no robot, no bins).
        lo, hi = pts.min(axis=0) - image_voxel, pts.max(axis=0) + image_voxel
        img = img[np.all((img >= lo) & (img <= hi), axis=1)]
        img = img[img @ n - c >= table_distance]
        vox = voxel_downsample(img, image_voxel)[0] if len(img) else img
        if len(vox):
            vox_n = None
            if concave_cut_deg < 180.0:
                vox_n = estimate_normals(vox, 12, 2.5 * image_cluster_tolerance, viewpoint).normals
            comp, _ = _cluster(vox, image_cluster_tolerance, vox_n, concave_cut_deg)
            comp = _merge_side_fragments(vox, comp, side_merge_radius)
            d, nearest = cKDTree(vox).query(pts[obj], k=1, distance_upper_bound=max(cluster_tolerance, 2 * image_voxel))
            found = np.isfinite(d)
            nearest = np.minimum(nearest, len(vox) - 1)
            n_img = int(comp.max()) + 1
            # Cloud points far from every image voxel fall back to clusters of their own.
            own, _ = _cluster(pts[obj], cluster_tolerance)
            point_comp = np.where(found, comp[nearest], n_img + own)
            is_inst = np.bincount(point_comp, minlength=n_img) >= min_cluster_points
            vox_lab = np.where(is_inst[comp], comp, -1)
            # Image fragments of too few cloud points (a steep side face a few pixels tall) join the
            # nearest instance within the cloud's clustering distance; the cloud points follow them.
            lone, named = np.flatnonzero(vox_lab < 0), np.flatnonzero(vox_lab >= 0)
            if len(lone) and len(named):
                dl, kl = cKDTree(vox[named]).query(vox[lone], k=1, distance_upper_bound=cluster_tolerance)
                near = np.isfinite(dl)
                vox_lab[lone[near]] = vox_lab[named[kl[near]]]
            point_lab = np.where(found, vox_lab[nearest], np.where(is_inst[point_comp], point_comp, -1))
            inst = point_lab >= 0
            comps, inverse, sizes = np.unique(point_lab[inst], return_inverse=True, return_counts=True)
            first = np.full(len(comps), len(inverse))
            np.minimum.at(first, inverse, np.arange(len(inverse)))
            rank = np.empty(len(comps), dtype=np.int64)
            rank[np.lexsort((first, -sizes))] = np.arange(len(comps))  # ids by decreasing size
            obj_labels = np.full(len(obj), NOISE, dtype=np.int64)
            obj_labels[inst] = rank[inverse]
            labels[obj] = obj_labels
            dense_labels = _map_labels(vox_lab, comps, rank)
            return Segmentation(_instances(pts, labels), labels, n, c, "euclidean", vox, dense_labels)
    comp, sizes = _cluster(pts[obj], cluster_tolerance)
    labels[obj] = _rank_by_size(comp, sizes, min_cluster_points)[comp]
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
