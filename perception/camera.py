"""The pinhole model of the overhead depth camera, in the OpenCV convention.

Camera frame: z along the optical axis, x to the image's right, y down. Pixel ``(row, col)`` has its
centre at image coordinates ``(u, v) = (col, row)``; ``K`` maps camera coordinates to them:
``[u, v, 1]^T ~ K [x, y, z]^T``. ``depth`` is the camera-frame z [m] (not the ray length).

MuJoCo's camera looks along its -z with y up (``robot.world.R_WORLD_MJCAM``); its square pixels and
vertical field of view ``fovy`` give ``fx = fy = (H / 2) / tan(fovy / 2)`` and the principal point
at the image centre, ``cx = (W - 1) / 2``, ``cy = (H - 1) / 2`` in pixel-centre coordinates.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

#: OpenCV camera axes expressed in MuJoCo camera axes (x same, y and z flipped).
R_MJCAM_CV = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class PinholeCamera:
    """Image size [px], intrinsics ``K`` (3x3, pixels) and pose ``T_world_camera`` (4x4, OpenCV axes)."""

    width: int
    height: int
    K: np.ndarray = field(repr=False)
    T_world_camera: np.ndarray = field(repr=False)

    @classmethod
    def from_mujoco(cls, model: mujoco.MjModel, data: mujoco.MjData, camera: str, width: int, height: int) -> "PinholeCamera":
        """The camera ``camera`` of a model (after ``mj_forward``) rendered at ``width`` x ``height``."""
        cam = model.camera(camera)
        f = 0.5 * height / np.tan(np.radians(float(cam.fovy[0])) / 2.0)
        K = np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
        T = np.eye(4)
        T[:3, :3] = data.cam_xmat[cam.id].reshape(3, 3) @ R_MJCAM_CV
        T[:3, 3] = data.cam_xpos[cam.id]
        return cls(int(width), int(height), K, T)

    # -- geometry ---------------------------------------------------------------------------------
    def world_to_camera(self, p_world: np.ndarray) -> np.ndarray:
        """(N, 3) points [m] from world to camera coordinates."""
        R, t = self.T_world_camera[:3, :3], self.T_world_camera[:3, 3]
        return (np.asarray(p_world, float) - t) @ R

    def project(self, p_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image coordinates ``uv`` (N, 2: u = col, v = row, pixel centres at integers) and depth
        ``z`` (N,) [m] of world points."""
        pc = self.world_to_camera(np.atleast_2d(p_world))
        z = pc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = (pc[:, :2] / z[:, None]) * np.diag(self.K)[:2] + self.K[:2, 2]
        return uv, z

    def spheres_in_view(self, centres_world: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """(N,) bool: which spheres (world centres (N, 3), radii (N,) [m]) reach into the view frustum."""
        pc = self.world_to_camera(np.atleast_2d(centres_world))
        r = np.asarray(radii, float)
        tx = 0.5 * self.width / self.K[0, 0]
        ty = 0.5 * self.height / self.K[1, 1]
        x, y, z = pc[:, 0], pc[:, 1], pc[:, 2]
        outside = z < -r
        for t, c in ((tx, x), (tx, -x), (ty, y), (ty, -y)):
            outside |= (c - t * z) / np.sqrt(1.0 + t * t) > r
        return ~outside

    def spheres_in_view_of_box(self, centres_world: np.ndarray, radii: np.ndarray, box_lo, box_hi) -> np.ndarray:
        """(N,) bool: which spheres (world centres (N, 3), radii (N,) [m]) reach into the camera's view of
        the world box ``[box_lo, box_hi]`` [m]: the convex hull of the camera centre and the box. Only
        something in it can show inside the box or hide part of it from the camera; conservative near the
        hull's edges (a sphere is outside when it lies beyond one face plane by its radius)."""
        from scipy.spatial import ConvexHull

        key = (tuple(float(v) for v in box_lo), tuple(float(v) for v in box_hi))  # the camera is frozen
        cache = self.__dict__.setdefault("_view_hulls", {})
        if key not in cache:
            lo, hi = np.asarray(box_lo, float), np.asarray(box_hi, float)
            corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            cache[key] = ConvexHull(np.vstack([corners, self.T_world_camera[:3, 3]])).equations
        n, d = cache[key][:, :3], cache[key][:, 3]  # outward unit normals: n . x + d <= 0 inside
        signed = np.atleast_2d(centres_world) @ n.T + d
        return ~np.any(signed > np.asarray(radii, float)[:, None], axis=1)

    def pixel_of(self, p_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest pixel ``(rows, cols)`` (int arrays) of world points (may lie outside the image)."""
        uv, _ = self.project(p_world)
        return np.rint(uv[:, 1]).astype(int), np.rint(uv[:, 0]).astype(int)

    def pixel_rays(self) -> np.ndarray:
        """(H, W, 3) camera-frame direction of each pixel with z = 1 (so ``xyz = ray * depth``)."""
        fx, fy, cx, cy = self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2]
        cols, rows = np.meshgrid(np.arange(self.width, dtype=np.float64), np.arange(self.height, dtype=np.float64))
        return np.stack([(cols - cx) / fx, (rows - cy) / fy, np.ones_like(cols)], axis=-1)

    def backproject(self, depth: np.ndarray) -> np.ndarray:
        """(H, W, 3) camera-frame points [m] of a depth image (z = depth)."""
        return self.pixel_rays() * np.asarray(depth, np.float64)[..., None]

    def camera_to_world(self, p_cam: np.ndarray) -> np.ndarray:
        R, t = self.T_world_camera[:3, :3], self.T_world_camera[:3, 3]
        return np.asarray(p_cam, float) @ R.T + t

    # -- files ------------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """``camera.json`` content: ``width``, ``height``, ``K`` (3x3), ``T_world_camera`` (4x4)."""
        return {"width": self.width, "height": self.height, "K": np.asarray(self.K).tolist(),
                "T_world_camera": np.asarray(self.T_world_camera).tolist(),
                "frame": "OpenCV: z optical axis, x right, y down; pixel centres at integer (u=col, v=row)",
                "depth": "camera-frame z [m]"}

    @classmethod
    def from_dict(cls, data: dict) -> "PinholeCamera":
        return cls(int(data["width"]), int(data["height"]), np.asarray(data["K"], float), np.asarray(data["T_world_camera"], float))

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        return path

    @classmethod
    def load(cls, path: str | Path) -> "PinholeCamera":
        return cls.from_dict(json.loads(Path(path).read_text()))
