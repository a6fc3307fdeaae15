"""The overhead depth sensor: MuJoCo offscreen depth and segmentation, the noise model, back-projection
and the scene cloud.

:class:`DepthSensor` keeps one ``mujoco.Renderer`` for its lifetime (creating one costs ~0.1 s) and
renders the ``overhead`` camera at ``world.camera.resolution``. MuJoCo's depth rendering returns the
distance along the optical axis (camera z, linearized from the z-buffer), which is the ``depth`` of
the contract; the tests check it against ``mj_ray`` on the same model. Depth outside
``[camera.near, camera.far]`` (the background) is invalid.
"""

from __future__ import annotations

import mujoco
import numpy as np

from executive.config import PgsConfig
from perception.camera import PinholeCamera
from perception.capture import SEG_BACKGROUND, SEG_FIRST_OBJECT, SEG_TABLE, Capture
from perception.cloud import scene_cloud
from perception.noise import apply_noise
from robot.world import OVERHEAD_CAMERA, TABLE_GEOM, World

#: Geoms that count as the table in segmentation (the top and the clearing area drawn on it).
TABLE_GEOMS = (TABLE_GEOM, "clearing_area")


def segmentation_lut(world: World) -> np.ndarray:
    """(ngeom + 1,) int32: instance id of each geom id (index -1 = no geom, background)."""
    m = world.model
    lut = np.full(m.ngeom + 1, SEG_BACKGROUND, dtype=np.int32)
    for name in TABLE_GEOMS:
        gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
        if gid >= 0:
            lut[gid] = SEG_TABLE
    for rec in world.objects.values():
        bid = m.body(rec.body).id
        lut[np.flatnonzero(m.geom_bodyid == bid)] = SEG_FIRST_OBJECT + rec.index
    return lut


class DepthSensor:
    """The overhead camera of ``world`` as a depth sensor (settings: ``cfg.world.camera`` and
    ``cfg.sensor``; default ``world.cfg``). Call :meth:`close` (or use ``with``) to free the GL context."""

    def __init__(self, world: World, cfg: PgsConfig | None = None):
        self.world = world
        self.cfg = cfg or world.cfg
        cam = self.cfg.world.camera
        self.width, self.height = cam.resolution
        m = world.model
        if m.vis.global_.offwidth < self.width or m.vis.global_.offheight < self.height:
            raise ValueError(f"the model's offscreen buffer {m.vis.global_.offwidth}x{m.vis.global_.offheight} is smaller than "
                             f"the camera resolution {self.width}x{self.height}")
        self._renderer = mujoco.Renderer(m, self.height, self.width)
        mujoco.mj_forward(m, world.data)
        self.camera = PinholeCamera.from_mujoco(m, world.data, OVERHEAD_CAMERA, self.width, self.height)
        # Pixel rays (z = 1 in the camera) turned into world axes: xyz_world = origin + depth * ray.
        R = self.camera.T_world_camera[:3, :3]
        self._rays_world = (self.camera.pixel_rays() @ R.T).astype(np.float32)
        self._origin = self.camera.T_world_camera[:3, 3].astype(np.float32)
        self._lut = segmentation_lut(world)
        self._geom_type = int(mujoco.mjtObj.mjOBJ_GEOM)
        self._table_top: np.ndarray | None = None
        self._coarse = None  # (factor, renderer, pixel rays in world axes) of coarse_geoms

    def render(self) -> tuple[np.ndarray, np.ndarray]:
        """Ideal ``depth`` (H x W float32 [m], background at the far clip) and ``seg`` (H x W int32)
        at the world's current state."""
        depth, geoms = self.render_geoms()
        seg = np.where(geoms >= 0, self._lut[geoms], SEG_BACKGROUND).astype(np.int32)
        return depth, seg

    def render_geoms(self) -> tuple[np.ndarray, np.ndarray]:
        """Ideal ``depth`` (H x W float32 [m]) and the id of the MuJoCo geom seen at each pixel (H x W
        int32, -1 where none): which pixels a part of the robot covers."""
        return self._depth_and_geoms(self._renderer, self.world.data)

    def _depth_and_geoms(self, r: mujoco.Renderer, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        r.update_scene(data, camera=OVERHEAD_CAMERA)
        r.enable_depth_rendering()
        depth = r.render().copy()
        r.enable_segmentation_rendering()
        raw = r.render()
        r.disable_segmentation_rendering()
        ids = np.where(raw[..., 1] == self._geom_type, raw[..., 0], -1).astype(np.int32)
        return depth, ids

    def table_top_pixels(self) -> np.ndarray:
        """(H, W) bool: pixels whose ray meets the table top (world z = 0 inside the table's rectangle)."""
        if self._table_top is None:
            (x0, x1), (y0, y1) = self.cfg.world.table.x_range, self.cfg.world.table.y_range
            rz = self._rays_world[..., 2]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.where(rz < 0, -self._origin[2] / rz, np.nan)
            x = self._origin[0] + t * self._rays_world[..., 0]
            y = self._origin[1] + t * self._rays_world[..., 1]
            with np.errstate(invalid="ignore"):
                self._table_top = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
        return self._table_top

    def render_depth(self) -> np.ndarray:
        """Ideal ``depth`` alone (H x W float32 [m], background at the far clip), as :meth:`render`
        gives it, at half its cost (no segmentation pass): for telling whether the scene moved."""
        r = self._renderer
        r.update_scene(self.world.data, camera=OVERHEAD_CAMERA)
        r.enable_depth_rendering()
        depth = r.render().copy()
        r.disable_depth_rendering()
        return depth

    def world_points(self, depth: np.ndarray) -> np.ndarray:
        """(H, W, 3) float32 world points [m] of a camera-frame ``depth`` image (H, W) [m] of this camera."""
        return self._rays_world * np.asarray(depth, np.float32)[..., None] + self._origin

    def coarse_geoms(self, data: mujoco.MjData, factor: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A render ``factor`` times coarser on each side (cheap: for views of configurations the robot
        will reach): ideal ``depth`` (h x w [m]), geom ids (h x w, -1 where none) and the world points of
        the depth (h x w x 3 [m]). Coarse pixel ``(r, c)`` sees what full pixels ``(factor r ..
        factor r + factor - 1, factor c ..)`` see."""
        if self._coarse is None or self._coarse[0] != factor:
            m = self.world.model
            h, w = self.height // factor, self.width // factor
            cam = PinholeCamera.from_mujoco(m, self.world.data, OVERHEAD_CAMERA, w, h)
            rays = (cam.pixel_rays() @ cam.T_world_camera[:3, :3].T).astype(np.float32)
            self._coarse = (factor, mujoco.Renderer(m, h, w), rays)
        _, r, rays = self._coarse
        depth, ids = self._depth_and_geoms(r, data)
        return depth, ids, rays * depth[..., None] + self._origin

    def world_points_at(self, depth: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """(N, 3) float32 world points [m] of the pixels ``(rows, cols)`` of a camera-frame ``depth`` image."""
        return self._rays_world[rows, cols] * np.asarray(depth, np.float32)[rows, cols][:, None] + self._origin

    def render_rgb(self) -> np.ndarray:
        """(H, W, 3) uint8 colour picture from the same camera (for people; not part of a capture)."""
        r = self._renderer
        r.update_scene(self.world.data, camera=OVERHEAD_CAMERA)
        return r.render().copy()

    def capture(self, rng: np.random.Generator | None = None, noise: bool | None = None, object_ids: bool = True) -> Capture:
        """Render, add noise (``noise``: default ``world.camera.noise.enabled``; ``rng``: default seed 0),
        back-project and build the cloud. ``object_ids``: also render the simulator's object id per
        pixel (``Capture.seg``, ground truth for data sets, scene files and the oracle segmentation);
        without it ``seg`` is None and the capture costs one render less (the depth is the same)."""
        cam = self.cfg.world.camera
        noise = cam.noise.enabled if noise is None else bool(noise)
        depth, seg = self.render() if object_ids else (self.render_depth(), None)
        valid = (depth >= cam.near) & (depth <= cam.far)
        if noise:
            depth, valid = apply_noise(depth, valid, cam.noise, rng if rng is not None else np.random.default_rng(0))
        else:
            depth = np.where(valid, depth, 0.0).astype(np.float32)
        xyz_world = self._rays_world * depth[..., None] + self._origin
        xyz_world[~valid] = np.nan
        cloud, pixels = scene_cloud(xyz_world, valid, self.cfg.world.table, self.cfg.sensor)
        return Capture(depth=depth, xyz_world=xyz_world, valid=valid, seg=seg, K=self.camera.K.copy(),
                       T_world_camera=self.camera.T_world_camera.copy(), cloud=cloud, cloud_pixel=pixels,
                       width=self.width, height=self.height, noise=noise)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._coarse is not None:
            self._coarse[1].close()
            self._coarse = None

    def __enter__(self) -> "DepthSensor":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
