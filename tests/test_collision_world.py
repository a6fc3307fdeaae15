"""The collision world from a point cloud: same answers with and without the broad phase, robot points
dropped, table and bins where MuJoCo has them, the allowed neighbourhood and a held object."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from planning.collision_pairs import never_colliding_pairs
from planning.collision_world import AllowedRegion, AttachedObject, CollisionWorld, static_boxes
from planning.ik.seeds import home_configuration
from planning.robot_geometry import ShapeSet, add_robot_geometries, robot_shapes
from planning.synthetic_scene import box_clutter
from robot.world import World


@pytest.fixture(scope="module")
def home(cfg, robot_model):
    return home_configuration(robot_model, cfg)


@pytest.fixture(scope="module")
def clutter(cfg):
    return box_clutter(cfg, 20, np.random.default_rng(4))


def _random_arm_states(robot_model, home, arm, n, rng):
    lim = robot_model.limits(arm)
    out = []
    for _ in range(n):
        q = home.copy()
        q[robot_model.q_indices(arm)] = rng.uniform(lim.lower, lim.upper)
        out.append(q)
    return out


@pytest.mark.parametrize("arm", ["left", "right"])
def test_broad_phase_agrees_with_checking_every_pair(cfg, robot_model, home, clutter, arm):
    world = CollisionWorld(robot_model, cfg, clutter.cloud, q_capture=home)
    checker = world.checker(arm)
    rng = np.random.default_rng(1)
    answers = []
    for q in _random_arm_states(robot_model, home, arm, 300, rng):
        every_pair = pin.computeCollisions(checker.model, checker.data, checker.geom_model, checker.geom_data, q, True)
        assert checker.is_valid(q) == (not every_pair)
        answers.append(checker.is_valid(q))
    assert 0.2 < np.mean(answers) < 0.95  # both kinds of states were tested


def test_empty_table_home_is_free_and_scene_points_block(cfg, robot_model, home):
    world = CollisionWorld(robot_model, cfg)
    assert world.octree is None and world.checker("right").is_valid(home)
    # A dense column of points where the right tool is at home blocks it.
    p = robot_model.fk(home, "tcp_r")[:3, 3]
    g = np.stack(np.meshgrid(*[np.linspace(-0.02, 0.02, 5)] * 3), -1).reshape(-1, 3)
    blocked = CollisionWorld(robot_model, cfg, p + g)
    assert blocked.checker("left").is_valid(home)  # the left arm moving: the points don't touch it ...
    # ... but with the right arm moving, its tool is in them (unless they were taken for the robot).
    assert len(blocked.points) == len(g)
    assert not blocked.checker("right").is_valid(home)


def test_points_on_the_robot_and_the_table_are_dropped(cfg, robot_model, home):
    shapes = ShapeSet(robot_model)
    rng = np.random.default_rng(2)
    on_robot = []
    for T, rg in zip(shapes.world_poses(home), shapes.shapes):
        if rg.shape.kind != "box":
            r, h = rg.shape.size
            local = np.column_stack([r * np.cos(t := rng.uniform(0, 2 * np.pi, 20)), r * np.sin(t), rng.uniform(-h, h, 20)])
            on_robot.append(local @ T[:3, :3].T + T[:3, 3])
    on_robot = np.vstack(on_robot)
    table = np.column_stack([rng.uniform(0.2, 0.5, 100), rng.uniform(-0.5, 0.5, 100), np.full(100, 0.001)])
    scene = np.array([[0.4, 0.1, 0.05], [0.35, -0.2, 0.03]])
    nan = np.full((3, 3), np.nan)
    world = CollisionWorld(robot_model, cfg, np.vstack([on_robot, table, scene, nan]), q_capture=home)
    np.testing.assert_allclose(world.points, scene)


def test_table_and_bins_are_where_mujoco_has_them(cfg):
    world = World.build(cfg)
    m = world.model
    for name, centre, half in static_boxes(cfg):
        if name == "table":
            g = m.geom("table")
            np.testing.assert_allclose(world.data.geom_xpos[g.id], centre, atol=1e-9)
            np.testing.assert_allclose(m.geom_size[g.id], half, atol=1e-9)
            continue
        g = m.geom(name)
        assert m.geom_type[g.id] == mujoco.mjtGeom.mjGEOM_BOX
        np.testing.assert_allclose(world.data.geom_xpos[g.id], centre, atol=1e-9)
        np.testing.assert_allclose(m.geom_size[g.id], half, atol=1e-9)


def test_allowed_region_lets_the_tool_touch_the_target_only(cfg, robot_model, home):
    """Points around the TCP block the transit checker but not the approach checker allowing them."""
    arm = "right"
    T_flange = robot_model.fk(home, "flange_r")
    p = T_flange[:3, 3] + 0.045 * T_flange[:3, 2]  # inside the gripper housing
    near = p + np.array([[0.0, 0.0, -0.005], [0.01, 0.0, -0.01]])
    world = CollisionWorld(robot_model, cfg, near)
    allow = AllowedRegion(p, 0.05)
    assert allow.contains(near).all()
    assert not world.checker(arm).is_valid(home)
    assert world.checker(arm, allow=allow).is_valid(home)
    # Points outside the region still count for the tool.
    elsewhere = AllowedRegion(p + [0.1, 0.0, 0.0], 0.02)
    assert not elsewhere.contains(near).any()
    assert not world.checker(arm, allow=elsewhere).is_valid(home)
    # A stroke allows the band it sweeps.
    band = AllowedRegion(p, 0.02, end=p + [0.2, 0.0, 0.0])
    assert band.contains(np.array([p + [0.1, 0.015, 0.0]])).all() and not band.contains(np.array([p + [0.1, 0.03, 0]])).any()


def test_held_object_moves_with_the_tool(cfg, robot_model, home):
    arm = "right"
    world = CollisionWorld(robot_model, cfg)
    T_tcp = robot_model.fk(home, "tcp_r")
    below = np.eye(4)
    below[2, 3] = T_tcp[2, 3] + 0.02  # a box hanging below the TCP, down into the table
    big = AttachedObject(arm, (0.02, 0.02, T_tcp[2, 3] + 0.02), below)
    assert world.checker(arm).is_valid(home)
    assert not world.checker(arm, attached=big).is_valid(home)
    small = AttachedObject(arm, (0.02, 0.02, 0.02), np.eye(4))
    assert world.checker(arm, attached=small).is_valid(home)


def test_never_colliding_pairs_really_do_not_collide(cfg, robot_model):
    """Pairs found by sampling never collide in an independent sample (with no margin)."""
    never = never_colliding_pairs(robot_model, cfg.planning.collision.sample_pairs)  # what the planner uses
    assert ("yumi_link_3_r", "yumi_link_7_r") in never  # the elbow cannot fold onto the flange
    arm_of = {link.name: link.arm for link in robot_model.desc.links}
    assert all(arm_of[a] is None or arm_of[b] is None or arm_of[a] == arm_of[b] for a, b in never)  # one arm only

    shapes = robot_shapes(robot_model)
    gm = pin.GeometryModel()
    add_robot_geometries(robot_model, gm, shapes)
    for i in range(len(shapes)):
        for k in range(i + 1, len(shapes)):
            if tuple(sorted((shapes[i].link, shapes[k].link))) in never:
                gm.addCollisionPair(pin.CollisionPair(i, k))
    gd = pin.GeometryData(gm)
    data = robot_model.model.createData()
    rng = np.random.default_rng(99)
    lo, hi = robot_model.model.lowerPositionLimit, robot_model.model.upperPositionLimit
    for _ in range(3000):
        assert not pin.computeCollisions(robot_model.model, data, gm, gd, rng.uniform(lo, hi), True)


def test_touching_the_other_arm_is_told_apart_from_other_collisions(cfg, robot_model, home):
    """``touches_other_arm`` (the test of a motion against a carry in the background) is true exactly
    when a colliding pair holds a shape of the other arm; the table, the bins and the body do not count.
    A box held by the right arm that reaches the left arm's tool touches it."""
    world = CollisionWorld(robot_model, cfg)
    checker = world.checker("left")
    assert not checker.touches_other_arm(home)
    rng = np.random.default_rng(0)
    touching = other_only = 0
    for q in _random_arm_states(robot_model, home, "left", 200, rng):
        hits = checker.collisions(q)
        with_right = any("_r/" in name or "_r_" in name for pair in hits for name in pair)
        assert checker.touches_other_arm(q) is with_right
        touching += with_right
        other_only += bool(hits) and not with_right
    assert touching >= 10 and other_only >= 10
    T_r, T_l = robot_model.fk(home, "tcp_r"), robot_model.fk(home, "tcp_l")
    reach = np.eye(4)
    reach[:3, 3] = T_r[:3, :3].T @ (0.5 * (T_l[:3, 3] - T_r[:3, 3]))  # centred halfway to the left tool
    half = 0.5 * np.linalg.norm(T_l[:3, 3] - T_r[:3, 3]) + 0.02
    box = AttachedObject("right", (half, half, half), reach)
    assert world.checker("right", attached=box).touches_other_arm(home)
    assert not world.checker("right").touches_other_arm(home)
