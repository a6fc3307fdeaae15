"""Arm backends: physics decides grasps and seals, the TCP tracks planned motions, backends agree.

Every scene is a real MuJoCo world (World.build with SceneObjects); motions are jerk-limited Ruckig
trajectories between PinocchioIK solutions (tests/motions.py). The tool's sensors decide success
(read_pick), the simulator's ground truth (object poses) checks them.
"""

import time

import numpy as np
import pytest

from executive.config import ConfigError, load_config
from motions import line, ptp, solve, top_down
from robot.backends.base import BackendError
from robot.backends.kinematic_backend import KinematicBackend
from robot.backends.mujoco_backend import MujocoBackend
from robot.backends.outcome import read_pick
from robot.backends.registry import UnknownBackend, backend_names, make_backend
from robot.backends.state import MotionPhase
from robot.objects import SceneObject
from robot.transforms import make_T, rpy_to_matrix
from robot.world import World

BACKENDS = ["mujoco", "kinematic"]
GRIP_XY = (0.40, -0.15)  # right arm (gripper)
SUCK_XY = (0.40, 0.15)  # left arm (suction)


def _box(name, size, xy, mass=None, porous=False, z=None):
    return SceneObject(name, "box", tuple(size), make_T(None, [xy[0], xy[1], size[2] / 2 if z is None else z]),
                       mass=mass, porous=porous)


class Pick:
    """Hover 10 cm above ``xyz`` (placed there), go straight down, take with the tool, lift 10 cm."""

    def __init__(self, backend_name, cfg, robot_model, home_q, objects, arm, xyz):
        self.world = World.build(cfg, objects)
        self.backend = make_backend(backend_name, self.world, cfg)
        self.robot, self.home, self.arm = robot_model, home_q, arm
        self.xyz = np.asarray(xyz, dtype=float)
        be = self.backend
        be.set_arm(arm, solve(robot_model, arm, top_down(*(self.xyz + [0, 0, 0.10])), home_q))
        be.run_for(0.1)
        self.z0 = {n: T[2, 3] for n, T in be.object_poses().items()}

    def move_to(self, xyz):
        be = self.backend
        be.start(line(self.robot, self.arm, be.q(self.arm), self.home, xyz, be.control_period_s))
        assert be.run_until_idle(5.0)
        return be.motion(self.arm)

    def grip(self):
        self.descent = self.move_to(self.xyz)
        self.backend.close_gripper(self.arm)
        assert self.backend.run_until_idle(3.0)
        self.at_close = read_pick(self.backend.tool(self.arm))
        return self.lift()

    def suck(self):
        self.backend.suction_on(self.arm)
        self.descent = self.move_to(self.xyz)
        self.backend.run_for(0.05)
        self.at_close = read_pick(self.backend.tool(self.arm))
        return self.lift()

    def lift(self):
        self.lifted = self.move_to(self.xyz + [0, 0, 0.10])
        self.backend.run_for(0.3)
        return read_pick(self.backend.tool(self.arm))

    def rise(self, name):
        """[m] how far the object rose (ground truth)."""
        return self.backend.object_poses()[name][2, 3] - self.z0[name]


@pytest.fixture(scope="module")
def pick(cfg, robot_model, home_q):
    return lambda backend, objects, arm, xyz: Pick(backend, cfg, robot_model, home_q, objects, arm, xyz)


# ------------------------------------------------------------------------------------------------
# Gripper
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
def test_gripper_grasps_a_30mm_cube_and_lifts_it_10cm(pick, backend):
    p = pick(backend, [_box("cube", (0.03, 0.03, 0.03), GRIP_XY)], "right", (*GRIP_XY, 0.025))
    after_lift = p.grip()
    assert p.descent.succeeded, p.descent.reason
    assert p.at_close.held, p.at_close.reason
    assert p.at_close.finger_width_m == pytest.approx(0.030, abs=0.0015)  # the sensor reads the cube
    assert after_lift.held, after_lift.reason
    assert p.rise("cube") == pytest.approx(0.10, abs=0.003)  # ground truth: it came along
    assert p.backend.held_object("right") == "cube"
    assert all(w.number == 0 for w in p.world.data.warning)  # the sim stepped cleanly
    assert p.backend._holding("right")  # motion supervision is tuned up for the held load (holding_tune)


@pytest.mark.parametrize("backend", BACKENDS)
def test_gripper_does_not_grasp_an_80mm_wide_box(pick, backend):
    p = pick(backend, [_box("box", (0.08, 0.08, 0.03), GRIP_XY)], "right", (*GRIP_XY, 0.025))
    after_lift = p.grip()
    assert not p.at_close.held and not after_lift.held
    assert after_lift.failure == "slip" and after_lift.finger_width_m < 0.002
    assert abs(p.rise("box")) < 0.002
    assert p.backend.held_object("right") is None
    if backend == "mujoco":  # the fingers landed on the box: motion supervision stopped the arm
        assert p.descent.phase is MotionPhase.FAILED and "blocked" in p.descent.reason
        assert p.descent.blocked  # supervision says so, not only its reason


def test_supervision_stops_at_the_collision_error_scaled_by_the_tune(cfg):
    """``MotionFollower.update(..., tune)``: the joint error that stops the arm is collision_error_rad x
    tune (``control.tracking.holding_tune`` while the tool holds an object)."""
    from planning.trajectory import Trajectory
    from robot.backends.motion import ArmLimits, MotionFollower

    n, tol = 7, cfg.control.tracking
    limits = ArmLimits(np.full(n, -3.0), np.full(n, 3.0), np.full(n, 1.0), np.full(n, 5.0), np.full(n, 50.0))
    t = np.arange(0.0, 1.0 + 1e-9, 0.004)
    q = np.zeros((len(t), n))
    traj = Trajectory("left", tuple(f"j{i}" for i in range(n)), 0.004, t, q, np.zeros_like(q), np.zeros_like(q))
    lag = np.zeros(n)
    lag[5] = 1.4 * tol.collision_error_rad  # a wrist lagging 1.4x the threshold, as under an unmodelled load

    def follow(tune: float, error: np.ndarray) -> MotionFollower:
        f = MotionFollower("left", traj.joint_names, np.zeros(n), limits, tol)
        f.start(traj, 0.0, np.zeros(n))
        f.update(0.1, error, np.zeros(n), 0.0, tune)
        return f

    assert follow(1.0, lag).phase is MotionPhase.FAILED and follow(1.0, lag).status(0.1).blocked
    assert follow(tol.holding_tune, lag).phase is MotionPhase.RUNNING
    held = follow(tol.holding_tune, lag * tol.holding_tune)  # 1.4x the raised threshold: something is in the way
    assert held.phase is MotionPhase.FAILED and held.status(0.1).blocked


def test_gripper_force_is_limited_to_the_command(cfg, robot_model, home_q):
    world = World.build(cfg, [_box("cube", (0.03, 0.03, 0.03), GRIP_XY)])
    be = MujocoBackend(world, cfg)
    be.set_arm("right", solve(robot_model, "right", top_down(*GRIP_XY, 0.025), home_q))
    be.close_gripper("right", force_n=5.0)
    assert be.run_until_idle(3.0)
    act = [world.model.actuator(f"servo_{j}").id for j in world.desc.tools["right"].finger_joints]
    assert be.tool("right").gripping
    be.run_for(be.control_period_s)  # the servo holds from the step it found the fingers held apart
    assert np.all(np.abs(world.data.actuator_force[act]) <= 5.0 + 1e-9)
    assert np.all(np.abs(world.data.actuator_force[act]) > 4.0)  # squeezing at the limit
    with pytest.raises(BackendError, match=r"grip force must be in \(0, 20\] N"):
        be.close_gripper("right", force_n=35.0)


def test_the_fingers_hold_as_soon_as_an_object_holds_them_apart(cfg, robot_model, home_q):
    """Pads closing on a 20 mm box bounce on it by about a millimetre and are never still until the
    set point reaches closed (0.4 s more); the servo holds once the gap stays ``block_lag_m`` behind
    the set point: the close takes the finger travel plus a few hundredths of a second."""
    world = World.build(cfg, [_box("box", (0.02, 0.02, 0.03), GRIP_XY, mass=0.2)])
    be = MujocoBackend(world, cfg)
    xyz = np.array([*GRIP_XY, 0.025])
    be.open_gripper("right", 0.029)
    be.set_arm("right", solve(robot_model, "right", top_down(*(xyz + [0, 0, 0.10])), home_q))
    be.run_for(0.3)
    be.start(line(robot_model, "right", be.q("right"), home_q, xyz, be.control_period_s))
    assert be.run_until_idle(5.0)
    t0 = world.data.time
    be.close_gripper("right")
    assert be.run_until_idle(3.0)
    travel_s = (0.029 - 0.020) / (2 * world.desc.tools["right"].finger_velocity)
    assert world.data.time - t0 < travel_s + 0.12
    tool = be.tool("right")
    assert tool.gripping and tool.finger_width_m == pytest.approx(0.020, abs=0.0015)
    be.run_for(0.05)
    act = [world.model.actuator(f"servo_{j}").id for j in world.desc.tools["right"].finger_joints]
    assert np.all(np.abs(world.data.actuator_force[act]) > 0.95 * cfg.robot.gripper_force)


# ------------------------------------------------------------------------------------------------
# Suction
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
def test_suction_holds_the_flat_top_of_a_box_while_lifting(pick, backend):
    p = pick(backend, [_box("box", (0.06, 0.04, 0.03), SUCK_XY)], "left", (*SUCK_XY, 0.03))
    after_lift = p.suck()
    assert p.at_close.held and p.at_close.vacuum == 1.0, p.at_close.reason
    assert after_lift.held, after_lift.reason
    assert p.rise("box") == pytest.approx(0.10, abs=0.003)
    assert p.backend.held_object("left") == "box"
    assert all(w.number == 0 for w in p.world.data.warning)
    p.backend.suction_off("left")
    p.backend.run_for(0.5)
    assert p.rise("box") < 0.002 and not read_pick(p.backend.tool("left")).held  # released, back on the table


NO_SEAL = {
    "porous": ([_box("o", (0.06, 0.04, 0.03), SUCK_XY, porous=True)], 0.03, "porous"),
    # a pen (8 mm across, narrower than the 20 mm cup) lying on the table
    "pen": ([SceneObject("o", "cylinder", (0.004, 0.14), make_T(rpy_to_matrix([0, np.pi / 2, 0.3]), [*SUCK_XY, 0.004]))],
            0.008, "not all on o"),
    # the cup centred on the box's edge: half the rim is over the table
    "box_edge": ([_box("o", (0.06, 0.04, 0.03), (SUCK_XY[0] + 0.03, SUCK_XY[1]))], 0.03, "not all on o"),
}


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("case", list(NO_SEAL))
def test_suction_does_not_seal(pick, backend, case):
    objects, z, why = NO_SEAL[case]
    p = pick(backend, objects, "left", (*SUCK_XY, z))
    after_lift = p.suck()
    assert p.descent.succeeded, p.descent.reason  # the cup did reach the surface
    assert not p.at_close.held and why in p.at_close.reason
    assert p.at_close.vacuum < 1.0
    assert not after_lift.held and after_lift.failure == "seal"
    assert abs(p.rise("o")) < 0.002


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_object_heavier_than_the_hold_force_drops(robot_model, home_q, backend):
    from executive.config import load_config

    weak = load_config(overrides={"robot": {"suction_hold_force": 6.0}})  # a weak vacuum: 6 N holds 0.61 kg
    mass = 1.5 * weak.robot.suction_hold_force / 9.81
    p = Pick(backend, weak, robot_model, home_q, [_box("heavy", (0.06, 0.04, 0.03), SUCK_XY, mass=mass)], "left", (*SUCK_XY, 0.03))
    after_lift = p.suck()
    assert p.at_close.held, p.at_close.reason  # it sealed...
    assert not after_lift.held and after_lift.failure == "seal"  # ...but the vacuum could not lift it
    assert abs(p.rise("heavy")) < 0.002


def test_adhesion_pulls_only_while_sealed(cfg, robot_model, home_q):
    """The adhesion actuator is off whenever the probe finds no seal, on (at the hold force) when it does."""
    p = Pick("mujoco", cfg, robot_model, home_q, [_box("o", (0.06, 0.04, 0.03), SUCK_XY, porous=True)], "left",
             (*SUCK_XY, 0.03))
    be, m, d = p.backend, p.world.model, p.world.data
    act = m.actuator("adhesion_suction_l_cup").id
    be.suction_on("left")
    p.move_to(p.xyz)
    assert d.ctrl[act] == 0.0 and d.actuator_force[act] == 0.0
    assert m.actuator_gainprm[act, 0] == pytest.approx(cfg.robot.suction_hold_force)


# ------------------------------------------------------------------------------------------------
# Motion
# ------------------------------------------------------------------------------------------------
def _planned_motions(robot_model, home_q, cfg):
    """Home -> above the table for both arms (full speed), then the right arm straight down 8 cm."""
    dt = 1.0 / cfg.sim.control_rate_hz
    q_r = solve(robot_model, "right", top_down(0.40, -0.15, 0.12), home_q)
    q_l = solve(robot_model, "left", top_down(0.45, 0.20, 0.10, 0.5), home_q)
    first = [ptp(robot_model, "right", cfg.robot.home.right, q_r, dt), ptp(robot_model, "left", cfg.robot.home.left, q_l, dt)]
    down = line(robot_model, "right", q_r, home_q, [0.40, -0.15, 0.04], dt)
    return first, down


def _run(backend, first, down):
    for traj in first:
        backend.start(traj)  # both arms at once
    assert backend.run_until_idle(5.0)
    backend.start(down)
    assert backend.run_until_idle(5.0)


@pytest.fixture(scope="module")
def motions(robot_model, home_q, cfg):
    first, down = _planned_motions(robot_model, home_q, cfg)
    for traj in [*first, down]:  # real trajectories within the YuMi's limits
        lim = robot_model.limits(traj.arm)
        assert np.all(np.abs(traj.qd) <= lim.velocity + 1e-6) and np.all(np.abs(traj.qdd) <= lim.acceleration + 1e-6)
    return first, down


def test_tracking_error_of_a_planned_trajectory_is_under_1mm_at_the_tcp(cfg, motions):
    first, down = motions
    be = MujocoBackend(World.build(cfg), cfg)
    for traj in first:
        be.start(traj)
    peak_speed = max(np.max(np.abs(t.qd)) for t in first)
    assert peak_speed > 2.0  # a fast motion, near the 3.14 rad/s joint limit
    wall = time.perf_counter()
    assert be.run_until_idle(5.0)
    wall = time.perf_counter() - wall
    assert be.time_s > wall  # faster than real time (about 15x here, on a loaded 2-core machine)
    for arm in ("left", "right"):
        st = be.motion(arm)
        assert st.succeeded and st.max_tcp_error_m < 0.001, (arm, st)
    be.start(down)
    assert be.run_until_idle(5.0)
    assert be.motion("right").max_tcp_error_m < 0.001


def test_kinematic_and_mujoco_end_in_the_same_joint_state(cfg, motions):
    first, down = motions
    ends = {}
    for name in BACKENDS:
        be = make_backend(name, World.build(cfg), cfg)
        _run(be, first, down)
        ends[name] = np.concatenate([be.q("left"), be.q("right")])
        assert be.motion("right").succeeded
    np.testing.assert_allclose(ends["mujoco"], ends["kinematic"], atol=1e-3)
    np.testing.assert_allclose(ends["kinematic"][7:], down.q[-1], atol=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_start_returns_at_once_and_progress_advances_until_done(cfg, motions, backend):
    first, _ = motions
    be = make_backend(backend, World.build(cfg), cfg)
    st = be.start(first[0])
    assert st.phase is MotionPhase.RUNNING and st.progress == 0.0 and be.time_s == 0.0  # nothing stepped yet
    seen = []
    while be.motion("right").busy:
        be.step()
        seen.append(be.motion("right").progress)
    assert seen == sorted(seen) and seen[-1] == 1.0 and be.motion("right").succeeded
    with pytest.raises(BackendError, match="starts .* rad from arm right's joint positions"):
        be.start(first[0])  # it starts at home, the arm is elsewhere now


@pytest.mark.parametrize("backend", BACKENDS)
def test_stop_brakes_to_rest_short_of_the_goal(cfg, motions, backend):
    first, _ = motions
    be = make_backend(backend, World.build(cfg), cfg)
    be.start(first[0])
    be.run_for(0.3 * first[0].duration)
    with pytest.raises(BackendError, match="busy"):
        be.start(first[0])
    be.stop("right")
    assert be.motion("right").phase is MotionPhase.STOPPING
    assert be.run_until_idle(2.0)
    st = be.motion("right")
    assert st.phase is MotionPhase.STOPPED and 0.3 <= st.progress < 1.0
    assert np.max(np.abs(be.qd("right"))) < 0.05
    assert np.max(np.abs(be.q("right") - first[0].q[-1])) > 0.1


# ------------------------------------------------------------------------------------------------
# Backend switching
# ------------------------------------------------------------------------------------------------
def test_backend_is_picked_by_config(tmp_path):
    world_cfg = load_config()
    world = World.build(world_cfg)
    for name, cls in (("mujoco", MujocoBackend), ("kinematic", KinematicBackend)):
        path = tmp_path / f"{name}.yaml"
        path.write_text(f"robot: {{backend: {name}}}\n")
        cfg = load_config(path)
        be = make_backend(cfg.robot.backend, world, cfg)
        assert type(be) is cls and be.name == name
    assert backend_names() == ("mujoco", "kinematic")
    with pytest.raises(UnknownBackend, match=r"^unknown backend 'ros' \(valid: mujoco, kinematic\)$"):
        make_backend("ros", world)
    with pytest.raises(ConfigError, match=r"^robot\.backend: 'ros' is not valid \(valid: mujoco, kinematic\)$"):
        load_config(overrides={"robot": {"backend": "ros"}})


def test_tool_commands_check_the_tool(cfg):
    be = make_backend("kinematic", World.build(cfg), cfg)
    with pytest.raises(BackendError, match="arm left carries a suction, not a gripper"):
        be.close_gripper("left")
    with pytest.raises(BackendError, match="unknown arm 'middle'"):
        be.motion("middle")


@pytest.mark.parametrize("override,message", [
    ({"suction": {"seal_gap_m": 0.5}}, "control.suction.seal_gap_m: must be in (0, 0.01] m, got 0.5"),
    ({"gripper": {"condim": 2}}, "control.gripper.condim: must be one of 1, 3, 4, 6, got 2"),
    ({"tracking": {"collision_error_rad": 0.0005}}, "control.tracking.collision_error_rad: must be above settle_tolerance_rad"),
    ({"servo": {"kp_big_nm_per_rad": 0.0}}, "control.servo.kp_big_nm_per_rad: must be in [1, 1e5] N m/rad, got 0.0"),
])
def test_control_config_is_validated_with_one_line(override, message):
    with pytest.raises(ConfigError) as e:
        load_config(overrides={"control": override})
    assert message in str(e.value) and "\n" not in str(e.value)


def test_together_opens_the_fingers_while_the_arm_moves(cfg, motions):
    """A Together step (the fingers opening on the way to a grasp) ends when the longer of its steps
    does, not after their sum, and both reach their goal."""
    from types import SimpleNamespace

    from py_trees.common import Status

    from behaviors.base import Move, Script, ScriptRunner, Together, ToolCommand

    first, _ = motions
    traj = next(t for t in first if t.arm == "right")  # the right arm carries the gripper
    be = MujocoBackend(World.build(cfg), cfg)
    be.close_gripper("right", 0.0)
    assert be.run_until_idle(3.0) and be.tool("right").finger_width_m < 1e-3
    width = 0.04
    open_ = ToolCommand("right", lambda: be.open_gripper("right", width), label="open")
    runner = ScriptRunner(SimpleNamespace(backend=be, arm_still_until={"left": 0.0, "right": 0.0}, background={}, off_plan=set()),
                          Script([Together([open_, Move([traj], label="move")])]))
    t0 = be.time_s
    while runner.advance() is Status.RUNNING:
        be.step()
    elapsed = be.time_s - t0
    travel = width / (2.0 * be.tool_spec("right", "gripper").finger_velocity)  # [s] 0.8 s at 25 mm/s a finger
    assert be.motion("right").succeeded
    assert be.tool("right").finger_width_m == pytest.approx(width, abs=1e-3)
    assert max(traj.duration, travel) <= elapsed < traj.duration + travel - 0.2


def test_an_arm_that_let_go_starts_its_next_motion_only_once_the_object_fell_clear(cfg, motions):
    """After a LetGo step the script goes on at once, but the arm's next Move waits out the fall (the
    runner is asked to let that sim time pass), and the other arm is not held."""
    from py_trees.common import Status

    from behaviors.base import LetGo, Move, Script, ScriptRunner

    class Mission:  # the part of executive.mission.Mission a ScriptRunner uses
        def __init__(self, backend):
            self.backend, self.wait_until = backend, 0.0
            self.arm_still_until = {"left": 0.0, "right": 0.0}
            self.background, self.off_plan = {}, set()  # no carries in the background

        def wait_sim(self, duration_s):
            self.wait_until = max(self.wait_until, self.backend.time_s + duration_s)
            return self.wait_until

        def hold_arm(self, arm, duration_s):
            self.arm_still_until[arm] = max(self.arm_still_until[arm], self.backend.time_s + duration_s)

    first, _ = motions
    right = next(t for t in first if t.arm == "right")
    left = next(t for t in first if t.arm == "left")
    be = MujocoBackend(World.build(cfg), cfg)
    m = Mission(be)
    t0 = be.time_s
    assert ScriptRunner(m, Script([LetGo("right", 0.3, label="drop")])).advance() is Status.SUCCESS
    assert be.time_s == t0  # no time passed: the script went on
    other = ScriptRunner(m, Script([Move([left], label="left moves")]))
    assert other.advance() is Status.RUNNING and be.motion("left").busy  # the other arm starts at once
    held = ScriptRunner(m, Script([Move([right], label="right moves")]))
    started = None
    while held.advance() is Status.RUNNING:
        if started is None and be.motion("right").busy:
            started = be.time_s
        assert m.wait_until >= min(t0 + 0.3, be.time_s) - 1e-9  # the runner was asked to let the fall pass
        be.step()
    assert started is not None and started >= t0 + 0.3 - 1e-9
    assert be.motion("right").succeeded


@pytest.mark.parametrize("go_on", [True, False])
def test_a_move_stopped_by_a_contact_goes_on_only_when_its_blocked_ok_says_so(cfg, robot_model, home_q, go_on):
    """A Move's ``blocked_ok`` is asked when supervision stopped its arm on a contact (the gripper
    coming down onto a 9 cm wide box, 6 cm high): True lets the script go on from where the arm came to rest, False
    fails it as before; a move that ran through is never asked."""
    from py_trees.common import Status

    from types import SimpleNamespace

    from behaviors.base import Check, Move, Script, ScriptRunner

    arm, xy = "right", GRIP_XY
    be = MujocoBackend(World.build(cfg, [_box("block", (0.09, 0.09, 0.06), xy, mass=2.0)]), cfg)
    be.set_arm(arm, solve(robot_model, arm, top_down(xy[0] + 0.1, xy[1], 0.12), home_q))
    be.run_for(0.1)
    over = line(robot_model, arm, be.q(arm), home_q, (xy[0], xy[1], 0.12), be.control_period_s)
    down = line(robot_model, arm, over.q[-1], home_q, (xy[0], xy[1], 0.02), be.control_period_s)
    asked, checked = [], []

    def blocked_ok():
        asked.append(be.T_world_tcp(arm)[2, 3])
        return go_on

    noted = []
    mission = SimpleNamespace(backend=be, arm_still_until={"left": 0.0, "right": 0.0}, background={}, off_plan=set(),
                              motion_blocked=lambda traj, status: noted.append(traj), wait_sim=lambda s: None)
    runner = ScriptRunner(mission, Script([Move([over], label="over", blocked_ok=blocked_ok), Move([down], label="down", blocked_ok=blocked_ok),
                                         Check(lambda: checked.append(be.time_s) or "", label="after")]))
    while (status := runner.advance()) is Status.RUNNING:
        be.step()
    assert be.motion(arm).blocked and len(asked) == 1 and noted == [down]  # asked once, for the blocked move only
    assert asked[0] > 0.06  # stopped on the box, not through it
    if go_on:
        assert status is Status.SUCCESS and len(checked) == 1
    else:
        assert status is Status.FAILURE and "down: " in runner.reason and "blocked" in runner.reason and not checked


def test_a_planned_step_now_plans_within_the_tick(cfg, motions):
    """``Planned(..., now=True)`` calls its plan when the step is reached, with no compute job (the
    mission here has no ``submit``): None is nothing to do and takes no time; a trajectory is
    followed to its end."""
    from types import SimpleNamespace

    from py_trees.common import Status

    from behaviors.base import Planned, Script, ScriptRunner

    first, _ = motions
    traj = next(t for t in first if t.arm == "right")
    be = MujocoBackend(World.build(cfg), cfg)
    mission = SimpleNamespace(backend=be, arm_still_until={"left": 0.0, "right": 0.0}, background={}, off_plan=set(),
                              motion_blocked=lambda traj, status: None)
    calls = []
    t0 = be.time_s
    nothing = ScriptRunner(mission, Script([Planned("right", lambda: calls.append("none") or None, now=True)]))
    assert nothing.advance() is Status.SUCCESS and be.time_s == t0 and calls == ["none"]
    runner = ScriptRunner(mission, Script([Planned("right", lambda: calls.append("move") or traj, now=True)]))
    while runner.advance() is Status.RUNNING:
        be.step()
    assert calls == ["none", "move"] and be.motion("right").succeeded
    assert np.allclose(be.q("right"), traj.q[-1], atol=2e-3)
