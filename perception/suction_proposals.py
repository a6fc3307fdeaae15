"""Per-point suction proposals: the paper's seal score (after Dex-Net 3.0), the Normal-STD baseline, and
a collision test of the cup body.

Seal score (paper, section IV): the cup's rim, a ring of radius ``r`` about the contact point in the
plane normal to the suction direction ``M1`` (= the inward surface normal), is projected along ``M1``
onto the local surface; a plane is fitted by least squares to the ``n`` projected points and

    S = exp(-b * sigma) * cos(M, M1),

with ``sigma`` the RMS distance of the projected points to the plane (the standard deviation of the
paper's projection distances: the least-squares residuals have zero mean) and ``M`` the plane's
inward normal. Ring completeness (SuctionNet-1Billion): a ring point whose ray meets no surface of
the same object within ``ring_max_depth`` of the ring plane is a gap (the rim hangs over an edge, a
hole or a neighbour) and the seal score is 0; with ``interior_ring`` a ring at ``r / 2`` must also
meet the surface (a hole under the cup leaks). A rim the surface bends out of plane by more than
``ring_max_warp`` (a saddle fitted to the rings, :func:`ring_warp`: the side of a can or a lying
bottle) leaks too, and so does a rim with a point farther than ``ring_max_bump`` from the fitted
plane (a ridge under the lip: a wire lying across the object): the score is 0. The projection reads
the organized XYZ image when there is one (camera resolution); on a bare cloud it takes the mean
depth of the points within ``ring_search_radius`` (at least twice the mean point spacing) of each ray.

Normal-STD baseline: ``exp(-normal_std_b * s)`` with ``s`` the RMS angle [rad] between the normals
within the cup radius and their mean (no ring, no gaps).

Collision: no point may lie inside the cup (beyond ``ring_max_depth`` behind the face: taller things
in the rim), the tube, the housing (its circumscribed cylinder) or their sweep over the last
``approach_distance`` of a straight approach.

Each proposal is ``T_world_tcp``: origin at the cup face centre, z = ``M1``, or with the seal score
and ``cup_axis: rim`` z = ``M``, the rim plane's inward normal (the point normal, from the few cloud
points around the contact, errs a few degrees more than the plane fitted to the rim, and a cup
tilted on a flat top pulls at one edge of it). With the seal score the face lies on the rim's
plane: the contact point moved along ``M1`` by the rim's mean depth (``SealResult.rim_depth``, below
the crown of a convex surface), where the lip meets the surface all round; with Normal-STD it is the
contact point. The score is the paper's either way; proposals (not the labels, which call
:func:`seal_scores` themselves) also need a ring ``edge_margin`` wider than the cup to lie on the
surface, so the lip keeps clear of the face's edge (score 0 otherwise).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from executive.config import SuctionProposalConfig
from perception.geometry import frames_from_axes, normalize, orthonormal_basis, voxel_downsample
from perception.nms import pose_nms
from perception.tool_geometry import SuctionGeometry

#: Cloud points examined per ring point (nearest first).
_RAY_NEIGHBOURS = 8
#: Label of an image point with no cloud point near it (never an instance's).
_NO_LABEL = -(1 << 40)
#: Voxel [m] of the cloud the housing part of the collision test runs on.
_HOUSING_VOXEL = 0.005


@dataclass(frozen=True)
class SuctionProposals:
    """Suctions, best first: ``T_world_tcp`` (n, 4, 4) (z = approach into the surface), ``score`` (n,),
    ``instance`` (n,) the instance id, ``point_index`` (n,) the cloud point each one sits on."""

    T_world_tcp: np.ndarray
    score: np.ndarray
    instance: np.ndarray
    point_index: np.ndarray

    def __len__(self) -> int:
        return len(self.score)

    def take(self, idx: np.ndarray) -> "SuctionProposals":
        idx = np.asarray(idx, dtype=int)
        return SuctionProposals(self.T_world_tcp[idx], self.score[idx], self.instance[idx], self.point_index[idx])

    @staticmethod
    def empty() -> "SuctionProposals":
        return SuctionProposals(np.zeros((0, 4, 4)), np.zeros(0), np.zeros(0, dtype=int), np.zeros(0, dtype=int))


@dataclass(frozen=True)
class SealResult:
    """Per candidate: ``score`` S (0 where the ring is incomplete, warped or bumped), ``complete`` (ring and
    interior met the surface), ``sigma`` [m] plane-fit RMS, ``cos`` = cos(M, M1), ``warp`` [m] the
    rim's saddle deviation from a plane (inf where incomplete), ``rim_depth`` [m] how far beyond the
    contact point along the approach the rim meets the surface on average (> 0 on a convex surface,
    where the lip touches below the crown; 0 where incomplete), ``bump`` [m] the largest distance of
    a rim point from the fitted plane (a ridge or a step under the lip: a wire lying on the object;
    inf where incomplete), ``axis`` (m, 3) the fitted plane's inward normal M (unit, on the approach's
    side; the approach itself where incomplete)."""

    score: np.ndarray
    complete: np.ndarray
    sigma: np.ndarray
    cos: np.ndarray
    warp: np.ndarray
    rim_depth: np.ndarray
    bump: np.ndarray
    axis: np.ndarray


def ring_warp(contacts: np.ndarray, centres: np.ndarray, approach: np.ndarray, radius: float) -> np.ndarray:
    """How far [m] a rim of ``radius`` on the surface the contacts sample departs from a plane.

    A quadric ``w = a + b u + c v + m (u^2 + v^2) + p (u^2 - v^2) + q 2uv`` is fitted by least squares
    to the contacts ``(m, n, 3)`` in the frame of each candidate (``u, v`` across ``approach``, ``w``
    along it). On a circle of radius ``rho`` the quadric is a plane plus the saddle
    ``rho^2 (p cos 2t + q sin 2t)``: a rim on it deviates ``rho^2 sqrt(p^2 + q^2)`` from the best plane
    (a cylinder of radius R: ``rho^2 / 4R``; a sphere: 0, its rim is a planar circle). A lip stiffer
    than that deviation leaks. With one ring only (all contacts at one radius) the ``m`` term is the
    constant and is left out."""
    e1, e2 = orthonormal_basis(approach)
    d = contacts - centres[:, None, :]
    u, v = np.einsum("mnd,md->mn", d, e1), np.einsum("mnd,md->mn", d, e2)
    w = np.einsum("mnd,md->mn", d, approach)
    cols = [np.ones_like(u), u, v, u * u - v * v, 2.0 * u * v]
    r2 = u * u + v * v
    if np.ptp(r2) > 0.01 * radius**2:
        cols.append(r2)
    A = np.stack(cols, axis=2)
    AtA = np.einsum("mni,mnj->mij", A, A) + 1e-12 * np.eye(A.shape[2])
    coef = np.linalg.solve(AtA, np.einsum("mni,mn->mi", A, w)[..., None])[..., 0]
    return radius**2 * np.hypot(coef[:, 3], coef[:, 4])


def project_ring_cloud(
    tree: cKDTree,
    points: np.ndarray,
    labels: np.ndarray | None,
    centres: np.ndarray,
    approach: np.ndarray,
    centre_labels: np.ndarray | None,
    radius: float,
    n_samples: int,
    search_radius: float,
    max_depth: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Project rings onto the cloud surface along their approach.

    Args:
        centres: (m, 3) ring centres; approach: (m, 3) unit directions into the surface (``M1``).
        labels / centre_labels: only points of the centre's label count (None: any point).
        radius: ring radius [m]; n_samples: points on the ring.
        search_radius: a ray takes cloud points within this of it [m]; max_depth: and within this
            of the ring plane along the ray [m].

    Returns ``(contacts (m, n, 3), hit (m, n) bool)``; a contact is the ring point moved along the
    approach by the mean depth of the surface points around its ray (undefined where ``hit`` is False).
    """
    m = len(centres)
    e1, e2 = orthonormal_basis(approach)
    phi = np.arange(n_samples) * 2 * np.pi / n_samples
    ring = centres[:, None, :] + radius * (np.cos(phi)[None, :, None] * e1[:, None, :] + np.sin(phi)[None, :, None] * e2[:, None, :])
    q = ring.reshape(-1, 3)
    k = min(_RAY_NEIGHBOURS, tree.n)
    dist, idx = tree.query(q, k=k, distance_upper_bound=float(np.hypot(search_radius, max_depth)))
    if k == 1:
        dist, idx = dist[:, None], idx[:, None]
    ok = np.isfinite(dist)
    idx = np.where(ok, idx, 0)
    a = np.repeat(approach, n_samples, axis=0)
    vec = points[idx] - q[:, None, :]
    t = np.einsum("qkd,qd->qk", vec, a)
    perp2 = np.einsum("qkd,qkd->qk", vec, vec) - t**2
    ok &= (perp2 <= search_radius**2) & (np.abs(t) <= max_depth)
    if labels is not None and centre_labels is not None:
        ok &= labels[idx] == np.repeat(centre_labels, n_samples)[:, None]
    n_hit = ok.sum(axis=1)
    hit = n_hit > 0
    t_mean = np.where(ok, t, 0.0).sum(axis=1) / np.maximum(n_hit, 1)
    contacts = q + t_mean[:, None] * a
    return contacts.reshape(m, n_samples, 3), hit.reshape(m, n_samples)


def project_ring_image(
    xyz_image: np.ndarray,
    K: np.ndarray,
    T_world_camera: np.ndarray,
    label_of: Callable[[np.ndarray], np.ndarray],
    centres: np.ndarray,
    approach: np.ndarray,
    centre_labels: np.ndarray | None,
    radius: float,
    n_samples: int,
    max_depth: float,
    iterations: int = 2,
) -> tuple[np.ndarray, np.ndarray]:
    """Project rings onto the surface seen in an organized XYZ image (camera resolution, not the cloud's).

    Each ring point is looked up at its pixel; the surface point found there is moved along the
    approach and looked up again (``iterations`` times), so the contact lies on the ray along ``M1``
    rather than on the camera ray; a point found farther than a pixel's footprint from that ray is a
    miss. ``label_of(points (q, 3)) -> (q,)`` labels surface points (e.g. by
    their nearest cloud point); a ring point hits when its pixel is valid, its label is the centre's
    and it lies within ``max_depth`` of the ring plane. Returns ``(contacts (m, n, 3), hit (m, n))``.
    """
    m = len(centres)
    H, W = xyz_image.shape[:2]
    e1, e2 = orthonormal_basis(approach)
    phi = np.arange(n_samples) * 2 * np.pi / n_samples
    ring = centres[:, None, :] + radius * (np.cos(phi)[None, :, None] * e1[:, None, :] + np.sin(phi)[None, :, None] * e2[:, None, :])
    q = ring.reshape(-1, 3)
    a = np.repeat(approach, n_samples, axis=0)
    R, c = T_world_camera[:3, :3], T_world_camera[:3, 3]
    t = np.zeros(len(q))
    ok = np.zeros(len(q), dtype=bool)
    X = q.copy()
    for _ in range(iterations):
        cam = (q + t[:, None] * a - c) @ R
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = cam[:, :2] / cam[:, 2:3] * K[[0, 1], [0, 1]] + K[:2, 2]
        col, row = np.round(uv[:, 0]), np.round(uv[:, 1])
        ok = (cam[:, 2] > 0) & (col >= 0) & (col < W) & (row >= 0) & (row < H)
        col, row = np.where(ok, col, 0).astype(np.int64), np.where(ok, row, 0).astype(np.int64)
        X = xyz_image[row, col].astype(float)
        ok &= np.all(np.isfinite(X), axis=1)
        X = np.where(ok[:, None], X, q)
        t = np.where(ok, np.einsum("qd,qd->q", X - q, a), 0.0)
    # The surface point must lie on the ray along the approach, within a pixel's footprint of it (a
    # camera ray past an edge can land on the object while the approach ray misses it).
    depth = np.maximum((X - c) @ R[:, 2], 1e-6)
    footprint = depth / K[0, 0]
    off = X - q - t[:, None] * a
    ok &= np.einsum("qd,qd->q", off, off) <= footprint**2
    ok &= np.abs(t) <= max_depth
    if centre_labels is not None:
        ok &= label_of(X) == np.repeat(centre_labels, n_samples)
    contacts = q + t[:, None] * a
    return contacts.reshape(m, n_samples, 3), ok.reshape(m, n_samples)


def seal_scores(projector, centres: np.ndarray, approach: np.ndarray, centre_labels: np.ndarray | None,
                cup_radius: float, cfg: SuctionProposalConfig) -> SealResult:
    """The paper's seal score with the ring-completeness check, for m candidates (see module doc).

    ``projector(centres, approach, centre_labels, radius, n_samples) -> (contacts, hit)`` is
    :func:`project_ring_cloud` or :func:`project_ring_image` with their data bound.
    """
    contacts, hit = projector(centres, approach, centre_labels, cup_radius, cfg.ring_samples)
    complete = hit.all(axis=1)
    surface = contacts
    if cfg.interior_ring:
        inner, hit_in = projector(centres, approach, centre_labels, cup_radius / 2, max(cfg.ring_samples // 2, 3))
        complete &= hit_in.all(axis=1)
        surface = np.concatenate([contacts, inner], axis=1)
    warp = np.full(len(centres), np.inf)
    if np.any(complete):
        warp[complete] = ring_warp(surface[complete], centres[complete], approach[complete], cup_radius)
    mean = contacts.mean(axis=1, keepdims=True)
    d = contacts - mean
    cov = np.einsum("mni,mnj->mij", d, d) / contacts.shape[1]
    _, vecs = np.linalg.eigh(cov)
    plane_n = vecs[:, :, 0]
    plane_n *= np.where(np.sum(plane_n * approach, axis=1) > 0, -1.0, 1.0)[:, None]  # outward, against M1
    residual = np.einsum("mnd,md->mn", d, plane_n)
    sigma = np.sqrt(np.mean(residual**2, axis=1))
    cos = np.clip(-np.sum(plane_n * approach, axis=1), 0.0, 1.0)  # M = -plane_n
    bump = np.where(complete, np.max(np.abs(residual), axis=1), np.inf)
    sealed = complete & (warp <= cfg.ring_max_warp) & (bump <= cfg.ring_max_bump)
    score = np.where(sealed, np.exp(-cfg.b * sigma) * cos, 0.0)
    rim_depth = np.where(complete, np.einsum("mnd,md->m", contacts - centres[:, None, :], approach) / contacts.shape[1], 0.0)
    axis = np.where(complete[:, None], -plane_n, approach)
    return SealResult(score, complete, np.where(complete, sigma, np.inf), cos, warp, rim_depth, bump, axis)


def normal_std_scores(
    tree: cKDTree,
    normals: np.ndarray,
    labels: np.ndarray | None,
    centres: np.ndarray,
    centre_labels: np.ndarray | None,
    cup_radius: float,
    b: float,
    max_neighbours: int = 32,
) -> np.ndarray:
    """Normal-STD baseline: ``exp(-b * s)``, ``s`` the RMS angle [rad] of the normals within the cup
    radius about their mean (same label only)."""
    k = min(max_neighbours, tree.n)
    dist, idx = tree.query(centres, k=k, distance_upper_bound=cup_radius)
    if k == 1:
        dist, idx = dist[:, None], idx[:, None]
    ok = np.isfinite(dist)
    idx = np.where(ok, idx, 0)
    if labels is not None and centre_labels is not None:
        ok &= labels[idx] == centre_labels[:, None]
    n = normals[idx] * ok[..., None]
    mean = normalize(n.sum(axis=1))
    cos = np.clip(np.einsum("mkd,md->mk", normals[idx], mean), -1.0, 1.0)
    ang2 = np.where(ok, np.arccos(cos) ** 2, 0.0)
    s = np.sqrt(ang2.sum(axis=1) / np.maximum(ok.sum(axis=1), 1))
    return np.exp(-b * s)


def cup_in_collision(
    T_world_tcp: np.ndarray,
    tree: cKDTree,
    points: np.ndarray,
    geom: SuctionGeometry,
    clearance: float,
    face_tolerance: float,
    approach_distance: float,
    tree_coarse: cKDTree | None = None,
    points_coarse: np.ndarray | None = None,
) -> np.ndarray:
    """Whether the suction tool at each pose (N, 4, 4) holds a cloud point (N,) bool.

    In the TCP frame (z into the surface, 0 at the cup face), a point collides inside radius
    ``cup_radius + clearance`` from ``face_tolerance`` behind the face back over the cup, the tube
    (``tube_radius + clearance``) and the approach stroke, or inside the housing's circumscribed
    cylinder and its stroke (tested on the coarse cloud when given).
    """
    T = np.asarray(T_world_tcp, dtype=float)
    n = len(T)
    hit = np.zeros(n, dtype=bool)
    if n == 0:
        return hit
    z_cup = -(geom.cup_height + approach_distance)
    z_tube = -(geom.cup_height + geom.tube_length + approach_distance)
    r_cup, r_tube = geom.cup_radius + clearance, geom.tube_radius + clearance

    def _inside(tree_, pts_, z0, z1, radius, test):
        centre = T[:, :3, :3] @ np.array([0.0, 0.0, 0.5 * (z0 + z1)]) + T[:, :3, 3]
        lists = tree_.query_ball_point(centre, float(np.hypot(radius, 0.5 * (z1 - z0))))
        lens = np.fromiter((len(x) for x in lists), dtype=np.int64, count=n)
        if lens.sum() == 0:
            return
        flat = np.concatenate([np.asarray(x, dtype=np.int64) for x in lists if len(x)])
        owner = np.repeat(np.arange(n), lens)
        local = np.einsum("nji,nj->ni", T[owner, :3, :3], pts_[flat] - T[owner, :3, 3])
        rr = np.hypot(local[:, 0], local[:, 1])
        np.logical_or.at(hit, owner[test(rr, local[:, 2])], True)

    _inside(tree, points, z_tube, -face_tolerance, r_cup, lambda rr, z: (
        ((rr <= r_cup) & (z >= z_cup) & (z <= -face_tolerance)) | ((rr <= r_tube) & (z >= z_tube) & (z <= -face_tolerance))))
    z_house = z_tube - geom.housing_height
    tc, pc = (tree, points) if tree_coarse is None else (tree_coarse, points_coarse)
    _inside(tc, pc, z_house, z_tube + approach_distance, geom.housing_radius,
            lambda rr, z: (rr <= geom.housing_radius) & (z >= z_house) & (z <= z_tube + approach_distance))
    return hit


def propose_suctions(
    points: np.ndarray,
    normals: np.ndarray,
    labels: np.ndarray,
    cfg: SuctionProposalConfig,
    geom: SuctionGeometry,
    rng: np.random.Generator,
    xyz_image: np.ndarray | None = None,
    K: np.ndarray | None = None,
    T_world_camera: np.ndarray | None = None,
    tree: cKDTree | None = None,
    dense_points: np.ndarray | None = None,
    dense_labels: np.ndarray | None = None,
) -> tuple[SuctionProposals, np.ndarray]:
    """Suction proposals on the instances of a world cloud.

    Args:
        points: (N, 3) world [m]; normals: (N, 3) unit outward; labels: (N,) instance ids (< 0: table /
            noise, never a candidate, always an obstacle).
        cfg: the ``proposals.suction`` settings (``method`` seal | normal_std).
        geom: the suction tool (perception.tool_geometry.suction_geometry(cup_radius)).
        rng: picks the candidates when there are more than ``max_candidates`` object points.
        xyz_image, K, T_world_camera: the organized XYZ image (H, W, 3) world [m], NaN where invalid,
            and its camera. When given, rings are projected at camera resolution (a 16,384-point cloud
            over the table is ~6 mm apart, too sparse to see a gap under a 10 mm cup); otherwise onto
            the cloud, with the search radius raised to twice the mean point spacing.
        dense_points, dense_labels: the segmentation's labelled image voxels, to label image points.

    Returns ``(proposals, point_score)``: the collision-free candidates above ``threshold`` after NMS,
    and the score of every cloud point (N,) (0 for colliding candidates, table and noise; NaN for
    object points left out of a subsample).
    """
    pts = np.asarray(points, dtype=float)
    nrm = np.asarray(normals, dtype=float)
    labels = np.asarray(labels, dtype=np.int64)
    point_score = np.where(labels >= 0, np.nan, 0.0)
    cand = np.flatnonzero(labels >= 0)
    if len(cand) > cfg.max_candidates:
        cand = np.sort(rng.choice(cand, size=cfg.max_candidates, replace=False))
    if len(cand) == 0:
        return SuctionProposals.empty(), point_score
    tree = tree or cKDTree(pts)
    approach = -nrm[cand]  # M1
    axis = approach
    if cfg.method == "seal":
        proj = ring_projector(pts, labels, tree, cfg, xyz_image, K, T_world_camera, dense_points, dense_labels)
        seal = seal_scores(proj, pts[cand], approach, labels[cand], geom.cup_radius, cfg)
        score, rim_depth = seal.score, seal.rim_depth
        if cfg.cup_axis == "rim":
            # The rim's plane, fitted to the ring of surface points at the cup radius, is the surface the
            # lip meets; the point normal, from the few cloud points around the contact, errs more.
            axis = seal.axis
        live = np.flatnonzero(score > cfg.threshold)
        if cfg.edge_margin > 0.0 and len(live):
            # The lip must keep clear of the face's edge: a ring edge_margin wider than the cup lies on
            # the surface too (the image resolves edges to a pixel, and a held object sways).
            _, hit = proj(pts[cand[live]], axis[live], labels[cand[live]], geom.cup_radius + cfg.edge_margin, cfg.ring_samples)
            score[live[~hit.all(axis=1)]] = 0.0
    else:
        score = normal_std_scores(tree, nrm, labels, pts[cand], labels[cand], geom.cup_radius, cfg.normal_std_b)
        rim_depth = np.zeros(len(cand))
    e1, e2 = orthonormal_basis(axis)
    # The cup face sits where its lip meets the surface: on the rim's plane (below the crown of a
    # convex surface), so a lip that reaches seal_gap in front of the face touches all round.
    face = pts[cand] + np.clip(rim_depth, -cfg.ring_max_depth, cfg.ring_max_depth)[:, None] * approach
    T = frames_from_axes(e1, e2, axis, face)
    positive = score > cfg.threshold
    coarse = voxel_downsample(pts, _HOUSING_VOXEL)[0]
    collide = cup_in_collision(T[positive], tree, pts, geom, cfg.cup_clearance, cfg.ring_max_depth, cfg.approach_distance,
                               cKDTree(coarse), coarse)
    score[np.flatnonzero(positive)[collide]] = 0.0
    point_score[cand] = score
    keep = np.flatnonzero(score > cfg.threshold)
    order = keep[pose_nms(T[keep], score[keep], cfg.nms_distance, np.radians(cfg.nms_angle_deg), z_axis_only=True,
                          max_keep=cfg.max_proposals)]
    return SuctionProposals(T[order], score[order], labels[cand][order], cand[order]), point_score


def ring_projector(points, labels, tree: cKDTree, cfg: SuctionProposalConfig, xyz_image=None, K=None, T_world_camera=None,
                   dense_points=None, dense_labels=None):
    """The ring projection :func:`seal_scores` uses: onto the XYZ image when given, else onto the cloud.

    Image points take the label of the nearest labelled point: of ``dense_points`` (the segmentation's
    image voxels) when given, else of the cloud within three mean point spacings.
    """
    d_nn, _ = tree.query(points[:: max(1, len(points) // 2000)], k=2)
    spacing = float(np.mean(d_nn[:, 1])) if tree.n > 1 else 0.0
    if xyz_image is not None and K is not None and T_world_camera is not None:
        img = np.asarray(xyz_image, dtype=float)
        K, T = np.asarray(K, dtype=float), np.asarray(T_world_camera, dtype=float)
        if dense_points is not None and len(dense_points):
            ltree, lab = cKDTree(dense_points), np.asarray(dense_labels)
            d_dense, _ = ltree.query(dense_points[:: max(1, len(dense_points) // 2000)], k=2)
            reach = max(3.0 * float(np.mean(d_dense[:, 1])), 1e-3)
        else:
            ltree, lab, reach = tree, labels, max(3.0 * spacing, cfg.ring_search_radius)

        def label_of(X):
            d, i = ltree.query(X, k=1, distance_upper_bound=reach)
            return np.where(np.isfinite(d), lab[np.minimum(i, len(lab) - 1)], _NO_LABEL)

        return lambda c, a, cl, r, n: project_ring_image(img, K, T, label_of, c, a, cl, r, n, cfg.ring_max_depth)
    rho = max(cfg.ring_search_radius, 2.0 * spacing)
    return lambda c, a, cl, r, n: project_ring_cloud(tree, points, labels, c, a, cl, r, n, rho, cfg.ring_max_depth)
