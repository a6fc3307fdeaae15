"""The object library: sizes that make each tool necessary, convex parts, seeded draws, every family
in a large random draw, and `pgs objects`."""

import dataclasses

import mujoco
import numpy as np
import pytest

from executive.cli import main
from robot.library import FAMILIES, FAMILY_NAMES, draw_objects, family
from robot.placement import box_corners, local_bounds
from robot.scene import random_scene
from robot.world import World

CUP_DIAMETER = 0.020  # [m] suction cup (radius 10 mm)
GRIPPER_OPENING = 0.050  # [m] SmartGripper maximum


def min_width(points_xy: np.ndarray) -> float:
    """Smallest width [m] of a 2-D point set over all directions (1 degree steps)."""
    angles = np.radians(np.arange(0, 180, 1.0))
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    proj = points_xy @ dirs.T
    return float((proj.max(axis=0) - proj.min(axis=0)).min())


def footprint_points(obj, R):
    """World-xy points of the object's surface resting with rotation R."""
    if obj.geometry is not None:
        return (np.asarray(obj.geometry.visual.vertices) @ R.T)[:, :2]
    if obj.shape == "cylinder":  # sample the rim circles
        r, length = obj.size
        a = np.linspace(0, 2 * np.pi, 72, endpoint=False)
        ring = np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(a)], axis=1)
        pts = np.concatenate([ring + [0, 0, length / 2], ring - [0, 0, length / 2]])
        return (pts @ R.T)[:, :2]
    return (box_corners(local_bounds(obj)) @ R.T)[:, :2]


def draws(fam, n=12, seed=0):
    rng = np.random.default_rng(seed)
    return [fam.sample(rng, f"x{i}", kind=k.name) for i in range(n) for k in fam.kinds]


def part_widths(obj):
    """Narrowest width [m] of each convex part (primitives: the primitive)."""
    if obj.geometry is not None:
        return [min(min_width(p.vertices[:, [0, 1]]), min_width(p.vertices[:, [1, 2]]), min_width(p.vertices[:, [0, 2]]))
                for p in obj.geometry.parts]
    if obj.shape == "cylinder":
        return [2 * obj.size[0]]
    return [min(obj.size)]


def test_small_thin_objects_offer_no_cup_sized_face():
    for lib in draws(family("small_thin")):
        assert max(part_widths(lib.obj)) < CUP_DIAMETER, (lib.kind, part_widths(lib.obj))
        assert not lib.obj.porous


def test_wide_flat_objects_are_wider_than_the_gripper_in_every_direction():
    for lib in draws(family("wide_flat")):
        for R in lib.rests:
            assert min_width(footprint_points(lib.obj, R)) > GRIPPER_OPENING, lib.kind


def test_graspable_families_fit_the_gripper_somewhere_and_porous_ones_are_flagged():
    for name in ("medium", "heavy"):
        for lib in draws(family(name)):
            assert min(min_width(footprint_points(lib.obj, R)) for R in lib.rests) < GRIPPER_OPENING, lib.kind
    for lib in draws(family("porous")):
        assert lib.obj.porous
        # Some wall, rim or the whole object is thin enough to close the fingers on.
        assert min(part_widths(lib.obj)) < GRIPPER_OPENING
    for lib in draws(family("heavy")):
        assert 0.40 <= lib.obj.mass <= 0.50


def test_parts_are_convex_watertight_and_mass_and_friction_in_range():
    for fam in FAMILIES:
        for lib in draws(fam, n=3, seed=1):
            o = lib.obj
            assert fam.friction[0] <= o.friction <= fam.friction[1]
            kind = next(k for k in fam.kinds if k.name == lib.kind)
            assert kind.mass[0] <= o.mass <= kind.mass[1]
            if o.geometry is not None:
                assert o.shape == "mesh" and o.collision == "parts" and o.geometry.parts_are_surface
                assert all(p.is_convex and p.is_watertight and p.volume > 0 for p in o.geometry.parts)
                np.testing.assert_allclose(o.geometry.bounds.mean(axis=0), 0, atol=1e-9)  # centred


def test_draws_are_seeded():
    a = draw_objects(30, np.random.default_rng(4))
    b = draw_objects(30, np.random.default_rng(4))
    assert [x.obj.name for x in a] == [x.obj.name for x in b]
    assert [x.obj.size for x in a] == [x.obj.size for x in b] and [x.obj.mass for x in a] == [x.obj.mass for x in b]
    assert [x.obj.name for x in draw_objects(30, np.random.default_rng(5))] != [x.obj.name for x in a]


def test_every_family_and_kind_appears_in_a_large_random_draw(cfg):
    scene = random_scene(60, np.random.default_rng(0), cfg)
    assert {o.family for o in scene.objects} == set(FAMILY_NAMES)
    drawn = draw_objects(250, np.random.default_rng(1), {f.name: getattr(cfg.scene.family_weights, f.name)
                                                          for f in dataclasses.fields(cfg.scene.family_weights)})
    assert {(x.obj.family, x.kind) for x in drawn} == {(f.name, k.name) for f in FAMILIES for k in f.kinds}


def test_every_kind_compiles_in_mujoco_with_its_mass(cfg):
    objs = []
    for i, fam in enumerate(FAMILIES):
        for j, lib in enumerate(draws(fam, n=1, seed=2)):
            T = np.eye(4)
            T[:3, 3] = [0.25 + 0.07 * (j % 4), -0.5 + 0.2 * i, 0.1]
            objs.append(dataclasses.replace(lib.obj, name=f"{fam.name}_{j}", T_world_object=T))
    world = World.build(cfg, objs)
    for o in objs:
        assert world.objects[o.name].mass == pytest.approx(o.mass, rel=1e-6)
    mujoco.mj_step(world.model, world.data)


def test_objects_command_lists_families_and_renders_a_sheet(tmp_path, capsys):
    assert main(["objects"]) == 0
    out = capsys.readouterr().out
    for name in FAMILY_NAMES:
        assert name in out
    assert main(["objects", "--render", str(tmp_path)]) == 0
    from PIL import Image

    img = np.asarray(Image.open(tmp_path / "objects.png"))
    assert img.shape[0] > 500 and img.shape[1] > 500 and img.std() > 10
