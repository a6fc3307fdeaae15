"""IK: both solvers reach what forward kinematics says (round trips), respect joint limits and the idle arm,
handle the tools' symmetries, and reject far targets at once with a typed reason."""

import time

import numpy as np
import pytest

from planning.collision_world import CollisionWorld
from planning.ik import IKStatus, Symmetry, ToolTarget, make_ik_solver
from planning.ik.seeds import home_configuration
from planning.ik.targets import nearest_yaw
from robot.transforms import T_from_xyz_rpy, rot_z, rotation_angle

SOLVERS = ("pinocchio", "placo")
ARMS = ("left", "right")


@pytest.fixture(scope="module")
def home(cfg, robot_model):
    return home_configuration(robot_model, cfg)


@pytest.fixture(scope="module")
def solvers(cfg, robot_model):
    return {(name, arm): make_ik_solver(cfg, robot_model, arm, solver=name) for name in SOLVERS for arm in ARMS}


def _valid_random_poses(cfg, robot_model, home, arm, n, seed):
    """TCP poses of random joint configurations clear of the body, other arm, table and bins."""
    checker = CollisionWorld(robot_model, cfg).checker(arm)
    rng = np.random.default_rng(seed)
    lim = robot_model.limits(arm)
    poses = []
    while len(poses) < n:
        q = home.copy()
        q[robot_model.q_indices(arm)] = rng.uniform(lim.lower, lim.upper)
        if checker.is_valid(q):
            poses.append(robot_model.fk(q, robot_model.tcp_frame(arm)))
    return poses


@pytest.mark.parametrize("name", SOLVERS)
@pytest.mark.parametrize("arm", ARMS)
def test_ik_then_fk_round_trip(cfg, robot_model, home, solvers, name, arm):
    ik = solvers[(name, arm)]
    poses = _valid_random_poses(cfg, robot_model, home, arm, 25, seed=11 + (arm == "right"))
    tol_p, tol_r = cfg.planning.ik.tol_position, cfg.planning.ik.tol_rotation
    for T in poses:
        res = ik.solve(ToolTarget(T, Symmetry.NONE), home, rng=np.random.default_rng(0), time_budget_s=0.1)
        assert res.success, res.reason
        assert robot_model.within_limits(res.q, arm)
        T_fk = robot_model.fk(robot_model.compose({arm: res.q}, home), robot_model.tcp_frame(arm))
        assert np.linalg.norm(T_fk[:3, 3] - T[:3, 3]) < tol_p
        assert rotation_angle(T_fk[:3, :3].T @ T[:3, :3]) < tol_r
        assert res.position_error < tol_p and res.rotation_error < tol_r


def test_suction_target_is_free_about_the_cup_normal(cfg, robot_model, home, solvers):
    """A suction target may come out at any yaw: position and cup normal exact, yaw as the arm likes."""
    arm = "left"
    assert robot_model.desc.tools[arm].kind == "suction"
    T = T_from_xyz_rpy([0.38, 0.22, 0.05], [np.pi, 0.0, 2.5])
    for name in SOLVERS:
        res = solvers[(name, arm)].solve(T, home, time_budget_s=0.05)  # plain 4x4: the tool's symmetry
        assert res.success, res.reason
        T_fk = robot_model.fk(robot_model.compose({arm: res.q}, home), robot_model.tcp_frame(arm))
        assert np.linalg.norm(T_fk[:3, 3] - T[:3, 3]) < 1e-4
        assert np.degrees(np.arccos(np.clip(T_fk[:3, 2] @ T[:3, 2], -1, 1))) < 0.1
        np.testing.assert_allclose(res.T_world_tcp, T_fk, atol=1e-3)  # the reached alternative is reported


def test_gripper_target_may_flip_about_the_approach_axis(cfg, robot_model, home, solvers):
    arm = "right"
    assert robot_model.desc.tools[arm].kind == "gripper"
    target = ToolTarget(T_from_xyz_rpy([0.4, -0.25, 0.06], [np.pi, 0.0, 0.4]), Symmetry.FLIP)
    res = solvers[("pinocchio", arm)].solve(target, home, time_budget_s=0.05)
    assert res.success, res.reason
    T_fk = robot_model.fk(robot_model.compose({arm: res.q}, home), robot_model.tcp_frame(arm))
    R_t = target.T_world_tcp[:3, :3]
    angle = min(rotation_angle(T_fk[:3, :3].T @ R_t), rotation_angle(T_fk[:3, :3].T @ R_t @ rot_z(np.pi)))
    assert angle < 1e-3
    # Both alternatives, the nearer to the current tool first.
    goals = target.goals(R_t @ rot_z(np.pi - 0.1))
    assert len(goals) == 2 and rotation_angle(goals[0].T_world_tcp[:3, :3].T @ (R_t @ rot_z(np.pi))) < 1e-9


def test_tool_target_errors_respect_the_symmetry():
    T = T_from_xyz_rpy([0.3, 0.0, 0.1], [np.pi, 0, 0.3])
    turned = T.copy()
    turned[:3, :3] = T[:3, :3] @ rot_z(1.0)
    assert ToolTarget(T, Symmetry.FREE).errors(turned)[1] < 1e-6
    assert ToolTarget(T, Symmetry.NONE).errors(turned)[1] == pytest.approx(1.0)
    flipped = T.copy()
    flipped[:3, :3] = T[:3, :3] @ rot_z(np.pi)
    assert ToolTarget(T, Symmetry.FLIP).errors(flipped)[1] < 1e-6
    assert ToolTarget(T, Symmetry.FLIP).errors(turned)[1] == pytest.approx(1.0)
    R = nearest_yaw(T[:3, :3], turned[:3, :3])
    assert rotation_angle(R.T @ turned[:3, :3]) < 1e-6


@pytest.mark.parametrize("name", SOLVERS)
def test_unreachable_pose_fails_fast_with_a_typed_reason(home, solvers, name):
    T = T_from_xyz_rpy([1.5, -0.2, 0.05], [np.pi, 0, 0])
    t0 = time.perf_counter()
    res = solvers[(name, "right")].solve(T, home)
    assert time.perf_counter() - t0 < 0.005
    assert res.status is IKStatus.OUT_OF_REACH and not res.success
    assert "beyond" in res.reason and "reach" in res.reason


def test_idle_arm_is_an_obstacle(cfg, robot_model, home, solvers):
    """The right tool cannot go where the left arm's tool is."""
    p_left = np.array([0.38, -0.02, 0.12])
    left = solvers[("pinocchio", "left")].solve(T_from_xyz_rpy(p_left, [np.pi, 0, 0]), home, time_budget_s=0.05)
    assert left.success, left.reason
    q = robot_model.compose({"left": left.q}, home)
    T = T_from_xyz_rpy(p_left, [np.pi, 0, 0])
    res = solvers[("pinocchio", "right")].solve(ToolTarget(T, Symmetry.FREE), q, time_budget_s=0.02)
    assert not res.success
    assert res.status in (IKStatus.COLLISION, IKStatus.NO_SOLUTION)
    # With the left arm at home the same spot is fine for the right arm.
    assert solvers[("pinocchio", "right")].solve(ToolTarget(T, Symmetry.FREE), home, time_budget_s=0.05).success


def test_same_seed_same_solution(home, solvers):
    T = T_from_xyz_rpy([0.45, -0.1, 0.04], [np.pi, 0, 0.2])
    for name in SOLVERS:
        ik = solvers[(name, "right")]
        a = ik.solve(T, home, rng=np.random.default_rng(3), time_budget_s=0.05)
        b = ik.solve(T, home, rng=np.random.default_rng(3), time_budget_s=0.05)
        assert a.success and b.success
        np.testing.assert_array_equal(a.q, b.q)


def test_unknown_solver_names_the_valid_ones(cfg, robot_model):
    with pytest.raises(ValueError, match="valid: pinocchio, placo"):
        make_ik_solver(cfg, robot_model, "right", solver="trac_ik")


@pytest.mark.parametrize("name", SOLVERS)
@pytest.mark.parametrize("arm", ARMS)
def test_fingers_read_past_their_limit_do_not_break_ik(robot_model, home, solvers, name, arm):
    """A gripper squeezed shut on nothing reads its fingers 1 mm past the closed limit; the other
    joints of the configuration are context, and IK of either arm still solves."""
    q = home.copy()
    q[-2:] = -0.0011
    assert q[-1] < robot_model.model.lowerPositionLimit[-1]
    side = 1.0 if arm == "left" else -1.0
    T = T_from_xyz_rpy([0.35, side * 0.2, 0.05], [np.pi, 0, 0])
    res = solvers[(name, arm)].solve(ToolTarget(T, Symmetry.NONE), q, rng=np.random.default_rng(0), time_budget_s=0.1)
    assert res.success, res.reason
