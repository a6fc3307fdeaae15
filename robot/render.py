"""Pictures of the simulated world (MuJoCo offscreen rendering; headless with ``MUJOCO_GL=egl``)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from PIL import Image

from robot.world import OVERHEAD_CAMERA, VIEW_CAMERA, World


def render_rgb(world: World, camera: str, width: int, height: int) -> np.ndarray:
    """An RGB image (HxWx3 uint8) from a named camera at the world's current state."""
    with mujoco.Renderer(world.model, height, width) as renderer:
        renderer.update_scene(world.data, camera=camera)
        return renderer.render().copy()


def render_world_views(world: World, out_dir: str | Path) -> list[Path]:
    """Save ``overhead.png`` (the depth sensor's view, in colour) and ``view.png`` (oblique)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    w, h = world.cfg.world.camera.resolution
    paths = [out / "overhead.png", out / "view.png"]
    Image.fromarray(render_rgb(world, OVERHEAD_CAMERA, w, h)).save(paths[0])
    Image.fromarray(render_rgb(world, VIEW_CAMERA, 960, 720)).save(paths[1])
    return paths
