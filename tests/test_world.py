"""The world: home is safe, the sim steps cleanly, exports load elsewhere, the camera sees the table."""

import subprocess
import sys

import mujoco
import numpy as np
import pytest

from robot.world import OVERHEAD_CAMERA, World


@pytest.fixture(scope="module")
def world(cfg):
    return World.build(cfg)


def test_home_is_collision_free(robot_model, home_q, world):
    assert robot_model.self_collisions(home_q) == []
    mujoco.mj_forward(world.model, world.data)
    assert world.data.ncon == 0  # no contacts at all: arms clear of the body, table and bins


def test_folding_an_arm_into_the_body_is_a_self_collision(robot_model, cfg):
    folded = robot_model.compose({"left": cfg.robot.home.left, "right": [1.5, -2.5, 0.0, -2.0, 0.0, 0.0, 0.0]})
    hits = robot_model.self_collisions(folded)
    assert ("flange_r", "yumi_body") in hits
    assert robot_model.in_self_collision(folded)


def test_world_holds_home_for_2s_without_warnings(world):
    world.reset()
    q0 = world.data.qpos.copy()
    steps = int(round(2.0 / world.model.opt.timestep))
    for _ in range(steps):
        mujoco.mj_step(world.model, world.data)
    assert all(w.number == 0 for w in world.data.warning)
    assert np.max(np.abs(world.data.qpos - q0)) < 2e-3
    assert world.data.time == pytest.approx(2.0)


def test_export_loads_in_a_fresh_process(world, tmp_path):
    path = world.export(tmp_path)
    code = f"import mujoco; m = mujoco.MjModel.from_xml_path({str(path)!r}); print(m.nu, m.njnt)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == [str(world.model.nu), str(world.model.njnt)]


def test_camera_sees_the_whole_table_and_no_arm_at_home(world):
    cfg = world.cfg
    w, h = cfg.world.camera.resolution
    world.reset()
    with mujoco.Renderer(world.model, h, w) as r:
        r.enable_segmentation_rendering()
        r.update_scene(world.data, camera=OVERHEAD_CAMERA)
        seg = r.render()[..., 0]
    arm_geoms = {g for g in range(world.model.ngeom) if world.model.body(world.model.geom_bodyid[g]).name.startswith(
        ("yumi_link", "flange", "gripper", "suction", "tcp"))}
    seen = set(np.unique(seg).tolist())
    assert not (seen & arm_geoms), "an arm is in the camera's view at home"
    # The clearing area's four corners project inside the image.
    cam = world.model.camera(OVERHEAD_CAMERA)
    f = 0.5 * h / np.tan(np.radians(cam.fovy[0]) / 2)
    R = world.data.cam_xmat[cam.id].reshape(3, 3)
    p = world.data.cam_xpos[cam.id]
    (x0, x1), (y0, y1) = cfg.world.table.x_range, cfg.world.table.y_range
    for corner in [(x0, y0), (x0, y1), (x1, y0), (x1, y1)]:
        c = R.T @ (np.array([*corner, 0.0]) - p)  # MuJoCo camera frame: looks along -z
        u, v = w / 2 + f * c[0] / -c[2], h / 2 - f * c[1] / -c[2]
        assert 0 <= u < w and 0 <= v < h, (corner, u, v)
