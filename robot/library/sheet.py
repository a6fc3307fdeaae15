"""A picture sheet of the object library: one drawn example of every kind, rendered by MuJoCo,
a row per family, labelled with the family's affordances and the object's size and mass."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image, ImageDraw

from robot.library.families import FAMILIES
from robot.objects import add_object
from robot.placement import box_corners, local_bounds
from robot.transforms import make_T

TILE = (300, 225)  # [px] width, height of one object's picture
LABEL_H = 34  # [px] under each picture
SPACING = 1.0  # [m] between objects in the sheet's world (each tile shows one)


def _sheet_spec(tile: tuple[int, int]) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.visual.global_.offwidth, spec.visual.global_.offheight = tile
    spec.visual.headlight.ambient = np.array([0.35, 0.35, 0.35])
    spec.visual.headlight.diffuse = np.array([0.5, 0.5, 0.5])
    floor = spec.worldbody.add_geom()
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = np.array([5.0, 5.0, 0.1])
    floor.rgba = np.array([0.9, 0.88, 0.84, 1.0])
    light = spec.worldbody.add_light()
    light.pos = np.array([0.0, -1.0, 3.0])
    light.dir = np.array([0.2, 0.3, -1.0])
    light.diffuse = np.array([0.6, 0.6, 0.6])
    return spec


def render_sheet(path: str | Path, rng: np.random.Generator, tile: tuple[int, int] = TILE) -> Path:
    """Draw one object of every kind with ``rng`` and save the labelled sheet as a PNG at ``path``."""
    path = Path(path)
    spec = _sheet_spec(tile)
    items = []
    for fi, fam in enumerate(FAMILIES):
        for ki, kind in enumerate(fam.kinds):
            lib = fam.sample(rng, name=f"{fam.name}_{kind.name}", kind=kind.name)
            R = lib.rests[0]
            corners = box_corners(local_bounds(lib.obj)) @ R.T
            center = np.array([ki * SPACING, -fi * SPACING, -corners[:, 2].min()])
            obj = replace(lib.obj, T_world_object=make_T(R, center))
            add_object(spec, obj)
            items.append((fi, ki, fam, kind, obj, center + corners.mean(axis=0), np.ptp(corners, axis=0)))
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    ncols = max(len(f.kinds) for f in FAMILIES)
    W, H = tile
    sheet = Image.new("RGB", (ncols * W, len(FAMILIES) * (H + LABEL_H)), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    cam = mujoco.MjvCamera()
    with mujoco.Renderer(model, H, W) as renderer:
        for fi, ki, fam, kind, obj, center, extent in items:
            cam.lookat[:] = center
            cam.distance = 1.9 * float(np.max(extent)) + 0.06
            cam.azimuth, cam.elevation = 120.0, -42.0
            renderer.update_scene(data, camera=cam)
            x0, y0 = ki * W, fi * (H + LABEL_H)
            sheet.paste(Image.fromarray(renderer.render()), (x0, y0))
            affordance = f"grasp {'yes' if fam.graspable else 'no'}, suction {'yes' if fam.suctionable else 'no'}" + (", porous" if fam.porous else "")
            dims = " x ".join(f"{e * 1000:.0f}" for e in extent)
            draw.text((x0 + 6, y0 + 4), f"{fam.name} / {kind.name}", fill=(0, 0, 0))
            draw.text((x0 + 6, y0 + H + 3), f"{dims} mm, {obj.mass * 1000:.0f} g", fill=(0, 0, 0))
            draw.text((x0 + 6, y0 + H + 17), affordance, fill=(60, 60, 60))
    path.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(path)
    return path
