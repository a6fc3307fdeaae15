"""What a scorer is given: the world point cloud and, when known, the camera and the image behind it.

:class:`Observation` is built from a depth-sensor ``Capture`` (perception.sensor; read by attribute,
so this module does not import it), from a bare cloud, or from a ``cloud.npz`` written by
``pgs scene`` (with its ``camera.json``, ``depth.npy`` and ``seg.npy`` when they lie beside it).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Observation:
    """A scene as the proposal code sees it.

    ``points`` (N, 3) world [m]; ``viewpoint`` (3,) the camera centre in world (normals turn toward it);
    optional: ``normals`` (N, 3) unit outward normals known beforehand (e.g. exact mesh normals of a
    synthetic cloud; otherwise the scorer estimates them), ``point_seg`` (N,) the simulator's id per point (0 background, 1 table, 2.. objects; for
    the ``oracle`` segmentation only), ``depth`` (H, W) [m] and ``K`` (3, 3), ``T_world_camera`` (4, 4)
    (OpenCV camera frame) for drawing and the image form of pushes, ``xyz_image`` (H, W, 3) the
    organized world points (NaN where invalid; the suction ring test reads it at camera resolution),
    ``cloud_pixel`` (N, 2) row, col.
    """

    points: np.ndarray
    viewpoint: np.ndarray | None = None
    normals: np.ndarray | None = None
    point_seg: np.ndarray | None = None
    depth: np.ndarray | None = None
    K: np.ndarray | None = None
    T_world_camera: np.ndarray | None = None
    xyz_image: np.ndarray | None = None
    cloud_pixel: np.ndarray | None = None

    def __post_init__(self):
        pts = np.asarray(self.points)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"points must be N x 3, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("points must be finite (drop invalid pixels before scoring)")
        if self.normals is not None and np.shape(self.normals) != pts.shape:
            raise ValueError(f"normals must match points: {np.shape(self.normals)} for {pts.shape}")
        if self.point_seg is not None and np.shape(self.point_seg) != (len(pts),):
            raise ValueError(f"point_seg needs one id per point, got shape {np.shape(self.point_seg)} for {len(pts)} points")

    @property
    def has_camera(self) -> bool:
        return self.K is not None and self.T_world_camera is not None

    def project(self, p_world: np.ndarray) -> np.ndarray:
        """Pixel coordinates (..., 2) as (u = column, v = row) of world points (..., 3)."""
        if not self.has_camera:
            raise ValueError("this observation has no camera")
        T = np.asarray(self.T_world_camera)
        cam = (np.asarray(p_world, dtype=float) - T[:3, 3]) @ T[:3, :3]
        uvw = cam @ np.asarray(self.K).T
        return uvw[..., :2] / uvw[..., 2:3]

    @classmethod
    def from_capture(cls, capture) -> "Observation":
        """From a depth-sensor ``Capture`` (cloud, cloud_pixel, seg, depth, K, T_world_camera)."""
        pix = np.asarray(capture.cloud_pixel)
        seg = np.asarray(capture.seg)[pix[:, 0], pix[:, 1]] if getattr(capture, "seg", None) is not None else None
        T = np.asarray(capture.T_world_camera, dtype=float)
        xyz = np.array(capture.xyz_world, dtype=float)
        xyz[~np.asarray(capture.valid, dtype=bool)] = np.nan
        return cls(points=np.asarray(capture.cloud, dtype=float), viewpoint=T[:3, 3].copy(), point_seg=seg,
                   depth=np.asarray(capture.depth), K=np.asarray(capture.K, dtype=float), T_world_camera=T,
                   xyz_image=xyz, cloud_pixel=pix)

    @classmethod
    def from_cloud_file(cls, path: str | Path) -> "Observation":
        """From ``cloud.npz`` (key ``points``; optional ``pixels`` (N, 2) row, col and ``seg`` (N,) ids),
        with ``camera.json``, ``depth.npy`` and ``seg.npy`` of the same directory when present
        (``pgs scene`` output).

        Raises ``ValueError`` with one line naming the problem.
        """
        path = Path(path)
        try:
            data = np.load(path)
        except (OSError, ValueError) as e:
            raise ValueError(f"{path}: cannot read as .npz ({e})") from None
        if "points" not in data:
            raise ValueError(f"{path}: no 'points' array (keys: {', '.join(data.files) or 'none'})")
        pts = np.asarray(data["points"], dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"{path}: 'points' must be N x 3, got shape {pts.shape}")
        finite = np.all(np.isfinite(pts), axis=1)
        pts = pts[finite]
        pix = np.asarray(data["pixels"])[finite] if "pixels" in data.files else None
        K = T = depth = seg = None
        cam_file, depth_file, seg_file = path.with_name("camera.json"), path.with_name("depth.npy"), path.with_name("seg.npy")
        if cam_file.exists():
            cam = json.loads(cam_file.read_text())
            K, T = np.asarray(cam["K"], dtype=float), np.asarray(cam["T_world_camera"], dtype=float)
        if depth_file.exists():
            depth = np.load(depth_file)
        if "seg" in data.files:  # pgs scene writes each point's id beside the points
            seg = np.asarray(data["seg"])[finite]
        elif pix is not None and seg_file.exists():
            seg_img = np.load(seg_file)
            seg = seg_img[pix[:, 0], pix[:, 1]]
        viewpoint = T[:3, 3].copy() if T is not None else None
        xyz = depth_to_xyz(depth, K, T) if depth is not None and K is not None else None
        return cls(points=pts, viewpoint=viewpoint, point_seg=seg, depth=depth, K=K, T_world_camera=T, xyz_image=xyz,
                   cloud_pixel=pix)


def depth_to_xyz(depth: np.ndarray, K: np.ndarray, T_world_camera: np.ndarray) -> np.ndarray:
    """World points (H, W, 3) [m] of a depth image (camera z [m], 0 = invalid -> NaN)."""
    d = np.asarray(depth, dtype=float)
    rows, cols = np.mgrid[0:d.shape[0], 0:d.shape[1]]
    cam = np.stack([(cols - K[0, 2]) / K[0, 0] * d, (rows - K[1, 2]) / K[1, 1] * d, d], axis=-1)
    xyz = cam @ np.asarray(T_world_camera)[:3, :3].T + np.asarray(T_world_camera)[:3, 3]
    xyz[d <= 0] = np.nan
    return xyz
