"""Random scenes: deterministic per seed, inside the table and the arms' reach, settled at rest without
interpenetration; a written scene.yaml reads back the same; scene.xml loads in a fresh process."""

import subprocess
import sys

import mujoco
import numpy as np
import pytest

from executive.config import load_config
from robot.placement import box_corners, in_reach, inside_table, local_bounds
from robot.scene import (build_scene_world, compile_scene_world, export_scene_xml, load_scene, random_scene, save_scene,
                         settle_world, settled_scene)
from robot.settle import object_speeds

N_OBJECTS = 14
SEED = 7


@pytest.fixture(scope="module")
def small_cfg():
    return load_config(overrides={"world": {"camera": {"resolution": [320, 240]}}})


@pytest.fixture(scope="module")
def settled(small_cfg):
    rng = np.random.default_rng(SEED)
    scene = random_scene(N_OBJECTS, rng, small_cfg)
    world = compile_scene_world(small_cfg, scene)
    result = settle_world(world, rng)
    return scene, world, result


def object_poses(world):
    return {n: (world.data.xpos[world.model.body(r.body).id].copy(), world.data.xquat[world.model.body(r.body).id].copy())
            for n, r in world.objects.items()}


def test_random_scene_is_deterministic_per_seed(small_cfg, settled):
    scene, world, _ = settled
    rng = np.random.default_rng(SEED)
    again = random_scene(N_OBJECTS, rng, small_cfg)
    assert [o.name for o in again.objects] == [o.name for o in scene.objects]
    for a, b in zip(scene.objects, again.objects):
        np.testing.assert_array_equal(a.T_world_object, b.T_world_object)
        assert (a.size, a.mass, a.friction, a.rgba) == (b.size, b.mass, b.friction, b.rgba)
    world2 = compile_scene_world(small_cfg, again)
    settle_world(world2, rng)
    np.testing.assert_array_equal(world2.data.qpos, world.data.qpos)
    other = random_scene(N_OBJECTS, np.random.default_rng(SEED + 1), small_cfg)
    assert [o.name for o in other.objects] != [o.name for o in scene.objects] or not np.allclose(
        other.objects[0].T_world_object, scene.objects[0].T_world_object)


def test_drop_poses_do_not_interpenetrate(small_cfg, settled):
    scene, _, _ = settled
    world = compile_scene_world(small_cfg, scene)  # at the drop poses
    mujoco.mj_forward(world.model, world.data)
    assert all(world.data.contact[i].dist >= 0 for i in range(world.data.ncon))


def test_settled_objects_are_at_rest_on_the_table_within_reach(small_cfg, settled):
    _, world, result = settled
    assert result.at_rest
    lin, ang = object_speeds(world)
    assert np.all(lin == 0) and np.all(ang == 0)  # the settled state is committed at rest
    table, scfg = world.cfg.world.table, world.cfg.scene
    for name, (p, _) in object_poses(world).items():
        assert inside_table(p[:2], table, 0.0) and p[2] > 0, name
    # Drop poses: each footprint (top-view disc of the rotated bounding box) lies wholly within reach.
    shoulders = np.array([scfg.shoulder_left_xy, scfg.shoulder_right_xy])
    for o in settled[0].objects:
        T = o.T_world_object
        corners_xy = (box_corners(local_bounds(o)) @ T[:3, :3].T)[:, :2]
        radius = float(np.max(np.linalg.norm(corners_xy, axis=1)))
        far = np.min(np.linalg.norm(T[:2, 3] - shoulders, axis=1)) + radius
        assert far <= scfg.reach_radius + 1e-9, (o.name, far)
        assert in_reach(T[:2, 3], scfg, radius) and inside_table(T[:2, 3], table, scfg.edge_margin)
    # Stepping on (with the world's own step and solver) moves nothing by more than a millimetre.
    before = object_poses(world)
    for _ in range(int(0.3 / world.model.opt.timestep)):
        mujoco.mj_step(world.model, world.data)
    after = object_poses(world)
    moved = max(np.linalg.norm(after[n][0] - before[n][0]) for n in before)
    assert moved < 1e-3, moved
    world.reset()  # back to the settled state: it is the world's initial state now
    for n, (p, q) in object_poses(world).items():
        np.testing.assert_allclose(p, before[n][0], atol=1e-12)


def test_settled_objects_do_not_interpenetrate(settled):
    _, world, _ = settled
    world.reset()
    m, d = world.model, world.data
    mujoco.mj_forward(m, d)
    depths = [d.contact[i].dist for i in range(d.ncon)]
    assert d.ncon > N_OBJECTS  # objects rest on the table and on each other
    assert min(depths) > -1e-3, min(depths)  # soft contacts sink less than a millimetre


def clutter_contacts(world):
    """Objects touching another object, and objects resting on another (contact normal near vertical)."""
    m, d = world.model, world.data
    bodies = {m.body(r.body).id: n for n, r in world.objects.items()}
    touching, stacked = set(), set()
    for i in range(d.ncon):
        c = d.contact[i]
        b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
        if b1 in bodies and b2 in bodies and b1 != b2:
            touching |= {bodies[b1], bodies[b2]}
            if abs(c.frame[2]) > 0.7:
                stacked |= {bodies[b1] if d.xpos[b1][2] > d.xpos[b2][2] else bodies[b2]}
    return touching, stacked


def test_clutter_touches_and_stacks(settled):
    _, world, _ = settled
    world.reset()
    touching, stacked = clutter_contacts(world)
    assert len(touching) >= 4 and len(stacked) >= 1, (touching, stacked)


def test_written_scene_reads_back_the_same_poses_and_world(tmp_path, small_cfg, settled):
    _, world, _ = settled
    world.reset()
    scene = settled_scene(world)
    assert not scene.settle
    path = save_scene(scene, tmp_path / "scene.yaml")
    loaded = load_scene(path, small_cfg)
    assert [o.name for o in loaded.objects] == [o.name for o in scene.objects]
    for a, b in zip(scene.objects, loaded.objects):
        np.testing.assert_allclose(b.T_world_object[:3, 3], a.T_world_object[:3, 3], atol=1e-6)
        np.testing.assert_allclose(b.T_world_object[:3, :3], a.T_world_object[:3, :3], atol=5e-6)
        assert (a.shape, a.family, a.porous, a.mass, a.friction) == (b.shape, b.family, b.porous, b.mass, b.friction)
        if a.shape == "mesh":
            assert b.collision == "parts" and len(b.geometry.parts) == len(a.geometry.parts)
        else:
            np.testing.assert_allclose(b.size, a.size, atol=1e-6)
    rebuilt = build_scene_world(small_cfg, loaded)
    m0, m1 = world.model, rebuilt.model
    assert (m1.ngeom, m1.nmesh, m1.nbody) == (m0.ngeom, m0.nmesh, m0.nbody)
    objects = np.flatnonzero(np.isin(m0.geom_bodyid, [m0.body(r.body).id for r in world.objects.values()]))
    np.testing.assert_allclose(rebuilt.data.geom_xpos[objects], world.data.geom_xpos[objects], atol=1e-5)
    np.testing.assert_allclose(m1.body_mass, m0.body_mass, rtol=1e-6)


def test_scene_xml_loads_in_a_fresh_process_with_meshes_beside_it(tmp_path, settled):
    _, world, _ = settled
    path = export_scene_xml(world, tmp_path)
    assert list((tmp_path / "meshes" / "mjcf").glob("*.obj"))
    code = (f"import mujoco, numpy as np; m = mujoco.MjModel.from_xml_path({str(path)!r}); d = mujoco.MjData(m);"
            "mujoco.mj_resetDataKeyframe(m, d, m.key('home').id); mujoco.mj_forward(m, d);"
            "print(m.nbody, m.ngeom, m.nmesh); print(' '.join(repr(float(v)) for v in d.qpos))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path)
    counts, qpos = out.stdout.strip().splitlines()
    m = world.model
    assert counts.split() == [str(m.nbody), str(m.ngeom), str(m.nmesh)]
    world.reset()
    np.testing.assert_allclose(np.array(qpos.split(), float), world.data.qpos, atol=2e-6)  # XML keeps ~7 digits
