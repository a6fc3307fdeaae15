"""What changed on the table since a capture: objects taken away, or anything else.

After a pick, the table differs from the last capture where the picked object lay. When nothing else
moved, the capture still describes the table once that object is left out. The mission can then go
on with the capture and its proposals, less the object's, instead of capturing, segmenting and
proposing again (about 1.1 s of compute a pick).

:func:`scene_change` compares two ideal depth frames of the overhead camera. The first was taken just
before the capture; the second is taken now, with the arms out of view. An instance is removed when
the pixels of almost all its cloud points changed and now show the table. Every other changed pixel
must also show the table now and lie within ``radius`` of a removed instance. Otherwise something
else moved: a neighbour nudged, a lower object uncovered, an object dropped back. Then only a new
capture tells where things are. :func:`without_instances` leaves removed instances out of a capture,
its observation, its segmentation and its proposals.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from perception.push_proposals import DeferredPushes
from perception.segmentation import TABLE, Instance, Segmentation


#: an instance with at most this many changed points never counts as moved (edge pixels flicker)
MOVED_MIN_POINTS = 2


@dataclass(frozen=True)
class SceneChange:
    """The difference between a capture's scene and the scene now.

    ``removed``: ids of the instances that are gone (their pixels show the table now); ``moved``: ids of
    instances of which some pixels changed but not all of them (pushed, nudged, partly covered);
    ``unexplained``: changed pixels that no removal explains (something appeared or moved there);
    ``changed``: all changed pixels; ``hidden``: ids of instances of which some points cannot be seen
    now (an arm carrying an object over the table covers them): whether they moved is not known.
    """

    removed: tuple[int, ...]
    moved: tuple[int, ...]
    unexplained: int
    changed: int
    hidden: tuple[int, ...] = ()

    def only_removals(self, max_pixels: int) -> bool:
        """True when instances were removed and nothing else changed (at most ``max_pixels`` pixels)."""
        return bool(self.removed) and not self.moved and self.unexplained <= max_pixels


def scene_change(
    depth_ref: np.ndarray,
    depth_now: np.ndarray,
    xyz_ref: np.ndarray,
    xyz_now: np.ndarray,
    cloud_pixel: np.ndarray,
    labels: np.ndarray,
    table_normal: np.ndarray,
    table_offset: float,
    depth_change: float,
    table_distance: float,
    removed_fraction: float,
    radius: float,
    moved_fraction: float = 0.03,
    region: np.ndarray | None = None,
    hidden: np.ndarray | None = None,
    taken: tuple[int, ...] = (),
) -> SceneChange:
    """Compare the ideal depth frame of a capture's scene with one taken now.

    Args:
        depth_ref, depth_now: (H, W) [m] ideal camera-frame depth, before the capture and now.
        xyz_ref, xyz_now: (H, W, 3) [m] the same frames back-projected to world (NaN where invalid).
        cloud_pixel: (N, 2) (row, col) of the capture's cloud points; labels: (N,) their instance ids.
        table_normal, table_offset: the capture's table plane ``n . x = c`` (``n`` up).
        depth_change: [m] a pixel changed when its depth moved more than this.
        table_distance: [m] a pixel shows the table when it is closer than this to the plane.
        removed_fraction: an instance is removed when at least this fraction of its points' pixels
            changed and show the table now.
        radius: [m] a changed pixel is explained by a removed instance when its point before lay
            within this (horizontally) of one of that instance's points.
        moved_fraction: an instance that is not removed moved when more than this fraction of its
            points' pixels changed (and more than ``MOVED_MIN_POINTS``): a few pixels along an edge
            flicker as it shifts by less than a pixel.
        region: (H, W) bool, the pixels compared (the table volume the cloud is cropped to, in either
            frame: an arm beside the table is no change of the scene); None: all.
        hidden: (H, W) bool, pixels that do not show the scene now (an arm and what it carries over
            the table): never compared. An instance with a point there is ``hidden`` unless it is
            removed by what is seen of it (at least half its points seen); None: none.
        taken: ids of instances known to be gone (lifted off the table, held by a tool): removed
            whatever their pixels show (the arm carrying one may cover them).
    """
    n = np.asarray(table_normal, dtype=float)
    # Removal and motion are read pixel by pixel at the instances' points (a pen is a few pixels wide:
    # all edge); what is left unexplained elsewhere, on changes that no one-pixel shift of an edge explains.
    plain = np.abs(np.asarray(depth_now, np.float32) - np.asarray(depth_ref, np.float32)) > depth_change
    changed = changed_pixels(depth_ref, depth_now, depth_change)
    if region is not None:
        changed &= np.asarray(region, dtype=bool)
    if hidden is not None:
        changed &= ~np.asarray(hidden, dtype=bool)
    with np.errstate(invalid="ignore"):
        table_now = (np.asarray(xyz_now) @ n - table_offset) < table_distance  # NaN: False
    labels = np.asarray(labels)
    rows, cols = np.asarray(cloud_pixel, dtype=int).T
    gone = plain[rows, cols] & table_now[rows, cols]
    touched = plain[rows, cols]
    seen = ~np.asarray(hidden, dtype=bool)[rows, cols] if hidden is not None else np.ones(len(rows), dtype=bool)
    removed, moved, unseen = [], [], []
    taken = {int(i) for i in taken}
    for i in np.unique(labels[labels >= 0]):
        own = labels == i
        if int(i) in taken:
            removed.append(int(i))
            continue
        vis = own & seen
        n_vis = int(vis.sum())
        if n_vis >= 0.5 * own.sum() and gone[vis].mean() >= removed_fraction:
            removed.append(int(i))
            continue
        if touched[vis].sum() > max(MOVED_MIN_POINTS, moved_fraction * own.sum()):
            moved.append(int(i))
        elif n_vis < own.sum():
            unseen.append(int(i))
    r, c = np.nonzero(changed)
    explained = np.zeros(len(r), dtype=bool)
    if removed and len(r):
        gone_pts = np.isin(labels, removed)
        tree = cKDTree(np.asarray(xyz_ref)[rows[gone_pts], cols[gone_pts], :2])
        before = np.asarray(xyz_ref)[r, c, :2]
        finite = np.all(np.isfinite(before), axis=1)
        near = np.zeros(len(r), dtype=bool)
        if finite.any():
            d, _ = tree.query(before[finite], distance_upper_bound=radius)
            near[finite] = np.isfinite(d)
        explained = near & table_now[r, c]
    return SceneChange(tuple(removed), tuple(moved), int(np.count_nonzero(~explained)), int(len(r)), tuple(unseen))


def changed_pixels(depth_ref: np.ndarray, depth_now: np.ndarray, depth_change: float) -> np.ndarray:
    """(H, W) bool: pixels whose depth now differs by more than ``depth_change`` [m] from the depth
    before at the pixel and at each of its 8 neighbours (a shift of an edge by a pixel, about 2 mm on
    the table, is no change; it is what a removed neighbour's last touch or the physics' settling
    leaves)."""
    ref = np.asarray(depth_ref, dtype=np.float32)
    now = np.asarray(depth_now, dtype=np.float32)
    h, w = ref.shape
    pad = np.pad(ref, 1, mode="edge")
    changed = np.ones((h, w), dtype=bool)
    for dr in range(3):
        for dc in range(3):
            changed &= np.abs(now - pad[dr:dr + h, dc:dc + w]) > depth_change
    return changed


def without_instances(capture, observation, segmentation: Segmentation, proposals, removed):
    """The capture, observation, segmentation and proposals (any may be None except the segmentation)
    with the points and proposals of the ``removed`` instance ids left out, the point indices renumbered.
    Images (depth, XYZ, pixel labels) keep their size; the removed instances' pixels turn to table in
    the pixel labels."""
    labels = np.asarray(segmentation.labels)
    removed = np.asarray(sorted(set(int(i) for i in removed)), dtype=labels.dtype)
    keep = ~np.isin(labels, removed)
    new_index = np.cumsum(keep) - 1  # old point index -> new one (for kept points)
    n_old = len(labels)
    gone = set(removed.tolist())
    instances = tuple(Instance(inst.id, inst.centroid, new_index[np.asarray(inst.points, dtype=int)])
                      for inst in segmentation.instances if inst.id not in gone)
    seg_kw = dict(instances=instances, labels=labels[keep])
    if segmentation.dense_labels is not None:
        dense_keep = ~np.isin(segmentation.dense_labels, removed)
        seg_kw.update(dense_points=segmentation.dense_points[dense_keep], dense_labels=segmentation.dense_labels[dense_keep])
    if segmentation.pixel_labels is not None:
        seg_kw.update(pixel_labels=np.where(np.isin(segmentation.pixel_labels, removed), TABLE, segmentation.pixel_labels))
    seg = dataclasses.replace(segmentation, **seg_kw)

    cap = None if capture is None else dataclasses.replace(capture, cloud=capture.cloud[keep], cloud_pixel=capture.cloud_pixel[keep])
    obs = None
    if observation is not None:
        obs = dataclasses.replace(observation, points=np.asarray(observation.points)[keep], normals=_per_point_or(observation.normals, keep, n_old),
                                  point_seg=_per_point_or(observation.point_seg, keep, n_old),
                                  cloud_pixel=_per_point_or(observation.cloud_pixel, keep, n_old))
    props = None
    if proposals is not None:
        g, s = proposals.grasps, proposals.suctions
        g = g.take(np.flatnonzero(~np.isin(g.instance, removed)))
        s = s.take(np.flatnonzero(~np.isin(s.instance, removed)))
        s = dataclasses.replace(s, point_index=new_index[np.asarray(s.point_index, dtype=int)]) if len(s) else s
        if isinstance(proposals.pushes, DeferredPushes):
            pushes = proposals.pushes.filtered(lambda p: p.object not in gone)
        else:
            pushes = tuple(p for p in proposals.pushes if p.object not in gone)
        props = dataclasses.replace(proposals, grasps=g, suctions=s, segmentation=seg, pushes=pushes,
                                    point_suction_score=_per_point_or(proposals.point_suction_score, keep, n_old),
                                    normals=_per_point_or(proposals.normals, keep, n_old))
    return cap, obs, seg, props


def _per_point_or(a: np.ndarray | None, keep: np.ndarray, n_old: int) -> np.ndarray | None:
    """``a[keep]`` when ``a`` holds one row per old point, else ``a`` unchanged (None, or e.g. empty)."""
    if a is None:
        return None
    a = np.asarray(a)
    return a[keep] if len(a) == n_old else a
