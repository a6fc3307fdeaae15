"""One capture of the overhead depth sensor, and its files.

:class:`Capture` is what perception works from (the Sensor contract): the depth image, its organized
world XYZ image, ground-truth instance masks and the down-sampled world cloud. :func:`write_capture`
writes the ``pgs scene`` files: ``depth.npy`` / ``depth.png``, ``seg.npy`` / ``seg.png``,
``camera.json`` and ``cloud.npz`` (``points`` N x 3 float32 world [m]; also ``pixels`` N x 2 (row, col)
and ``seg`` N, the instance id of each point).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from PIL import Image

from perception.camera import PinholeCamera

#: Segmentation ids: 0 background (and robot, bins), 1 the table, 2.. objects in scene order.
SEG_BACKGROUND = 0
SEG_TABLE = 1
SEG_FIRST_OBJECT = 2


@dataclass(frozen=True)
class Capture:
    """One overhead capture (arrays are H x W images unless noted).

    ``depth``: float32 [m], camera-frame z, 0 where invalid; ``xyz_world``: float32 H x W x 3 [m],
    NaN where invalid; ``valid``: bool; ``seg``: int32 ground-truth instance ids (0 background,
    1 table, 2.. objects in scene order; independent of depth validity; None when the capture was
    taken without them, ``DepthSensor.capture(object_ids=False)``); ``K``: 3x3;
    ``T_world_camera``: 4x4 (OpenCV axes); ``cloud``: N x 3 float32 world [m], cropped to the table
    volume and farthest-point sampled; ``cloud_pixel``: N x 2 int (row, col) of each cloud point.
    """

    depth: np.ndarray = field(repr=False)
    xyz_world: np.ndarray = field(repr=False)
    valid: np.ndarray = field(repr=False)
    seg: np.ndarray | None = field(repr=False)
    K: np.ndarray = field(repr=False)
    T_world_camera: np.ndarray = field(repr=False)
    cloud: np.ndarray = field(repr=False)
    cloud_pixel: np.ndarray = field(repr=False)
    width: int
    height: int
    noise: bool = False  # whether the noise model was applied

    @property
    def camera(self) -> PinholeCamera:
        return PinholeCamera(self.width, self.height, self.K, self.T_world_camera)

    @property
    def cloud_seg(self) -> np.ndarray:
        """(N,) int32 instance id of each cloud point (from ``seg``)."""
        if self.seg is None:
            raise ValueError("this capture was taken without the simulator's object ids (object_ids=False): no seg")
        return self.seg[self.cloud_pixel[:, 0], self.cloud_pixel[:, 1]]


# ------------------------------------------------------------------------------------------------
# Pictures and files
# ------------------------------------------------------------------------------------------------
def depth_image(depth: np.ndarray, valid: np.ndarray | None = None, focus: np.ndarray | None = None) -> np.ndarray:
    """(H, W, 3) uint8 picture of a depth image: near bright yellow to far dark blue (matplotlib
    ``viridis`` reversed), invalid pixels black. The colour range spans the depths of the ``focus``
    pixels (bool mask, e.g. the table volume; default all valid ones); nearer ones saturate."""
    from matplotlib import colormaps

    valid = (depth > 0) if valid is None else valid
    focus = valid if focus is None or not (focus & valid).any() else (focus & valid)
    img = np.zeros((*depth.shape, 3), np.uint8)
    if valid.any():
        lo, hi = np.percentile(depth[focus], [0.2, 99.8])
        t = np.clip((depth - lo) / max(hi - lo, 1e-6), 0.0, 1.0)
        rgb = colormaps["viridis_r"](t)[..., :3]
        img[valid] = (rgb[valid] * 255).astype(np.uint8)
    return img


def seg_palette(n: int) -> np.ndarray:
    """(n, 3) uint8 colours for ids 0..n-1: black background, grey table, distinct object colours."""
    from matplotlib import colormaps

    pal = np.zeros((max(n, 2), 3), np.uint8)
    pal[SEG_TABLE] = (110, 110, 110)
    cmap = colormaps["tab20"]
    for i in range(SEG_FIRST_OBJECT, n):
        k = i - SEG_FIRST_OBJECT
        pal[i] = (np.asarray(cmap((k * 7) % 20)[:3]) * 255).astype(np.uint8)
    return pal


def seg_image(seg: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 picture of a segmentation image."""
    return seg_palette(int(seg.max()) + 1)[seg]


def write_capture(capture: Capture, out_dir: str | Path) -> list[Path]:
    """Write ``depth.npy``, ``depth.png``, ``seg.npy``, ``seg.png``, ``camera.json``, ``cloud.npz``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / n for n in ("depth.npy", "depth.png", "seg.npy", "seg.png", "camera.json", "cloud.npz")]
    np.save(paths[0], capture.depth.astype(np.float32))
    focus = np.zeros_like(capture.valid)
    focus[capture.cloud_pixel[:, 0], capture.cloud_pixel[:, 1]] = True
    Image.fromarray(depth_image(capture.depth, capture.valid, focus)).save(paths[1])
    np.save(paths[2], capture.seg.astype(np.int32))
    Image.fromarray(seg_image(capture.seg)).save(paths[3])
    capture.camera.save(paths[4])
    np.savez(paths[5], points=capture.cloud.astype(np.float32), pixels=capture.cloud_pixel.astype(np.int32),
             seg=capture.cloud_seg.astype(np.int32))
    return paths
