"""Checking predicted grasps and suctions on the scene meshes: the inputs of the AP metrics.

Built on the label machinery of :mod:`perception.labels` (mesh surface samples with exact normals,
the model-free hand and cup collision tests, the seal score with ring completeness), so a prediction
is judged by the rules its training labels came from.

Grasp (GraspNet-1Billion's minimum friction): in the hand frame of ``T_world_tcp`` (x across the
pads, y closing, z approach) the surface samples between the pads (``|x| <= pad_half_width``,
``|y| <= width / 2``, ``z`` from the palm to the fingertips) are what the jaws squeeze. No sample
there, samples of two objects there, a finger, the housing or its approach sweep holding a sample
(``perception.grasp_proposals.gripper_in_collision``; the housing on 5 mm voxels of the samples, as
the labels), or a fingertip / the housing face below the
table top: the grasp fails at every friction (``inf``). Otherwise the contacts are the extreme
samples along -y and +y; each contact normal is the mean outward normal of the samples within
``contact_band_m`` of that extreme, and with ``beta`` the larger angle between the pad's push (+y at
the -y contact, -y at the +y one) and the inward contact normal, two-finger force closure holds for
``mu >= tan(beta)``: the minimum friction (``inf`` when ``beta >= 90 deg``).

Suction (SuctionNet-1Billion's seal x wrench): the cup centre is the pose's origin, its approach the
pose's z. The object is that of the nearest mesh sample (none within ``2 x suction_spacing`` of the
centre: quality 0). Seal: the paper's seal score on the mesh samples of that object
(``perception.suction_proposals.seal_scores`` with the ring projected on the samples, as the
labels); 0 on porous objects, where the cup or housing would meet the table or the clutter
(``cup_in_collision``). Wrench: gravity on the held object pulls at its centre of mass, a lever
``d`` [m] from the cup axis; the cup resists a moment up to ``F_hold x r_cup`` (hold force x cup
radius), so ``wrench = max(0, 1 - m g d / (F_hold r_cup))``. Quality = seal x wrench (seal only with
``network.eval.wrench: false``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree

from executive.config import PgsConfig
from perception.geometry import voxel_downsample
from perception.grasp_proposals import gripper_in_collision
from perception.labels import surface_samples
from perception.suction_proposals import cup_in_collision, project_ring_cloud, seal_scores
from perception.tool_geometry import GripperGeometry, SuctionGeometry, gripper_geometry, suction_geometry

GRAVITY = 9.81  # [m/s^2]
#: [m] voxels of the samples the housing test runs on (as perception.labels)
HOUSING_VOXEL_M = 0.005
#: A contact's normal: the mean of the band's normals within this (cosine) of the one best turned to the pad.
_FACE_COS = 0.05


def _face_cos(cos: np.ndarray) -> float:
    """The cosine between the pad's push and the contact normal: the mean over the band's samples
    within :data:`_FACE_COS` of the best-aligned one (a flat pad meets a convex edge on its best face)."""
    best = float(cos.max())
    return float(cos[cos >= best - _FACE_COS].mean())


class MeshJudge:
    """The checks of one scene: ``meshes`` (world-frame trimeshes, one per object), ``porous`` (K,),
    ``mass`` (K,) [kg], ``com`` (K, 3) [m] centres of mass; settings from ``cfg`` (tools, labels,
    ``network.eval``); ``rng`` draws the surface samples."""

    def __init__(self, cfg: PgsConfig, meshes: Sequence, porous: np.ndarray, mass: np.ndarray, com: np.ndarray,
                 rng: np.random.Generator, gripper: GripperGeometry | None = None, cup: SuctionGeometry | None = None):
        self.cfg = cfg
        self.ecfg = cfg.network.eval
        self.pcfg = cfg.proposals
        self.gripper = gripper or gripper_geometry()
        self.cup = cup or suction_geometry(cfg.robot.suction_cup_radius)
        self.porous = np.asarray(porous, dtype=bool)
        self.mass = np.asarray(mass, dtype=float)
        self.com = np.asarray(com, dtype=float).reshape(-1, 3)
        self.pts, self.nrm, self.obj = surface_samples(list(meshes), self.ecfg.sample_spacing_m, rng)
        self.tree = cKDTree(self.pts)
        self.coarse = voxel_downsample(self.pts, HOUSING_VOXEL_M)[0] if len(self.pts) else self.pts
        self.coarse_tree = cKDTree(self.coarse)
        sp = self.pcfg.labels.suction_spacing
        self.s_pts, _, self.s_obj = surface_samples(list(meshes), sp, rng)
        self.s_tree = cKDTree(self.s_pts)

    # -- grasps ---------------------------------------------------------------------------------
    def grasp_min_friction(self, T_world_tcp: np.ndarray, width: np.ndarray) -> np.ndarray:
        """(G,) minimum friction coefficient of each grasp (``inf``: fails at any friction); see the module doc."""
        T = np.asarray(T_world_tcp, dtype=float).reshape(-1, 4, 4)
        w = np.clip(np.asarray(width, dtype=float).reshape(-1), 0.0, self.gripper.max_opening)
        out = np.full(len(T), np.inf)
        if len(T) == 0 or len(self.pts) == 0:
            return out
        g = self.gripper
        owner = np.full(len(T), -1, dtype=np.int64)
        half_len = 0.5 * (g.tip_z - g.palm_z)
        centres = T[:, :3, :3] @ np.array([0.0, 0.0, 0.5 * (g.tip_z + g.palm_z)]) + T[:, :3, 3]
        radius = np.sqrt(g.pad_half_width ** 2 + (w / 2) ** 2 + half_len ** 2) + 1e-6
        band = self.ecfg.contact_band_m
        for i in range(len(T)):
            near = np.asarray(self.tree.query_ball_point(centres[i], float(radius[i])), dtype=np.int64)
            if len(near) == 0:
                continue
            local = (self.pts[near] - T[i, :3, 3]) @ T[i, :3, :3]
            inside = (np.abs(local[:, 0]) <= g.pad_half_width) & (np.abs(local[:, 1]) <= w[i] / 2) & \
                     (local[:, 2] >= g.palm_z) & (local[:, 2] <= g.tip_z)
            if not inside.any():
                continue
            objs = np.unique(self.obj[near[inside]])
            if len(objs) != 1:
                continue  # two objects between the pads
            owner[i] = objs[0]
            y = local[inside, 1]
            n_local = self.nrm[near[inside]] @ T[i, :3, :3]  # outward normals in the hand frame
            # the -y pad pushes along +y against the inward normal -n of the contact (cos = -n_y); the +y
            # pad along -y (cos = n_y); at an edge the flat pad meets the face turned most toward it
            cos_lo = _face_cos(-n_local[y <= y.min() + band, 1])
            cos_hi = _face_cos(n_local[y >= y.max() - band, 1])
            cos_b = min(cos_lo, cos_hi)
            if cos_b > 1e-9:
                out[i] = np.sqrt(max(1.0 - cos_b ** 2, 0.0)) / cos_b
        ok = np.flatnonzero(np.isfinite(out))
        if len(ok):
            corners = np.stack([g.low_corners(o) for o in w[ok]])
            z = (np.einsum("nij,nkj->nki", T[ok, :3, :3], corners) + T[ok, None, :3, 3])[..., 2]
            bad = np.any(z < 0.0, axis=1)
            # fingers on the dense samples (another object between the pads collides); the housing and its
            # approach sweep on 5 mm voxels of them, as the labels test it
            bad |= gripper_in_collision(T[ok], w[ok], self.tree, self.pts, g, self.pcfg.grasp.approach_distance,
                                        housing=False, point_labels=self.obj, grasp_labels=owner[ok])
            bad |= gripper_in_collision(T[ok], w[ok], self.coarse_tree, self.coarse, g, self.pcfg.grasp.approach_distance,
                                        fingers=False)
            out[ok[bad]] = np.inf
        return out

    # -- suctions -------------------------------------------------------------------------------
    def suction_quality(self, T_world_tcp: np.ndarray, wrench: bool | None = None) -> np.ndarray:
        """(S,) quality in [0, 1] of each suction: seal x wrench (``wrench``: default
        ``network.eval.wrench``; False: the seal score alone); see the module doc."""
        T = np.asarray(T_world_tcp, dtype=float).reshape(-1, 4, 4)
        out = np.zeros(len(T))
        wrench = self.ecfg.wrench if wrench is None else wrench
        if len(T) == 0 or len(self.s_pts) == 0:
            return out
        scfg, lab, cup = self.pcfg.suction, self.pcfg.labels, self.cup
        p, a = T[:, :3, 3], T[:, :3, 2] / np.linalg.norm(T[:, :3, 2], axis=1, keepdims=True)
        d, j = self.s_tree.query(p, k=1, distance_upper_bound=2.0 * lab.suction_spacing)
        on = np.flatnonzero(np.isfinite(d))
        if len(on) == 0:
            return out
        obj = self.s_obj[j[on]]
        rho = 2.0 * lab.suction_spacing

        def projector(c, ax, cl, r, n):
            return project_ring_cloud(self.s_tree, self.s_pts, self.s_obj, c, ax, cl, r, n, rho, scfg.ring_max_depth)

        seal = seal_scores(projector, p[on], a[on], obj, cup.cup_radius, scfg).score
        seal[self.porous[obj]] = 0.0
        tilt_sin = np.sqrt(np.maximum(1.0 - a[on, 2] ** 2, 0.0))
        back = cup.cup_height + cup.tube_length
        housing_low = p[on, 2] - a[on, 2] * back - cup.housing_radius * tilt_sin
        cup_low = p[on, 2] - cup.cup_radius * tilt_sin
        seal[(housing_low < 0.0) | (cup_low < -1e-9)] = 0.0
        live = np.flatnonzero(seal > 0)
        if len(live):
            hit = cup_in_collision(T[on[live]], self.tree, self.pts, cup, scfg.cup_clearance, scfg.ring_max_depth,
                                   scfg.approach_distance)
            seal[live[hit]] = 0.0
        quality = seal
        if wrench:
            quality = seal * wrench_scores(p[on], a[on], self.mass[obj], self.com[obj], self.cfg.robot.suction_hold_force,
                                           cup.cup_radius)
        out[on] = quality
        return out


def wrench_scores(points: np.ndarray, approach: np.ndarray, mass: np.ndarray, com: np.ndarray, hold_force: float,
                  cup_radius: float) -> np.ndarray:
    """(S,) ``max(0, 1 - m g d / (F_hold r_cup))`` of suctions at ``points`` (S, 3) [m] along ``approach``
    (S, 3) on objects of ``mass`` (S,) [kg] with centres of mass ``com`` (S, 3) [m]: ``d`` is the centre
    of mass's distance from the cup axis, ``hold_force`` [N] and ``cup_radius`` [m] bound the moment the
    cup resists."""
    a = np.asarray(approach, dtype=float)
    a = a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), 1e-12)
    r = np.asarray(com, dtype=float) - np.asarray(points, dtype=float)
    lever = np.linalg.norm(r - np.sum(r * a, axis=-1, keepdims=True) * a, axis=-1)
    return np.clip(1.0 - np.asarray(mass, dtype=float) * GRAVITY * lever / (hold_force * cup_radius), 0.0, 1.0)
