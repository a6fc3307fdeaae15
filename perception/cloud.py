"""Point-cloud steps after back-projection: cropping to the table volume and farthest point sampling.

The scene cloud is the valid world points inside the table volume (the table's rectangle, grown by
``sensor.crop_margin``, between the heights ``sensor.crop_z``), down-sampled to
``sensor.cloud_points`` by farthest point sampling (``fpsample``'s bucket sampler, deterministic) from
the pixels on every ``sensor.fps_input_stride``-th row and column while those hold at least
``MIN_POINTS_PER_SAMPLE`` points per sample (the sampling's time grows with the points it draws from;
at stride 2 the 1032 x 772 camera's are 2.8 mm apart on the table, 2.6 times faster, but what lies
between the grid's pixels, a thin wire, may be missed: the default, 1, draws from every pixel).
"""

from __future__ import annotations

import numpy as np

from executive.config import SensorConfig, TableConfig

#: The strided pixel grid is used only while it holds at least this many points per sample.
MIN_POINTS_PER_SAMPLE = 2


def table_volume_mask(xyz_world: np.ndarray, table: TableConfig, crop_z: tuple[float, float], margin: float = 0.0) -> np.ndarray:
    """Bool mask (shape of ``xyz_world[..., 0]``) of finite points inside the table volume [m]."""
    (x0, x1), (y0, y1) = table.x_range, table.y_range
    x, y, z = xyz_world[..., 0], xyz_world[..., 1], xyz_world[..., 2]
    with np.errstate(invalid="ignore"):
        return ((x >= x0 - margin) & (x <= x1 + margin) & (y >= y0 - margin) & (y <= y1 + margin)
                & (z >= crop_z[0]) & (z <= crop_z[1]))


def farthest_point_indices(points: np.ndarray, n: int, bucket_height: int = 7) -> np.ndarray:
    """Sorted indices of ``min(n, len(points))`` points chosen by farthest point sampling (fpsample's
    bucket sampler: deterministic, and within a percent of exact FPS's coverage). Fewer points than
    ``n``: all of them."""
    import fpsample

    m = len(points)
    if m <= n:
        return np.arange(m)
    pts = np.ascontiguousarray(points, dtype=np.float32)
    idx = fpsample.bucket_fps_kdline_sampling(pts, n, h=bucket_height, start_idx=0)
    return np.sort(np.asarray(idx, dtype=np.int64))


def scene_cloud(xyz_world: np.ndarray, valid: np.ndarray, table: TableConfig, cfg: SensorConfig) -> tuple[np.ndarray, np.ndarray]:
    """The down-sampled cloud of an organized world XYZ image: ``points`` (N, 3) float32 [m] and
    their ``pixels`` (N, 2) int (row, col), N <= ``cfg.cloud_points``."""
    keep = valid & table_volume_mask(xyz_world, table, cfg.crop_z, cfg.crop_margin)
    k = cfg.fps_input_stride
    if k > 1:
        on_grid = np.zeros(keep.shape, dtype=bool)
        on_grid[::k, ::k] = True
        if np.count_nonzero(keep & on_grid) >= MIN_POINTS_PER_SAMPLE * cfg.cloud_points:
            keep &= on_grid  # else (a coarse image) the sampling draws from every pixel
    rows, cols = np.nonzero(keep)
    pts = xyz_world[rows, cols]
    idx = farthest_point_indices(pts, cfg.cloud_points, cfg.fps_bucket_height)
    return pts[idx].astype(np.float32), np.stack([rows[idx], cols[idx]], axis=1).astype(np.int64)
