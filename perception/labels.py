"""Dense training labels from ground truth: grasp and suction labels on the object meshes, projected
onto the visible cloud (what a dataset builder calls for each rendered scene).

Grasps (after GraspNet-1Billion / GPR's labelling): contacts sampled on each mesh; closing axes
along the inward normal and, when inside the friction cone, the nearest horizontal direction; the
opposite contact is where a ray along the axis leaves the mesh; pairs narrower than the stroke whose
normals both lie inside the friction cones of the axis are antipodal, with quality
``1 - tan(theta_max) / mu`` (theta_max: the larger angle between the axis and an inward normal). Each pair is tried at ``grasp_approaches`` approach directions about
its axis (within ``max_approach_tilt_deg`` of straight down) and ``grasp_offsets`` back along them
(plus the least offset that lifts the fingertips over the table, for thin objects lying flat), and
kept if the whole hand (fingers, housing, approach sweep) is free of the clutter's surface samples,
no other object lies between the pads and every fingertip clears the table.

Suction (the paper's dataset section): dense samples of each mesh with their exact normals get the
seal score of perception.suction_proposals (ring projected onto the mesh's own samples, plane fit,
``S = exp(-b sigma) cos(M, M1)``, ring completeness), 0 on porous objects and where the suction tool
would collide with the clutter or the table; ``S > threshold`` is a positive (the paper's ``u``).

Projection: a visible cloud point of object ``k`` takes the best grasp one of whose contacts lies
within ``label_radius`` of it, and the suction label of the nearest dense sample of ``k`` within it.
Inputs are trimesh meshes in their object frames with world poses, the visible cloud (N, 3) and its
per-point object index (-1: table or background).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from executive.config import ProposalsConfig
from perception.geometry import DOWN, frames_from_axes, orthonormal_basis, voxel_downsample
from perception.grasp_proposals import GraspProposals, gripper_in_collision
from perception.raycast import first_hits
from perception.suction_proposals import cup_in_collision, project_ring_cloud, seal_scores
from perception.tool_geometry import GripperGeometry, SuctionGeometry

#: Contacts stay at least this far [m] inside the pads' tips.
_PAD_EDGE = 0.0005
#: Voxel [m] of the clutter samples the housing test runs on.
_HOUSING_VOXEL = 0.005


@dataclass(frozen=True)
class GraspLabels:
    """Per visible point (N,): ``score`` (0 = negative), ``T_world_tcp`` (N, 4, 4) and ``width`` [m] of
    its best grasp (NaN where negative); ``grasps`` the collision-free mesh grasps behind them
    (``instance`` = object index)."""

    score: np.ndarray
    T_world_tcp: np.ndarray
    width: np.ndarray
    grasps: GraspProposals


@dataclass(frozen=True)
class SuctionLabels:
    """Per visible point (N,): ``score`` (seal score, 0 where it collides or leaks), ``approach`` (N, 3)
    (into the surface; NaN without a sample nearby), ``positive`` (score > threshold); and the dense
    mesh samples behind them: ``samples`` (M, 3), ``sample_normals`` (M, 3), ``sample_score`` (M,),
    ``sample_object`` (M,)."""

    score: np.ndarray
    approach: np.ndarray
    positive: np.ndarray
    samples: np.ndarray
    sample_normals: np.ndarray
    sample_score: np.ndarray
    sample_object: np.ndarray


def place_meshes(meshes: Sequence[trimesh.Trimesh], T_world_object: Sequence[np.ndarray]) -> list[trimesh.Trimesh]:
    """Copies of the meshes in the world frame."""
    out = []
    for m, T in zip(meshes, T_world_object):
        w = m.copy()
        w.apply_transform(np.asarray(T, dtype=float))
        out.append(w)
    return out


def surface_samples(meshes_world: Sequence[trimesh.Trimesh], spacing: float, rng: np.random.Generator):
    """Random surface samples about ``spacing`` [m] apart: points (M, 3), exact outward normals (M, 3),
    object index (M,)."""
    pts, nrm, obj = [], [], []
    for k, m in enumerate(meshes_world):
        n = max(int(np.ceil(m.area / spacing**2)), 16)
        p, face = trimesh.sample.sample_surface(m, n, seed=int(rng.integers(1 << 31)))
        pts.append(np.asarray(p))
        nrm.append(np.asarray(m.face_normals[face]))
        obj.append(np.full(len(p), k, dtype=np.int64))
    if not pts:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    return np.vstack(pts), np.vstack(nrm), np.concatenate(obj)


def _near_visible(points: np.ndarray, owner: np.ndarray, cloud: np.ndarray, point_object: np.ndarray,
                  radius: float) -> np.ndarray:
    """(n,) whether any of ``points`` (n, k, 3) lies within ``radius`` [m] of a visible cloud point of
    object ``owner`` (n,) (``point_object``: the object index of each cloud point, -1 none)."""
    out = np.zeros(len(points), dtype=bool)
    cloud, point_object = np.asarray(cloud), np.asarray(point_object)
    for k in np.unique(owner):
        mine = np.flatnonzero(owner == k)
        vis = cloud[point_object == k]
        if len(vis) == 0 or len(mine) == 0:
            continue
        d, _ = cKDTree(vis).query(points[mine].reshape(-1, 3), k=1, distance_upper_bound=radius * (1 + 1e-9) + 1e-12)
        out[mine] = np.isfinite(d).reshape(len(mine), -1).any(axis=1)
    return out


def mesh_antipodal_grasps(mesh_world: trimesh.Trimesh, obj: int, cfg: ProposalsConfig, geom: GripperGeometry,
                          rng: np.random.Generator) -> GraspProposals:
    """Antipodal grasp candidates on one mesh (world frame), before any collision test."""
    g, lab = cfg.grasp, cfg.labels
    p1, face = trimesh.sample.sample_surface(mesh_world, lab.grasp_samples_per_object, seed=int(rng.integers(1 << 31)))
    p1 = np.asarray(p1)
    n1 = np.asarray(mesh_world.face_normals[face])
    # Closing axes from each first contact: the inward normal, and the horizontal axis nearest to it
    # when that is inside the friction cone (top-down grasps close horizontally).
    horiz = -n1 * np.array([1.0, 1.0, 0.0])
    h_norm = np.linalg.norm(horiz, axis=1)
    horiz = horiz / np.maximum(h_norm, 1e-12)[:, None]
    h_ok = (h_norm > 1e-6) & (np.sum(horiz * -n1, axis=1) >= np.cos(np.arctan(g.friction)) + 1e-9)
    p1 = np.concatenate([p1, p1[h_ok]])
    n1 = np.concatenate([n1, n1[h_ok]])
    y = np.concatenate([-n1[: len(n1) - h_ok.sum()], horiz[h_ok]])  # closing axis, first contact -> second
    t, f2 = first_hits(p1 + 1e-6 * y, y, np.asarray(mesh_world.triangles), t_min=1e-6)
    ok = np.isfinite(t) & (t > 1e-4) & (t <= geom.max_opening - 2 * g.min_clearance)
    p1, n1, y, t, f2 = p1[ok], n1[ok], y[ok], t[ok], f2[ok]
    if len(p1) == 0:
        return GraspProposals.empty()
    p2 = p1 + t[:, None] * y
    n2 = np.asarray(mesh_world.face_normals[f2])
    # Friction-angle test at both contacts: the pads push along +y at p1 and -y at p2.
    cos1 = np.clip(np.sum(y * -n1, axis=1), -1.0, 1.0)
    cos2 = np.clip(np.sum(y * n2, axis=1), -1.0, 1.0)
    cos_min = np.minimum(cos1, cos2)
    tan_max = np.sqrt(np.maximum(1.0 - cos_min**2, 0.0)) / np.maximum(cos_min, 1e-9)
    quality = np.where(cos_min > 0, 1.0 - tan_max / g.friction, 0.0)
    good = quality > 0
    p1, p2, y, t, quality = p1[good], p2[good], y[good], t[good], quality[good]
    # Approaches about each axis, kept within the tilt limit from straight down.
    e1, e2 = orthonormal_basis(y)
    phi = np.arange(lab.grasp_approaches) * 2 * np.pi / lab.grasp_approaches
    a = np.cos(phi)[None, :, None] * e1[:, None, :] + np.sin(phi)[None, :, None] * e2[:, None, :]  # (n, A, 3)
    keep = a @ DOWN >= np.cos(np.radians(g.max_approach_tilt_deg)) - 1e-9
    pi, ai = np.nonzero(keep)
    if len(pi) == 0:
        return GraspProposals.empty()
    Z, Y = a[pi, ai], y[pi]
    X = np.cross(Y, Z)
    centre = 0.5 * (p1[pi] + p2[pi])
    width = np.minimum(t[pi] + 2 * g.width_margin, geom.max_opening)
    # Offsets back along the approach: the configured ones, and the least that lifts every fingertip
    # corner over the table (thin objects lying flat), while the contacts stay on the pads.
    corners = np.stack([geom.tip_corners(o) for o in width])  # (n, 8, 3) TCP frame
    R = np.stack([X, Y, Z], axis=-1)
    corner_z = np.einsum("nij,nkj->nki", R, corners)[..., 2] + centre[:, None, 2]
    lift = -Z[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        need = np.where(lift > 1e-3, (g.table_clearance - corner_z.min(axis=1)) / lift, np.inf) + 5e-4
    offsets = np.asarray(lab.grasp_offsets, dtype=float)
    off = np.concatenate([np.broadcast_to(offsets, (len(pi), len(offsets))), np.maximum(need, 0.0)[:, None]], axis=1)
    off_ok = off <= geom.tip_z - _PAD_EDGE
    ci, oi = np.nonzero(off_ok)
    pi, Z, Y, X, centre, width = pi[ci], Z[ci], Y[ci], X[ci], centre[ci], width[ci]
    T = frames_from_axes(X, Y, Z, centre - Z * off[ci, oi, None])
    contacts = np.stack([p1[pi], p2[pi]], axis=1)
    return GraspProposals(T, width, t[pi], quality[pi], np.full(len(pi), obj, dtype=np.int64), contacts)


def grasp_labels(
    meshes: Sequence[trimesh.Trimesh],
    T_world_object: Sequence[np.ndarray],
    cloud: np.ndarray,
    point_object: np.ndarray,
    cfg: ProposalsConfig,
    geom: GripperGeometry,
    rng: np.random.Generator,
    visible_only: bool = False,
) -> GraspLabels:
    """Collision-filtered antipodal grasps on the meshes, projected onto the visible cloud (see module doc).

    ``visible_only``: collision-test only the candidates with a contact within ``label_radius`` of a
    visible point of their object (the others cannot label a point): the per-point labels are the same,
    ``grasps`` then holds only those (what a dataset builder needs, several times faster in clutter).
    """
    world = place_meshes(meshes, T_world_object)
    scene_pts, _, scene_obj = surface_samples(world, cfg.labels.scene_spacing, rng)
    tree = cKDTree(scene_pts)
    found = [mesh_antipodal_grasps(m, k, cfg, geom, rng) for k, m in enumerate(world)]
    found = [f for f in found if len(f)]
    if found:
        cand = GraspProposals(*(np.concatenate([getattr(f, name) for f in found]) for name in
                                ("T_world_tcp", "width", "contact_width", "score", "instance", "contacts")))
        if visible_only:
            cand = cand.take(np.flatnonzero(_near_visible(cand.contacts, cand.instance, cloud, point_object,
                                                          cfg.labels.label_radius)))
    if found and len(cand):
        corners = np.stack([geom.low_corners(o) for o in cand.width])
        z = (np.einsum("nij,nkj->nki", cand.T_world_tcp[:, :3, :3], corners) + cand.T_world_tcp[:, None, :3, 3])[..., 2]
        free = np.all(z >= cfg.grasp.table_clearance - 1e-9, axis=1)
        free[free] = ~gripper_in_collision(cand.T_world_tcp[free], cand.width[free], tree, scene_pts, geom,
                                           cfg.grasp.approach_distance, housing=False, point_labels=scene_obj,
                                           grasp_labels=cand.instance[free])
        # The housing and its approach sweep on coarser samples (5 mm voxels): as precise there, far faster.
        coarse = voxel_downsample(scene_pts, _HOUSING_VOXEL)[0]
        free[free] = ~gripper_in_collision(cand.T_world_tcp[free], cand.width[free], cKDTree(coarse), coarse, geom,
                                           cfg.grasp.approach_distance, fingers=False)
        grasps = cand.take(np.flatnonzero(free))
    else:
        grasps = GraspProposals.empty()
    n = len(cloud)
    score, T_out, width = np.zeros(n), np.full((n, 4, 4), np.nan), np.full(n, np.nan)
    point_object = np.asarray(point_object)
    for k in np.unique(point_object[point_object >= 0]):
        mine = np.flatnonzero(grasps.instance == k)
        pts_k = np.flatnonzero(point_object == k)
        if len(mine) == 0 or len(pts_k) == 0:
            continue
        contact_tree = cKDTree(grasps.contacts[mine].reshape(-1, 3))
        lists = contact_tree.query_ball_point(np.asarray(cloud)[pts_k], cfg.labels.label_radius)
        for i, near in zip(pts_k, lists):
            if near:
                cands = mine[np.asarray(near) // 2]
                best = cands[np.argmax(grasps.score[cands])]
                score[i], T_out[i], width[i] = grasps.score[best], grasps.T_world_tcp[best], grasps.width[best]
    return GraspLabels(score, T_out, width, grasps)


def suction_labels(
    meshes: Sequence[trimesh.Trimesh],
    T_world_object: Sequence[np.ndarray],
    cloud: np.ndarray,
    point_object: np.ndarray,
    cfg: ProposalsConfig,
    geom: SuctionGeometry,
    rng: np.random.Generator,
    porous: Sequence[bool] | None = None,
    visible_only: bool = False,
) -> SuctionLabels:
    """Seal-score labels on dense mesh samples, projected onto the visible cloud (see module doc).

    ``visible_only``: score only the samples within ``label_radius`` of a visible point of their object
    (the others cannot label a point; their ``sample_score`` is 0): the per-point labels are the same.
    """
    scfg = cfg.suction
    world = place_meshes(meshes, T_world_object)
    pts, nrm, obj = surface_samples(world, cfg.labels.suction_spacing, rng)
    tree = cKDTree(pts)
    rho = 2.0 * cfg.labels.suction_spacing  # a disc this wide holds ~12 random samples: no false gaps

    def projector(c, a, cl, r, n):
        return project_ring_cloud(tree, pts, obj, c, a, cl, r, n, rho, scfg.ring_max_depth)

    approach = -nrm
    if visible_only:
        need = np.flatnonzero(_near_visible(pts[:, None], obj, cloud, point_object, cfg.labels.label_radius))
        score = np.zeros(len(pts))
        if len(need):
            score[need] = seal_scores(projector, pts[need], approach[need], obj[need], geom.cup_radius, scfg).score
    else:
        score = seal_scores(projector, pts, approach, obj, geom.cup_radius, scfg).score
    if porous is not None:
        score[np.asarray(porous, dtype=bool)[obj]] = 0.0
    e1, e2 = orthonormal_basis(approach)
    T = frames_from_axes(e1, e2, approach, pts)
    cand = np.flatnonzero(score > 0)
    # The tool's lowest point (the housing's rim, or the cup's) stays above the table.
    tilt_sin = np.sqrt(np.maximum(1.0 - approach[cand, 2] ** 2, 0.0))
    back = geom.cup_height + geom.tube_length  # cup face to the housing, along -approach
    housing_low = pts[cand, 2] - approach[cand, 2] * back - geom.housing_radius * tilt_sin
    cup_low = pts[cand, 2] - geom.cup_radius * tilt_sin
    table_hit = (housing_low < 0.0) | (cup_low < -1e-9)
    coll_pts = surface_samples(world, cfg.labels.scene_spacing, rng)[0]
    ctree = cKDTree(coll_pts)
    hit = table_hit.copy()
    hit[~table_hit] = cup_in_collision(T[cand[~table_hit]], ctree, coll_pts, geom, scfg.cup_clearance, scfg.ring_max_depth,
                                       scfg.approach_distance)
    score[cand[hit]] = 0.0
    n = len(cloud)
    out_score, out_app = np.zeros(n), np.full((n, 3), np.nan)
    point_object = np.asarray(point_object)
    for k in np.unique(point_object[point_object >= 0]):
        mine = np.flatnonzero(obj == k)
        pts_k = np.flatnonzero(point_object == k)
        if len(mine) == 0:
            continue
        d, j = cKDTree(pts[mine]).query(np.asarray(cloud)[pts_k], k=1, distance_upper_bound=cfg.labels.label_radius)
        ok = np.isfinite(d)
        out_score[pts_k[ok]] = score[mine[j[ok]]]
        out_app[pts_k[ok]] = approach[mine[j[ok]]]
    return SuctionLabels(out_score, out_app, out_score > scfg.threshold, pts, nrm, score, obj)
