"""Synthetic table-top scenes with analytic targets, for the network's tests and benchmarks.

Boxes (yawed) and upright cylinders stand on the table (z = 0, world frame) under an overhead pinhole
camera (OpenCV frame: looking down, image x along world -y, image y along world -x). Each pixel's ray
is intersected with the objects and the table analytically, giving the organized XYZ image, the
class/instance images and the object centres; the cloud is a random subset of the valid pixels.
Per-point targets are geometric and simple, not physics-checked (that is the labels' job):

- grasp on a box whose short side b fits the gripper: closing across b, the TCP on the box's long
  axis at the point's position along it, 15 mm below the top (at most half the height deep), the
  approach tilted by the box's tilt angle toward its long axis; width b + 10 mm; score falls off
  toward the box's ends and with the tilt. On a thin cylinder: top-down, closing along world x.
- suction on a top face, at least a cup radius inside its edges: top-down; score falls off toward the edge.

This is not a simulator of the real sensor (no noise, no occlusion shadows of a second viewpoint).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .bins import pose_from_params


@dataclass(frozen=True)
class SynthObject:
    """``kind`` box: ``size`` (length, width, height) [m] along its local x, y, z, yawed by ``yaw`` [rad];
    cylinder: (radius, radius, height). ``center_xy`` [m] in world; ``tilt`` [rad]: grasp approach tilt."""

    kind: str
    center_xy: tuple[float, float]
    size: tuple[float, float, float]
    yaw: float
    tilt: float

    @property
    def center(self) -> np.ndarray:
        """The object's centroid in world [m]."""
        return np.array([self.center_xy[0], self.center_xy[1], self.size[2] / 2])


@dataclass(frozen=True)
class SynthCamera:
    position: tuple[float, float, float] = (0.62, 0.0, 1.30)  # [m]
    width: int = 1032  # [px]
    height: int = 772
    fovy_deg: float = 45.0

    @property
    def K(self) -> np.ndarray:
        f = (self.height / 2) / math.tan(math.radians(self.fovy_deg) / 2)
        return np.array([[f, 0, (self.width - 1) / 2], [0, f, (self.height - 1) / 2], [0, 0, 1.0]])

    @property
    def R_world_camera(self) -> np.ndarray:
        # columns: camera x (image right) = world -y, camera y (image down) = world -x, optical z = world -z
        return np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


@dataclass(frozen=True)
class SynthScene:
    """A rendered synthetic scene, shaped like the sensor's Capture plus ground truth."""

    objects: tuple[SynthObject, ...]
    xyz_world: np.ndarray  # (H, W, 3) float32 [m], 0 where invalid
    valid: np.ndarray  # (H, W) bool
    seg: np.ndarray  # (H, W) int32: 0 background, 1 table, 2.. objects in order
    K: np.ndarray
    cloud: np.ndarray  # (N, 3) float32 [m]
    cloud_pixel: np.ndarray  # (N, 2) int32 row, col
    cloud_object: np.ndarray  # (N,) int32: -1 table, k object index


TABLE_X = (0.19, 0.55)
TABLE_Y = (-0.60, 0.60)


def random_objects(n: int, rng: np.random.Generator, x_range=TABLE_X, y_range=TABLE_Y,
                   margin: float = 0.03) -> tuple[SynthObject, ...]:
    """``n`` non-overlapping boxes and upright cylinders on the table (bounding circles kept apart)."""
    objs: list[SynthObject] = []
    placed: list[tuple[float, float, float]] = []
    tries = 0
    while len(objs) < n and tries < 5000:
        tries += 1
        if rng.random() < 0.6:
            a, b = sorted(rng.uniform([0.03, 0.02], [0.14, 0.09]))[::-1]
            size = (a, b, rng.uniform(0.02, 0.07))
            kind, rad = "box", math.hypot(a, b) / 2
        else:
            r = rng.uniform(0.012, 0.035)
            size = (r, r, rng.uniform(0.03, 0.10))
            kind, rad = "cylinder", r
        x = rng.uniform(x_range[0] + rad + margin, x_range[1] - rad - margin)
        y = rng.uniform(y_range[0] + rad + margin, y_range[1] - rad - margin)
        if any(math.hypot(x - px, y - py) < rad + pr + 0.01 for px, py, pr in placed):
            continue
        placed.append((x, y, rad))
        objs.append(SynthObject(kind, (x, y), size, float(rng.uniform(-math.pi, math.pi)),
                                float(rng.uniform(-0.3, 0.3)) if kind == "box" else 0.0))
    return tuple(objs)


def _ray_box(o: np.ndarray, d: np.ndarray, obj: SynthObject) -> np.ndarray:
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    lo = -np.array([obj.size[0] / 2, obj.size[1] / 2, 0.0])
    hi = np.array([obj.size[0] / 2, obj.size[1] / 2, obj.size[2]])
    ol = (o - np.array([*obj.center_xy, 0.0])) @ R
    dl = d @ R
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dl
        t1 = (lo - ol) * inv
        t2 = (hi - ol) * inv
    tmin = np.nanmax(np.minimum(t1, t2), axis=-1)
    tmax = np.nanmin(np.maximum(t1, t2), axis=-1)
    hit = (tmax >= tmin) & (tmax > 0)
    return np.where(hit, np.maximum(tmin, 0.0), np.inf)


def _ray_cylinder(o: np.ndarray, d: np.ndarray, obj: SynthObject) -> np.ndarray:
    r, h = obj.size[0], obj.size[2]
    q = o[:2] - np.asarray(obj.center_xy)
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    b = 2 * (q[0] * d[:, 0] + q[1] * d[:, 1])
    cc = q @ q - r * r
    disc = b * b - 4 * a * cc
    t = np.full(len(d), np.inf)
    with np.errstate(invalid="ignore", divide="ignore"):
        t_side = (-b - np.sqrt(disc)) / (2 * a)
    z_side = o[2] + t_side * d[:, 2]
    side = (disc >= 0) & (z_side >= 0) & (z_side <= h) & (t_side > 0)
    t = np.where(side, t_side, t)
    t_top = (h - o[2]) / d[:, 2]
    p = o[:2] + t_top[:, None] * d[:, :2] - np.asarray(obj.center_xy)
    top = (np.sum(p * p, axis=1) <= r * r) & (t_top > 0)
    return np.where(top, np.minimum(t, t_top), t)


def render(objects: tuple[SynthObject, ...], rng: np.random.Generator, num_points: int = 16384,
           camera: SynthCamera = SynthCamera(), x_range=TABLE_X, y_range=TABLE_Y) -> SynthScene:
    """Ray-cast the scene into an organized XYZ image and sample the cloud from the table-volume pixels."""
    H, W = camera.height, camera.width
    K = camera.K
    u, v = np.meshgrid(np.arange(W), np.arange(H))
    rays_cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u, dtype=float)], axis=-1)
    d = rays_cam.reshape(-1, 3) @ camera.R_world_camera.T
    o = np.asarray(camera.position, dtype=float)
    t_table = -o[2] / d[:, 2]
    p_table = o + t_table[:, None] * d
    on_table = (p_table[:, 0] >= x_range[0]) & (p_table[:, 0] <= x_range[1]) & \
               (p_table[:, 1] >= y_range[0]) & (p_table[:, 1] <= y_range[1])
    best = np.where(on_table, t_table, np.inf)
    seg = np.where(on_table, 1, 0).astype(np.int32)
    for k, obj in enumerate(objects):
        t = _ray_box(o, d, obj) if obj.kind == "box" else _ray_cylinder(o, d, obj)
        closer = t < best
        best = np.where(closer, t, best)
        seg = np.where(closer, k + 2, seg)
    valid = np.isfinite(best)
    xyz = np.where(valid[:, None], o + np.where(valid, best, 0.0)[:, None] * d, 0.0).astype(np.float32)
    xyz_img, valid_img, seg_img = xyz.reshape(H, W, 3), valid.reshape(H, W), seg.reshape(H, W)
    flat = np.flatnonzero(valid)
    pick = rng.choice(flat, size=num_points, replace=len(flat) < num_points)
    pix = np.stack([pick // W, pick % W], axis=1).astype(np.int32)
    return SynthScene(objects, xyz_img, valid_img, seg_img, K, xyz[pick].astype(np.float32), pix,
                      (seg[pick] - 2).astype(np.int32))


@dataclass(frozen=True)
class SynthLabels:
    """Per cloud point: grasp (positive, T_world_tcp, width [m], score) and suction (positive, T, score)."""

    grasp_positive: np.ndarray
    grasp_pose: np.ndarray
    grasp_width: np.ndarray
    grasp_score: np.ndarray
    suction_positive: np.ndarray
    suction_pose: np.ndarray
    suction_score: np.ndarray


def analytic_labels(scene: SynthScene, max_width: float = 0.05, center_range: float = 0.04,
                    cup_radius: float = 0.01) -> SynthLabels:
    """The geometric per-point targets described in the module docstring."""
    P = scene.cloud.astype(np.float64)
    N = len(P)
    g_pos = np.zeros(N, bool)
    g_ctr = P.copy()
    g_ang = np.tile([0.0, math.pi / 2, 0.0], (N, 1))
    g_w = np.zeros(N)
    g_s = np.zeros(N)
    s_pos = np.zeros(N, bool)
    s_ang = np.tile([0.0, math.pi / 2, 0.0], (N, 1))
    s_s = np.zeros(N)
    for k, obj in enumerate(scene.objects):
        m = scene.cloud_object == k
        if not m.any():
            continue
        p = P[m]
        h = obj.size[2]
        depth = min(0.015, h / 2)
        top = p[:, 2] >= h - 1e-4
        rel = p[:, :2] - np.asarray(obj.center_xy)
        if obj.kind == "box":
            a, b = obj.size[0], obj.size[1]
            e_long = np.array([math.cos(obj.yaw), math.sin(obj.yaw)])
            e_short = np.array([-math.sin(obj.yaw), math.cos(obj.yaw)])
            s_along = np.clip(rel @ e_long, -(a / 2 - 0.005), a / 2 - 0.005)
            ctr = np.column_stack([obj.center_xy[0] + s_along * e_long[0], obj.center_xy[1] + s_along * e_long[1],
                                   np.full(len(p), h - depth)])
            if b + 0.01 <= max_width:
                # approach -z tilted toward the long axis; closing across the short side
                z = np.array([math.sin(obj.tilt) * e_long[0], math.sin(obj.tilt) * e_long[1], -math.cos(obj.tilt)])
                u = -z
                theta1 = math.atan2(u[1], u[0]) % (2 * math.pi) if abs(obj.tilt) > 1e-9 else 0.0
                theta2 = math.atan2(u[2], math.hypot(u[0], u[1]))
                theta3 = math.atan2(e_short[1], e_short[0])
                theta3 = (theta3 + math.pi / 2) % math.pi - math.pi / 2
                ok = np.all(np.abs(ctr - p) <= center_range - 1e-6, axis=1)
                idx = np.flatnonzero(m)[ok]
                g_pos[idx] = True
                g_ctr[idx] = ctr[ok]
                g_ang[idx] = (theta1, theta2, theta3)
                g_w[idx] = b + 0.01
                g_s[idx] = (1.0 - 0.5 * np.abs(s_along[ok]) / (a / 2)) * (1.0 - abs(obj.tilt))
            edge = np.minimum(a / 2 - np.abs(rel @ e_long), b / 2 - np.abs(rel @ e_short))
        else:
            r = obj.size[0]
            ctr = np.column_stack([np.full(len(p), obj.center_xy[0]), np.full(len(p), obj.center_xy[1]),
                                   np.full(len(p), h - depth)])
            if 2 * r + 0.01 <= max_width:
                ok = np.all(np.abs(ctr - p) <= center_range - 1e-6, axis=1)
                idx = np.flatnonzero(m)[ok]
                g_pos[idx] = True
                g_ctr[idx] = ctr[ok]
                g_ang[idx] = (0.0, math.pi / 2, 0.0)
                g_w[idx] = 2 * r + 0.01
                g_s[idx] = 0.9
            edge = r - np.linalg.norm(rel, axis=1)
        sok = top & (edge >= cup_radius)
        idx = np.flatnonzero(m)[sok]
        s_pos[idx] = True
        s_s[idx] = 0.6 + 0.4 * np.minimum(1.0, (edge[sok] - cup_radius) / 0.02)
    return SynthLabels(g_pos, pose_from_params(g_ctr, g_ang), np.clip(g_w, 0, max_width), g_s,
                       s_pos, pose_from_params(P, s_ang), s_s)


def instance_targets(scene: SynthScene) -> tuple[np.ndarray, np.ndarray]:
    """(instance (H, W) int32: 0 none, k + 1 object k; centre offsets (H, W, 3) float32 [m])."""
    inst = np.where(scene.seg >= 2, scene.seg - 1, 0).astype(np.int32)
    offsets = np.zeros(scene.xyz_world.shape, dtype=np.float32)
    for k, obj in enumerate(scene.objects):
        m = inst == k + 1
        offsets[m] = (obj.center - scene.xyz_world[m]).astype(np.float32)
    return inst, offsets


SMALL_TABLE_X = (0.25, 0.50)
SMALL_TABLE_Y = (-0.15, 0.15)


def synthetic_sample(rng: np.random.Generator, n_objects: int = 4, num_points: int = 1536,
                     camera: SynthCamera = SynthCamera((0.375, 0.0, 0.55), width=258, height=193), x_range=SMALL_TABLE_X,
                     y_range=SMALL_TABLE_Y) -> tuple[dict, SynthScene, SynthLabels]:
    """(on-disk sample dict, scene, labels) of a random scene; defaults: a small table and image, for tests."""
    from .dataset import sample_from_labels

    objs = random_objects(n_objects, rng, x_range=x_range, y_range=y_range)
    sc = render(objs, rng, num_points=num_points, camera=camera, x_range=x_range, y_range=y_range)
    lab = analytic_labels(sc)
    sample = sample_from_labels(sc.cloud, lab.grasp_positive, lab.grasp_pose, lab.grasp_width, lab.grasp_score,
                                lab.suction_positive, lab.suction_pose, lab.suction_score, sc.xyz_world, sc.valid,
                                sc.seg, [o.center for o in objs], cloud_pixel=sc.cloud_pixel)
    return sample, sc, lab


def tiny_network_config(ncfg, num_points: int = 1536):
    """A copy of a NetworkConfig with small model sizes (~1.5k points, narrow MLPs), for tests and demos."""
    import dataclasses

    pre = dataclasses.replace(
        ncfg.prehensile, num_points=num_points, sa_npoints=(256, 64), sa_radii_m=((0.02, 0.04), (0.04, 0.08)),
        sa_nsamples=((8, 16), (8, 16)), sa_mlps=(((16, 16, 32), (16, 16, 32)), ((32, 32, 64), (32, 32, 64))),
        fp_mlps=((32, 32), (64, 64)), head_channels=32)
    seg = dataclasses.replace(ncfg.segmentation, input_stride=2, channels=(8, 16, 16, 32, 32))
    return dataclasses.replace(ncfg, prehensile=pre, segmentation=seg)


# ------------------------------------------------------------------------------------------------
# Analytic evaluation of predicted grasps and suctions (the metrics' inputs) on synthetic scenes
# ------------------------------------------------------------------------------------------------
def _box_frame(obj: SynthObject) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    half = np.array([obj.size[0] / 2, obj.size[1] / 2, obj.size[2] / 2])
    return R, obj.center, half


def _box_contacts(p: np.ndarray, y: np.ndarray, obj: SynthObject):
    """(chord [m], inward normals at the +y and -y exits) of the line p + t y through the box, or None."""
    R, ctr, half = _box_frame(obj)
    pl, yl = R.T @ (p - ctr), R.T @ y
    if np.any(np.abs(pl) > half + 1e-9):
        return None
    normals, ts = [], []
    for sign in (1.0, -1.0):
        d = sign * yl
        with np.errstate(divide="ignore"):
            t = np.where(np.abs(d) > 1e-12, (np.sign(d) * half - pl) / d, np.inf)
        i = int(np.argmin(t))
        n_local = np.zeros(3)
        n_local[i] = -np.sign(d[i])  # inward normal of the exit face
        normals.append(R @ n_local)
        ts.append(t[i])
    return ts[0] + ts[1], normals


def _cylinder_contacts(p: np.ndarray, y: np.ndarray, obj: SynthObject):
    r, h = obj.size[0], obj.size[2]
    q = p[:2] - np.asarray(obj.center_xy)
    if q @ q > r * r or not 0.0 <= p[2] <= h:
        return None
    normals, ts = [], []
    for sign in (1.0, -1.0):
        d = sign * y
        a = d[0] ** 2 + d[1] ** 2
        t_side = np.inf
        if a > 1e-12:
            b = 2 * (q @ d[:2])
            t_side = (-b + math.sqrt(max(b * b - 4 * a * (q @ q - r * r), 0.0))) / (2 * a)
        t_cap = ((h if d[2] > 0 else 0.0) - p[2]) / d[2] if abs(d[2]) > 1e-12 else np.inf
        if t_side <= t_cap:
            e = q + t_side * d[:2]
            normals.append(-np.array([e[0], e[1], 0.0]) / max(np.linalg.norm(e), 1e-12))
            ts.append(t_side)
        else:
            normals.append(np.array([0.0, 0.0, -math.copysign(1.0, d[2])]))
            ts.append(t_cap)
    return ts[0] + ts[1], normals


def grasp_min_friction(scene: SynthScene, poses: np.ndarray, widths: np.ndarray, max_width: float = 0.05) -> np.ndarray:
    """(G,) smallest friction coefficient at which each grasp (T_world_tcp, opening width [m]) holds.

    The closing line through the TCP must cross an object (the TCP inside it) and the object's chord
    along it must fit the opening (chord <= width <= max_width, else the jaws collide: inf); with the
    two contacts' inward normals n1, n2 at angles b1, b2 to the closing line, two-finger force closure
    needs mu >= tan(max(b1, b2)). Approaches from below the table plane are inf. Collisions of the
    fingers with other objects or the table are not checked.
    """
    out = np.full(len(poses), np.inf)
    for g, (T, w) in enumerate(zip(np.asarray(poses), np.asarray(widths))):
        p, y, z = T[:3, 3], T[:3, 1] / np.linalg.norm(T[:3, 1]), T[:3, 2]
        if z[2] > 0 or w > max_width + 1e-9:
            continue
        for obj in scene.objects:
            hit = _box_contacts(p, y, obj) if obj.kind == "box" else _cylinder_contacts(p, y, obj)
            if hit is None:
                continue
            chord, (n_plus, n_minus) = hit
            if chord > w + 1e-9:
                break
            # the +y jaw pushes along -y at its contact: the friction cone must hold -y; the -y jaw holds +y
            cos_b = min(float(n_plus @ -y), float(n_minus @ y))
            if cos_b > 1e-6:
                out[g] = math.tan(math.acos(min(cos_b, 1.0)))
            break
    return out


def suction_quality(scene: SynthScene, poses: np.ndarray, cup_radius: float = 0.01, tol: float = 0.002) -> np.ndarray:
    """(S,) quality in [0, 1] of suction poses: the cup centre on a top face (within ``tol`` [m]) with the
    whole cup disc on the face gives cos(angle between the approach and the face's inward normal); else 0."""
    out = np.zeros(len(poses))
    for k, T in enumerate(np.asarray(poses)):
        p, z = T[:3, 3], T[:3, 2]
        for obj in scene.objects:
            if abs(p[2] - obj.size[2]) > tol:
                continue
            rel = p[:2] - np.asarray(obj.center_xy)
            if obj.kind == "box":
                c, s = math.cos(obj.yaw), math.sin(obj.yaw)
                lx, ly = rel @ np.array([c, s]), rel @ np.array([-s, c])
                edge = min(obj.size[0] / 2 - abs(lx), obj.size[1] / 2 - abs(ly))
            else:
                edge = obj.size[0] - float(np.linalg.norm(rel))
            if edge >= cup_radius:
                out[k] = max(0.0, float(-z[2]))
                break
    return out
