"""Motion plans: collision-free when replayed in MuJoCo (its own contacts, not the planner's checker),
within every joint limit, straight where they should be, deterministic, and failing as typed results."""

import numpy as np
import pytest

from planning.collision_world import AllowedRegion, AttachedObject
from planning.ik import Symmetry, ToolTarget
from planning.ik.seeds import home_configuration
from planning.motion import MotionPlanner, PlanRequest, PlanStatus
from planning.retime import ArmLimits, limit_violations
from planning.synthetic_scene import box_clutter, pick_targets
from robot.transforms import T_from_xyz_rpy
from robot.world import World

from replay import robot_contacts


@pytest.fixture(scope="module")
def planner(cfg, robot_model):
    return MotionPlanner(cfg, robot_model)


@pytest.fixture(scope="module")
def home(cfg, robot_model):
    return home_configuration(robot_model, cfg)


@pytest.fixture(scope="module")
def clutter(cfg):
    return box_clutter(cfg, 20, np.random.default_rng(7))


@pytest.fixture(scope="module")
def clutter_world(cfg, clutter):
    return World.build(cfg, clutter.objects)


def _pick(planner, clutter, home, arm, k, approach=0.08, seed=0):
    obj = clutter.objects[k]
    T = pick_targets(obj, planner.robot.desc.tools[arm].kind)
    return obj, planner.plan(PlanRequest(arm, home, target=T, approach=approach, cloud=clutter.cloud, seed=seed))


def _reachable_objects(clutter, arm):
    side = 1 if arm == "left" else -1
    return [k for k, o in enumerate(clutter.objects) if 0.0 < side * o.T_world_object[1, 3] < 0.35]


@pytest.mark.parametrize("arm", ["left", "right"])
def test_pick_motions_are_collision_free_in_mujoco_and_within_limits(cfg, planner, home, clutter, clutter_world, arm):
    limits = ArmLimits.of(planner.robot, arm, cfg.limits)
    planned = 0
    for k in _reachable_objects(clutter, arm)[:6]:
        obj, res = _pick(planner, clutter, home, arm, k)
        if not res.success:
            assert res.stage in ("ik", "plan") and res.reason  # clutter can block a pick; it says why
            continue
        planned += 1
        traj = res.trajectory
        assert traj.arm == arm and traj.dt == pytest.approx(1 / cfg.sim.control_rate_hz)
        assert limit_violations(traj, limits, cfg.limits.tolerance) == []
        # Only the target may be touched (by the tool, at the end of the approach).
        hits = robot_contacts(clutter_world, traj, ignore_bodies=[f"object_{obj.name}"])
        assert hits == [], hits[:3]
        # The tool ends where asked.
        q_end = planner.robot.compose({arm: traj.q[-1]}, home)
        T_end = planner.robot.fk(q_end, planner.robot.tcp_frame(arm))
        assert np.linalg.norm(T_end[:3, 3] - res.T_world_tcp[:3, 3]) < 1e-3
        assert set(res.timings_ms) >= {"ik", "plan", "timing", "total"}
    assert planned >= 2


def test_approach_is_a_straight_tool_line(cfg, planner, home, clutter, robot_model):
    arm = "left"
    for k in _reachable_objects(clutter, arm):
        obj, res = _pick(planner, clutter, home, arm, k, approach=0.08)
        if res.success:
            break
    else:
        pytest.fail("no pick planned")
    T_goal = res.T_world_tcp
    z = T_goal[:3, 2]
    P = np.array([robot_model.fk(robot_model.compose({arm: q}, home), "tcp_l")[:3, 3] for q in res.trajectory.q])
    along = (T_goal[:3, 3] - P) @ z  # distance before the goal along the approach axis
    last = (along >= -1e-6) & (along <= 0.08 - 0.01)  # the line's part away from the rounded corner
    off = P[last] - (T_goal[:3, 3] - np.outer(along[last], z))
    assert last.sum() > 5 and np.linalg.norm(off, axis=1).max() < 0.002


def test_start_equals_goal_gives_a_trivial_trajectory(planner, home):
    q_arm = home[planner.robot.q_indices("right")]
    res = planner.plan(PlanRequest("right", home, q_goal=q_arm))
    assert res.success, res.reason
    assert len(res.trajectory) == 2 and not res.trajectory.qd.any()
    np.testing.assert_array_equal(res.trajectory.q[0], q_arm)


def test_unreachable_pose_fails_fast_with_a_typed_reason(planner, home):
    res = planner.plan(PlanRequest("right", home, target=T_from_xyz_rpy([1.2, -0.9, 0.05], [np.pi, 0, 0])))
    assert res.status is PlanStatus.OUT_OF_REACH and res.stage == "ik" and not res.success
    assert "reach" in res.reason and res.trajectory is None
    assert res.timings_ms["ik"] < 5.0


def _wall_request(robot_model, home) -> PlanRequest:
    """The right arm from home to a joint goal with a 12 x 12 cm wall of points halfway between their
    tool positions: the direct segment is blocked."""
    arm = "right"
    q_goal = np.array([-0.4, -1.2, -1.0, 0.3, 2.5, 1.0, -1.5])
    assert robot_model.within_limits(q_goal, arm)
    a = robot_model.fk(home, "tcp_r")[:3, 3]
    b = robot_model.fk(robot_model.compose({arm: q_goal}, home), "tcp_r")[:3, 3]
    mid = 0.5 * (a + b)
    g = np.stack(np.meshgrid(np.linspace(-0.06, 0.06, 13), np.linspace(-0.06, 0.06, 13)), -1).reshape(-1, 2)
    wall = np.column_stack([np.full(len(g), mid[0]), mid[1] + g[:, 0], mid[2] + g[:, 1]])
    return PlanRequest(arm, home, q_goal=q_goal, cloud=wall, seed=5)


def test_blocked_straight_segment_goes_through_ompl_and_same_seed_same_plan(cfg, home, robot_model, monkeypatch):
    """A wall of points between start and goal: the direct segment is blocked, RRTConnect finds a way.
    The same seed gives the same path, also when every collision check is slowed down as on a loaded
    machine (the budgets that decide are counts, not wall time)."""
    import time

    from planning.collision_world import ArmChecker

    planner = MotionPlanner(cfg, robot_model)
    req = _wall_request(robot_model, home)
    wall, arm = req.cloud, req.arm
    first = planner.plan(req)
    assert first.success, first.reason
    assert len(first.path) > 2  # not the direct segment
    again = planner.plan(req)
    np.testing.assert_array_equal(first.path, again.path)
    np.testing.assert_array_equal(first.trajectory.q, again.trajectory.q)
    fast_ms = first.timings_ms["plan"]
    segment_valid = ArmChecker.segment_valid

    def slow(self, *args, **kwargs):
        t_end = time.perf_counter() + 3e-3  # ~10x a segment check's own time
        while time.perf_counter() < t_end:
            pass
        return segment_valid(self, *args, **kwargs)

    monkeypatch.setattr(ArmChecker, "segment_valid", slow)
    slowed = planner.plan(req)
    assert slowed.timings_ms["plan"] > 2.0 * fast_ms, (fast_ms, slowed.timings_ms)
    np.testing.assert_array_equal(first.path, slowed.path)
    # The MuJoCo world has no such wall; check the planner's own world with a fresh checker instead.
    checker = planner.world(wall, home).checker(arm)
    for q in first.trajectory.q[::3]:
        assert checker.arm_state_valid(home, q)


def test_a_request_bounds_the_planners_iterations(cfg, home, robot_model):
    """``PlanRequest.max_iterations`` replaces the planner's budget for that request: the wall above,
    which RRTConnect gets around with the shipped budget, is a typed failure after a single iteration,
    and a budget under one is a caller's bug."""
    from dataclasses import replace

    planner = MotionPlanner(cfg, robot_model)
    req = _wall_request(robot_model, home)
    assert planner.plan(req).success
    short = planner.plan(replace(req, max_iterations=1))
    assert not short.success and short.status is PlanStatus.NO_PATH and short.stage == "plan"
    assert "in 1 iterations" in short.reason, short.reason
    with pytest.raises(ValueError, match="max_iterations"):
        planner.plan(replace(req, max_iterations=0))


def test_held_object_moves_with_the_tool(cfg, planner, home, robot_model):
    """Lowering the tool: fine empty-handed, blocked by the table with a long box in the gripper."""
    arm = "right"
    down = np.array([0.0, 0.0, -0.07])
    # An IK solution above the spot from which the tool can go straight down (not every one can: an
    # elbow near its limit loses the line); which one IK finds first depends on its seed library.
    q_above = None
    for seed, yaw in enumerate((0.0, 0.4, -0.4, 0.8, -0.8, 1.2, -1.2, 1.57, 2.0, -2.0)):
        T = T_from_xyz_rpy([0.40, -0.20, 0.11], [np.pi, 0, yaw])
        res = planner.plan(PlanRequest(arm, home, target=ToolTarget(T, Symmetry.NONE), seed=seed))
        assert res.success, res.reason
        q = robot_model.compose({arm: res.q_goal}, home)
        if planner.plan(PlanRequest(arm, q, stroke=down)).success:
            q_above = q
            break
    assert q_above is not None, "no IK solution above the spot can lower the tool"
    hanging = np.eye(4)
    hanging[2, 3] = 0.05  # the box's centre 5 cm beyond the TCP, 10 cm tall: it reaches 1 cm below z = 0 at the bottom
    held = AttachedObject(arm, (0.02, 0.02, 0.05), hanging)
    blocked = planner.plan(PlanRequest(arm, q_above, stroke=down, attached=held))
    assert blocked.status is PlanStatus.LINE_FAILED and "collision" in blocked.reason
    lift = planner.plan(PlanRequest(arm, q_above, stroke=-down, attached=held))
    assert lift.success, lift.reason


def test_request_is_printable_and_bad_requests_are_results(planner, home):
    T = T_from_xyz_rpy([0.4, 0.1, 0.05], [np.pi, 0, 0])
    req = PlanRequest("left", home, target=T, approach=0.05, cloud=np.zeros((10, 3)), seed=3)
    text = repr(req)
    assert "arm=left" in text and "0.4" in text and "10 points" in text and "seed=3" in text
    bad = planner.plan(PlanRequest("left", home, target=T, q_goal=np.zeros(7)))
    assert bad.status is PlanStatus.BAD_REQUEST and "exactly one" in bad.reason
    assert planner.plan(PlanRequest("middle", home, target=T)).status is PlanStatus.BAD_REQUEST


def test_mujoco_replay_sees_what_an_unperceived_scene_hides(cfg, planner, home, clutter, clutter_world):
    """Negative control of the replay check: planned without the cloud, a pick into a box touches it."""
    arm = "left"
    k = _reachable_objects(clutter, arm)[0]
    obj = clutter.objects[k]
    T = pick_targets(obj, "suction")
    T[:3, 3] = obj.T_world_object[:3, 3]  # the cup in the middle of the box
    res = planner.plan(PlanRequest(arm, home, target=T))  # no cloud: the planner sees an empty table
    assert res.success, res.reason
    hits = robot_contacts(clutter_world, res.trajectory)
    assert any(f"object_{obj.name}" in a + b for _, a, b in hits)


def test_push_stroke_may_touch_only_the_band_it_sweeps(cfg, planner, home, robot_model):
    arm = "right"
    T = T_from_xyz_rpy([0.30, -0.25, 0.035], [np.pi, 0, 0.0])
    start = planner.plan(PlanRequest(arm, home, target=ToolTarget(T, Symmetry.NONE)))
    assert start.success, start.reason
    q0 = robot_model.compose({arm: start.q_goal}, home)
    stroke = np.array([0.12, 0.0, 0.0])
    g = np.stack(np.meshgrid(np.linspace(0.0, 0.04, 9), np.linspace(-0.02, 0.02, 9), np.linspace(0.01, 0.04, 4)), -1).reshape(-1, 3)
    block = T[:3, 3] + [0.06, 0.0, 0.0] + g - [0.0, 0.0, T[2, 3]]  # an object in the stroke's way
    blocked = planner.plan(PlanRequest(arm, q0, stroke=stroke, cloud=block))
    assert blocked.status is PlanStatus.LINE_FAILED and "collision" in blocked.reason
    # The line the arm could follow but not sweep free: its end joints (on the start's branch) come back.
    p_blocked = robot_model.fk(robot_model.compose({arm: blocked.q_goal}, home), "tcp_r")[:3, 3]
    np.testing.assert_allclose(p_blocked, T[:3, 3] + stroke, atol=1e-3)
    band = AllowedRegion(T[:3, 3], 0.07, end=T[:3, 3] + stroke)
    push = planner.plan(PlanRequest(arm, q0, stroke=stroke, cloud=block, allow=band))
    assert push.success, push.reason
    p_end = robot_model.fk(robot_model.compose({arm: push.trajectory.q[-1]}, home), "tcp_r")[:3, 3]
    np.testing.assert_allclose(p_end, T[:3, 3] + stroke, atol=1e-3)


def _tilt_deg(robot_model, q_full, arm):
    T = robot_model.fk(q_full, robot_model.tcp_frame(arm))
    return float(np.degrees(np.arccos(np.clip(-T[2, 2], -1.0, 1.0))))


def test_carry_path_keeps_the_tool_upright(cfg, planner, home, robot_model):
    """A joint path between two top-down tool poses with max_tilt_rad: every timed sample keeps the
    tool within the limit of pointing down; a start tilted beyond it is refused with the reason."""
    arm = "right"
    ends = []
    for xyz in ([0.42, -0.25, 0.20], [0.04, -0.40, 0.20]):
        res = planner.plan(PlanRequest(arm, home, target=ToolTarget(T_from_xyz_rpy(xyz, [np.pi, 0, 0]), Symmetry.NONE)))
        assert res.success, res.reason
        ends.append(res.q_goal)
    q_from = robot_model.compose({arm: ends[0]}, home)
    limit = np.radians(35.0)
    res = planner.plan(PlanRequest(arm, q_from, q_goal=ends[1], max_tilt_rad=limit, seed=3))
    assert res.success, res.reason
    tilts = [_tilt_deg(robot_model, robot_model.compose({arm: q}, home), arm) for q in res.trajectory.q]
    assert max(tilts) <= 35.0 + 1.0  # samples between the checked states (planner resolution) may lean a little more
    # At home the tool leans about 10 deg: as a start it breaks a 5 deg limit.
    assert _tilt_deg(robot_model, home, arm) > 5.0
    refused = planner.plan(PlanRequest(arm, home, q_goal=ends[1], max_tilt_rad=np.radians(5.0)))
    assert refused.status is PlanStatus.START_IN_COLLISION and "tilted" in refused.reason


def test_attached_box_contains_the_points_it_overlaps():
    T_tcp_object = np.eye(4)
    T_tcp_object[2, 3] = 0.03
    held = AttachedObject("left", (0.02, 0.01, 0.03), T_tcp_object)
    T_world_tcp = T_from_xyz_rpy([0.3, 0.1, 0.2], [np.pi, 0, np.pi / 2])  # tool down, turned 90 deg about z
    # The box spans z 0.14-0.20 (its centre 3 cm below the TCP); its 2 cm half extent (tool x) runs along world y.
    pts = np.array([[0.3, 0.1, 0.17], [0.3, 0.119, 0.17], [0.319, 0.1, 0.17], [0.3, 0.1, 0.145], [0.3, 0.1, 0.205]])
    assert held.contains(pts, T_world_tcp).tolist() == [True, True, False, True, False]
    assert held.contains(pts, T_world_tcp, margin=0.01).tolist() == [True, True, True, True, True]
    assert held.lowest_z(T_world_tcp) == pytest.approx(0.14)
    # Tool z horizontal (turned 90 deg about world x): the box's 1 cm half extent (tool y) hangs down.
    assert held.lowest_z(T_from_xyz_rpy([0.3, 0.1, 0.2], [np.pi / 2, 0, 0])) == pytest.approx(0.19)
