"""Parallel-jaw grasp proposals from a point cloud: antipodal sampling, model-free collision test, NMS.

The method follows GPD's hand search and Drake's clutter demo: sample surface points on the objects
(plus, with ``centre_samples``, the middle of each instance's footprint at its top, so that a ring is
also tried whole), approach each along its inward surface normal (and straight down), turn the
closing axis about the approach, slide the fingertips a few depths past the point, and keep the
hands whose closing region holds the object and whose fingers and palm hold no point (GraspNet's
model-free collision test, on a voxel-downsampled cloud). Then non-maximum suppression over position
and rotation.

Contacts and quality. In the hand frame (x across the pads, y closing, z approach) the contacts are
the object's extreme points along y inside the closing region; the hand is centred between them and
opens to the contact width plus a margin (at most the 50 mm stroke). Each point of a contact's patch
(the points within ``contact_band`` of the extreme) proposes a surface normal: its own where the
camera sees that surface from the side (farther than ``side_view_angle_deg`` from face-on), and, for
points on a surface that faces the camera, the normal of the hidden side below its rim (where the
object does not go on beyond the contact in the pad's slab), taken parallel to the view ray (the 2.5-D
model of depth-image antipodal samplers such as Dex-Net's) and along the rim, whose direction is the
least-squares slope of the contact envelope across the pad width. A flat pad meets a convex edge on
the face turned most toward it, so the contact normal is the mean of the proposals best aligned with
the pad. A single overhead view rarely sees the faces a parallel jaw squeezes; this model gives a box
seen from above vertical side walls and a pen a round waist. The antipodal friction-angle test then
asks that the line between the contacts (normal to the approach) lies inside both friction cones
(half-angle ``atan(mu)``):

    score = (1 - tan(theta_max) / mu) * support,

with ``theta_max`` the larger of the two angles between the contact line and the inward contact
normals (the line runs along the closing axis where the two contact patches overlap across the pad,
as flat pads squeeze along it), and ``support`` the pads' hold on the object: the fraction of the pad
width the narrower contact patch spans (a face fills it, a corner touches it in a point) times the
depth the pads reach past the object's top in the closing region, as a fraction of half the pad
length or of the object's height along the approach down to the table clearance, whichever is less
(capped at 1; deeper grasps hold better, and a grasp over the whole height of an object lower than
half the pads, a wire clip lying flat, holds it as well as it can be held).

Frames: world points; each proposal is ``T_world_tcp`` with z = approach, y = closing direction,
origin midway between the pads at the TCP (tool_geometry: the fingertips are ``tip_z`` ahead).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from executive.config import GraspProposalConfig
from perception.geometry import DOWN, frames_from_axes, normalize, orthonormal_basis, voxel_downsample
from perception.nms import pose_nms
from perception.normals import estimate_normals
from perception.segmentation import TABLE
from perception.tool_geometry import GripperGeometry

#: Hand axes (sample, approach) processed together (bounds memory: axes x rotations x neighbours).
_CHUNK = 64
#: Largest neighbourhood kept per sample (the collision cloud is voxelized, so this is rarely reached).
_MAX_NEIGHBOURS = 2048
#: A contact's normal averages the patch normals within this (cosine) of the best aligned with the pad.
_FACE_COS = 0.05
#: Voxel [m] of the cloud the whole-hand (housing and approach sweep) test runs on.
_HOUSING_VOXEL = 0.005


@dataclass(frozen=True)
class GraspProposals:
    """Grasps, best first: ``T_world_tcp`` (n, 4, 4); ``width`` (n,) [m] the opening the collision test
    passed (contact width + margins, <= max opening); ``contact_width`` (n,) [m] between the contacts;
    ``score`` (n,) in (0, 1]; ``instance`` (n,) the instance id of the grasped object; ``contacts``
    (n, 2, 3) world contact points (closing -y side first)."""

    T_world_tcp: np.ndarray
    width: np.ndarray
    contact_width: np.ndarray
    score: np.ndarray
    instance: np.ndarray
    contacts: np.ndarray

    def __len__(self) -> int:
        return len(self.score)

    def take(self, idx: np.ndarray) -> "GraspProposals":
        idx = np.asarray(idx, dtype=int)
        return GraspProposals(self.T_world_tcp[idx], self.width[idx], self.contact_width[idx], self.score[idx],
                              self.instance[idx], self.contacts[idx])

    @staticmethod
    def empty() -> "GraspProposals":
        return GraspProposals(np.zeros((0, 4, 4)), np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0, dtype=int),
                              np.zeros((0, 2, 3)))


def allocate_samples(labels: np.ndarray, total: int, min_per_instance: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of sampled object points: ``total`` spread over instances by size, at least
    ``min_per_instance`` each (or all of a smaller instance's points)."""
    labels = np.asarray(labels)
    ids, counts = np.unique(labels[labels >= 0], return_counts=True)
    if len(ids) == 0:
        return np.zeros(0, dtype=int)
    share = np.maximum(np.round(total * counts / counts.sum()).astype(int), min_per_instance)
    share = np.minimum(share, counts)
    out = [rng.choice(np.flatnonzero(labels == i), size=k, replace=False) for i, k in zip(ids, share) if k > 0]
    return np.sort(np.concatenate(out)) if out else np.zeros(0, dtype=int)


def footprint_centres(points: np.ndarray, labels: np.ndarray, n_up: np.ndarray, table_offset: float) -> tuple[np.ndarray, np.ndarray]:
    """One more sample per instance: the middle of its points seen from above, raised to its top
    ((M, 3) world [m], approached straight down), and the instance ids (M,). Samples on an object's
    surface centre the closing region on themselves, so an object whose middle is empty (a ring, a
    frame) is only ever taken by one side; from here the pads close on it whole."""
    ids = np.unique(labels[labels >= 0])
    out = np.zeros((len(ids), 3))
    for k, i in enumerate(ids):
        q = points[labels == i]
        h = q @ n_up - table_offset
        out[k] = q.mean(axis=0) + (h.max() - h.mean()) * n_up
    return out, ids.astype(labels.dtype)


def gripper_in_collision(
    T_world_tcp: np.ndarray,
    opening: np.ndarray,
    tree: cKDTree,
    points: np.ndarray,
    geom: GripperGeometry,
    approach_distance: float,
    fingers: bool = True,
    housing: bool = True,
    point_labels: np.ndarray | None = None,
    grasp_labels: np.ndarray | None = None,
) -> np.ndarray:
    """Model-free collision test of whole hands (N,) against cloud points (GraspNet-style).

    A hand collides when a point lies in a finger (at ``opening`` (N,) [m]), or in the housing or the
    volume it sweeps over the last ``approach_distance`` [m] of a straight approach along +z (the
    fingers' own sweep lies inside the housing's). Points between the pads are the grasped object and
    do not count, unless labels are given: then a point between the pads whose ``point_labels`` entry
    differs from the hand's ``grasp_labels`` entry (another object) collides. ``fingers`` /
    ``housing`` select the parts tested.
    """
    T = np.asarray(T_world_tcp, dtype=float)
    n = len(T)
    hit = np.zeros(n, dtype=bool)
    if n == 0 or not (fingers or housing):
        return hit
    hx, hy = geom.housing_half
    z_house = geom.palm_z - geom.housing_height - approach_distance
    z0 = z_house if housing else geom.palm_z
    z1 = geom.tip_z if fingers else geom.palm_z
    half_y = np.maximum(hy if housing else 0.0, opening / 2 + geom.pad_thickness if fingers else 0.0)
    half_x = max(hx if housing else 0.0, geom.pad_half_width if fingers else 0.0)
    centres = T[:, :3, :3] @ np.array([0.0, 0.0, 0.5 * (z0 + z1)]) + T[:, :3, 3]
    # one radius per hand (a housing-only test has a scalar one: without the broadcast only hand 0 was tested)
    radius = np.broadcast_to(np.sqrt(half_x**2 + half_y**2 + (0.5 * (z1 - z0)) ** 2), (n,))
    bad_total = np.zeros(n, dtype=bool)
    # Balls of different radii per hand: query in groups of equal opening to keep one call each.
    for r in np.unique(np.round(radius, 4)):
        sel = np.flatnonzero(np.isclose(np.round(radius, 4), r))
        lists = tree.query_ball_point(centres[sel], float(r) + 1e-6)
        lens = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(sel))
        if lens.sum() == 0:
            continue
        flat = np.concatenate([np.asarray(x, dtype=np.int64) for x in lists if len(x)])
        owner = sel[np.repeat(np.arange(len(sel)), lens)]
        local = np.einsum("nji,nj->ni", T[owner, :3, :3], points[flat] - T[owner, :3, 3])
        x, y, z = local[:, 0], local[:, 1], local[:, 2]
        half_open = opening[owner] / 2
        bad = np.zeros(len(flat), dtype=bool)
        if housing:
            bad |= (np.abs(x) <= hx) & (np.abs(y) <= hy) & (z >= z_house) & (z <= geom.palm_z)
        if fingers:
            in_pads = (np.abs(x) <= geom.pad_half_width) & (z >= geom.palm_z) & (z <= geom.tip_z)
            bad |= in_pads & (np.abs(y) >= half_open) & (np.abs(y) <= half_open + geom.pad_thickness)
            if point_labels is not None and grasp_labels is not None:
                bad |= in_pads & (np.abs(y) < half_open) & (point_labels[flat] != grasp_labels[owner])
        np.logical_or.at(bad_total, owner[bad], True)
    return bad_total | hit


def cloud_spacing(tree: cKDTree, points: np.ndarray) -> float:
    """Median distance [m] from ``points`` to their nearest other point of the tree's cloud."""
    if len(points) == 0 or tree.n < 2:
        return 0.0
    d, _ = tree.query(points, k=2)
    return float(np.median(d[:, 1]))


def propose_grasps(
    points: np.ndarray,
    normals: np.ndarray,
    labels: np.ndarray,
    table_normal: np.ndarray,
    table_offset: float,
    cfg: GraspProposalConfig,
    geom: GripperGeometry,
    rng: np.random.Generator,
    viewpoint: np.ndarray | None = None,
    dense_points: np.ndarray | None = None,
    dense_labels: np.ndarray | None = None,
    normals_cfg: tuple[int, float] = (16, 0.015),
) -> GraspProposals:
    """Grasp proposals on the instances of a world cloud.

    Args:
        points: (N, 3) world [m].
        normals: (N, 3) unit outward normals (perception.normals).
        labels: (N,) instance id per point (< 0: table / noise, never grasped, always an obstacle).
        table_normal, table_offset: the table plane ``n . x = c`` (fingertips stay above it).
        cfg: the ``proposals.grasp`` settings.
        geom: the gripper (perception.tool_geometry.gripper_geometry()).
        rng: for sampling the contact points.
        viewpoint: camera centre in world (3,); None: views straight down.
        dense_points, dense_labels: a finer labelled picture of the objects (segmentation's image
            voxels) for the contact and collision tests; default: the cloud's points off the table.
            The table itself is the plane (fingertips and palm corners stay ``table_clearance`` above).
        normals_cfg: (k neighbours, max radius [m]) of the PCA normals of the dense points.
    """
    pts = np.asarray(points, dtype=float)
    nrm = np.asarray(normals, dtype=float)
    labels = np.asarray(labels, dtype=np.int64)
    n_up = np.asarray(table_normal, dtype=float)
    samples = allocate_samples(labels, cfg.samples, cfg.min_samples_per_instance, rng)
    if len(samples) == 0:
        return GraspProposals.empty()
    if dense_points is not None:
        coll_pts, coll_lab, _ = voxel_downsample(dense_points, cfg.collision_voxel, dense_labels)
        coll_nrm = estimate_normals(coll_pts, normals_cfg[0], normals_cfg[1], viewpoint, coll_lab).normals
    else:
        off_table = labels != TABLE
        coll_pts, coll_lab, coll_nrm = voxel_downsample(pts[off_table], cfg.collision_voxel, labels[off_table], nrm[off_table])
        coll_nrm = normalize(coll_nrm)
    if len(coll_pts) == 0:
        return GraspProposals.empty()
    view = normalize(coll_pts - viewpoint) if viewpoint is not None else np.broadcast_to(DOWN, coll_pts.shape)
    side_seen = np.abs(np.sum(coll_nrm * view, axis=1)) < np.cos(np.radians(cfg.side_view_angle_deg))
    tree = cKDTree(coll_pts)
    spacing = cloud_spacing(tree, pts[samples])
    W = geom.max_opening
    depth_cap = geom.closing_depth
    # Neighbourhoods reach the outer face of a finger of the widest hand the search can build.
    margin = cfg.width_margin + spacing / 2
    y_finger = W / 2 + 2 * margin + geom.pad_thickness
    r_nb = float(np.sqrt(y_finger**2 + geom.pad_half_width**2 + depth_cap**2))

    p_s, n_s, l_s = pts[samples], nrm[samples], labels[samples]
    if cfg.centre_samples:
        c_p, c_l = footprint_centres(coll_pts, coll_lab, n_up, table_offset)
        p_s, l_s = np.vstack([p_s, c_p]), np.concatenate([l_s, c_l])
        n_s = np.vstack([n_s, np.broadcast_to(n_up, c_p.shape)])
    # Approaches (S, 2, 3): along the inward normal, and straight down; each kept if not tilted too far.
    appr = np.stack([-n_s, np.broadcast_to(DOWN, n_s.shape)], axis=1)
    a_ok = appr @ DOWN >= np.cos(np.radians(cfg.max_approach_tilt_deg)) - 1e-9
    duplicate = a_ok[:, 0] & (np.sum(appr[:, 0] * appr[:, 1], axis=1) >= np.cos(np.radians(10.0)))
    a_ok[:, 1] &= cfg.top_down & ~duplicate

    # Hand axes = the valid (sample, approach) pairs, grouped by neighbourhood size so each chunk pads
    # its neighbour lists (nearest first) only to its own largest.
    col_s, col_a = np.nonzero(a_ok)
    counts = np.asarray(tree.query_ball_point(p_s, r_nb, return_length=True))
    K = int(min(max(int(counts.max()), 1), _MAX_NEIGHBOURS))
    dist, idx = tree.query(p_s, k=K, distance_upper_bound=r_nb)
    if K == 1:
        dist, idx = dist[:, None], idx[:, None]
    nb_valid = np.isfinite(dist)
    idx = np.where(nb_valid, idx, 0)
    order = np.argsort(counts[col_s], kind="stable")
    col_s, col_a = col_s[order], col_a[order]

    search = _HandSearch(cfg, geom, n_up, table_offset, spacing)
    found = []
    for a0 in range(0, len(col_s), _CHUNK):
        cs, ca = col_s[a0:a0 + _CHUNK], col_a[a0:a0 + _CHUNK]
        kc = max(int(min(counts[cs].max(), K)), 1)
        ix = idx[cs, :kc]
        res = search.run(p_s[cs], appr[cs, ca], l_s[cs], coll_pts[ix], coll_lab[ix], coll_nrm[ix], view[ix],
                         side_seen[ix], nb_valid[cs, :kc])
        if res is not None:
            found.append(res)
    if not found:
        return GraspProposals.empty()
    T, opening, cw, score, inst, contacts = (np.concatenate(c) for c in zip(*found))
    if len(score) == 0:
        return GraspProposals.empty()

    # Whole-hand checks on the survivors: table under every low corner, housing + approach sweep.
    keep = score >= cfg.min_score
    keep[keep] = whole_hand_free(T[keep], opening[keep], coll_pts, n_up, table_offset, cfg, geom)
    T, opening, cw, score, inst, contacts = T[keep], opening[keep], cw[keep], score[keep], inst[keep], contacts[keep]
    order = pose_nms(T, score, cfg.nms_distance, np.radians(cfg.nms_angle_deg), symmetric_z=True, max_keep=cfg.max_proposals)
    return GraspProposals(T[order], opening[order], cw[order], score[order], inst[order], contacts[order])


def whole_hand_free(
    T_world_tcp: np.ndarray,
    opening: np.ndarray,
    points: np.ndarray,
    table_normal: np.ndarray,
    table_offset: float,
    cfg: GraspProposalConfig,
    geom: GripperGeometry,
    point_labels: np.ndarray | None = None,
    grasp_labels: np.ndarray | None = None,
) -> np.ndarray:
    """(N,) bool: which hands at ``opening`` (N,) [m] keep every low corner ``cfg.table_clearance``
    above the table plane ``n . x = c`` and have their housing and its approach sweep clear of the
    object ``points`` (M, 3) [m] (on voxels of at least 5 mm). With ``point_labels`` (M,) and
    ``grasp_labels`` (N,) the fingers are tested on ``points`` too, a point of another object between
    the pads colliding (for hands the contact search did not build: the learned scorer's)."""
    T = np.asarray(T_world_tcp, dtype=float)
    opening = np.asarray(opening, dtype=float)
    if len(T) == 0:
        return np.zeros(0, dtype=bool)
    corners = np.stack([geom.low_corners(o) for o in opening])  # (n, 12, 3) TCP frame
    corners_w = np.einsum("nij,nkj->nki", T[:, :3, :3], corners) + T[:, None, :3, 3]
    keep = np.all(corners_w @ np.asarray(table_normal, float) - table_offset >= cfg.table_clearance - 1e-9, axis=1)
    if len(points) == 0:
        return keep
    if point_labels is not None and keep.any():
        keep[keep] = ~gripper_in_collision(T[keep], opening[keep], cKDTree(points), points, geom, cfg.approach_distance,
                                           housing=False, point_labels=point_labels, grasp_labels=np.asarray(grasp_labels)[keep])
    if keep.any():
        # The housing is big: a coarser cloud (at least 5 mm voxels) is precise enough there and much faster.
        coarse = voxel_downsample(points, max(cfg.collision_voxel, _HOUSING_VOXEL))[0]
        keep[keep] = ~gripper_in_collision(T[keep], opening[keep], cKDTree(coarse), coarse, geom,
                                           cfg.approach_distance, fingers=False)
    return keep


class _HandSearch:
    """The closing-region tests of :func:`propose_grasps` for a chunk of samples."""

    def __init__(self, cfg: GraspProposalConfig, geom: GripperGeometry, n_up: np.ndarray, table_offset: float, spacing: float):
        self.cfg, self.geom = cfg, geom
        self.n_up, self.table_offset = n_up, table_offset
        self.spacing = spacing
        # Observed extremes lie up to about half a point spacing inside the true surface.
        self.margin = cfg.width_margin + spacing / 2
        self.min_clear = cfg.min_clearance + spacing / 2
        # Object extents are measured out to W / 2 + margin: an object reaching that far may be wider
        # than what is measured, and then the finger test on the wider neighbourhood rejects the hand.
        self.y_reach = geom.max_opening / 2 + self.margin
        theta = np.arange(cfg.rotations) * np.pi / cfg.rotations
        self.cth, self.sth = np.cos(theta), np.sin(theta)
        self.depths = np.minimum(np.asarray(cfg.depths, dtype=float), geom.closing_depth)
        # Envelope bins no narrower than the point spacing (else sparse clouds leave most of them empty).
        n_bins = int(np.clip(np.floor(2 * geom.pad_half_width / max(spacing, 1e-6)), 2, max(cfg.pad_bins, 2)))
        n_bins = min(n_bins, cfg.pad_bins) if cfg.pad_bins >= 2 else 1
        edges = np.linspace(-geom.pad_half_width, geom.pad_half_width, n_bins + 1)
        self.bin_x = 0.5 * (edges[:-1] + edges[1:])

    def run(self, p, appr, lab_s, nb_pts, nb_lab, nb_nrm, nb_view, nb_side, nb_valid):
        """Candidates for C hand axes: sample points p (C, 3), approaches (C, 3), labels (C,), and
        their neighbours (C, K, ...). Returns (T, opening, contact width, score, instance, contacts)."""
        cfg, g = self.cfg, self.geom
        cth, sth = self.cth, self.sth
        W, hw, t_pad, L = g.max_opening, g.pad_half_width, g.pad_thickness, g.closing_depth
        e1, e2 = orthonormal_basis(appr)  # (C, 3)
        # The (C, R, K) arrays in float32: millimetre geometry needs no more, and it halves the traffic.
        V = (nb_pts - p[:, None, :]).astype(np.float32)  # (C, K, 3)
        u = np.einsum("ckd,cd->ck", V, e1.astype(np.float32))[:, None, :]
        v = np.einsum("ckd,cd->ck", V, e2.astype(np.float32))[:, None, :]
        w = np.einsum("ckd,cd->ck", V, appr.astype(np.float32))[:, None, :]  # depth along the approach
        c3, s3 = cth[None, :, None].astype(np.float32), sth[None, :, None].astype(np.float32)
        x = u * c3 + v * s3  # (C, R, K)
        y = -u * s3 + v * c3
        valid = nb_valid[:, None, :] & (np.abs(x) <= hw)
        same = (nb_lab == lab_s[:, None])[:, None, :]
        other = ((nb_lab >= 0) & (nb_lab != lab_s[:, None]))[:, None, :]  # another instance (noise is not)
        # Hand axes per (axis, rotation).
        xa = e1[:, None, :] * cth[None, :, None] + e2[:, None, :] * sth[None, :, None]  # (C, R, 3)
        ya = -e1[:, None, :] * sth[None, :, None] + e2[:, None, :] * cth[None, :, None]
        za = np.broadcast_to(appr[:, None, :], xa.shape)
        # The deepest fingertip depth the table allows (tip corners at full opening) is one more depth.
        h_p = p @ self.n_up - self.table_offset
        down = -(za @ self.n_up)
        drop = hw * np.abs(xa @ self.n_up) + (W / 2 + t_pad) * np.abs(ya @ self.n_up)
        # d_floor: where the hand's centre line comes within the clearance of the table (the object's own
        # height below the sample along the approach, whatever the fingers' corners allow).
        above = h_p[:, None] - cfg.table_clearance
        with np.errstate(divide="ignore", invalid="ignore"):
            d_table = np.where(down > 1e-3, (above - drop) / down, np.inf)
            d_floor = np.where(down > 1e-3, above / down, np.inf)
        d_table = np.minimum(d_table, L)
        depth_sets = [np.full(d_table.shape, d) for d in self.depths]
        depth_sets.append(np.where((d_table > 0) & (d_table < self.depths.max()), d_table, np.nan))

        out = []
        for d in depth_sets:
            usable = np.isfinite(d) & (d <= d_table + 1e-9)
            if not usable.any():
                continue
            dd = d[..., None]
            band = valid & (w >= dd - L) & (w <= dd)
            obj = band & same & (np.abs(y) <= self.y_reach)
            cnt = obj.sum(-1)
            good = usable & (cnt >= cfg.min_points)
            if not good.any():
                continue
            ymin = np.where(obj, y, np.inf).min(-1)
            ymax = np.where(obj, y, -np.inf).max(-1)
            cw = np.where(good, ymax - ymin, 0.0)
            opening = np.minimum(cw + 2 * self.margin, W)
            good &= opening - cw >= 2 * self.min_clear - 1e-9
            with np.errstate(invalid="ignore"):
                c = np.where(good, 0.5 * (ymin + ymax), 0.0)
            yc = np.abs(y - c[..., None])
            ho = opening[..., None] / 2
            good &= ~(band & other & (yc < ho)).any(-1)  # no other instance between the pads
            good &= ~(band & (yc >= ho) & (yc <= ho + t_pad)).any(-1)  # nothing in the fingers
            if not good.any():
                continue
            ci, ri = np.nonzero(good)
            # A contact is on a rim (the visible surface ends there) unless the object goes on beyond it
            # in the pad's slab at another depth, under or over the finger (then the band just cuts a
            # surface that recedes). Beyond the finger's outer face is another part of the object (the
            # far side of a ring's hole), not this surface going on.
            slab = valid[ci, ri] & same[ci, 0]
            yy = y[ci, ri]
            face_hi = (c[ci, ri] + ho[ci, ri, 0] + t_pad)[:, None]  # outer faces of the +y and -y fingers
            face_lo = (c[ci, ri] - ho[ci, ri, 0] - t_pad)[:, None]
            rim_lo = ~(slab & (yy < ymin[ci, ri, None] - cfg.contact_band) & (yy >= face_lo)).any(-1)
            rim_hi = ~(slab & (yy > ymax[ci, ri, None] + cfg.contact_band) & (yy <= face_hi)).any(-1)
            q = self._quality(x[ci, ri], yy, w[ci, 0], obj[ci, ri], ymin[ci, ri], ymax[ci, ri], xa[ci, ri], ya[ci, ri],
                              nb_nrm[ci], nb_view[ci], nb_side[ci], rim_lo, rim_hi, d[ci, ri], d_floor[ci, ri])
            score, x_lo, x_hi, w_lo, w_hi = q
            keep = score > 0
            ci, ri = ci[keep], ri[keep]
            X, Y, Z = xa[ci, ri], ya[ci, ri], za[ci, ri]
            tcp = p[ci] + Z * (d[ci, ri] - g.tip_z)[:, None] + Y * c[ci, ri, None]
            T = frames_from_axes(X, Y, Z, tcp)
            con = np.stack([
                p[ci] + X * x_lo[keep, None] + Y * ymin[ci, ri, None] + Z * w_lo[keep, None],
                p[ci] + X * x_hi[keep, None] + Y * ymax[ci, ri, None] + Z * w_hi[keep, None],
            ], axis=1)
            out.append((T, opening[ci, ri], cw[ci, ri], score[keep], lab_s[ci], con))
        if not out:
            return None
        return tuple(np.concatenate(c) for c in zip(*out))

    def _quality(self, x, y, w, obj, ymin, ymax, X, Y, nrm, view, side, rim_lo, rim_hi, depth, depth_floor):
        """Friction-angle quality times pad support for n candidates (arrays (n, K) / (n, 3) / (n, K, 3));
        ``depth`` and ``depth_floor`` (n,) [m]: the fingertips' depth along the approach, and the depth
        where the hand's centre line comes within the table clearance (infinite when it never does)."""
        cfg, hw = self.cfg, self.geom.pad_half_width
        nbins = len(self.bin_x)
        b = np.clip(((x + hw) / (2 * hw) * nbins).astype(np.int64), 0, nbins - 1)
        env_lo = np.full(x.shape[:1] + (nbins,), np.inf)
        env_hi = np.full(x.shape[:1] + (nbins,), -np.inf)
        for k in range(nbins):
            mk = obj & (b == k)
            env_lo[:, k] = np.where(mk, y, np.inf).min(-1)
            env_hi[:, k] = np.where(mk, y, -np.inf).max(-1)
        occ = np.isfinite(env_lo)
        slope_lo = _envelope_slope(self.bin_x, env_lo, occ)
        slope_hi = _envelope_slope(self.bin_x, env_hi, occ)
        patch_lo = obj & (y <= ymin[:, None] + cfg.contact_band)
        patch_hi = obj & (y >= ymax[:, None] - cfg.contact_band)
        m_lo = self._contact_normal(patch_lo, slope_lo, -Y, X, Y, nrm, view, side, rim_lo)
        m_hi = self._contact_normal(patch_hi, slope_hi, Y, X, Y, nrm, view, side, rim_hi)
        x_lo, x_hi = _patch_mean(x, patch_lo), _patch_mean(x, patch_hi)
        # The squeezing line runs along y through both patches where their spans across the pad
        # overlap; otherwise it joins their nearest ends.
        lo_min, lo_max = np.where(patch_lo, x, np.inf).min(-1), np.where(patch_lo, x, -np.inf).max(-1)
        hi_min, hi_max = np.where(patch_hi, x, np.inf).min(-1), np.where(patch_hi, x, -np.inf).max(-1)
        offset = np.where(hi_min > lo_max, hi_min - lo_max, np.where(lo_min > hi_max, hi_max - lo_min, 0.0))
        line = normalize(X * offset[:, None] + Y * (ymax - ymin)[:, None])
        cos_min = np.clip(np.minimum(-np.sum(line * m_lo, -1), np.sum(line * m_hi, -1)), -1.0, 1.0)
        tan_max = np.sqrt(np.maximum(1.0 - cos_min**2, 0.0)) / np.maximum(cos_min, 1e-9)
        quality = np.where(cos_min > 0, 1.0 - tan_max / cfg.friction, 0.0)
        # Contact area across the pad: the narrower contact patch's span (a face fills the pad, a corner
        # or edge touches it in a point).
        span = np.minimum(lo_max - lo_min, hi_max - hi_min)
        across = np.clip((span + self.spacing) / (2 * hw), 0.0, 1.0)
        top = np.where(obj, w, np.inf).min(-1)  # the object's top in the closing region, along the approach
        # Depth of the pads over the object: full support from half the closing depth, or over the
        # object's whole height above the table clearance when it is lower than that (a 5 mm wire lying
        # flat is held all over its height by fingertips at the table; a tilted hand whose corners stop
        # it higher covers less of it).
        room = np.maximum(np.minimum(self.geom.closing_depth / 2, depth_floor - top), 1e-4)
        along = np.clip((depth - top) / room, 0.0, 1.0)
        support = across * along
        score = np.where(quality > 0, quality * support, 0.0)
        return score, x_lo, x_hi, _patch_mean(w, patch_lo), _patch_mean(w, patch_hi)

    @staticmethod
    def _contact_normal(patch, slope, outward, X, Y, nrm, view, side, rim):
        """Outward contact normals (n, 3) of contact patches (n, K).

        Each patch point proposes a normal: its own where the camera sees its surface from the side
        (or the contact is no rim), else that of the hidden side under the rim (parallel to the mean
        view ray of the facing points, along the rim). A flat pad meets a convex corner or edge on
        the face turned most toward it, so the contact normal is the mean of the proposals within
        ``_FACE_COS`` of the best aligned with the pad's push.
        """
        side = side | ~rim[:, None]
        facing = (patch & ~side).astype(float)
        v_mean = normalize(np.einsum("nk,nkd->nd", facing, view))
        tangent = normalize(X + slope[:, None] * Y)
        rim_n = normalize(np.cross(v_mean, tangent))
        rim_n *= np.where(np.sum(rim_n * outward, -1) < 0, -1.0, 1.0)[:, None]
        cand = np.where(side[..., None], nrm, rim_n[:, None, :])  # (n, K, 3)
        align = np.where(patch, np.einsum("nkd,nd->nk", cand, outward), -np.inf)
        best = align.max(-1, keepdims=True)
        sel = (patch & (align >= best - _FACE_COS)).astype(float)
        return normalize(np.einsum("nk,nkd->nd", sel, cand))


def _envelope_slope(bin_x: np.ndarray, env: np.ndarray, occ: np.ndarray) -> np.ndarray:
    """Least-squares slope dy/dx of the envelope over the occupied bins (0 with fewer than two)."""
    wgt = occ.astype(float)
    n = np.maximum(wgt.sum(-1), 1.0)
    xm = (wgt * bin_x).sum(-1) / n
    e = np.where(occ, env, 0.0)
    ym = (wgt * e).sum(-1) / n
    dx = (bin_x - xm[..., None]) * wgt
    sxx = (dx * dx).sum(-1)
    sxy = (dx * (e - ym[..., None])).sum(-1)
    return np.where(sxx > 1e-12, sxy / np.maximum(sxx, 1e-12), 0.0)


def _patch_mean(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    n = mask.sum(-1)
    return np.where(n > 0, np.where(mask, values, 0.0).sum(-1) / np.maximum(n, 1), 0.0)
